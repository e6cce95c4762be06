// One track's worker run (src/model/client.ts): its frames buffer filled as chunks arrive, the meter fed, and for
// Nonstop the progress bar, the beat-time note, playback started once the first generated step is there.
// launchRun(context, song, what, onStep) -> Job.
import type { Features } from '../audio/features.ts';
import type { BeatGrid } from '../audio/grid.ts';
import type { ModelSet } from '../model/assets.ts';
import { type GenerationCallbacks, type Phase, startGeneration } from '../model/client.ts';
import type { GenreChoice } from '../model/generate.ts';
import type { Manifest, Variant } from '../model/manifest.ts';
import { DIM } from '../motion/motion.ts';
import type { Meter, Track } from '../ui/meter.ts';
import type { Song } from '../ui/song.ts';
import type { Run } from './dance-view.ts';
import type { Playback } from './playback.ts';
import { beatMessage, genreMessage } from './song.ts';
import type { Status } from './status.ts';

/** A run of one track: its frames as they arrive, and how to stop its workers. */
export interface Job extends Run {
  cancel: () => void;
}

/** What a run reads and updates of the session it belongs to (read when each message arrives). */
export interface RunContext {
  readonly status: Status;
  readonly playback: Playback;
  readonly manifest: Manifest | null;
  readonly meter: Meter | null;
  readonly frames: number;
  readonly shown: Track;
  grid: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null;
  genre: GenreChoice | null; // the genre Nonstop danced (Auto's pick), once the song is known
  firstFramesAt: number | null;
  autoPlayed: boolean;
  compareMayLoad: boolean;
  onDanced(done: boolean): void;
  warmUp(): void;
  /** the genre a Nonstop run dances, once it is known (the picker's Auto names it) */
  showGenre(g: GenreChoice): void;
  fail(err: unknown): void;
}

/** What a run dances: the track, the genre, the model set and variant, the name its messages give it. */
export interface RunOf {
  track: Track;
  genre: string;
  set: ModelSet;
  variant: Variant;
  label: string;
}

/** context, song, what, features -> a worker run filling its frame buffer (onStep after each chunk) */
export function launchRun(ctx: RunContext, song: Song, what: RunOf, features: Features | Promise<Features>, onStep: () => void = () => {}): Job {
  const run: Job = { data: new Float32Array(ctx.frames * DIM), generated: 0, done: false, error: null, cancel: () => {} };
  const job = startGeneration(
    { samples: song.audio.samples, sampleRate: song.audio.sampleRate, genre: what.genre, set: what.set, variant: what.variant, name: song.name, features },
    runCallbacks(ctx, run, what, onStep),
  );
  run.cancel = job.cancel;
  return run;
}

// (context, run, what, onStep) -> the worker's callbacks for that run
function runCallbacks(ctx: RunContext, run: Job, { track, label }: RunOf, onStep: () => void): GenerationCallbacks {
  return {
    onProgress(phase, done, total) {
      if (track === 'nonstop') showProgress(ctx.status, phase, done, total);
    },
    onGrid(g) {
      if (track !== 'nonstop') return;
      ctx.grid = g;
      const note = beatMessage(g);
      if (note) ctx.status.say(note, 'info');
    },
    onGenre(g) {
      if (track !== 'nonstop') return;
      ctx.genre = g;
      ctx.showGenre(g);
      // after the grid's note, which it keeps
      const note = [ctx.grid && beatMessage(ctx.grid), genreMessage(g)].filter(Boolean).join(' ');
      if (note) ctx.status.say(note, 'info');
    },
    onFrames(start, data) {
      if (addFrames(ctx, run, track, start, data)) onStep();
    },
    onDone() {
      run.done = true;
      run.generated = ctx.frames;
      if (track === 'nonstop') nonstopDone(ctx);
      onStep();
      ctx.warmUp();
    },
    onError(err) {
      run.error = err.message;
      if (track === 'nonstop' || ctx.shown === track) ctx.fail(err);
      else ctx.status.say(`${label}: ${err.message}`, 'info');
      ctx.warmUp();
    },
  };
}

// (status, phase, done, total) -> Nonstop's progress on the bar
function showProgress(status: Status, phase: Phase, done: number, total: number): void {
  if (phase === 'features') {
    status.phase = 'features';
    status.progress('Listening to the music…', 0.03 + 0.27 * (total ? done / total : 0));
  }
  if (phase === 'models') {
    status.phase = 'models';
    status.progress('Loading the dance models…', 0.32);
  }
  if (phase === 'generate') {
    status.phase = 'generate';
    status.progress(`Dancing ahead: ${Math.round((100 * done) / Math.max(1, total))}%`, 0.35 + 0.65 * (total ? done / total : 0));
  }
}

// (context, run, track, first frame, frames) -> the frames in the run's buffer, the meter fed, playback started once
// Nonstop's first generated step (past the seed) is there; false when none of them falls inside the song
function addFrames(ctx: RunContext, run: Job, track: Track, start: number, data: Float32Array): boolean {
  const n = Math.min(data.length / DIM, ctx.frames - start);
  if (n <= 0) return false;
  run.data.set(data.subarray(0, n * DIM), start * DIM);
  run.generated = Math.max(run.generated, start + n);
  ctx.meter?.add(track, run.data, 0, run.generated);
  if (track === 'nonstop' && ctx.firstFramesAt === null) ctx.firstFramesAt = performance.now();
  if (track === 'nonstop' && !ctx.autoPlayed && run.generated > (ctx.manifest?.past ?? 0)) {
    ctx.autoPlayed = true;
    ctx.playback.resume();
  }
  ctx.playback.enable();
  return true;
}

// context -> Nonstop's dance whole: the comparison may load, the bar says so, playback started if it has not been
function nonstopDone(ctx: RunContext): void {
  ctx.compareMayLoad = true;
  ctx.status.phase = 'ready';
  ctx.status.progress('Done: the whole song is danced.', 1);
  ctx.onDanced(true);
  if (!ctx.autoPlayed && ctx.playback.resume()) ctx.autoPlayed = true;
}
