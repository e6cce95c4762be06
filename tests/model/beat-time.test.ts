// spec/vectors/beat.json: the app's beat-time plan (src/model/beat-time.ts, onnxruntime-web in Node) on the vector's
// chooser, units, grid (a tempo change), features and seed reproduces the plan beat_dance.plan_dance made in Python
// (train/nonstop/vectors.py --beat), and the plan's parts do what they say on small known cases.

import { readFileSync } from 'node:fs';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { allowedUnits, beatMusic, draw, type Grid, gridFrame, levelGrid, Planner, type UnitLibrary, warp } from '../../src/model/beat-time.ts';
import { TakeNoise } from '../../src/model/noise.ts';

interface Vector {
  units: [string, string, number, number, number, number, number][];
  genre_bpm: Record<string, number>;
  meter: Record<string, number>;
  temperature: number;
  prior_shape: number[];
  features: number[][];
  beats: number[];
  meter_song: number;
  downbeat: number;
  seed: number[][];
  take: number;
  frames: number;
  genre: string;
  music_first: number[][];
  drawn: [number, number][];
  probs_first: number[];
  plan: number[][];
}

const DIR = resolve(__dirname, '../../spec/vectors');
const vec = JSON.parse(readFileSync(join(DIR, 'beat.json'), 'utf8')) as Vector;
const bytes = readFileSync(join(DIR, 'beat', 'units.bin'));
const lib: UnitLibrary = {
  units: vec.units.map(([tag, genre, beats, bar, period, offset, frames]) => ({ tag, genre, beats, bar, period, offset, frames })),
  data: new Float32Array(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength)),
  genreBpm: vec.genre_bpm,
  meter: vec.meter,
  temperature: vec.temperature,
};
const flat = (rows: number[][]) => Float32Array.from(rows.flat());
const feat = flat(vec.features);
const grid: Grid = { beats: Float64Array.from(vec.beats), meter: vec.meter_song, downbeat: vec.downbeat };

function maxDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  let e = 0;
  for (let i = 0; i < a.length; i++) e = Math.max(e, Math.abs(a[i] - b[i]));
  return e;
}

describe('beat-time plan vector (Python plan == app plan)', () => {
  it('the same units drawn on the same beats, the same plan to 1e-4', async () => {
    const session = await ort.InferenceSession.create(readFileSync(join(DIR, 'beat', 'chooser.onnx')), { executionProviders: ['wasm'] });
    const prior = new ort.Tensor('float32', new Float32Array(vec.prior_shape.reduce((a, b) => a * b)), vec.prior_shape);
    const probs: Float64Array[] = [];
    const noise = new TakeNoise(vec.take),
      one = new Float32Array(1);
    const choose = async (past: Float32Array, music: Float32Array) => {
      const out = await session.run({
        motion: new ort.Tensor('float32', past.slice(), [1, 120, 219]),
        music: new ort.Tensor('float32', music.slice(), [1, 240, 43]),
        prior,
      });
      const logits = out.logits.data as Float32Array;
      return logits;
    };
    const plan = new Planner(
      lib,
      feat,
      vec.features.length,
      35,
      grid,
      flat(vec.seed),
      vec.frames,
      vec.genre,
      () => {
        noise.fill(one);
        return one[0];
      },
      async (p, m) => {
        const l = await choose(p, m);
        probs.push(draw(l, allowedUnits(lib, vec.genre, 0), 0, vec.temperature).probs);
        return l;
      },
    );
    await plan.extend(vec.frames + 20);
    expect(plan.drawn.map((d) => [d.unit, d.beat])).toEqual(vec.drawn);
    expect(maxDiff(probs[0], vec.probs_first)).toBeLessThan(1e-5);
    const want = flat(vec.plan);
    const got = plan.data.subarray(120 * 219, vec.frames * 219);
    expect(got.length).toBe(want.length);
    expect(maxDiff(got, want)).toBeLessThan(1e-4);
  });

  it("beatMusic: the chooser's music input at beat 2 to 1e-5", () => {
    const out = new Float32Array(240 * 43);
    beatMusic(feat, vec.features.length, 35, grid, 2, out);
    expect(maxDiff(out, flat(vec.music_first))).toBeLessThan(1e-5);
  });
});

describe('beat-time parts', () => {
  const steady = (period: number, n: number, meter = 4, downbeat = 0): Grid => ({
    beats: Float64Array.from({ length: n }, (_, i) => 10 + i * period),
    meter,
    downbeat,
  });

  it('levelGrid: a song twice the genre tempo is danced every other beat, half as fast on half beats', () => {
    const g = steady(30, 20, 4, 1); // 120 BPM
    const fast = levelGrid(g, 60);
    expect(fast.beats[1] - fast.beats[0]).toBe(60);
    expect(fast.meter).toBe(2);
    expect(fast.beats[0]).toBe(g.beats[1]); // the kept beats include the downbeat
    const slow = levelGrid(g, 240);
    expect(slow.beats[1] - slow.beats[0]).toBe(15);
    expect(levelGrid(g, 110)).toBe(g);
  });

  it('gridFrame extends the grid past both ends by its end intervals', () => {
    const g: Grid = { beats: Float64Array.from([0, 10, 30]), meter: 3, downbeat: 0 };
    expect(gridFrame(g, -1)).toBe(-10);
    expect(gridFrame(g, 1.5)).toBe(20);
    expect(gridFrame(g, 3)).toBe(50);
  });

  it('warp: a unit at 30 frames a beat laid on 20-frame beats plays its beat k at song beat k', () => {
    const frames = 2 + 60 + 1; // entry, 2 beats of 30 frames, one after
    const data = new Float32Array(frames * 219);
    for (let f = 0; f < frames; f++) data[f * 219 + 216] = f; // root x = the unit's own frame index
    const l: UnitLibrary = {
      units: [{ tag: 'a', genre: 'x', beats: 2, bar: 0, period: 30, offset: 0, frames }],
      data,
      genreBpm: { x: 120 },
      meter: { x: 4 },
      temperature: 1,
    };
    const w = warp(l, l.units[0], Float64Array.from([100, 120, 140]));
    expect(w.first).toBe(98);
    const x = (f: number) => w.data[(f - w.first) * 219 + 216];
    expect(x(100)).toBeCloseTo(1, 6); // beat 0 = the unit's first frame (after its entry)
    expect(x(120)).toBeCloseTo(31, 6); // beat 1
    expect(x(110)).toBeCloseTo(16, 6); // half way
    expect(x(99)).toBeCloseTo(0, 6); // the entry, before the first beat (clamped)
  });

  it('draw: inverse CDF over the allowed units only', () => {
    const allowed = Uint8Array.from([1, 0, 1]);
    const low = draw([0, 100, 0], allowed, -3, 1);
    const high = draw([0, 100, 0], allowed, 3, 1);
    expect(low.probs[1]).toBe(0);
    expect(low.pick).toBe(0);
    expect(high.pick).toBe(2);
  });
});
