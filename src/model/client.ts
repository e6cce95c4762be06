// The page's side of the generation worker: a tiny API over postMessage.
// startGeneration(input, callbacks) -> { cancel() }; loadManifest() -> Promise<Manifest>.

import { bundledManifest } from './assets.ts';
import type { Manifest, Variant } from './manifest.ts';
import type { Features } from './generate.ts';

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

export interface StartMessage {
  samples: Float32Array; // empty when features are given (the worker needs only the length then)
  sampleCount: number;
  sampleRate: number;
  genre: string;
  variant: Variant;
  name: string;
  features?: Features;
}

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

/** Starts features + generation in a fresh worker. cancel() stops it at once; no callback fires after cancel. */
export function startGeneration(input: GenerationInput, cb: GenerationCallbacks): { cancel(): void } {
  const worker = new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
  let finished = false;
  const stop = () => { finished = true; worker.terminate(); };
  const fail = (message: string) => { if (!finished) { stop(); cb.onError?.(new Error(message)); } };
  worker.onmessage = (e: MessageEvent<WorkerMessage>) => {
    if (finished) return;
    const m = e.data;
    if (m.type === 'progress') cb.onProgress?.(m.phase, m.done, m.total);
    else if (m.type === 'features') cb.onFeatures?.(m.data, m.frames);
    else if (m.type === 'frames') cb.onFrames?.(m.start, m.data);
    else if (m.type === 'done') { stop(); cb.onDone?.(m.frames); }
    else if (m.type === 'error') fail(m.message);
  };
  worker.onerror = (e: ErrorEvent) => { e.preventDefault(); fail(`generation worker failed to start: ${e.message || 'script error'}`); };
  worker.onmessageerror = () => fail('generation worker sent an unreadable message');
  // with features from an earlier run the song was already checked: send its length, not another copy of the samples
  const msg: StartMessage = {
    samples: input.features ? new Float32Array(0) : input.samples, sampleCount: input.samples.length,
    sampleRate: input.sampleRate, genre: input.genre, variant: input.variant,
    name: input.name ?? 'song', features: input.features,
  };
  worker.postMessage(msg);
  return { cancel: stop };
}
