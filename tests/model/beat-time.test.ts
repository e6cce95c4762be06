// spec/vectors/beat.json: the app's loop in beat time (generate() with src/model/beat-time.ts, onnxruntime-web in
// Node) on the vector's chooser, units, grid (a tempo change) and features reproduces the clip beat.dance.plan_dance +
// refine made in Python (train/nonstop/ship/vectors.py --beat), and the plan's parts do what they say on known cases.

import { existsSync, readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import motionSpec from '../../spec/motion.json';
import { featuresFrom } from '../../src/audio/features.ts';
import type { FrameGrid } from '../../src/audio/grid.ts';
import { barEcho, echoProfile, unitEchoes } from '../../src/model/bar-echo.ts';
import { beatMusic, draw, gridFrame, levelGrid, musicRepeat, warp } from '../../src/model/beat-time.ts';
import { generateClip } from '../../src/model/generate.ts';
import { parseManifest } from '../../src/model/manifest.ts';
import { type LoadFile, openModels } from '../../src/model/sessions.ts';
import type { UnitLibrary } from '../../src/model/units.ts';

interface Vector {
  features: number[][];
  beats: number[];
  meter_song: number;
  downbeat: number;
  take: number;
  frames: number;
  genre: string;
  music_first: number[][];
  clip: number[][];
}

const VECTORS = resolve(__dirname, '../../spec/vectors');
const vec = JSON.parse(readFileSync(join(VECTORS, 'beat.json'), 'utf8')) as Vector;
const DIR = join(VECTORS, 'beat');
// the beat vector's own files (chooser, units, manifest); RefineBank, TransitBank, banks and seed are the generate vector's
const load: LoadFile = async (f) => new Uint8Array(await readFile(existsSync(join(DIR, f)) ? join(DIR, f) : join(VECTORS, 'generate', f)));
const manifest = parseManifest(JSON.parse(readFileSync(join(DIR, 'manifest.json'), 'utf8')), 'spec/vectors/beat/manifest.json');
const flat = (rows: number[][]) => Float32Array.from(rows.flat());
const feat = flat(vec.features);
const grid: FrameGrid = { beats: Float64Array.from(vec.beats), meter: vec.meter_song, downbeat: vec.downbeat };

function maxDiff(a: ArrayLike<number>, b: ArrayLike<number>): number {
  let e = 0;
  for (let i = 0; i < a.length; i++) e = Math.max(e, Math.abs(a[i] - b[i]));
  return e;
}

describe('beat-time vector (Python loop == app loop)', () => {
  it('generate() in beat time: the clip beat.dance.plan_dance + refine made, to 1e-4', async () => {
    expect(manifest.beatTime?.table.length).toBe(7);
    const store = openModels(ort as any, manifest, load);
    const clip = await generateClip(store, {
      features: featuresFrom(feat, vec.features.length),
      frames: vec.frames,
      genre: vec.genre,
      variant: 'full',
      take: vec.take,
      grid,
    });
    const want = flat(vec.clip);
    const got = clip.data.subarray(120 * 219, vec.frames * 219);
    expect(got.length).toBe(want.length);
    expect(maxDiff(got, want)).toBeLessThan(1e-4);
    // another take draws other units: the comparison can fail
    const other = await generateClip(store, {
      features: featuresFrom(feat, vec.features.length),
      frames: vec.frames,
      genre: vec.genre,
      variant: 'full',
      take: vec.take + 1,
      grid,
    });
    expect(maxDiff(other.data.subarray(120 * 219, vec.frames * 219), want)).toBeGreaterThan(1e-2);
  });

  it("beatMusic: the chooser's music input at beat 2 to 1e-5", () => {
    const out = new Float32Array(240 * 43);
    beatMusic(feat, vec.features.length, 35, grid, 2, out);
    expect(maxDiff(out, flat(vec.music_first))).toBeLessThan(1e-5);
  });
});

describe('beat-time parts', () => {
  const steady = (period: number, n: number, meter = 4, downbeat = 0): FrameGrid => ({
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
    const g: FrameGrid = { beats: Float64Array.from([0, 10, 30]), meter: 3, downbeat: 0 };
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
      echo: 0,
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

  it('barEcho: the unit that keeps the rhythm of the last bar scores 1, its opposite -1 (beat.dance.bar_echo)', () => {
    const ramp = echoProfile(
      Float64Array.from({ length: 60 }, (_, i) => 1 + Math.floor(i / 15)),
      30,
      2,
    );
    const want = [-3, -1, 1, 3].map((x) => x / Math.sqrt(20));
    want.forEach((x, k) => expect(ramp[k]).toBeCloseTo(x, 12));
    expect(Array.from(echoProfile(new Float64Array(60).fill(1), 30, 2)).every((x) => x === 0)).toBe(true);
    // units fast in the first (or second) half of every beat, 30 frames a beat; the step into unit frame k has phase k - 1
    const paced = (early: boolean, beats: number) => {
      const n = 2 + beats * 30 + 1;
      const d = new Float32Array(n * 219);
      let x = 0;
      for (let f = 0; f < n; f++) {
        for (let j = 0; j < 24; j++) for (let a = 0; a < 3; a++) d[f * 219 + j * 9 + a * 4] = 1;
        x += (f - 1 + 30) % 30 < 15 === early ? 0.02 : 0.005;
        d[f * 219 + 216] = x;
        d[f * 219 + 217] = 0.9;
      }
      return d;
    };
    const parts = [paced(true, 4), paced(false, 4), paced(true, 2)];
    const data = new Float32Array(parts.reduce((a, p) => a + p.length, 0));
    let o = 0;
    const units = parts.map((p, i) => {
      data.set(p, o);
      const u = { tag: `u${i}`, genre: 'rumba', beats: i === 2 ? 2 : 4, bar: 0, period: 30, offset: o / 219, frames: p.length / 219 };
      o += p.length;
      return u;
    });
    const lib: UnitLibrary = { units, data, genreBpm: { rumba: 120 }, meter: { rumba: 4 }, temperature: 1, echo: 1 };
    const profiles = unitEchoes(lib);
    expect(profiles.map((p) => p.length)).toEqual([8, 8, 4]);
    // a dance whose last bar (frames 120 .. 240) moved like the first unit
    const motion = new Float32Array(240 * 219);
    let x = 0;
    for (let f = 0; f < 240; f++) {
      for (let j = 0; j < 24; j++) for (let a = 0; a < 3; a++) motion[f * 219 + j * 9 + a * 4] = 1;
      x += f % 30 < 15 ? 0.02 : 0.005;
      motion[f * 219 + 216] = x;
      motion[f * 219 + 217] = 0.9;
    }
    const e = barEcho(motion, 240, 120, 240, 4, profiles);
    expect(e[0]).toBeGreaterThan(0.99);
    expect(e[1]).toBeLessThan(-0.99);
    expect(e[2]).toBeGreaterThan(0.99);
    expect(Array.from(barEcho(motion, 240, 200, 320, 4, profiles)).every((v) => v === 0)).toBe(true);
  });

  it('musicRepeat: 1 for accented bars that repeat, 0 where the next bar is the last turned over (beat.dance.music_repeat)', () => {
    const F = 43;
    const music = new Float32Array(240 * F);
    const pulse = (i: number) => {
      const t = i / 15 - 4;
      const m = ((t % 1) + 1) % 1;
      return Math.exp(-0.5 * (m / 0.1) ** 2) * (1 + (((t % 4) + 4) % 4 < 1 ? 1 : 0));
    };
    for (let i = 0; i < 240; i++) music[i * F] = pulse(i);
    expect(musicRepeat(music, 35, 4)).toBeCloseTo(1, 6);
    let mx = 0;
    for (let i = 60; i < 240; i++) mx = Math.max(mx, music[i * F]);
    for (let i = 60; i < 240; i++) music[i * F] = mx - music[i * F];
    expect(musicRepeat(music, 35, 4)).toBe(0);
    expect(musicRepeat(new Float32Array(240 * F), 35, 3)).toBe(0);
  });

  it('musicRepeat counts the correlation only above spec "echo".repeat_floor: (c - floor) / (1 - floor), else 0', () => {
    const F = 43;
    const floor = motionSpec.echo.repeat_floor;
    const n = 60;
    const last = Array.from({ length: n }, (_, i) => Math.sin(i * 0.7) + Math.cos(i * 1.9));
    const noise = Array.from({ length: n }, (_, i) => Math.sin(i * 2.3 + 1) * Math.cos(i * 0.31));
    const corr = (a: number[], b: number[]) => {
      const ma = a.reduce((x, y) => x + y, 0) / a.length;
      const mb = b.reduce((x, y) => x + y, 0) / b.length;
      let ab = 0;
      let aa = 0;
      let bb = 0;
      for (let i = 0; i < a.length; i++) {
        ab += (a[i] - ma) * (b[i] - mb);
        aa += (a[i] - ma) ** 2;
        bb += (b[i] - mb) ** 2;
      }
      return ab / Math.sqrt(aa * bb);
    };
    const seen: number[] = [];
    for (const mix of [0.5, 6]) {
      const next = last.map((v, i) => v + mix * noise[i]);
      const music = new Float32Array(240 * F);
      for (let i = 0; i < n; i++) {
        music[i * F] = 0;
        music[(60 - n + i) * F] = last[i];
        music[(60 + i) * F] = next[i];
      }
      const c = corr(
        Array.from({ length: n }, (_, i) => music[(60 - n + i) * F]),
        Array.from({ length: n }, (_, i) => music[(60 + i) * F]),
      );
      seen.push(c);
      expect(musicRepeat(music, 35, 4)).toBeCloseTo(Math.max(c - floor, 0) / (1 - floor), 5);
    }
    expect(seen[0]).toBeGreaterThan(floor); // one case above the floor, one under it
    expect(seen[1]).toBeLessThan(floor);
  });
});
