// The page's side of the generation workers: a tiny API over postMessage.
// startGeneration(input, callbacks) -> { cancel() }; loadManifest() -> Promise<Manifest>.

import { bundledManifest } from './assets.ts';
import type { Manifest, Variant } from './manifest.ts';
import { checkSong, framesForSong, type Features } from './generate.ts';

export type Phase = 'features' | 'models' | 'generate';

export interface GenerationInput {
  samples: Float32Array; // mono, decoded in the page
  sampleRate: number;
  genre: string; // a manifest genre or 'all'
  variant: Variant;
  name?: string; // file name for error messages
  features?: Features; // reuse features from an earlier run (A/B) instead of computing them again
}

export interface GenerationCallbacks {
  onProgress?(phase: Phase, done: number, total: number): void;
  onFeatures?(data: Float32Array, frames: number): void;
  onFrames?(start: number, data: Float32Array /* n * 219 world-space frames */): void;
  onDone?(frames: number): void;
  onError?(err: Error): void;
}

export interface ComputeMessage { type: 'compute'; samples: Float32Array; sampleRate: number; name: string }
export interface GenerateMessage { type: 'generate'; frames: number; genre: string; variant: Variant }
export type ToWorker = ComputeMessage | GenerateMessage | { type: 'features'; features: Features } | { type: 'load'; genre: string; variant: Variant };

export type WorkerMessage =
  | { type: 'progress'; phase: Phase; done: number; total: number }
  | { type: 'features'; data: Float32Array; frames: number }
  | { type: 'frames'; start: number; data: Float32Array }
  | { type: 'done'; frames: number }
  | { type: 'error'; message: string };

/** The manifest shipped in this build (genres, fps, freezing thresholds, ...). */
export async function loadManifest(): Promise<Manifest> {
  return bundledManifest();
}

const spawn = () => new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
const warm = new Map<string, Worker>();

/** Optional: start a generation worker now (onnxruntime + this variant's models load before the song arrives), so
 * the next startGeneration with the same genre and variant begins sooner. Call it e.g. on page load or genre change. */
export function prepare(genre: string, variant: Variant): void {
  const key = `${genre}/${variant}`;
  if (warm.has(key)) return;
  const w = spawn();
  w.onerror = () => { warm.delete(key); w.terminate(); }; // startGeneration then spawns afresh and reports the error
  w.postMessage({ type: 'load', genre, variant } satisfies ToWorker);
  warm.set(key, w);
}

/** Starts generation in a worker (and features in a second one, in parallel with model loading, unless `features`
 * is given). The seed frames arrive first. cancel() stops both at once; no callback fires after cancel or error. */
export function startGeneration(input: GenerationInput, cb: GenerationCallbacks): { cancel(): void } {
  const workers: Worker[] = [];
  let finished = false;
  const stop = () => { finished = true; for (const w of workers) w.terminate(); };
  const fail = (message: string) => { if (!finished) { stop(); cb.onError?.(new Error(message)); } };
  // worker -> its messages routed to the callbacks
  const listen = (w: Worker) => {
    workers.push(w);
    w.onmessage = (e: MessageEvent<WorkerMessage>) => {
      if (finished) return;
      const m = e.data;
      if (m.type === 'progress') cb.onProgress?.(m.phase, m.done, m.total);
      else if (m.type === 'features') {
        gen.postMessage({ type: 'features', features: { data: m.data, frames: m.frames } } satisfies ToWorker);
        if (w !== gen) w.terminate(); // the features worker is done
        cb.onFeatures?.(m.data, m.frames);
      } else if (m.type === 'frames') cb.onFrames?.(m.start, m.data);
      else if (m.type === 'done') { stop(); cb.onDone?.(m.frames); }
      else if (m.type === 'error') fail(m.message);
    };
    w.onerror = (e: ErrorEvent) => { e.preventDefault(); fail(`generation worker failed: ${e.message || 'script error'}`); };
    w.onmessageerror = () => fail('generation worker sent an unreadable message');
    return w;
  };
  let frames: number;
  try {
    if (!input.features) checkSong(input.samples, input.sampleRate, input.name ?? 'song'); // fail before any frame shows
    frames = framesForSong(input.samples.length, input.sampleRate, bundledManifest().fps);
  } catch (e) {
    queueMicrotask(() => fail((e as Error).message));
    return { cancel: stop };
  }
  const key = `${input.genre}/${input.variant}`;
  const gen = listen(warm.get(key) ?? spawn());
  warm.delete(key);
  gen.postMessage({ type: 'generate', frames, genre: input.genre, variant: input.variant } satisfies ToWorker);
  if (input.features) {
    gen.postMessage({ type: 'features', features: input.features } satisfies ToWorker);
  } else {
    listen(spawn()).postMessage({ type: 'compute', samples: input.samples, sampleRate: input.sampleRate, name: input.name ?? 'song' } satisfies ToWorker);
  }
  return { cancel: stop };
}
