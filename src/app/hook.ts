// The test and bench hook: window.__nonstop, read live from the page's modules, with a few controls
// (tests/browser/*.ts, bench/*.ts). installHook(parts) -> window.__nonstop set.
import { Vector3 } from 'three';
import type { Playback } from './playback.ts';
import type { Session } from './session.ts';
import type { SongIntake } from './song.ts';
import type { StageView } from './stage.ts';
import type { Status } from './status.ts';

export interface HookParts {
  status: Status;
  stageView: StageView;
  playback: Playback;
  session: Session;
  song: SongIntake;
}

// parts -> the hook object: every field a getter over the module that owns it
function createHook({ status, stageView, playback, session, song }: HookParts) {
  const pelvis = new Vector3();
  return {
    get generated() {
      return { nonstop: session.run('nonstop')?.generated ?? 0, compare: session.run('compare')?.generated ?? 0 };
    },
    get done() {
      return { nonstop: !!session.run('nonstop')?.done, compare: !!session.run('compare')?.done };
    },
    get time() {
      return playback.time;
    },
    get playing() {
      return playback.playing;
    },
    get shownFrame() {
      return playback.shownFrame;
    },
    get freezing() {
      const meter = session.meter;
      return meter
        ? {
            nonstop: meter.rate('nonstop'),
            compare: meter.rate('compare'),
            windows: { nonstop: meter.windows('nonstop').length, compare: meter.windows('compare').length },
          }
        : null;
    },
    /** main-thread cost since the last read: frames, panel redraws, ms in posing / panel / stage.render, seconds */
    get frameCost() {
      return playback.readCost();
    },
    get quality() {
      return stageView.stage?.quality ?? null;
    },
    get warm() {
      return { ...session.warm };
    },
    get dancer() {
      return stageView.dancer?.kind ?? null;
    },
    get webgl() {
      return !!stageView.stage;
    },
    get pelvis() {
      const d = stageView.dancer;
      return d ? d.pelvis(pelvis).toArray() : null;
    },
    showDancer(v: boolean) {
      stageView.stage?.showDancer(v);
      stageView.stage?.render();
    },
    play() {
      if (playback.loaded && !playback.playing) playback.toggle();
    },
    pause() {
      if (playback.playing) playback.toggle();
    },
    seek(s: number) {
      playback.seek(s);
    },
    show: session.show,
    /** what the A/B's other track dances (src/app/comparisons.ts), and a control to change it */
    get comparison() {
      return session.comparison;
    },
    compareWith: session.compareWith,
    get phase() {
      return status.phase;
    },
    get error() {
      return status.error;
    },
    get frames() {
      return session.frames;
    },
    get waiting() {
      return playback.waiting;
    },
    get shown() {
      return session.shown;
    },
    get danceAt() {
      return session.danceAt;
    },
    get firstFramesAt() {
      return session.firstFramesAt;
    },
    get firstMovingFrameAt() {
      return playback.firstMovingFrameAt;
    },
    get droppedAt() {
      return song.droppedAt;
    },
    get songReadyAt() {
      return song.songReadyAt;
    },
    get grid() {
      return session.grid;
    },
    get genre() {
      return session.genre;
    },
  };
}

declare global {
  interface Window {
    /** What the page is doing, for tests and `npm run bench`. */
    __nonstop: ReturnType<typeof createHook>;
  }
}

/** parts -> window.__nonstop reading them live. */
export function installHook(parts: HookParts): void {
  window.__nonstop = createHook(parts);
}
