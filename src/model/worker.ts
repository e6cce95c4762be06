// Web Worker: features + generation off the main thread. The page posts decoded samples (OfflineAudioContext is not
// available in workers); the worker posts progress, features, frame chunks as they are generated, done or error.

import mjsUrl from 'onnxruntime-web/ort-wasm-simd-threaded.mjs?url';
import wasmUrl from 'onnxruntime-web/ort-wasm-simd-threaded.wasm?url';
import { computeFeatures } from '../audio/features.ts';
import { bundledManifest, modelUrls } from './assets.ts';
import { checkSong, framesForSong, generate, preload } from './generate.ts';
import { genreFiles } from './manifest.ts';
import { openModels, urlLoader, type Ort } from './sessions.ts';
import type { StartMessage, WorkerMessage } from './client.ts';

const post = (m: WorkerMessage, transfer: Transferable[] = []) => (self as unknown as Worker).postMessage(m, transfer);

// (nothing) -> the wasm build of onnxruntime-web with explicit file URLs (toolchain.md: else its pthread worker loads the app)
async function loadOrt(): Promise<Ort> {
  const ort = (await import('onnxruntime-web/wasm')) as unknown as Ort;
  ort.env.wasm.wasmPaths = { mjs: mjsUrl, wasm: wasmUrl };
  return ort;
}

// start message -> posts features, frames, done
async function run(msg: StartMessage): Promise<void> {
  const manifest = bundledManifest();
  if (!msg.features) checkSong(msg.samples, msg.sampleRate, msg.name);
  const store = openModels(await loadOrt(), manifest, urlLoader(modelUrls()));
  const frames = framesForSong(msg.sampleCount, msg.sampleRate, manifest.fps);
  // the seed is the first 2 s of the dance and needs no music: show it while features are computed
  preload(store, msg.genre, msg.variant).catch(() => {}); // errors surface again in generate()
  const seed = await store.seed(genreFiles(manifest, msg.genre).seed);
  post({ type: 'frames', start: 0, data: seed.slice() });
  let features = msg.features;
  if (!features) {
    post({ type: 'progress', phase: 'features', done: 0, total: 1 });
    features = computeFeatures(msg.samples, msg.sampleRate, (done: number) => post({ type: 'progress', phase: 'features', done, total: 1 }));
    post({ type: 'features', data: features.data.slice(), frames: features.frames });
  }
  msg.samples = new Float32Array(0); // let the song's samples go: generation needs only the features
  post({ type: 'progress', phase: 'models', done: 0, total: 1 });
  const chunks = generate(store, {
    features, frames, genre: msg.genre, variant: msg.variant,
    onProgress: (done, total) => post({ type: 'progress', phase: 'generate', done, total }),
  });
  for await (const c of chunks) {
    if (c.start === 0) continue; // the seed, posted above
    const data = c.data.slice();
    post({ type: 'frames', start: c.start, data }, [data.buffer]);
  }
  post({ type: 'done', frames });
}

self.onmessage = (e: MessageEvent<StartMessage>) => {
  run(e.data).catch((err: unknown) => post({ type: 'error', message: err instanceof Error ? err.message : String(err) }));
};
