// Playback: the song's clock (src/ui/player.ts) behind Play/Pause, the seek bar (src/ui/timeline.ts) and the clock
// text, and the loop that shows the frame under the playhead on the stage: playback held while generation is behind,
// the panel (clock, seek bar, meter plot, rates) redrawn at most 10 times a second and only on change.
// createPlayback(elements, status, stageView) -> Playback; follow(dance) starts the loop.
import { JITTER } from '../motion/jitter.ts';
import { type Meter, TRACKS, type Track } from '../ui/meter.ts';
import { createPlayer, type Player } from '../ui/player.ts';
import { audioContext, type Song } from '../ui/song.ts';
import { createTimeline } from '../ui/timeline.ts';
import type { PageElements } from './dom.ts';
import type { StageView } from './stage.ts';
import type { Status } from './status.ts';

const PANEL_EVERY_MS = 100; // clock, seek bar, meter and rates redraw at most 10 times a second (and only on change)

/** A dance being generated, as the loop reads it. */
export interface Run {
  data: Float32Array; // frames * 219, filled from frame 0 up to `generated`
  generated: number;
  done: boolean;
  error: string | null;
}

/** What the loop shows: the shown track's run at the dance's frame rate, and the meter beside it. */
export interface DanceView {
  readonly fps: number;
  readonly frames: number;
  /** the song's length, seconds (0 while there is none) */
  readonly duration: number;
  readonly shown: Track;
  readonly meter: Meter | null;
  run(track: Track): Run | undefined;
}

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

// seconds -> m:ss
export const mmss = (s: number) => `${Math.floor(s / 60)}:${String(Math.floor(s % 60)).padStart(2, '0')}`;

// element, text -> textContent set only when it differs (no needless relayout)
function setText(el: HTMLElement, text: string): void {
  if (el.textContent !== text) el.textContent = text;
}

type Elements = Pick<PageElements, 'play' | 'seek' | 'marks' | 'clock' | 'rateNonstop' | 'rateCompare' | 'jitterNonstop' | 'jitterCompare'>;

/** Playback driving `els`, showing frames on `stageView`; the label under the progress bar through `status`. */
export function createPlayback(els: Elements, status: Status, stageView: StageView): Playback {
  let player: Player | null = null;
  let waiting = false;
  let filming = false; // a video is being rendered on the stage: the loop leaves the stage alone
  let lastShownFrame = -1;
  let firstMovingFrameAt: number | null = null;
  let panelAt = -Infinity;
  let panelKey = '';
  const cost: FrameCost = { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: 0 };
  const timeline = createTimeline(els.seek, els.marks, (s) => player?.seek(s));

  // (nothing) -> Play/Pause flipped (not while a video is filmed: the stage belongs to it)
  function toggle(): void {
    if (!player || filming) return;
    audioContext();
    if (player.playing || waiting) {
      player.pause();
      waiting = false;
      els.play.textContent = '▶';
    } else {
      player.play();
      els.play.textContent = '❚❚';
    }
  }

  // rAF time, dance -> the dancer posed at the playhead, the panel redrawn (throttled), the stage drawn if anything changed
  function tick(now: number, dance: DanceView): void {
    if (filming) return;
    const c0 = performance.now();
    showFrame(dance);
    const c1 = performance.now();
    if (now - panelAt >= PANEL_EVERY_MS) {
      panelAt = now;
      drawPanel(dance);
    }
    const c2 = performance.now();
    stageView.stage?.render();
    cost.frames++;
    cost.poseMs += c1 - c0;
    cost.uiMs += c2 - c1;
    cost.stageMs += performance.now() - c2;
  }

  // dance -> the frame under the playhead on the dancer (posed only when it changed); playback held while behind
  function showFrame(dance: DanceView): void {
    const run = dance.run(dance.shown);
    if (!run || run.generated === 0 || !stageView.dancer) return;
    const t = player?.time() ?? 0;
    const frame = Math.min(Math.floor(t * dance.fps), dance.frames - 1);
    hold(run, frame, dance.fps); // resumed once a second more is generated
    const show = Math.min(frame, run.generated - 1);
    stageView.pose(run.data, show);
    if (show !== lastShownFrame && player?.playing && lastShownFrame >= 0 && firstMovingFrameAt === null) {
      firstMovingFrameAt = performance.now();
    }
    lastShownFrame = show;
  }

  // run, wanted frame, frames ahead -> paused while the frame is not generated yet, resumed once `ahead` more are ready
  function hold(run: Run, frame: number, ahead: number): void {
    if (!player) return;
    if (player.playing && frame >= run.generated && !run.done) {
      player.pause();
      waiting = true;
      status.caption('Waiting for the dance to catch up…');
    } else if (waiting && (run.done || run.generated > frame + ahead || run.error)) {
      waiting = false;
      if (!run.error) player.play();
    }
  }

  // dance -> clock, seek bar, meter plot and rates redrawn when what they show changed
  function drawPanel(dance: DanceView): void {
    const run = dance.run(dance.shown);
    const meter = dance.meter;
    const t = player?.time() ?? 0;
    const duration = dance.duration;
    const nw = meter ? `${meter.windows('nonstop').length},${meter.windows('compare').length}` : '';
    const key = `${Math.round(t * 10)}|${duration}|${run?.generated ?? -1}|${dance.shown}|${!!dance.run('compare')}|${nw}|${dance.frames}`;
    if (key === panelKey) return;
    panelKey = key;
    cost.panelDraws++;
    setText(els.clock, `${mmss(t)} / ${mmss(duration)}`);
    timeline.setTime(t, duration || 1);
    if (run) timeline.draw(run.generated / Math.max(1, dance.frames), meter?.windows(dance.shown) ?? [], dance.frames);
    if (!meter) return;
    meter.draw(t, dance.shown, !!dance.run('compare'));
    for (const tr of TRACKS) {
      const el = tr === 'nonstop' ? els.rateNonstop : els.rateCompare;
      setText(el, meter.windows(tr).length ? `${(meter.rate(tr) * 100).toFixed(1)}%` : '–');
      // jitter over the last seconds up to the playhead; red above the ground truth's band
      const jel = tr === 'nonstop' ? els.jitterNonstop : els.jitterCompare,
        j = meter.jitter(tr, t);
      setText(jel, j === null ? '–' : j.toFixed(2));
      jel.classList.toggle('rough', j !== null && j > JITTER.truthBand[1]);
    }
  }

  els.play.addEventListener('click', toggle);
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) {
      e.preventDefault();
      toggle();
    }
  });

  return {
    get loaded() {
      return !!player;
    },
    get playing() {
      return !!player?.playing;
    },
    get time() {
      return player?.time() ?? 0;
    },
    get waiting() {
      return waiting;
    },
    get shownFrame() {
      return lastShownFrame;
    },
    get firstMovingFrameAt() {
      return firstMovingFrameAt;
    },
    load(song) {
      player = createPlayer(audioContext(), song.buffer);
      player.onended = () => {
        els.play.textContent = '▶';
      };
      els.clock.textContent = `0:00 / ${mmss(song.audio.duration)}`;
    },
    toggle,
    resume() {
      if (!player || player.playing) return false;
      player.play();
      els.play.textContent = '❚❚';
      return true;
    },
    rewind() {
      firstMovingFrameAt = null;
      lastShownFrame = -1;
      player?.seek(0);
    },
    stop() {
      player?.pause();
      waiting = false;
    },
    enable() {
      els.play.disabled = els.seek.disabled = false;
    },
    seek(s) {
      player?.seek(s);
    },
    takeStage() {
      player?.pause();
      waiting = false;
      els.play.textContent = '▶';
      filming = true;
      return () => {
        filming = false;
        lastShownFrame = -1;
        stageView.forget(); // the loop poses the playhead's frame again
        stageView.stage?.invalidate();
      };
    },
    follow(dance) {
      const frame = (now: number) => {
        requestAnimationFrame(frame);
        tick(now, dance);
      };
      requestAnimationFrame(frame);
    },
    readCost() {
      const now = performance.now(),
        r = { ...cost, seconds: (now - cost.since) / 1000 };
      Object.assign(cost, { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: now });
      return r;
    },
  };
}
