// The generation loop on the real exported models (onnxruntime-web's wasm backend in Node): exact length, no NaN,
// proper rotations, grounded frames, streaming, recentring undone (a shifted seed shifts the whole dance), and clear errors.

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import featureSpec from '../../spec/features.json';
import motionSpec from '../../spec/motion.json';
import { type Features, featuresFrom } from '../../src/audio/features.ts';
import { musicInput } from '../../src/audio/phase.ts';
import { checkSong, framesForSong, generate, generateClip } from '../../src/model/generate.ts';
import { parseManifest, VARIANTS } from '../../src/model/manifest.ts';
import { TakeNoise } from '../../src/model/noise.ts';
import { type LoadFile, openModels } from '../../src/model/sessions.ts';
import { forwardKinematics } from '../../src/motion/fk.ts';
import { orthonormalize } from '../../src/motion/rotations.ts';
import { jointIndex } from '../../src/motion/skeleton.ts';
import { frameTimeJson } from './frame-time.ts';

const BEAT = featureSpec.layout.find((l) => l.name === 'beat')!.start;

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
// the predictor loop of spec/README.md (every variant steps its predictor): the shipped manifest without "beat_time"
// (frame-time.ts; the app variant's beat-time loop: tests/model/beat-time.test.ts, beat-time-song.test.ts)
const manifest = parseManifest(frameTimeJson(JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'))));
const FULL = manifest.predictors.full!;
const fromDisk: LoadFile = async (f) => new Uint8Array(await readFile(join(MODELS, f)));
const store = openModels(ort as any, manifest, fromDisk);

// frames -> smooth synthetic features (a 2 Hz beat in channel 0 and 34, slow drifts elsewhere)
function features(frames: number): Features {
  const data = new Float32Array(frames * 35);
  for (let i = 0; i < frames; i++) for (let k = 0; k < 35; k++) data[i * 35 + k] = k === 34 ? +(i % 30 === 0) : Math.sin(i / 40 + k);
  return featuresFrom(data, frames);
}

// clip data -> largest |R R^T - I| entry and smallest det over all joints of all frames
function rotationError(d: Float32Array): { ortho: number; minDet: number } {
  let ortho = 0,
    minDet = Infinity;
  for (let o = 0; o < d.length; o += 219)
    for (let j = 0; j < 24; j++) {
      const r = d.subarray(o + j * 9, o + j * 9 + 9);
      for (let a = 0; a < 3; a++)
        for (let b = 0; b < 3; b++) {
          const dot = r[a * 3] * r[b * 3] + r[a * 3 + 1] * r[b * 3 + 1] + r[a * 3 + 2] * r[b * 3 + 2];
          ortho = Math.max(ortho, Math.abs(dot - (a === b ? 1 : 0)));
        }
      minDet = Math.min(minDet, r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]));
    }
  return { ortho, minDet };
}

// (clip data, frame) -> lowest y of the spec's ground joints (spec/motion.json "ground"), by fk.ts
const groundJoints = motionSpec.ground.joints.map(jointIndex);
function lowestFoot(d: Float32Array, f: number): number {
  const p = forwardKinematics(d, d, new Float64Array(72), f * 219, f * 219 + 216);
  return Math.min(...groundJoints.map((j) => p[j * 3 + 1]));
}

describe('generate (real models)', () => {
  const genre = Object.keys(manifest.genres).find((g) => g !== 'all') ?? 'all';

  it.each(VARIANTS)('%s: exactly ceil(seconds*60) frames, finite, rotations, seed first, every generated frame grounded', async (variant) => {
    const frames = framesForSong(44100 * 5.31, 44100, 60); // 5.31 s -> 319 frames: the last step is trimmed
    expect(frames).toBe(319);
    const clip = await generateClip(store, { features: features(frames - 3), frames, genre, variant });
    expect(clip.frames).toBe(frames);
    expect(clip.data.length).toBe(frames * 219);
    expect(clip.data.every(Number.isFinite)).toBe(true);
    const { ortho, minDet } = rotationError(clip.data);
    expect(ortho).toBeLessThan(1e-5);
    expect(minDet).toBeGreaterThan(0.9999);
    const seed = new Float32Array((await fromDisk(manifest.genres[genre].seed)).buffer.slice(0));
    expect(Array.from(clip.data.subarray(0, 120 * 219))).toEqual(Array.from(seed));
    // generated frames move (not a copy of the last seed frame)
    const last = clip.data.subarray((frames - 1) * 219, frames * 219),
      seedLast = seed.subarray(119 * 219);
    expect(last.some((x, i) => Math.abs(x - seedLast[i]) > 1e-4)).toBe(true);
    // grounding: every generated frame has its lowest foot joint on the floor or within the band above it (the seed is
    // left as given)
    const { height_m: floor, band_m: band } = motionSpec.ground;
    for (let f = 120; f < frames; f++) {
      const low = lowestFoot(clip.data, f);
      expect(low).toBeGreaterThan(floor - 1e-5);
      expect(low).toBeLessThan(floor + band + 1e-5);
    }
  });

  it('streams: the seed first, then one chunk per K-frame step, in order', async () => {
    const frames = 120 + 20 * 3 + 7,
      seen: number[][] = [],
      progress: number[] = [];
    for await (const c of generate(store, { features: features(frames), frames, genre: 'all', variant: 'full', onProgress: (d) => progress.push(d) })) {
      seen.push([c.start, c.data.length / 219]);
    }
    expect(seen).toEqual([
      [0, 120],
      [120, 20],
      [140, 20],
      [160, 20],
      [180, 7],
    ]);
    expect(progress).toEqual([120, 140, 160, 180, 187]);
  });

  it('undoes the recentring: a seed moved 5 m in x,z gives the same dance moved 5 m', async () => {
    const shifted: LoadFile = async (f) => {
      const b = await fromDisk(f);
      if (f !== manifest.genres.all.seed) return b;
      const s = new Float32Array(b.buffer.slice(0));
      for (let i = 0; i < 120; i++) {
        s[i * 219 + 216] += 5;
        s[i * 219 + 218] -= 5;
      }
      return new Uint8Array(s.buffer);
    };
    const frames = 300,
      req = { features: features(frames), frames, genre: 'all', variant: 'full' as const };
    const a = await generateClip(store, req);
    const b = await generateClip(openModels(ort as any, manifest, shifted), req);
    let err = 0;
    for (let i = 0; i < a.data.length; i++) {
      const k = i % 219,
        off = k === 216 ? 5 : k === 218 ? -5 : 0;
      err = Math.max(err, Math.abs(b.data[i] - off - a.data[i]));
    }
    expect(err).toBeLessThan(2e-3);
  });

  it('each step is the spec step: tb -> predictor -> rb on [t-100, t) ++ future, recentred, undone, orthonormalised, grounded', async () => {
    const frames = 160,
      f = features(frames),
      take = 5,
      STEP_TOL = 5e-5;
    const clip = (await generateClip(store, { features: f, frames, genre: 'all', variant: 'full', take })).data;
    const s = (file: string, kind: any) => store.session(file, kind);
    const [tb, pred, rb] = [await s(manifest.tb, 'tb'), await s(FULL, 'predictorPrior'), await s(manifest.rb, 'rb')];
    const banks = await store.banks(manifest.genres.all.bank);
    const T = (d: Float32Array, dims: number[]) => new ort.Tensor('float32', d, dims);
    const rel = (d: Float32Array, x: number, z: number) => {
      const o = d.slice();
      for (let i = 0; i < o.length; i += 219) {
        o[i + 216] -= x;
        o[i + 218] -= z;
      }
      return o;
    };
    // models with a noise input (manifest "noise" = D_n > 0): each step, in order from the first, takes the take's
    // next D_n normals
    const takeNoise = new TakeNoise(take);
    let moved = 0; // largest root-y shift grounding made
    for (const t of [120, 140]) {
      const ref = clip.subarray((t - 120) * 219, t * 219);
      const past = rel(ref, ref[216], ref[218]);
      // music = the music input (the features, then their beat phase: spec/features.json), the mean past the end
      const M = manifest.musicDim,
        song = musicInput(f.data, frames, manifest.featureDim, BEAT, manifest.beatPhase);
      const music = new Float32Array(240 * M);
      for (let i = 0; i < 240; i++) music.set(t - 120 + i < frames ? song.subarray((t - 120 + i) * M, (t - 119 + i) * M) : manifest.featureMean, i * M);
      const prior = (
        await tb.run({
          past: T(past, [1, 120, 219]),
          keys: T(banks.K, [manifest.codes, manifest.latentWidth]),
          values: T(banks.V, [manifest.codes, manifest.latentWidth]),
        })
      ).prior;
      const feeds: Record<string, ort.Tensor> = { motion: T(past, [1, 120, 219]), music: T(music, [1, 240, M]), prior };
      if (manifest.noise > 0) feeds.noise = T(takeNoise.fill(new Float32Array(manifest.noise)), [1, manifest.noise]);
      const future = (await pred.run(feeds)).future.data as Float32Array;
      if (manifest.noise > 0) {
        // the noise is part of the step: it draws the future (the first hypothesis for a very low draw, the last for a
        // very high one), and another draw moves the future past the step tolerance
        const far = (z: number) => T(new Float32Array(manifest.noise).fill(z), [1, manifest.noise]);
        let d = 0;
        for (const z of [-4, 4]) {
          const other = (await pred.run({ ...feeds, noise: far(z) })).future.data as Float32Array;
          for (let i = 0; i < future.length; i++) d = Math.max(d, Math.abs(other[i] - future[i]));
        }
        expect(d).toBeGreaterThan(2 * STEP_TOL);
      }
      const w0 = new Float32Array(120 * 219);
      w0.set(past.subarray(20 * 219));
      w0.set(future, 100 * 219);
      const win = rel(w0, w0[216], w0[218]);
      const refined = (await rb.run({ motion: T(win, [1, 120, 219]), bank: T(banks.B, [manifest.codes, manifest.latentWidth]) })).refined.data as Float32Array;
      // expected frame: refined, rotations orthonormalised, x,z back in world space, then root y shifted so the lowest
      // ground joint (fk.ts) is neither under the floor nor above the band
      const want = new Float32Array(219);
      for (let k = 0; k < 20; k++) {
        want.set(refined.subarray((100 + k) * 219, (101 + k) * 219));
        for (let j = 0; j < 24; j++) orthonormalize(want, want, j * 9, j * 9);
        want[216] += ref[216] + w0[216];
        want[218] += ref[218] + w0[218];
        const low = lowestFoot(want, 0) - motionSpec.ground.height_m,
          band = motionSpec.ground.band_m;
        want[217] += low < 0 ? -low : low > band ? band - low : 0;
        const got = clip.subarray((t + k) * 219, (t + k + 1) * 219);
        let err = 0;
        for (let c = 0; c < 219; c++) err = Math.max(err, Math.abs(got[c] - want[c]));
        expect(err).toBeLessThan(STEP_TOL);
        moved = Math.max(moved, Math.abs(refined[(100 + k) * 219 + 217] - want[217]));
      }
    }
    // grounding is part of the step: the model's own root y would miss these frames by far more than the tolerance
    expect(moved).toBeGreaterThan(1e-2);
  });

  it('a seed override (ground-truth frames) replaces the genre seed, and the dance goes on from it', async () => {
    const frames = 180,
      f = features(frames);
    const seed = new Float32Array(120 * 219);
    for (let i = 0; i < 120; i++) {
      for (let j = 0; j < 24; j++) {
        const c = Math.cos(0.3 * Math.sin(i / 9 + j)),
          s = Math.sin(0.3 * Math.sin(i / 9 + j));
        seed.set([c, -s, 0, s, c, 0, 0, 0, 1], i * 219 + j * 9);
      }
      seed.set([0.01 * i, 0.9, 0], i * 219 + 216);
    }
    const own = await generateClip(store, { features: f, frames, genre: 'all', variant: 'full' });
    const given = await generateClip(store, { features: f, frames, genre: 'all', variant: 'full', seed });
    expect(Array.from(given.data.subarray(0, 120 * 219))).toEqual(Array.from(seed));
    expect(given.data.every(Number.isFinite)).toBe(true);
    // the seed drives what follows: generated frames differ from the genre-seeded dance
    expect(given.data.subarray(120 * 219).some((x, i) => Math.abs(x - own.data[120 * 219 + i]) > 1e-3)).toBe(true);
    await expect(generateClip(store, { features: f, frames, genre: 'all', variant: 'full', seed: seed.subarray(219) })).rejects.toThrow(
      'seed: 26061 floats, expected 120 frames x 219',
    );
    const bad = seed.slice();
    bad[5 * 219 + 216] = NaN;
    await expect(generateClip(store, { features: f, frames, genre: 'all', variant: 'full', seed: bad })).rejects.toThrow(
      'seed: non-finite value at frame 5, column 216',
    );
  });

  it('fails clearly: unknown genre, missing or corrupt model, NaN from a model, bad song', async () => {
    const req = { features: features(200), frames: 200, genre: 'all', variant: 'full' as const };
    await expect(generateClip(store, { ...req, genre: 'polka-xyz' })).rejects.toThrow(/unknown genre "polka-xyz": choose one of .*all/);
    const missing = openModels(ort as any, manifest, async (f) => {
      if (f === manifest.rb) throw new Error('ENOENT');
      return fromDisk(f);
    });
    await expect(generateClip(missing, req)).rejects.toThrow(`models/${manifest.rb}: cannot be read (ENOENT)`);
    // another model set's store names its own folder (the page's comparison from models/fact, say)
    const elsewhere = openModels(ort as any, manifest, async () => new Uint8Array(0), 'models/fact');
    await expect(generateClip(elsewhere, req)).rejects.toThrow(/^models\/fact\/[^ ]+: the file is empty$/);
    const corrupt = openModels(ort as any, manifest, async (f) => (f === FULL ? new Uint8Array(5000).fill(7) : fromDisk(f)));
    await expect(generateClip(corrupt, req)).rejects.toThrow(`models/${FULL}: not a loadable ONNX model`);
    const wrongGraph = openModels(ort as any, manifest, async (f) => fromDisk(f === FULL ? manifest.rb : f));
    const want = ['motion', 'music', 'prior', ...(manifest.noise > 0 ? ['noise'] : [])].join(', '); // spec: + noise when D_n > 0
    await expect(generateClip(wrongGraph, req)).rejects.toThrow(`models/${FULL}: graph inputs [motion, bank] -> [refined], expected [${want}] -> [future]`);
    const shared = manifest.anchors;
    if (shared) {
      const cut = openModels(ort as any, manifest, async (f) => (f === shared.file ? (await fromDisk(f)).subarray(8) : fromDisk(f)));
      await expect(generateClip(cut, req)).rejects.toThrow(
        `models/${shared.file}: the predictors' shared initializers (manifest "anchors") must be ${shared.bytes} bytes, the file has ${shared.bytes - 8}`,
      );
    }
    const huge = openModels(ort as any, manifest, async (f) => {
      if (f !== manifest.genres.all.bank) return fromDisk(f);
      return new Uint8Array(new Float32Array(3 * manifest.codes * manifest.latentWidth).fill(3e38).buffer);
    });
    await expect(generateClip(huge, req)).rejects.toThrow(/gave a non-finite value at the step for frames \[120, 140\)/);
    const sr = 8000,
      tone = (s: number, a = 0.5) => Float32Array.from({ length: s * sr }, (_, i) => a * Math.sin(i / 3));
    expect(() => checkSong(tone(1.5), sr, 'a.wav')).toThrow('a.wav: the song is 1.50 s long; Nonstop needs at least 2 s');
    expect(() => checkSong(tone(3, 0), sr, 'b.wav')).toThrow(/b.wav: the song is silent/);
    expect(() => checkSong(new Float32Array(16 * 60 * 100), 100, 'c.wav')).toThrow('c.wav: the song is 16.0 min long; the limit is 15 min');
    expect(() => checkSong(tone(3), sr, 'ok.wav')).not.toThrow();
  });
});
