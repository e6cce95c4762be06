// Takes (spec/README.md "Takes (noise input)"): the generation loop feeds the predictor "noise" = the take's next D_n
// normals at every step when the manifest says "noise" > 0, and nothing new otherwise. The exact feeds are checked on a
// fake store (recording sessions around real ort tensors) for any D_n, with and without noise; the contract check
// (a manifest that disagrees with the graphs) and takes end to end run on the shipped models, as their manifest says.

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { type Features, featuresFrom } from '../../src/audio/features.ts';
import { generate, generateClip, stepFeeds } from '../../src/model/generate.ts';
import { type Manifest, parseManifest, VARIANT_MODULES, VARIANTS, type Variant } from '../../src/model/manifest.ts';
import { TakeNoise } from '../../src/model/noise.ts';
import { checkGraph, graphContract, type LoadFile, type ModelStore, openModels, type Session } from '../../src/model/sessions.ts';
import { frameTimeJson } from './frame-time.ts';

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
const raw = () => JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));
const manifestWith = (noise: number | undefined): Manifest => {
  // the predictors' noise input, on the frame-time loop (frame-time.ts; the beat-time loop's takes:
  // tests/model/beat-time-song.test.ts)
  const j = frameTimeJson(raw());
  if (noise === undefined) delete j.noise;
  else j.noise = noise;
  return parseManifest(j);
};
const fromDisk: LoadFile = async (f) => new Uint8Array(await readFile(join(MODELS, f)));

// frames -> smooth synthetic features
function features(frames: number): Features {
  const data = new Float32Array(frames * 35);
  for (let i = 0; i < frames; i++) for (let k = 0; k < 35; k++) data[i * 35 + k] = Math.sin(i / 40 + k);
  return featuresFrom(data, frames);
}

// (manifest) -> a store whose sessions are fakes: the predictor records its feed names and noise vector, and moves the
// last past frame by the noise (so a take shows in the dance); tb gives a zero prior; rb returns its window
function fakeStore(m: Manifest) {
  const calls: { names: string[]; dims?: readonly number[]; noise?: number[] }[] = [];
  const T = (d: Float32Array, dims: number[]) => new ort.Tensor('float32', d, dims);
  const predictor = {
    async run(feeds: Record<string, ort.Tensor>) {
      const nz = feeds.noise?.data as Float32Array | undefined;
      calls.push({ names: Object.keys(feeds).sort(), dims: feeds.noise?.dims, noise: nz && Array.from(nz) });
      const past = feeds.motion.data as Float32Array,
        last = past.subarray((m.past - 1) * 219, m.past * 219);
      const out = new Float32Array(m.future * 219);
      for (let k = 0; k < m.future; k++) {
        out.set(last, k * 219);
        out[k * 219 + 216] += 0.01 * (k + 1) * (1 + (nz ? nz[0] : 0));
        out[k * 219 + 218] += 0.01 * (k + 1) * (nz ? nz[1] : 0);
      }
      return { future: T(out, [1, m.future, 219]) };
    },
  };
  const tb = { run: async () => ({ prior: T(new Float32Array(m.priorTokens * m.priorD), [1, m.priorTokens, m.priorD]) }) };
  const rb = { run: async (f: Record<string, ort.Tensor>) => ({ refined: T((f.motion.data as Float32Array).slice(), [1, m.window, 219]) }) };
  const seed = new Float32Array(m.past * 219);
  for (let f = 0; f < m.past; f++) {
    for (const c of [0, 4, 8]) for (let j = 0; j < 24; j++) seed[f * 219 + j * 9 + c] = 1;
    seed[f * 219 + 217] = 0.9;
  }
  const nz = new Float32Array(m.codes * m.latentWidth);
  const store: ModelStore = {
    manifest: m,
    ort: ort as any,
    folder: 'models',
    session: async (file) => (file === m.rb ? rb : file === m.tb ? tb : predictor) as unknown as Session,
    banks: async () => ({ B: nz, K: nz, V: nz }),
    seed: async () => seed,
    units: async () => new Float32Array(0),
    pack: async () => {
      throw new Error('no packs in this store');
    },
  };
  return { store, calls };
}

describe('stepFeeds', () => {
  it('motion + music (+ prior), and with noise the next D_n normals of the take, written into its buffer', () => {
    expect(stepFeeds('m', 'a', null, null)).toEqual({ motion: 'm', music: 'a' });
    expect(stepFeeds('m', 'a', 'p', null)).toEqual({ motion: 'm', music: 'a', prior: 'p' });
    const data = new Float32Array(5),
      noise = { tensor: 'n', data, source: new TakeNoise(4) };
    const want = Array.from(new TakeNoise(4).fill(new Float32Array(10)));
    expect(stepFeeds('m', 'a', 'p', noise)).toEqual({ motion: 'm', music: 'a', prior: 'p', noise: 'n' });
    expect(Array.from(data)).toEqual(want.slice(0, 5));
    expect(stepFeeds('m', 'a', null, noise)).toEqual({ motion: 'm', music: 'a', noise: 'n' });
    expect(Array.from(data)).toEqual(want.slice(5, 10)); // the next step: the next 5
  });
});

describe('generate with a noise input (fake sessions)', () => {
  const m = manifestWith(6);
  const frames = 120 + 20 * 3 + 7; // 4 steps, the last one trimmed

  it.each(VARIANTS)('%s: every step feeds "noise" [1, 6] = the take\'s next 6 normals, in order', async (variant: Variant) => {
    const { store, calls } = fakeStore(m);
    await generateClip(store, { features: features(frames), frames, genre: 'all', variant, take: 11 });
    const names = ['motion', 'music', 'noise', ...(VARIANT_MODULES[variant].tb ? ['prior'] : [])].sort();
    expect(calls.map((c) => c.names)).toEqual([names, names, names, names]);
    expect(calls.every((c) => c.dims?.join() === '1,6')).toBe(true);
    const stream = Array.from(new TakeNoise(11).fill(new Float32Array(24)));
    expect(calls.map((c) => c.noise)).toEqual([0, 1, 2, 3].map((s) => stream.slice(6 * s, 6 * s + 6)));
  });

  it('same song + same take = the same dance; another take = another dance; no take = take 0', async () => {
    const dance = async (take?: number) =>
      (await generateClip(fakeStore(m).store, { features: features(frames), frames, genre: 'all', variant: 'full', take })).data;
    const [a, b, c, d] = await Promise.all([dance(3), dance(3), dance(4), dance(undefined)]);
    expect(a.every(Number.isFinite)).toBe(true);
    expect(Array.from(b)).toEqual(Array.from(a));
    expect(Array.from(c.subarray(120 * 219))).not.toEqual(Array.from(a.subarray(120 * 219)));
    expect(Array.from(c.subarray(0, 120 * 219))).toEqual(Array.from(a.subarray(0, 120 * 219))); // the seed is the seed
    expect(Array.from(d)).toEqual(
      Array.from((await generateClip(fakeStore(m).store, { features: features(frames), frames, genre: 'all', variant: 'full', take: 0 })).data),
    );
  });

  it('a bad take fails before any frame', async () => {
    for (const take of [-1, 2.5, 2 ** 32]) {
      const it = generate(fakeStore(m).store, { features: features(frames), frames, genre: 'all', variant: 'baseline', take });
      await expect(it.next()).rejects.toThrow(`take ${take}: a take is a whole number from 0 to 4294967295`);
    }
  });

  it('without "noise" (absent or 0) no noise is fed and every take is the same dance', async () => {
    for (const noise of [undefined, 0]) {
      const mm = manifestWith(noise);
      expect(mm.noise).toBe(0);
      const a = fakeStore(mm),
        b = fakeStore(mm);
      const [x, y] = await Promise.all([
        generateClip(a.store, { features: features(frames), frames, genre: 'all', variant: 'tb', take: 0 }),
        generateClip(b.store, { features: features(frames), frames, genre: 'all', variant: 'tb', take: 99 }),
      ]);
      expect(a.calls.map((c) => c.names.join())).toEqual(Array(4).fill('motion,music,prior'));
      expect(Array.from(y.data)).toEqual(Array.from(x.data));
    }
  });
});

describe('graph contract with "noise"', () => {
  it('the predictors take "noise" when the manifest says so; rb and tb never do', () => {
    expect(graphContract('predictor', { noise: 8 }).inputs).toEqual(['motion', 'music', 'noise']);
    expect(graphContract('predictorPrior', { noise: 8 }).inputs).toEqual(['motion', 'music', 'prior', 'noise']);
    expect(graphContract('predictorPrior', { noise: 0 }).inputs).toEqual(['motion', 'music', 'prior']);
    expect(graphContract('rb', { noise: 8 }).inputs).toEqual(['motion', 'bank']);
    expect(graphContract('tb', { noise: 8 }).inputs).toEqual(['past', 'keys', 'values']);
    const g = (inputNames: string[]) => ({ inputNames, outputNames: ['future'] });
    expect(() => checkGraph(g(['music', 'noise', 'motion']), 'p.onnx', 'predictor', { noise: 4 })).not.toThrow();
    expect(() => checkGraph(g(['motion', 'music', 'noise']), 'p.onnx', 'predictor', { noise: 0 })).toThrow(
      'models/p.onnx: graph inputs [motion, music, noise] -> [future], expected [motion, music] -> [future]: unexpected input "noise" (manifest "noise" is 0 or absent)',
    );
    expect(() => checkGraph(g(['motion', 'music']), 'p.onnx', 'predictor', { noise: 4 })).toThrow(
      'expected [motion, music, noise] -> [future]: missing input "noise" (manifest "noise" is 4)',
    );
  });

  const shipped = manifestWith(raw().noise);

  it(`shipped graphs with a manifest that disagrees about "noise" (shipped: ${shipped.noise}) -> an error naming the file and the input`, async () => {
    const run = (m: Manifest) => generateClip(openModels(ort as any, m, fromDisk), { features: features(200), frames: 200, genre: 'all', variant: 'full' });
    if (shipped.noise > 0) {
      // the shipped predictors take "noise"; a manifest saying "noise": 0 (or none) does not expect it
      for (const m of [manifestWith(0), manifestWith(undefined)]) {
        await expect(run(m)).rejects.toThrow(
          `models/${m.predictors.full!}: graph inputs [motion, music, prior, noise] -> [future], expected [motion, music, prior] -> [future]: unexpected input "noise" (manifest "noise" is 0 or absent)`,
        );
      }
    } else {
      const m = manifestWith(8);
      await expect(run(m)).rejects.toThrow(
        `models/${m.predictors.full!}: graph inputs [motion, music, prior] -> [future], expected [motion, music, prior, noise] -> [future]: missing input "noise" (manifest "noise" is 8)`,
      );
    }
  });

  it(`shipped models, full, 3 s: same take = the same dance, ${shipped.noise > 0 ? 'another take = another dance, no take = take 0' : 'and without a noise input every take is that dance'}`, async () => {
    const store = openModels(ort as any, shipped, fromDisk),
      D = shipped.dim,
      T = shipped.past;
    const frames = T + 3 * shipped.fps,
      req = { features: features(frames), frames, genre: 'all', variant: 'full' as const };
    const a = (await generateClip(store, { ...req, take: 7 })).data,
      b = (await generateClip(store, { ...req, take: 7 })).data;
    expect(a.every(Number.isFinite)).toBe(true);
    expect(Array.from(b)).toEqual(Array.from(a)); // same take: bit for bit
    const c = (await generateClip(store, { ...req, take: 8 })).data;
    if (shipped.noise === 0) {
      expect(Array.from(c)).toEqual(Array.from(a));
      return;
    }
    expect(Array.from(c.subarray(0, T * D))).toEqual(Array.from(a.subarray(0, T * D))); // the seed is the seed
    // every generated second differs: rotations or root by more than 1e-3 (float noise between runs is 0: see b)
    for (let s = 0; s < 3; s++) {
      let d = 0;
      for (let i = (T + s * shipped.fps) * D; i < (T + (s + 1) * shipped.fps) * D; i++) d = Math.max(d, Math.abs(c[i] - a[i]));
      expect(d, `second ${s + 1} of the dance: take 8 vs take 7`).toBeGreaterThan(1e-3);
    }
    const none = (await generateClip(store, { ...req })).data,
      zero = (await generateClip(store, { ...req, take: 0 })).data;
    expect(Array.from(none)).toEqual(Array.from(zero));
    expect(Array.from(zero)).not.toEqual(Array.from(a));
  });
});
