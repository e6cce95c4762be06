import { AnimationMixer, type Bone, LoopOnce, Vector3 } from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';
import { describe, expect, it } from 'vitest';
import { rotationToEulerZXY, toBvh } from '../../src/export/bvh.ts';
import { fkClip } from '../../src/motion/fk.ts';
import { createClip, DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { JOINT_NAMES } from '../../src/motion/skeleton.ts';
import { axisAngleToMatrix } from '../motion/conversions.ts';
import { maxAbsDiff, randomRotation, rng } from '../motion/helpers.ts';
import { bvhTestMotion } from './write-bvh-fixture.ts';

const mul = (a: ArrayLike<number>, b: ArrayLike<number>) =>
  Float64Array.from({ length: 9 }, (_, k) => {
    const i = Math.floor(k / 3),
      j = k % 3;
    return a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  });
const fromZXY = (e: ArrayLike<number>) => mul(mul(axisAngleToMatrix([0, 0, e[0]]), axisAngleToMatrix([e[1], 0, 0])), axisAngleToMatrix([0, e[2], 0]));

describe('rotationToEulerZXY', () => {
  const rand = rng(2);
  it('reproduces random rotations and exact gimbal-lock rotations', () => {
    const e = new Float64Array(3);
    for (let i = 0; i < 500; i++) {
      const m = randomRotation(rand);
      expect(maxAbsDiff(fromZXY(rotationToEulerZXY(m, e)), m)).toBeLessThan(1e-12);
    }
    // exactly at the lock, and near it on both sides of the 1e-7 switch (error there is ~ distance to the lock)
    for (const x of [Math.PI / 2, -Math.PI / 2, Math.PI / 2 - 1e-9, -Math.PI / 2 + 1e-6, Math.PI / 2 - 1e-4]) {
      const m = fromZXY([1.1, x, -0.7]);
      expect(maxAbsDiff(fromZXY(rotationToEulerZXY(m, e)), m)).toBeLessThan(1e-8);
      expect(maxAbsDiff(fromZXY(rotationToEulerZXY(m, e, 0, Float64Array.of(3, 1.5, 2))), m)).toBeLessThan(1e-8);
    }
  });
  it('keeps curves continuous through 90 degrees of x and full turns of y', () => {
    let prev: Float64Array | null = null,
      first: Float64Array | null = null;
    let maxJump = 0;
    for (let i = 0; i <= 720; i++) {
      const t = i / 720;
      const m = fromZXY([0.2 * Math.sin(6 * t), -3 + 6 * t, 4 * Math.PI * t]);
      const e: Float64Array = rotationToEulerZXY(m, new Float64Array(3), 0, prev);
      expect(maxAbsDiff(fromZXY(e), m)).toBeLessThan(1e-12);
      if (prev) maxJump = Math.max(maxJump, maxAbsDiff(e, prev));
      else first = e;
      prev = e;
    }
    expect(maxJump).toBeLessThan(0.05); // per-frame steps are ~0.02 rad; a flip would be ~pi
    expect(prev![2] - first![2]).toBeCloseTo(4 * Math.PI, 2); // y unwrapped: two full turns, no wrap to [-pi, pi]
  });
});

describe('toBvh', () => {
  it('writes the SMPL hierarchy, End Sites, 60 fps and every frame', () => {
    const clip = bvhTestMotion(30);
    const text = toBvh(clip);
    const [head, motion] = text.split('MOTION\n');
    expect(
      head
        .match(/^\s*(ROOT|JOINT) (\w+)$/gm)!
        .map((l) => l.trim().split(' ')[1])
        .sort(),
    ).toEqual([...JOINT_NAMES].sort());
    expect(head.match(/End Site/g)!.length).toBe(5);
    expect(head).toContain('CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation');
    expect(head.match(/CHANNELS 3 Zrotation Xrotation Yrotation/g)!.length).toBe(23);
    const lines = motion.trim().split('\n');
    expect(lines.slice(0, 2)).toEqual(['Frames: 30', 'Frame Time: 0.0166667']);
    expect(lines.length).toBe(32);
    for (const l of lines.slice(2)) {
      const v = l.split(' ').map(Number);
      expect(v.length).toBe(75);
      expect(v.every(Number.isFinite)).toBe(true);
    }
    expect(text).not.toMatch(/NaN|Infinity|e[+-]\d/);
  });
  it('root position is the absolute pelvis position in centimetres (or metres on request)', () => {
    const clip = createClip(1);
    clip.data.set([1, 0.5, -2], ROT_DIMS);
    const first = (t: string) =>
      t
        .split('\n')
        .find((l) => /^-?\d/.test(l))!
        .split(' ')
        .slice(0, 3)
        .map(Number);
    const pelvis = fkClip(clip).subarray(0, 3);
    expect(
      maxAbsDiff(
        first(toBvh(clip)),
        Array.from(pelvis, (x) => x * 100),
      ),
    ).toBeLessThan(1e-4);
    expect(maxAbsDiff(first(toBvh(clip, { units: 'm' })), pelvis)).toBeLessThan(1e-6);
  });
  it('rejects NaN, non-rotation matrices and empty clips with clear errors', () => {
    const clip = createClip(3);
    clip.data[2 * DIM + 17 * 9 + 4] = NaN;
    expect(() => toBvh(clip, { source: 'song.bvh' })).toThrow(/song.bvh: non-finite value NaN at frame 2, joint 17 rotation entry 4/);
    const scaled = createClip(2);
    for (let i = 0; i < 9; i++) scaled.data[DIM + 5 * 9 + i] *= 2;
    expect(() => toBvh(scaled)).toThrow(/frame 1, joint right_knee: not a rotation matrix/);
    expect(() => toBvh(createClip(0))).toThrow(/at least one frame/);
    expect(() => toBvh(createClip(1), { units: 'mm' as 'cm' })).toThrow(/units/);
  });
});

describe('round trip through three.js BVHLoader', () => {
  it('joint world positions match our FK within 1 mm on every frame (gimbal-lock frames included)', () => {
    const clip = bvhTestMotion(240);
    const ours = fkClip(clip);
    const bvh = new BVHLoader().parse(toBvh(clip));
    const root = bvh.skeleton.bones[0];
    const mixer = new AnimationMixer(root);
    const action = mixer.clipAction(bvh.clip).setLoop(LoopOnce, 1);
    action.clampWhenFinished = true; // the last key sits at the clip's end: do not wrap to frame 0
    action.play();
    const byName = new Map<string, Bone>(bvh.skeleton.bones.map((b) => [b.name, b]));
    const times = bvh.clip.tracks[0].times;
    expect(times.length).toBe(240);
    expect(times[239]).toBeCloseTo(239 / 60, 4);
    const v = new Vector3();
    let worst = 0;
    for (let f = 0; f < 240; f++) {
      mixer.setTime(times[f]);
      root.updateMatrixWorld(true);
      JOINT_NAMES.forEach((name, j) => {
        byName.get(name)!.getWorldPosition(v);
        const d = maxAbsDiff([v.x / 100, v.y / 100, v.z / 100], ours.subarray(f * 72 + j * 3, f * 72 + j * 3 + 3));
        worst = Math.max(worst, d);
      });
    }
    console.log(`BVHLoader round trip: 240 frames x 24 joints, worst joint difference ${(worst * 1000).toExponential(2)} mm`);
    expect(worst).toBeLessThan(1e-3);
  });
});
