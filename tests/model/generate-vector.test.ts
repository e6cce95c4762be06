// spec/vectors/generate.json: the app's generate() (onnxruntime-web, wasm, Node) on the fixed model in
// spec/vectors/generate/ reproduces, for every variant, the frames the PyTorch loop generated for the same seed, music
// and take (train/nonstop/ship/vectors.py --generate; train/tests/test_vector_generate.py replays them in PyTorch).

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { featuresFrom } from '../../src/audio/features.ts';
import { generateClip } from '../../src/model/generate.ts';
import { parseManifest, VARIANTS } from '../../src/model/manifest.ts';
import { TakeNoise } from '../../src/model/noise.ts';
import { type LoadFile, openModels } from '../../src/model/sessions.ts';

interface Vector {
  models: string;
  genre: string;
  take: number;
  frames: number;
  tolerance: number;
  noise: number[][];
  seed: number[][];
  features: number[][];
  generated: Record<string, number[][]>;
}

const VECTORS = resolve(__dirname, '../../spec/vectors');
const vec = JSON.parse(readFileSync(join(VECTORS, 'generate.json'), 'utf8')) as Vector;
const DIR = join(VECTORS, vec.models);
const manifest = parseManifest(JSON.parse(readFileSync(join(DIR, 'manifest.json'), 'utf8')), 'spec/vectors/generate/manifest.json');
const fromDisk: LoadFile = async (f) => new Uint8Array(await readFile(join(DIR, f)));
const store = openModels(ort as any, manifest, fromDisk);
const flat = (rows: number[][]) => Float32Array.from(rows.flat());
const features = featuresFrom(flat(vec.features), vec.features.length);
const seed = flat(vec.seed);

describe('generation-loop vector (PyTorch loop == app loop)', () => {
  it("the vector: a hypotheses model, the take's noise as Python drew it, the seed file = the JSON seed", async () => {
    expect(manifest.noise).toBe(1); // one normal per step draws the hypothesis (train/nonstop/model/networks.py modes)
    const steps = (vec.frames - manifest.past) / manifest.future;
    expect(vec.noise.length).toBe(steps);
    const n = new TakeNoise(vec.take),
      buf = new Float32Array(manifest.noise);
    for (const row of vec.noise) expect(Array.from(n.fill(buf))).toEqual(Array.from(Float32Array.from(row)));
    expect(Array.from(await store.seed(manifest.genres[vec.genre].seed))).toEqual(Array.from(seed));
  });

  it.each(VARIANTS)('%s: the stored frames to the tolerance, seed first', async (variant) => {
    const clip = await generateClip(store, { features, frames: vec.frames, genre: vec.genre, variant, take: vec.take });
    const d = clip.data,
      T = manifest.past * 219;
    expect(Array.from(d.subarray(0, T))).toEqual(Array.from(seed));
    const want = flat(vec.generated[variant]);
    expect(d.length - T).toBe(want.length);
    let err = 0,
      at = 0;
    for (let i = 0; i < want.length; i++) {
      const e = Math.abs(d[T + i] - want[i]);
      if (e > err) {
        err = e;
        at = i;
      }
    }
    console.log(`${variant}: generate() vs PyTorch max |diff| ${err.toExponential(2)} (frame ${manifest.past + Math.floor(at / 219)}, column ${at % 219})`);
    expect(err).toBeLessThanOrEqual(vec.tolerance);
    // the same with the JSON seed given explicitly (the request's seed override)
    const again = await generateClip(store, { features, frames: vec.frames, genre: vec.genre, variant, take: vec.take, seed });
    expect(Array.from(again.data)).toEqual(Array.from(d));
  });

  it('another take gives another dance', async () => {
    const frames = manifest.past + 2 * manifest.future;
    const clip = await generateClip(store, { features, frames, genre: vec.genre, variant: 'baseline', take: vec.take + 1 });
    const want = flat(vec.generated.baseline),
      T = manifest.past * 219;
    let diff = 0;
    for (let i = 0; i < (frames - manifest.past) * 219; i++) diff = Math.max(diff, Math.abs(clip.data[T + i] - want[i]));
    expect(diff).toBeGreaterThan(1e-3);
  });
});
