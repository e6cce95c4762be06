// Web Worker for features and generation, so the page never blocks. The page decodes (OfflineAudioContext is not
// available in workers) and client.ts runs two of these: one computes features while the other loads the models and
// posts the seed, then generates from the features it is handed. It opens a model set (src/model/assets.ts) only when
// a message names it, one ModelStore per set. Messages: see client.ts (ToWorker / WorkerMessage).

import mjsUrl from 'onnxruntime-web/ort-wasm-simd-threaded.mjs?url';
import wasmUrl from 'onnxruntime-web/ort-wasm-simd-threaded.wasm?url';
import { computeFeatures, type Features } from '../audio/features.ts';
import { bundledManifest, type ModelSet, modelUrls } from './assets.ts';
import type { ComputeMessage, GenerateMessage, ToWorker, WorkerMessage } from './client.ts';
import { checkSong, generate, preload, seedFile } from './generate.ts';
import type { Variant } from './manifest.ts';
import { type ModelStore, type Ort, openModels, urlLoader } from './sessions.ts';

const post = (m: WorkerMessage, transfer: Transferable[] = []) => (self as unknown as Worker).postMessage(m, transfer);
let giveFeatures: (f: Features) => void = () => {};
const featuresArrive = new Promise<Features>((resolve) => (giveFeatures = resolve));

// (nothing) -> the wasm build of onnxruntime-web with explicit file URLs: with a plain import, ORT's pthread worker
// re-imports ORT's module URL, and the build puts shared helpers in the app's index.js, so that worker would run the app
// and fail on "document is not defined". vite.config.ts keeps onnxruntime-web out of the dev server's pre-bundling.
async function loadOrt(): Promise<Ort> {
  const ort = (await import('onnxruntime-web/wasm')) as unknown as Ort;
  ort.env.wasm.wasmPaths = { mjs: mjsUrl, wasm: wasmUrl };
  return ort;
}

// samples -> checked, features and their grid posted (transferred: this worker is done with them)
function computeJob(msg: ComputeMessage): void {
  checkSong(msg.samples, msg.sampleRate, msg.name);
  post({ type: 'progress', phase: 'features', done: 0, total: 1 });
  const f = computeFeatures(msg.samples, msg.sampleRate, (done: number) => post({ type: 'progress', phase: 'features', done, total: 1 }));
  post({ type: 'features', data: f.data, frames: f.frames, grid: f.grid }, [f.data.buffer, f.grid.beats.buffer]);
}

let ortP: Promise<Ort> | null = null;
const stores = new Map<ModelSet, Promise<ModelStore>>(); // one per model set, opened by the first message naming it

// set -> its store (opened once: onnxruntime loaded, nothing of the set fetched until a variant is preloaded)
function storeOf(set: ModelSet): Promise<ModelStore> {
  let store = stores.get(set);
  if (!store) {
    ortP ??= loadOrt();
    store = ortP.then((ort) => openModels(ort, bundledManifest(set), urlLoader(modelUrls(set)), set));
    store.catch(() => {}); // awaited by generateJob
    stores.set(set, store);
  }
  return store;
}

// (set, genre, variant) -> the set's store with that variant's sessions loading ('load', then 'generate', ask alike)
function load({ set, genre, variant }: { set: ModelSet; genre: string; variant: Variant }): { store: Promise<ModelStore>; loading: Promise<void> } {
  const store = storeOf(set);
  const loading = store.then((s) => preload(s, genre, variant));
  loading.catch(() => {}); // awaited by generateJob (or reported by the 'load' message)
  return { store, loading };
}

// generate message -> models loaded, seed posted at once, then (once features arrive) every chunk, then done
async function generateJob(msg: GenerateMessage): Promise<void> {
  const job = load(msg);
  const store = await job.store;
  let loaded = false;
  const loading = job.loading.then(() => {
    loaded = true;
  });
  // the seed is the first 2 s of the dance and needs no music: show it while features are computed (Auto's genre,
  // and so its seed, is known only once the song is: it comes with the dance)
  const seed = seedFile(store.manifest, msg.genre, msg.variant);
  if (seed) post({ type: 'frames', start: 0, data: (await store.seed(seed)).slice() });
  const features = await featuresArrive;
  if (!loaded) post({ type: 'progress', phase: 'models', done: 0, total: 1 });
  await loading;
  const chunks = generate(store, {
    features,
    frames: msg.frames,
    genre: msg.genre,
    variant: msg.variant,
    take: msg.take ?? 0,
    onProgress: (done, total) => post({ type: 'progress', phase: 'generate', done, total }),
    onGrid: (g) => post({ type: 'grid', ...g }),
    onGenre: (g) => post({ type: 'genre', ...g }),
  });
  for await (const c of chunks) {
    if (c.start === 0 && seed) continue; // the seed, posted above
    const data = c.data.slice();
    post({ type: 'frames', start: c.start, data }, [data.buffer]);
  }
  post({ type: 'done', frames: msg.frames });
}

self.onmessage = (e: MessageEvent<ToWorker>) => {
  const m = e.data;
  const fail = (err: unknown) => post({ type: 'error', message: err instanceof Error ? err.message : String(err) });
  try {
    if (m.type === 'compute') computeJob(m);
    else if (m.type === 'generate') generateJob(m).catch(fail);
    else if (m.type === 'features') giveFeatures(m.features);
    else if (m.type === 'load') load(m).loading.then(() => post({ type: 'loaded', genre: m.genre, set: m.set, variant: m.variant }), fail);
  } catch (err) {
    fail(err);
  }
};
