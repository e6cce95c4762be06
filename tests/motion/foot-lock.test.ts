// src/motion/foot-lock.ts: a standing pose whose root drifts sideways while its legs bend a little (what the blend into
// a move and the root's eased velocity do): the planted feet slide with the root. Locked, the foot each leg stands on
// stays within a millimetre of where it landed, the legs keep their length, the ankle its world rotation, and after
// the run the offset is let go smoothly, not at once.

import { describe, expect, it } from 'vitest';
import spec from '../../spec/motion.json';
import { forwardKinematics } from '../../src/motion/fk.ts';
import { lockFeet, plantedFeet } from '../../src/motion/foot-lock.ts';
import { DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { jointIndex } from '../../src/motion/skeleton.ts';
import { axisAngleToMatrix } from './conversions.ts';

const N = 60;
const LA = jointIndex('left_ankle'),
  LF = jointIndex('left_foot'),
  LK = jointIndex('left_knee'),
  LH = jointIndex('left_hip');

// frames: identity pose, knees bent by `bend`, root at height y drifting by `drift` m a frame in x
function clip(drift: number, y: number): Float32Array {
  const x = new Float32Array(N * DIM);
  for (let f = 0; f < N; f++) {
    const o = f * DIM;
    for (let j = 0; j < 24; j++) axisAngleToMatrix([0, 0, 0], x, 0, o + 9 * j);
    const bend = 0.2 + 0.1 * Math.sin(f / 9);
    for (const [j, a] of [
      [jointIndex('left_hip'), -bend],
      [jointIndex('right_hip'), -bend],
      [jointIndex('left_knee'), 2 * bend],
      [jointIndex('right_knee'), 2 * bend],
      [jointIndex('left_ankle'), -bend],
      [jointIndex('right_ankle'), -bend],
    ])
      axisAngleToMatrix([a, 0, 0], x, 0, o + 9 * j);
    x[o + ROT_DIMS] = drift * f;
    x[o + ROT_DIMS + 1] = y;
  }
  return x;
}

const joint = (x: Float32Array, f: number, j: number) => {
  const p = forwardKinematics(x, x, new Float64Array(72), f * DIM, f * DIM + ROT_DIMS);
  return [p[3 * j], p[3 * j + 1], p[3 * j + 2]];
};
const dist = (a: number[], b: number[]) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);

describe('foot lock', () => {
  // the root's height that puts the lowest foot joint of frame 0 on the floor
  const probe = clip(0, 0);
  const floor = -Math.min(joint(probe, 0, LA)[1], joint(probe, 0, LF)[1]);

  it('finds a planted foot in a still stance and none in a fast slide or in the air', () => {
    expect(plantedFeet(clip(0, floor), 1, N - 1, 60)[0].every((v) => v === 1)).toBe(true);
    expect(plantedFeet(clip(0.02, floor), 1, N - 1, 60)[0].some((v) => v === 1)).toBe(false); // 1.2 m/s
    expect(plantedFeet(clip(0, floor + 0.3), 1, N - 1, 60)[1].some((v) => v === 1)).toBe(false);
  });

  it('holds the planted foot where it landed while the root drifts, then lets go smoothly', () => {
    const x = clip(0.004, floor); // 24 cm/s sideways: a slide the eye sees
    const planted = [new Uint8Array(N), new Uint8Array(N)];
    for (let k = 5; k < 40; k++) planted[0][k] = planted[1][k] = 1;
    const before = x.slice();
    const on = joint(x, 5, LA)[1] <= joint(x, 5, LF)[1] ? LA : LF;
    const hold = joint(x, 5, on);
    const sliding = dist(joint(before, 39, on), hold);
    expect(sliding).toBeGreaterThan(0.1);
    lockFeet(x, 0, N, planted);
    let worst = 0;
    for (let f = 5; f < 40; f++) worst = Math.max(worst, dist(joint(x, f, on), hold));
    expect(worst).toBeLessThan(1e-3);
    // legs keep their length (FK of rotations) and frames before the run are untouched
    expect(dist(joint(x, 20, LK), joint(x, 20, LH))).toBeCloseTo(dist(joint(before, 20, LK), joint(before, 20, LH)), 6);
    expect(Array.from(x.subarray(0, 5 * DIM))).toEqual(Array.from(before.subarray(0, 5 * DIM)));
    // let go over release_frames: the foot moves toward the unlocked one a bit each frame, no single jump
    const R = spec.foot_lock.release_frames;
    const gap = (f: number) => dist(joint(x, f, on), joint(before, f, on));
    for (let f = 40; f < 40 + R; f++) expect(gap(f + 1)).toBeLessThan(gap(f) + 1e-9);
    expect(gap(40 + R + 1)).toBeLessThan(1e-6);
    let step = 0;
    for (let f = 39; f < 40 + R + 1; f++) step = Math.max(step, dist(joint(x, f + 1, on), joint(x, f, on)));
    expect(step).toBeLessThan(sliding / 3);
  });
});
