// onnxruntime-web sessions, banks and seeds for Node and the browser, loaded once and checked against spec/README.md.
// openModels(ort, manifest, load, folder) -> ModelStore; load(file) returns the bytes of <folder>/<file> (fs in Node, fetch
// in a page).

import type * as OrtModule from 'onnxruntime-web';
import type { Manifest } from './manifest.ts';
import { type Banks, readBanks, readSeed, readUnits } from './seed.ts';
import { type PackLibrary, readPack } from './unit-pack.ts';

export type Ort = typeof OrtModule;
export type Session = OrtModule.InferenceSession;
export type LoadFile = (file: string) => Promise<Uint8Array>;

/** Input names each graph must have (spec/README.md "ONNX graphs"); the predictors also take "noise" when the
 * manifest's "noise" is > 0 (graphContract). */
const GRAPH_INPUTS: Record<string, { inputs: string[]; output: string }> = {
  rb: { inputs: ['motion', 'bank'], output: 'refined' },
  tb: { inputs: ['past', 'keys', 'values'], output: 'prior' },
  predictor: { inputs: ['motion', 'music'], output: 'future' },
  predictorPrior: { inputs: ['motion', 'music', 'prior'], output: 'future' },
  chooser: { inputs: ['motion', 'music', 'prior'], output: 'logits' },
};
export type GraphKind = keyof typeof GRAPH_INPUTS;

export interface ModelStore {
  manifest: Manifest;
  ort: Ort;
  /** the model set's folder (models, models/fact), which messages name a file by */
  folder: string;
  session(file: string, kind: GraphKind): Promise<Session>;
  banks(file: string): Promise<Banks>;
  seed(file: string): Promise<Float32Array>;
  units(file: string): Promise<Float32Array>;
  /** a pack genre's units (manifest "packs"), fetched and decoded once */
  pack(genre: string): Promise<PackLibrary>;
}

/** (graph kind, manifest) -> the input names and output name that graph must have. */
export function graphContract(kind: GraphKind, manifest: Pick<Manifest, 'noise'>): { inputs: string[]; output: string } {
  const c = GRAPH_INPUTS[kind];
  const noisy = (kind === 'predictor' || kind === 'predictorPrior') && manifest.noise > 0;
  return { inputs: noisy ? [...c.inputs, 'noise'] : c.inputs, output: c.output };
}

/** Session (its input/output names) + expected graph kind -> throws naming the file, the missing and the unexpected
 * inputs if they differ from the contract. */
export function checkGraph(
  s: Pick<Session, 'inputNames' | 'outputNames'>,
  file: string,
  kind: GraphKind,
  manifest: Pick<Manifest, 'noise'>,
  folder = 'models',
): void {
  const want = graphContract(kind, manifest);
  const missing = want.inputs.filter((x) => !s.inputNames.includes(x));
  const extra = s.inputNames.filter((x) => !want.inputs.includes(x));
  if (missing.length || extra.length || !s.outputNames.includes(want.output)) {
    const why = [
      ...missing.map((x) => `missing input "${x}"${x === 'noise' ? ` (manifest "noise" is ${manifest.noise})` : ''}`),
      ...extra.map((x) => `unexpected input "${x}"${x === 'noise' ? ' (manifest "noise" is 0 or absent)' : ''}`),
      ...(s.outputNames.includes(want.output) ? [] : [`missing output "${want.output}"`]),
    ];
    throw new Error(
      `${folder}/${file}: graph inputs [${s.inputNames.join(', ')}] -> [${s.outputNames.join(', ')}], expected [${want.inputs.join(', ')}] -> [${want.output}]: ${why.join(', ')}`,
    );
  }
}

// file -> its bytes, with an error naming the file when it is missing or empty
async function fetchBytes(load: LoadFile, file: string, folder: string): Promise<Uint8Array> {
  let bytes: Uint8Array;
  try {
    bytes = await load(file);
  } catch (e) {
    throw new Error(`${folder}/${file}: cannot be read (${(e as Error).message})`);
  }
  if (bytes.byteLength === 0) throw new Error(`${folder}/${file}: the file is empty`);
  return bytes;
}

// file (manifest "anchors") -> its bytes, with an error naming it when its size is not the manifest's
async function sharedBytes(load: LoadFile, file: string, expected: number, folder: string): Promise<Uint8Array> {
  const bytes = await fetchBytes(load, file, folder);
  if (bytes.byteLength !== expected) {
    throw new Error(`${folder}/${file}: the predictors' shared initializers (manifest "anchors") must be ${expected} bytes, the file has ${bytes.byteLength}`);
  }
  return bytes;
}

/** Memoising store: each file is read and each session created at most once (the shared initializers of manifest
 * "anchors" too, handed to every graph that reads them); `folder` is the model set's, for the messages. */
export function openModels(ort: Ort, manifest: Manifest, load: LoadFile, folder = 'models'): ModelStore {
  const cache = new Map<string, Promise<unknown>>();
  const once = <T>(key: string, make: () => Promise<T>): Promise<T> => {
    if (!cache.has(key)) cache.set(key, make());
    return cache.get(key) as Promise<T>;
  };
  return {
    manifest,
    ort,
    folder,
    session: (file, kind) =>
      once(`s:${file}`, async () => {
        const bytes = await fetchBytes(load, file, folder);
        // the initializers this graph reads from the shared file (manifest "anchors"), fetched once for all of them
        const a = manifest.anchors;
        const externalData = a?.graphs.includes(file)
          ? [{ path: a.file, data: await once(`a:${a.file}`, () => sharedBytes(load, a.file, a.bytes, folder)) }]
          : undefined;
        let s: Session;
        try {
          s = await ort.InferenceSession.create(bytes, { executionProviders: ['wasm'], graphOptimizationLevel: 'all', externalData });
        } catch (e) {
          throw new Error(`${folder}/${file}: not a loadable ONNX model (${(e as Error).message ?? e})`);
        }
        checkGraph(s, file, kind, manifest, folder);
        return s;
      }),
    banks: (file) => once(`b:${file}`, async () => readBanks(await fetchBytes(load, file, folder), manifest, file, folder)),
    seed: (file) => once(`z:${file}`, async () => readSeed(await fetchBytes(load, file, folder), manifest, file, folder)),
    units: (file) => once(`u:${file}`, async () => readUnits(await fetchBytes(load, file, folder), manifest, file, folder)),
    pack: (genre) =>
      once(`p:${genre}`, async () => {
        const g = manifest.packs?.genres[genre];
        if (!g) throw new Error(`${folder}/manifest.json: the genre "${genre}" has no unit pack ("packs.genres")`);
        return readPack(await fetchBytes(load, g.units, folder), manifest.packs!, genre, g, `${folder}/${g.units}`);
      }),
  };
}

/** A LoadFile for the page/worker: models/<file> -> URL (vite-emitted), fetched. */
export function urlLoader(urls: Record<string, string>): LoadFile {
  return async (file) => {
    const url = urls[file];
    if (!url) throw new Error('missing from this build (not in models/)');
    const res = await fetch(url);
    if (!res.ok) throw new Error(`HTTP ${res.status} for ${url}`);
    return new Uint8Array(await res.arrayBuffer());
  };
}
