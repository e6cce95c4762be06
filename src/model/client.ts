// The page's side of the generation workers: a tiny API over postMessage. A worker dances one variant of one model set
// (src/model/assets.ts: models/, or models/fact/ for the A/B).
// startGeneration(input, callbacks) -> { cancel() }; prepare(genre, set, variant) -> Promise (models warm);
// songFeatures(samples, rate, name) -> { features, cancel() }; loadManifest() -> Promise<Manifest> (models/).

import type { Features } from '../audio/features.ts';
import type { BeatGrid } from '../audio/grid.ts';
import { bundledManifest, type ModelSet } from './assets.ts';
import { checkSong, framesForSong, type GenreChoice } from './generate.ts';
import type { Manifest, Variant } from './manifest.ts';
import { checkTake } from './noise.ts';

export type Phase = 'features' | 'models' | 'generate';

export interface GenerationInput {
  samples: Float32Array; // mono, decoded in the page
  sampleRate: number;
  genre: string; // a genre with units, 'auto', or 'all' (generate.ts GenerateRequest)
  set: ModelSet; // the model set that dances
  variant: Variant; // a variant of that set
  name?: string; // file name for error messages
  features?: Features | Promise<Features>; // features computed earlier (songFeatures, or another run's)
  take?: number; // which take of the dance (0..2^32-1, default 0): another take is another dance of the same song
}

export interface GenerationCallbacks {
  onProgress?(phase: Phase, done: number, total: number): void;
  onFeatures?(features: Features): void; // the song's features and grid, as computed in the features worker
  onFrames?(start: number, data: Float32Array /* n * 219 world-space frames */): void;
  onDone?(frames: number): void;
  /** beat time: the song's tempo and meter, and whether it has a clear beat */
  onGrid?(grid: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'>): void;
  /** beat time: the genre danced (Auto's pick and why) and a pack's beat level */
  onGenre?(g: GenreChoice): void;
  onError?(err: Error): void;
}

export interface ComputeMessage {
  type: 'compute';
  samples: Float32Array;
  sampleRate: number;
  name: string;
}
export interface GenerateMessage {
  type: 'generate';
  frames: number;
  genre: string;
  set: ModelSet;
  variant: Variant;
  take: number;
}
export interface LoadMessage {
  type: 'load';
  genre: string;
  set: ModelSet;
  variant: Variant;
}
export type ToWorker = ComputeMessage | GenerateMessage | { type: 'features'; features: Features } | LoadMessage;

export type WorkerMessage =
  | { type: 'progress'; phase: Phase; done: number; total: number }
  | { type: 'loaded'; genre: string; set: ModelSet; variant: Variant }
  | { type: 'features'; data: Float32Array; frames: number; grid: BeatGrid }
  | { type: 'frames'; start: number; data: Float32Array }
  | { type: 'done'; frames: number }
  | ({ type: 'grid' } & Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'>)
  | ({ type: 'genre' } & GenreChoice)
  | { type: 'error'; message: string };

/** The manifest of models/, the set the page dances as Nonstop (genres, fps, freezing thresholds, ...). */
export async function loadManifest(): Promise<Manifest> {
  return bundledManifest('models');
}

const spawn = () => new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
const warm = new Map<string, Worker>(); // one prepared worker per set and variant (any genre: sessions are genre-free)
const warmKey = (set: ModelSet, variant: Variant) => `${set}:${variant}`;

/** Optional: start (or reuse) the generation worker of this set's variant now, so onnxruntime, the sessions and the
 * genre's banks and seed are loaded before the song arrives; the next startGeneration of that set and variant takes
 * it. Call it on page load and on genre change. Resolves once loaded; rejects (and drops the worker) when loading
 * fails. */
export function prepare(genre: string, set: ModelSet, variant: Variant): Promise<void> {
  const key = warmKey(set, variant);
  let w = warm.get(key);
  if (!w) {
    w = spawn();
    warm.set(key, w);
  }
  const worker = w;
  return new Promise((resolve, reject) => {
    const drop = (message: string) => {
      if (warm.get(key) === worker) warm.delete(key);
      worker.terminate();
      reject(new Error(message));
    };
    worker.onmessage = (e: MessageEvent<WorkerMessage>) => {
      const m = e.data;
      if (m.type === 'loaded' && m.genre === genre && m.set === set && m.variant === variant) resolve();
      else if (m.type === 'error') drop(m.message);
    };
    worker.onerror = (e: ErrorEvent) => {
      e.preventDefault();
      drop(`generation worker failed: ${e.message || 'script error'}`);
    };
    worker.postMessage({ type: 'load', genre, set, variant } satisfies ToWorker);
  });
}

/** Computes a song's features in a worker now (e.g. as soon as the song is decoded), for startGeneration's
 * `features`. Rejects with a message naming the song when it cannot be danced to; cancel() stops the worker. */
export function songFeatures(samples: Float32Array, sampleRate: number, name: string): { features: Promise<Features>; cancel(): void } {
  const w = spawn();
  let settle: { resolve(f: Features): void; reject(e: Error): void } | null = null;
  const features = new Promise<Features>((resolve, reject) => {
    settle = { resolve, reject };
  });
  features.catch(() => {}); // the caller may never await a cancelled job
  const end = (f: Features | Error) => {
    w.terminate();
    const s = settle;
    settle = null;
    if (s) f instanceof Error ? s.reject(f) : s.resolve(f);
  };
  w.onmessage = (e: MessageEvent<WorkerMessage>) => {
    const m = e.data;
    if (m.type === 'features') end({ data: m.data, frames: m.frames, grid: m.grid });
    else if (m.type === 'error') end(new Error(m.message));
  };
  w.onerror = (e: ErrorEvent) => {
    e.preventDefault();
    end(new Error(`features worker failed: ${e.message || 'script error'}`));
  };
  w.postMessage({ type: 'compute', samples, sampleRate, name } satisfies ToWorker);
  return { features, cancel: () => end(new Error('features cancelled')) };
}

/** Starts generation in a worker (and features in a second one, in parallel with model loading, unless `features`
 * is given). The seed frames arrive first; input.take (default 0) picks the take (another take: another dance of the
 * song, with models that have a noise input). cancel() stops both at once; no callback fires after cancel or error. */
export function startGeneration(input: GenerationInput, cb: GenerationCallbacks): { cancel(): void } {
  const workers: Worker[] = [];
  let finished = false;
  const stop = () => {
    finished = true;
    for (const w of workers) w.terminate();
  };
  const fail = (message: string) => {
    if (!finished) {
      stop();
      cb.onError?.(new Error(message));
    }
  };
  // worker -> its messages routed to the callbacks
  const listen = (w: Worker) => {
    workers.push(w);
    w.onmessage = (e: MessageEvent<WorkerMessage>) => {
      if (finished) return;
      const m = e.data;
      if (m.type === 'progress') cb.onProgress?.(m.phase, m.done, m.total);
      else if (m.type === 'features') {
        const features: Features = { data: m.data, frames: m.frames, grid: m.grid };
        gen.postMessage({ type: 'features', features } satisfies ToWorker);
        if (w !== gen) w.terminate(); // the features worker is done
        cb.onFeatures?.(features);
      } else if (m.type === 'frames') cb.onFrames?.(m.start, m.data);
      else if (m.type === 'grid') cb.onGrid?.(m);
      else if (m.type === 'genre') cb.onGenre?.(m);
      else if (m.type === 'done') {
        stop();
        cb.onDone?.(m.frames);
      } else if (m.type === 'error') fail(m.message);
    };
    w.onerror = (e: ErrorEvent) => {
      e.preventDefault();
      fail(`generation worker failed: ${e.message || 'script error'}`);
    };
    w.onmessageerror = () => fail('generation worker sent an unreadable message');
    return w;
  };
  let frames: number, take: number;
  try {
    take = checkTake(input.take ?? 0);
    if (!input.features) checkSong(input.samples, input.sampleRate, input.name ?? 'song'); // fail before any frame shows
    frames = framesForSong(input.samples.length, input.sampleRate, bundledManifest(input.set).fps);
  } catch (e) {
    queueMicrotask(() => fail((e as Error).message));
    return { cancel: stop };
  }
  const key = warmKey(input.set, input.variant);
  const gen = listen(warm.get(key) ?? spawn());
  warm.delete(key);
  gen.postMessage({ type: 'generate', frames, genre: input.genre, set: input.set, variant: input.variant, take } satisfies ToWorker);
  if (input.features) {
    Promise.resolve(input.features).then(
      (features) => {
        if (!finished) gen.postMessage({ type: 'features', features } satisfies ToWorker);
      },
      (e: unknown) => fail(e instanceof Error ? e.message : String(e)),
    );
  } else {
    listen(spawn()).postMessage({ type: 'compute', samples: input.samples, sampleRate: input.sampleRate, name: input.name ?? 'song' } satisfies ToWorker);
  }
  return { cancel: stop };
}
