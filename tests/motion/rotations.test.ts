import { describe, expect, it } from 'vitest';
import { geodesicAngle, orthonormalize } from '../../src/motion/rotations.ts';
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
import { maxAbsDiff, randomAxisAngle, randomRotation, rng } from './helpers.ts';

const mul = (a: ArrayLike<number>, b: ArrayLike<number>) =>
  Float64Array.from({ length: 9 }, (_, k) => {
    const i = Math.floor(k / 3),
      j = k % 3;
    return a[i * 3] * b[j] + a[i * 3 + 1] * b[3 + j] + a[i * 3 + 2] * b[6 + j];
  });
const transpose = (a: ArrayLike<number>) => Float64Array.from({ length: 9 }, (_, k) => a[(k % 3) * 3 + Math.floor(k / 3)]);
const det = (m: ArrayLike<number>) => m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
const I3 = [1, 0, 0, 0, 1, 0, 0, 0, 1];
const frobDist = (a: ArrayLike<number>, b: ArrayLike<number>) => Math.sqrt(Array.from({ length: 9 }, (_, i) => (a[i] - b[i]) ** 2).reduce((s, x) => s + x));

describe('rotations: known answers', () => {
  it('90 degrees about z', () => {
    const aa = [0, 0, Math.PI / 2];
    expect(maxAbsDiff(axisAngleToMatrix(aa), [0, -1, 0, 1, 0, 0, 0, 0, 1])).toBeLessThan(1e-15);
    expect(maxAbsDiff(axisAngleToQuat(aa), [Math.SQRT1_2, 0, 0, Math.SQRT1_2])).toBeLessThan(1e-15);
    expect(maxAbsDiff(matrixToSixD(axisAngleToMatrix(aa)), [0, 1, 0, -1, 0, 0])).toBeLessThan(1e-15);
  });
  it('180 degrees about x (the w = 0 branch) and the zero rotation', () => {
    const m = [1, 0, 0, 0, -1, 0, 0, 0, -1];
    const aa = matrixToAxisAngle(m);
    expect(Math.abs(aa[0])).toBeCloseTo(Math.PI, 12);
    expect(maxAbsDiff(axisAngleToMatrix(aa), m)).toBeLessThan(1e-12);
    expect(maxAbsDiff(matrixToAxisAngle(I3), [0, 0, 0])).toBe(0);
    expect(maxAbsDiff(axisAngleToMatrix([0, 0, 0]), I3)).toBe(0);
  });
});

describe('rotations: round trips over random rotations (angles near 0 and pi included)', () => {
  const rand = rng(7);
  const angles = [0, 1e-9, 1e-7, 1e-4, 0.3, 1, 2, 3, Math.PI - 1e-4, Math.PI - 1e-7, ...Array.from({ length: 200 }, () => rand() * Math.PI)];
  it('axis-angle -> matrix -> quat -> matrix, axis-angle, 6D all agree', () => {
    for (const ang of angles) {
      const aa = randomAxisAngle(rand, ang);
      const m = axisAngleToMatrix(aa);
      expect(maxAbsDiff(mul(transpose(m), m), I3)).toBeLessThan(1e-14);
      expect(det(m)).toBeCloseTo(1, 14);
      const q = matrixToQuat(m);
      expect(q[0]).toBeGreaterThanOrEqual(0);
      expect(maxAbsDiff(quatToMatrix(q), m)).toBeLessThan(1e-14);
      // quaternion from axis-angle equals the one from the matrix, up to sign at pi
      const q2 = axisAngleToQuat(aa),
        s = Math.sign(q2[0] * q[0] + q2[1] * q[1] + q2[2] * q[2] + q2[3] * q[3]);
      expect(
        maxAbsDiff(
          q2.map((x) => x * s),
          q,
        ),
      ).toBeLessThan(1e-12);
      const back = axisAngleToMatrix(matrixToAxisAngle(m));
      expect(maxAbsDiff(back, m)).toBeLessThan(1e-12);
      expect(maxAbsDiff(axisAngleToMatrix(quatToAxisAngle(q)), m)).toBeLessThan(1e-12);
      if (ang < Math.PI - 1e-3) expect(maxAbsDiff(matrixToAxisAngle(m), aa)).toBeLessThan(1e-10);
      expect(maxAbsDiff(sixDToMatrix(matrixToSixD(m)), m)).toBeLessThan(1e-14);
    }
  });
  it('works inside packed arrays via offsets, float32 included', () => {
    const packed = new Float32Array(2 * 9 + 5);
    const m = randomRotation(rand);
    axisAngleToMatrix(matrixToAxisAngle(m), packed, 0, 9 + 5);
    expect(maxAbsDiff(packed.subarray(14), m)).toBeLessThan(1e-6);
    expect(Array.from(packed.subarray(0, 14)).every((x) => x === 0)).toBe(true);
  });
  it('6D Gram-Schmidt fixes a scaled, skewed pair of columns and rejects parallel ones', () => {
    const m = randomRotation(rand);
    const d = matrixToSixD(m);
    const noisy = [2 * d[0], 2 * d[1], 2 * d[2], d[3] + 0.3 * d[0], d[4] + 0.3 * d[1], d[5] + 0.3 * d[2]];
    expect(maxAbsDiff(sixDToMatrix(noisy), m)).toBeLessThan(1e-14);
    expect(() => sixDToMatrix([1, 0, 0, 2, 0, 0])).toThrow(/parallel/);
  });
});

describe('geodesicAngle', () => {
  const rand = rng(11);
  it('is the rotation angle of A^T B, accurate for tiny angles and near pi', () => {
    for (const ang of [0, 1e-8, 1e-5, 0.5, 2, Math.PI - 1e-6]) {
      const a = randomRotation(rand);
      const b = mul(a, axisAngleToMatrix(randomAxisAngle(rand, ang)));
      expect(Math.abs(geodesicAngle(a, b) - ang)).toBeLessThan(1e-12 + 1e-9 * ang);
      expect(Math.abs(geodesicAngle(b, a) - ang)).toBeLessThan(1e-12 + 1e-9 * ang);
    }
  });
});

describe('orthonormalize: nearest rotation', () => {
  const rand = rng(3);
  const sym = (s: number[]) => {
    // random symmetric positive definite Q diag(s) Q^T
    const q = randomRotation(rand);
    const d = [s[0], 0, 0, 0, s[1], 0, 0, 0, s[2]];
    return mul(mul(q, d), transpose(q));
  };
  it('returns R for R times a symmetric positive definite matrix (the polar factor)', () => {
    for (let i = 0; i < 100; i++) {
      const r = randomRotation(rand);
      const a = mul(r, sym([0.5 + rand(), 0.5 + rand(), 0.5 + rand()]));
      expect(maxAbsDiff(orthonormalize(a), r)).toBeLessThan(1e-12);
    }
  });
  it('handles det < 0: R Q diag(s1, s2, -s3) Q^T with s3 smallest goes to R, not a reflection', () => {
    for (let i = 0; i < 100; i++) {
      const r = randomRotation(rand);
      const q = randomRotation(rand);
      const a = mul(r, mul(mul(q, [2, 0, 0, 0, 1.5, 0, 0, 0, -0.2 * rand()]), transpose(q)));
      const out = orthonormalize(a);
      expect(det(out)).toBeCloseTo(1, 12);
      expect(maxAbsDiff(out, r)).toBeLessThan(1e-10);
    }
  });
  it('small noise: result is orthonormal and no farther than nearby rotations', () => {
    for (let i = 0; i < 100; i++) {
      const a = Array.from(randomRotation(rand), (x) => x + 0.05 * (rand() - 0.5));
      const out = orthonormalize(a);
      expect(maxAbsDiff(mul(transpose(out), out), I3)).toBeLessThan(1e-13);
      expect(det(out)).toBeCloseTo(1, 13);
      for (let k = 0; k < 20; k++) {
        const near = mul(out, axisAngleToMatrix(randomAxisAngle(rand, 0.01)));
        expect(frobDist(a, out)).toBeLessThanOrEqual(frobDist(a, near) + 1e-15);
      }
    }
  });
  it('degenerate input: zero and rank-1 matrices still give a rotation; NaN throws', () => {
    for (const a of [
      [0, 0, 0, 0, 0, 0, 0, 0, 0],
      [1, 2, 3, 2, 4, 6, 0, 0, 0],
      [1, 0, 0, 0, 1, 0, 0, 0, 0],
    ]) {
      const out = orthonormalize(a);
      expect(maxAbsDiff(mul(transpose(out), out), I3)).toBeLessThan(1e-12);
      expect(det(out)).toBeCloseTo(1, 12);
    }
    expect(() => orthonormalize([1, 0, 0, 0, NaN, 0, 0, 0, 1])).toThrow(/non-finite/);
  });
});
