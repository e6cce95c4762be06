// Playback: the song's clock (src/ui/player.ts) behind Play/Pause, the seek bar (src/ui/timeline.ts) and the clock
// text, and the loop that shows the frame under the playhead on the stage: playback held while generation is behind,
// the panel (clock, seek bar, meter plot, rates) redrawn at most 10 times a second and only on change.
// createPlayback(elements, status, stageView) -> Playback; follow(dance) starts the loop.
import { createPlayer, type Player } from '../ui/player.ts';
import { audioContext, type Song } from '../ui/song.ts';
import type { DanceView, Run } from './dance-view.ts';
import type { PageElements } from './dom.ts';
import { createPanel, mmss, type Panel } from './panel.ts';
import type { StageView } from './stage.ts';
import type { Status } from './status.ts';

const PANEL_EVERY_MS = 100; // clock, seek bar, meter and rates redraw at most 10 times a second (and only on change: panel.ts)

/** Main-thread cost of the loop: frames, panel redraws, ms in posing / panel / stage.render since `since`. */
export interface FrameCost {
  frames: number;
  panelDraws: number;
  poseMs: number;
  uiMs: number;
  stageMs: number;
  since: number;
}

export interface Playback {
  readonly loaded: boolean;
  readonly playing: boolean;
  /** song position, seconds */
  readonly time: number;
  /** paused because generation is behind */
  readonly waiting: boolean;
  readonly shownFrame: number;
  /** when the dancer first showed a new frame while playing, since the last rewind */
  readonly firstMovingFrameAt: number | null;
  /** song -> a player for it, the clock at 0:00 of its length */
  load(song: Song): void;
  /** (nothing) -> playing if paused, paused if playing or waiting (not while a video is filmed) */
  toggle(): void;
  /** (nothing) -> playing from the playhead unless it plays; true when it started */
  resume(): boolean;
  /** (nothing) -> back at 0, the first moving frame counted afresh */
  rewind(): void;
  /** (nothing) -> paused, not waiting */
  stop(): void;
  /** (nothing) -> Play and the seek bar usable (the first frames are there) */
  enable(): void;
  seek(seconds: number): void;
  /** (nothing) -> playback paused and the stage left alone until the returned function gives it back */
  takeStage(): () => void;
  /** dance -> the loop showing it, once per animation frame */
  follow(dance: DanceView): void;
  /** (nothing) -> the cost since the last read, with its span in seconds */
  readCost(): FrameCost & { seconds: number };
}

type Elements = Pick<PageElements, 'play' | 'seek' | 'marks' | 'clock' | 'rateNonstop' | 'rateCompare' | 'jitterNonstop' | 'jitterCompare'>;

/** What the loop and the controls share: the player, whether it waits for the dance, the last frame shown. */
interface State {
  els: Elements;
  status: Status;
  stageView: StageView;
  panel: Panel;
  player: Player | null;
  waiting: boolean;
  filming: boolean; // a video is being rendered on the stage: the loop leaves the stage alone
  lastShownFrame: number;
  firstMovingFrameAt: number | null;
  panelAt: number;
  cost: FrameCost;
}

/** Playback driving `els`, showing frames on `stageView`; the label under the progress bar through `status`. */
export function createPlayback(els: Elements, status: Status, stageView: StageView): Playback {
  const cost: FrameCost = { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: 0 };
  const st: State = {
    els,
    status,
    stageView,
    panel: null!,
    player: null,
    waiting: false,
    filming: false,
    lastShownFrame: -1,
    firstMovingFrameAt: null,
    panelAt: -Infinity,
    cost,
  };
  st.panel = createPanel(els, (s) => st.player?.seek(s));
  els.play.addEventListener('click', () => toggle(st));
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) {
      e.preventDefault();
      toggle(st);
    }
  });
  return playbackOf(st);
}

// state -> Play/Pause flipped (not while a video is filmed: the stage belongs to it)
function toggle(st: State): void {
  const player = st.player;
  if (!player || st.filming) return;
  audioContext();
  if (player.playing || st.waiting) {
    player.pause();
    st.waiting = false;
    st.els.play.textContent = '▶';
  } else {
    player.play();
    st.els.play.textContent = '❚❚';
  }
}

// state, rAF time, dance -> the dancer posed at the playhead, the panel redrawn (throttled), the stage drawn if anything changed
function tick(st: State, now: number, dance: DanceView): void {
  if (st.filming) return;
  const cost = st.cost;
  const c0 = performance.now();
  showFrame(st, dance);
  const c1 = performance.now();
  if (now - st.panelAt >= PANEL_EVERY_MS) {
    st.panelAt = now;
    if (st.panel.draw(dance, st.player?.time() ?? 0)) cost.panelDraws++;
  }
  const c2 = performance.now();
  st.stageView.stage?.render();
  cost.frames++;
  cost.poseMs += c1 - c0;
  cost.uiMs += c2 - c1;
  cost.stageMs += performance.now() - c2;
}

// state, dance -> the frame under the playhead on the dancer (posed only when it changed); playback held while behind
function showFrame(st: State, dance: DanceView): void {
  const run = dance.run(dance.shown);
  if (!run || run.generated === 0 || !st.stageView.dancer) return;
  const t = st.player?.time() ?? 0;
  const frame = Math.min(Math.floor(t * dance.fps), dance.frames - 1);
  hold(st, run, frame, dance.fps); // resumed once a second more is generated
  const show = Math.min(frame, run.generated - 1);
  st.stageView.pose(run.data, show);
  if (show !== st.lastShownFrame && st.player?.playing && st.lastShownFrame >= 0 && st.firstMovingFrameAt === null) {
    st.firstMovingFrameAt = performance.now();
  }
  st.lastShownFrame = show;
}

// state, run, wanted frame, frames ahead -> paused while the frame is not generated yet, resumed once `ahead` more are ready
function hold(st: State, run: Run, frame: number, ahead: number): void {
  const player = st.player;
  if (!player) return;
  if (player.playing && frame >= run.generated && !run.done) {
    player.pause();
    st.waiting = true;
    st.status.caption('Waiting for the dance to catch up…');
  } else if (st.waiting && (run.done || run.generated > frame + ahead || run.error)) {
    st.waiting = false;
    if (!run.error) player.play();
  }
}

// state -> the Playback over it
function playbackOf(st: State): Playback {
  const { els } = st;
  return {
    get loaded() {
      return !!st.player;
    },
    get playing() {
      return !!st.player?.playing;
    },
    get time() {
      return st.player?.time() ?? 0;
    },
    get waiting() {
      return st.waiting;
    },
    get shownFrame() {
      return st.lastShownFrame;
    },
    get firstMovingFrameAt() {
      return st.firstMovingFrameAt;
    },
    load(song) {
      st.player = createPlayer(audioContext(), song.buffer);
      st.player.onended = () => {
        els.play.textContent = '▶';
      };
      els.clock.textContent = `0:00 / ${mmss(song.audio.duration)}`;
    },
    toggle: () => toggle(st),
    resume() {
      if (!st.player || st.player.playing) return false;
      st.player.play();
      els.play.textContent = '❚❚';
      return true;
    },
    rewind() {
      st.firstMovingFrameAt = null;
      st.lastShownFrame = -1;
      st.player?.seek(0);
    },
    stop() {
      st.player?.pause();
      st.waiting = false;
    },
    enable() {
      els.play.disabled = els.seek.disabled = false;
    },
    seek(s) {
      st.player?.seek(s);
    },
    takeStage() {
      st.player?.pause();
      st.waiting = false;
      els.play.textContent = '▶';
      st.filming = true;
      return () => {
        st.filming = false;
        st.lastShownFrame = -1;
        st.stageView.forget(); // the loop poses the playhead's frame again
        st.stageView.stage?.invalidate();
      };
    },
    follow(dance) {
      const frame = (now: number) => {
        requestAnimationFrame(frame);
        tick(st, now, dance);
      };
      requestAnimationFrame(frame);
    },
    readCost() {
      const cost = st.cost;
      const now = performance.now(),
        r = { ...cost, seconds: (now - cost.since) / 1000 };
      Object.assign(cost, { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: now });
      return r;
    },
  };
}
