// Checks our conversions and FK against the Python-written shared vectors spec/vectors/fk.json (to 1e-5).
// The file is a contract between the languages: a missing file is a failure, not a skip.

import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { forwardKinematics } from '../../src/motion/fk.ts';
import {
  axisAngleToMatrix,
  axisAngleToQuat,
  matrixToAxisAngle,
  matrixToQuat,
  matrixToSixD,
  quatToAxisAngle,
  quatToMatrix,
  sixDToMatrix,
} from './conversions.ts';
import { maxAbsDiff } from './helpers.ts';

interface Pose {
  axis_angle: number[][];
  quat: number[][];
  rotmat: number[][];
  sixd: number[][];
  trans: number[];
  joints: number[][];
}
const path = fileURLToPath(new URL('../../spec/vectors/fk.json', import.meta.url));
const TOL = 1e-5;

// quaternions q and -q are the same rotation: compare with the sign that matches
const quatDiff = (a: ArrayLike<number>, b: number[]) => {
  const s = Math.sign(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]) || 1;
  return maxAbsDiff(
    Array.from(a, (x) => x * s),
    b,
  );
};

describe('spec/vectors/fk.json', () => {
  it('exists and holds at least 50 poses of the agreed schema', () => {
    expect(existsSync(path), `${path} is missing: the Python side (train/nonstop/ship/vectors.py) must write it`).toBe(true);
    const poses: Pose[] = JSON.parse(readFileSync(path, 'utf8')).poses;
    expect(poses.length).toBeGreaterThanOrEqual(50);
    for (const p of poses) {
      expect([p.axis_angle.length, p.quat.length, p.rotmat.length, p.sixd.length, p.joints.length]).toEqual([24, 24, 24, 24, 24]);
      expect([p.axis_angle[0].length, p.quat[0].length, p.rotmat[0].length, p.sixd[0].length, p.trans.length]).toEqual([3, 4, 9, 6, 3]);
    }
  });

  it('every conversion and FK agree to 1e-5', () => {
    if (!existsSync(path)) throw new Error(`${path} is missing`);
    const poses: Pose[] = JSON.parse(readFileSync(path, 'utf8')).poses;
    let worst = 0,
      checked = 0;
    const note = (d: number) => {
      worst = Math.max(worst, d);
      checked++;
      return d;
    };
    poses.forEach((p, i) => {
      for (let j = 0; j < 24; j++) {
        const where = `pose ${i} joint ${j}`;
        const R = p.rotmat[j],
          aa = p.axis_angle[j],
          q = p.quat[j],
          d6 = p.sixd[j];
        expect(note(maxAbsDiff(axisAngleToMatrix(aa), R)), `${where} axisAngleToMatrix`).toBeLessThan(TOL);
        expect(note(quatDiff(axisAngleToQuat(aa), q)), `${where} axisAngleToQuat`).toBeLessThan(TOL);
        expect(note(maxAbsDiff(quatToMatrix(q), R)), `${where} quatToMatrix`).toBeLessThan(TOL);
        expect(note(quatDiff(matrixToQuat(R), q)), `${where} matrixToQuat`).toBeLessThan(TOL);
        expect(note(maxAbsDiff(matrixToSixD(R), d6)), `${where} matrixToSixD`).toBeLessThan(TOL);
        expect(note(maxAbsDiff(sixDToMatrix(d6), R)), `${where} sixDToMatrix`).toBeLessThan(TOL);
        // axis-angle is unique for angles below pi; at pi both signs are right, so compare the matrices there
        const back = matrixToAxisAngle(R),
          fromQ = quatToAxisAngle(q);
        if (Math.hypot(aa[0], aa[1], aa[2]) < Math.PI - 1e-3) {
          expect(note(maxAbsDiff(back, aa)), `${where} matrixToAxisAngle`).toBeLessThan(TOL);
          expect(note(maxAbsDiff(fromQ, aa)), `${where} quatToAxisAngle`).toBeLessThan(TOL);
        } else {
          expect(note(maxAbsDiff(axisAngleToMatrix(back), R)), `${where} matrixToAxisAngle (angle ~ pi)`).toBeLessThan(TOL);
        }
      }
      const joints = forwardKinematics(p.rotmat.flat(), p.trans);
      expect(note(maxAbsDiff(joints, p.joints.flat())), `pose ${i} FK joints`).toBeLessThan(TOL);
    });
    expect(checked).toBeGreaterThan(50 * 24 * 8);
    console.log(`fk.json: ${poses.length} poses, ${checked} comparisons, worst difference ${worst.toExponential(2)}`);
  });
});
