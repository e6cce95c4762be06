// BVH round-trip fixture: a random but plausible motion with joints held at and near gimbal lock of the
// ZXY Euler order, its BVH, and our FK joint positions. Used by tests/export/bvh.test.ts and, via
//   npx tsx tests/export/write-bvh-fixture.ts OUT_DIR [frames] [seed]
// by train/tests/test_bvh_roundtrip.py (writes OUT_DIR/fixture.bvh and OUT_DIR/fixture_joints.json).
import { mkdirSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { pathToFileURL } from 'node:url';
import { toBvh } from '../../src/export/bvh.ts';
import { fkClip } from '../../src/motion/fk.ts';
import { DIM, type MotionClip } from '../../src/motion/motion.ts';
import { axisAngleToMatrix } from '../motion/conversions.ts';
import { randomMotion, rng } from '../motion/helpers.ts';

// z, x, y (radians) -> Rz Rx Ry written at out[o..o+9)
function zxy(z: number, x: number, y: number, out: Float32Array, o: number): void {
  const rz = axisAngleToMatrix([0, 0, z]),
    rx = axisAngleToMatrix([x, 0, 0]),
    ry = axisAngleToMatrix([0, y, 0]);
  const mul = (a: ArrayLike<number>, b: ArrayLike<number>) =>
    Float64Array.from({ length: 9 }, (_, k) => {
      const i = Math.floor(k / 3),
        j = k % 3;
      return a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
    });
  out.set(mul(mul(rz, rx), ry), o);
}

/** randomMotion with large swings, plus: every 7th frame three joints sit exactly at x = +-90 degrees
 * (gimbal lock), and a knee bends slowly through 90 degrees about x (across the lock). */
export function bvhTestMotion(frames = 240, seed = 21): MotionClip {
  const clip = randomMotion(frames, seed, 2.0);
  const rand = rng(seed + 1);
  for (let f = 0; f < frames; f++) {
    const o = f * DIM;
    zxy(0.3, -2.4 + (4.8 * f) / frames, 0.2, clip.data, o + 4 * 9); // left knee: x from -137 to +137 degrees
    if (f % 7 === 0)
      for (const j of [0, 16, 19]) {
        zxy((rand() - 0.5) * 6, ((rand() < 0.5 ? -1 : 1) * Math.PI) / 2, (rand() - 0.5) * 6, clip.data, o + j * 9);
      }
    if (f % 7 === 3) zxy(1, Math.PI / 2 - 1e-6, -2, clip.data, o + 18 * 9); // left elbow just off the lock
  }
  return clip;
}

/** Writes fixture.bvh and fixture_joints.json ({frames, units, joints [frames][24][3] metres}) into dir. */
export function writeFixture(dir: string, frames = 240, seed = 21): void {
  const clip = bvhTestMotion(frames, seed);
  mkdirSync(dir, { recursive: true });
  writeFileSync(join(dir, 'fixture.bvh'), toBvh(clip));
  const j = fkClip(clip);
  const joints = Array.from({ length: frames }, (_, f) => Array.from({ length: 24 }, (_, k) => Array.from(j.subarray(f * 72 + k * 3, f * 72 + k * 3 + 3))));
  writeFileSync(join(dir, 'fixture_joints.json'), JSON.stringify({ frames, units: 'metres', bvh_units: 'cm', joints }));
}

if (process.argv[1] && import.meta.url === pathToFileURL(process.argv[1]).href) {
  const [dir, frames, seed] = process.argv.slice(2);
  if (!dir) {
    console.error('usage: npx tsx tests/export/write-bvh-fixture.ts OUT_DIR [frames] [seed]');
    process.exit(2);
  }
  writeFixture(dir, frames ? Number(frames) : undefined, seed ? Number(seed) : undefined);
}
