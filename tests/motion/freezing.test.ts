import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { FreezingMeter, freezing, WINDOW } from '../../src/motion/freezing.ts';
import { createClip, DIM, type MotionClip, ROT_DIMS } from '../../src/motion/motion.ts';
import { axisAngleToMatrix } from './conversions.ts';
import { randomMotion } from './helpers.ts';

const thresholds = { poseThreshold: 0.005, transThreshold: 0.002 };

// a clip that moves like randomMotion for `moving` frames, then holds its last pose
function stopsAfter(frames: number, moving: number): MotionClip {
  const clip = randomMotion(frames, 9);
  const last = clip.data.slice((moving - 1) * DIM, moving * DIM);
  for (let f = moving; f < frames; f++) clip.data.set(last, f * DIM);
  return clip;
}

describe('freezing on built cases', () => {
  it('a motion that stops after 2 s of 10 is 80% frozen', () => {
    const r = freezing(stopsAfter(600, 120), thresholds);
    expect(r.windows.length).toBe(10);
    expect(r.windows.map((w) => w.frozen)).toEqual([false, false, true, true, true, true, true, true, true, true]);
    expect(r.rate).toBeCloseTo(0.8, 12);
    expect(r.windows[5].deltaPose).toBe(0);
  });
  it('pure translation: delta_pose is 0, delta_trans is the step length', () => {
    const clip = createClip(120);
    const rot = axisAngleToMatrix([0.3, -1.2, 2.0]);
    for (let f = 0; f < 120; f++) {
      for (let j = 0; j < 24; j++) clip.data.set(rot, f * DIM + j * 9);
      clip.data[f * DIM + ROT_DIMS] = 0.01 * f;
      clip.data[f * DIM + ROT_DIMS + 2] = -0.02 * f;
    }
    const r = freezing(clip, thresholds);
    expect(r.windows.map((w) => w.deltaPose)).toEqual([0, 0]);
    for (const w of r.windows) expect(w.deltaTrans).toBeCloseTo(Math.hypot(0.01, 0.02), 6);
    expect(r.rate).toBe(0);
  });
  it('a pose change exactly between two windows counts in neither; a short tail is dropped', () => {
    const clip = createClip(179);
    for (let f = 60; f < 179; f++) for (let j = 0; j < 24; j++) axisAngleToMatrix([0, 1, 0], clip.data, 0, f * DIM + j * 9);
    const r = freezing(clip, thresholds);
    expect(r.windows.length).toBe(2);
    expect(r.windows.every((w) => w.frozen && w.deltaPose === 0)).toBe(true);
    const jump = createClip(60);
    for (let j = 0; j < 24; j++) axisAngleToMatrix([0, 0.59, 0], jump.data, 0, 59 * DIM + j * 9);
    expect(freezing(jump, thresholds).windows[0].deltaPose).toBeCloseTo(0.59 / 59, 8); // float32 storage;
  });
  it('incremental feeding (any chunking) equals the whole-clip result', () => {
    const clip = randomMotion(250, 4, 0.4);
    const whole = freezing(clip, thresholds);
    const meter = new FreezingMeter(thresholds);
    const seen: number[] = [];
    for (let f = 0; f < clip.frames; f += 7) {
      meter.pushClip(clip, f, Math.min(f + 7, clip.frames));
      seen.push(meter.windows.length);
    }
    expect(meter.windows).toEqual(whole.windows);
    expect(meter.rate).toBe(whole.rate);
    expect(seen[8]).toBe(1); // 63 frames in: one window done
    meter.reset();
    expect([meter.windows.length, meter.rate]).toEqual([0, 0]);
    expect(meter.push(clip.data, 0)).toBeNull();
  });
  it('rejects NaN frames and bad thresholds with clear errors', () => {
    const clip = createClip(2);
    clip.data[DIM + 5] = NaN;
    expect(() => freezing(clip, thresholds)).toThrow(/frame 1 has non-finite value NaN at entry 5/);
    expect(() => new FreezingMeter({ poseThreshold: NaN, transThreshold: 0 })).toThrow(/poseThreshold/);
  });
});

interface VectorMotion {
  name: string;
  frames: number;
  rotmat: number[][];
  trans: number[][];
  delta_pose: number[];
  delta_trans: number[];
  frozen: boolean[];
}
const vectorsPath = fileURLToPath(new URL('../../spec/vectors/freezing.json', import.meta.url));

describe('spec/vectors/freezing.json (written by train/nonstop/eval/freezing.py)', () => {
  it('per-window delta_pose, delta_trans and flags match to 1e-6', () => {
    expect(existsSync(vectorsPath), `${vectorsPath} is missing: the model side must write it`).toBe(true);
    const v = JSON.parse(readFileSync(vectorsPath, 'utf8'));
    const t = { poseThreshold: v.pose_threshold, transThreshold: v.trans_threshold };
    expect(v.motions.length).toBeGreaterThan(0);
    for (const m of v.motions as VectorMotion[]) {
      const clip = createClip(m.frames);
      m.rotmat.forEach((r, f) => {
        clip.data.set(r, f * DIM);
        clip.data.set(m.trans[f], f * DIM + ROT_DIMS);
      });
      const r = freezing(clip, t);
      expect(r.windows.length, m.name).toBe(Math.floor(m.frames / WINDOW));
      expect(r.windows.length, m.name).toBe(m.delta_pose.length);
      r.windows.forEach((w, i) => {
        expect(Math.abs(w.deltaPose - m.delta_pose[i]), `${m.name} window ${i} delta_pose`).toBeLessThan(1e-6);
        expect(Math.abs(w.deltaTrans - m.delta_trans[i]), `${m.name} window ${i} delta_trans`).toBeLessThan(1e-6);
        expect(w.frozen, `${m.name} window ${i} frozen`).toBe(m.frozen[i]);
      });
    }
  });
});
