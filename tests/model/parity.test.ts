// onnxruntime-web (wasm, Node) on the shipped graphs in models/ vs the PyTorch outputs export.py wrote to
// models/parity/ for the same inputs: max abs difference <= 1e-4. With a manifest "noise" = D_n > 0 the predictors also
// take the stored noise vector (parity "noise", [1, D_n]), and a different noise vector must change their output.

import fs from 'node:fs';
import path from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';

const MODELS = path.resolve(__dirname, '../../models');
const TOL = 1e-4;

interface ParityIndex {
  bank: string;
  arrays: Record<string, { file: string; shape: number[] }>;
}
interface Manifest {
  dims: { prior_tokens: number; prior_d: number };
  bank: { codes: number; latent_width: number };
  rb: string;
  tb: string;
  noise?: number;
  variants: Record<string, { predictor: string; rb: boolean; tb: boolean }>;
  genres: Record<string, { banks: string; seed: string }>;
  anchors?: { file: string; graphs: string[] }; // initializers the predictors read from one shared file
}

// little-endian float32 file -> Float32Array (copied, so it is aligned)
function readF32(file: string): Float32Array {
  const b = fs.readFileSync(file);
  return new Float32Array(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength));
}

const manifest = JSON.parse(fs.readFileSync(path.join(MODELS, 'manifest.json'), 'utf8')) as Manifest;
const index = JSON.parse(fs.readFileSync(path.join(MODELS, 'parity', 'index.json'), 'utf8')) as ParityIndex;
const arr = (name: string): ort.Tensor => {
  const a = index.arrays[name];
  return new ort.Tensor('float32', readF32(path.join(MODELS, 'parity', a.file)), a.shape);
};

// banks/<genre>.bin -> the three [codes, latent_width] matrices B, K, V
function banks(file: string): { bank: ort.Tensor; keys: ort.Tensor; values: ort.Tensor } {
  const { codes, latent_width: width } = manifest.bank;
  const all = readF32(path.join(MODELS, file));
  expect(all.length).toBe(3 * codes * width);
  const m = (i: number) => new ort.Tensor('float32', all.slice(i * codes * width, (i + 1) * codes * width), [codes, width]);
  return { bank: m(0), keys: m(1), values: m(2) };
}

async function run(file: string, feeds: Record<string, ort.Tensor>): Promise<ort.Tensor> {
  const a = manifest.anchors;
  const externalData = a?.graphs.includes(file) ? [{ path: a.file, data: new Uint8Array(fs.readFileSync(path.join(MODELS, a.file))) }] : undefined;
  const s = await ort.InferenceSession.create(fs.readFileSync(path.join(MODELS, file)), { executionProviders: ['wasm'], externalData });
  const out = await s.run(feeds);
  return out[s.outputNames[0]];
}

function maxAbsDiff(a: ort.Tensor, b: ort.Tensor): number {
  expect(a.dims).toEqual(b.dims);
  const x = a.data as Float32Array,
    y = b.data as Float32Array;
  let m = 0;
  for (let i = 0; i < x.length; i++) {
    if (!Number.isFinite(x[i])) return Infinity;
    m = Math.max(m, Math.abs(x[i] - y[i]));
  }
  return m;
}

describe('exported graphs in onnxruntime-web match PyTorch', () => {
  const b = banks(index.bank);
  const motion = arr('motion'),
    music = arr('music');

  it('tb.onnx', async () => {
    const prior = await run(manifest.tb, { past: motion, keys: b.keys, values: b.values });
    expect(prior.dims).toEqual([1, manifest.dims.prior_tokens, manifest.dims.prior_d]);
    expect(maxAbsDiff(prior, arr('prior'))).toBeLessThanOrEqual(TOL);
  });

  it('rb.onnx', async () => {
    const refined = await run(manifest.rb, { motion, bank: b.bank });
    expect(refined.dims).toEqual([1, 120, 219]);
    expect(maxAbsDiff(refined, arr('refined'))).toBeLessThanOrEqual(TOL);
  });

  const Dn = manifest.noise ?? 0;

  it(`parity inputs match the manifest: a "noise" array [1, D_n] exactly when "noise" = D_n > 0 (here ${Dn})`, () => {
    if (Dn > 0) {
      expect(index.arrays.noise?.shape).toEqual([1, Dn]);
      expect((arr('noise').data as Float32Array).every(Number.isFinite)).toBe(true);
    } else {
      expect(index.arrays.noise).toBeUndefined();
    }
  });

  for (const [v, info] of Object.entries(manifest.variants)) {
    it(info.predictor, async () => {
      const feeds: Record<string, ort.Tensor> = { motion, music };
      if (info.tb) feeds.prior = arr('prior');
      if (Dn > 0) feeds.noise = arr('noise');
      const future = await run(info.predictor, feeds);
      expect(future.dims).toEqual([1, 20, 219]);
      expect(maxAbsDiff(future, arr(`future_${v}`))).toBeLessThanOrEqual(TOL);
      if (Dn > 0) {
        // the noise input is live: another noise vector (sign flipped) moves the output well past the tolerance (the
        // shipped 0.4.0 graphs: 1.4e-3 (tb) to 1.6e-2 (full))
        const flipped = new ort.Tensor(
          'float32',
          (arr('noise').data as Float32Array).map((x) => -x),
          [1, Dn],
        );
        const other = await run(info.predictor, { ...feeds, noise: flipped });
        expect(maxAbsDiff(other, future)).toBeGreaterThan(5 * TOL);
      }
    });
  }

  it('every genre has a bank file of 3*N*Z floats and a finite 120x219 seed', () => {
    for (const g of Object.values(manifest.genres)) {
      banks(g.banks);
      const seed = readF32(path.join(MODELS, g.seed));
      expect(seed.length).toBe(120 * 219);
      expect(seed.every(Number.isFinite)).toBe(true);
    }
  });
});
