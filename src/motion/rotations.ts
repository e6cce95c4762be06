// Nearest-rotation orthonormalisation and geodesic angle (spec/README.md "Conventions"): the two rotation operations the
// app runs (the generation loop and the BVH writer orthonormalise, the freezing meter measures angles). Matrices are
// row-major and act on column vectors. Every function reads `src` at `srcOffset` and writes `out` at `outOffset`, so it
// works inside packed clip arrays. (The axis-angle / quaternion / 6D conversions the tests build poses with are
// tests/motion/conversions.ts.)

export type Vec = ArrayLike<number>;
export type OutVec = Float32Array | Float64Array | number[];

/** Geodesic angle (radians, [0, pi]) between rotations A and B: the angle of A^T B, via atan2 (accurate near 0 and pi). */
export function geodesicAngle(a: Vec, b: Vec, aOffset = 0, bOffset = 0): number {
  const p = aOffset,
    q = bOffset;
  // M = A^T B, M_rc = A_0r B_0c + A_1r B_1c + A_2r B_2c; trace(M) = sum A_ij B_ij (written out: this runs per joint
  // per frame in the freezing meter, and a helper closure made it 6x slower)
  let tr = 0;
  for (let i = 0; i < 9; i++) tr += a[p + i] * b[q + i];
  const sx = a[p + 2] * b[q + 1] + a[p + 5] * b[q + 4] + a[p + 8] * b[q + 7] - (a[p + 1] * b[q + 2] + a[p + 4] * b[q + 5] + a[p + 7] * b[q + 8]); // M21 - M12
  const sy = a[p] * b[q + 2] + a[p + 3] * b[q + 5] + a[p + 6] * b[q + 8] - (a[p + 2] * b[q] + a[p + 5] * b[q + 3] + a[p + 8] * b[q + 6]); // M02 - M20
  const sz = a[p + 1] * b[q] + a[p + 4] * b[q + 3] + a[p + 7] * b[q + 6] - (a[p] * b[q + 1] + a[p + 3] * b[q + 4] + a[p + 6] * b[q + 7]); // M10 - M01
  return Math.atan2(0.5 * Math.sqrt(sx * sx + sy * sy + sz * sz), 0.5 * (tr - 1));
}

/** Nearest rotation (Frobenius norm, det +1) to a 3x3 matrix: Higham's scaled Newton polar iteration,
 * and, when det <= 0 (the polar factor would be a reflection) or the matrix is near singular, an SVD from a
 * Jacobi eigen-solve. Throws on non-finite input. */
export function orthonormalize<T extends OutVec = Float64Array>(m: Vec, out: T = new Float64Array(9) as T, srcOffset = 0, outOffset = 0): T {
  const a = polarA;
  for (let i = 0; i < 9; i++) {
    a[i] = m[srcOffset + i];
    if (!Number.isFinite(a[i])) throw new Error(`rotations: orthonormalize got a non-finite entry ${a[i]} at ${i}`);
  }
  const scale = frob(a);
  if (scale === 0) return writeIdentity(out, outOffset);
  const r = det3(a) > 1e-6 * scale * scale * scale && polarNewton(a, polarX) ? polarX : nearestRotationSvd(a, polarX);
  for (let i = 0; i < 9; i++) out[outOffset + i] = r[i];
  return out;
}
const polarA = new Float64Array(9),
  polarX = new Float64Array(9),
  polarInvT = new Float64Array(9);

// (a with det > 0) -> x = orthogonal polar factor of a; false when it fails to converge in 50 steps
function polarNewton(a: Float64Array, x: Float64Array): boolean {
  x.set(a);
  for (let it = 0; it < 50; it++) {
    const d = det3(x);
    cofactor(x, polarInvT); // cof(X) / det = X^-T
    for (let i = 0; i < 9; i++) polarInvT[i] /= d;
    const g = Math.sqrt(frob(polarInvT) / frob(x)); // Higham's scaling: ||X^-1||_F = ||X^-T||_F
    let change = 0;
    for (let i = 0; i < 9; i++) {
      const v = 0.5 * (g * x[i] + polarInvT[i] / g);
      change = Math.max(change, Math.abs(v - x[i]));
      x[i] = v;
    }
    if (change < 1e-14) return true;
  }
  return false;
}

// any finite a -> r = U diag(1,1,det(UV^T)) V^T from a^T a = V S^2 V^T, written as u1 v1^T + u2 v2^T + (u1 x u2)(v1 x v2)^T
function nearestRotationSvd(a: Float64Array, r: Float64Array): Float64Array {
  const s = svdS,
    v = svdV;
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) s[i * 3 + j] = a[i] * a[j] + a[3 + i] * a[3 + j] + a[6 + i] * a[6 + j];
  jacobiEigen(s, v); // columns of v: eigenvectors, eigenvalues descending
  const v1 = [v[0], v[3], v[6]],
    v2 = [v[1], v[4], v[7]];
  const u1 = mulVec(a, v1),
    u2 = mulVec(a, v2);
  const n1 = normalize(u1);
  if (!(n1 > 0)) return writeIdentity(r, 0) as Float64Array;
  const d = dot(u1, u2);
  for (let i = 0; i < 3; i++) u2[i] -= d * u1[i];
  if (!(normalize(u2) > 1e-12 * n1)) {
    // rank 1: any direction perpendicular to u1 is as near as another
    const t = Math.abs(u1[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
    const c = cross(u1, t);
    normalize(c);
    u2[0] = c[0];
    u2[1] = c[1];
    u2[2] = c[2];
  }
  const u3 = cross(u1, u2),
    v3 = cross(v1, v2);
  for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) r[i * 3 + j] = u1[i] * v1[j] + u2[i] * v2[j] + u3[i] * v3[j];
  return r;
}
const svdS = new Float64Array(9),
  svdV = new Float64Array(9);

// symmetric s (destroyed) -> v whose columns are unit eigenvectors, sorted by eigenvalue, largest first (cyclic Jacobi)
function jacobiEigen(s: Float64Array, v: Float64Array): void {
  v.fill(0);
  v[0] = v[4] = v[8] = 1;
  for (let sweep = 0; sweep < 50; sweep++) {
    const off = s[1] * s[1] + s[2] * s[2] + s[5] * s[5];
    if (off < 1e-30 * (s[0] * s[0] + s[4] * s[4] + s[8] * s[8]) || off === 0) break;
    for (const [p, q] of [
      [0, 1],
      [0, 2],
      [1, 2],
    ]) {
      const apq = s[p * 3 + q];
      if (apq === 0) continue;
      const theta = (s[q * 3 + q] - s[p * 3 + p]) / (2 * apq);
      const t = Math.sign(theta || 1) / (Math.abs(theta) + Math.sqrt(theta * theta + 1));
      const c = 1 / Math.sqrt(t * t + 1),
        sn = t * c;
      for (let k = 0; k < 3; k++) {
        // s = J^T s J, v = v J
        const skp = s[k * 3 + p],
          skq = s[k * 3 + q];
        s[k * 3 + p] = c * skp - sn * skq;
        s[k * 3 + q] = sn * skp + c * skq;
      }
      for (let k = 0; k < 3; k++) {
        const spk = s[p * 3 + k],
          sqk = s[q * 3 + k];
        s[p * 3 + k] = c * spk - sn * sqk;
        s[q * 3 + k] = sn * spk + c * sqk;
      }
      for (let k = 0; k < 3; k++) {
        const vkp = v[k * 3 + p],
          vkq = v[k * 3 + q];
        v[k * 3 + p] = c * vkp - sn * vkq;
        v[k * 3 + q] = sn * vkp + c * vkq;
      }
    }
  }
  const order = [0, 1, 2].sort((i, j) => s[j * 4] - s[i * 4]);
  const copy = Float64Array.from(v);
  for (let k = 0; k < 3; k++) for (let c = 0; c < 3; c++) v[k * 3 + c] = copy[k * 3 + order[c]];
}

// small 3-vector / 3x3 helpers
function det3(m: ArrayLike<number>): number {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) + m[2] * (m[3] * m[7] - m[4] * m[6]);
}
function cofactor(m: ArrayLike<number>, out: Float64Array): void {
  out[0] = m[4] * m[8] - m[5] * m[7];
  out[1] = m[5] * m[6] - m[3] * m[8];
  out[2] = m[3] * m[7] - m[4] * m[6];
  out[3] = m[2] * m[7] - m[1] * m[8];
  out[4] = m[0] * m[8] - m[2] * m[6];
  out[5] = m[1] * m[6] - m[0] * m[7];
  out[6] = m[1] * m[5] - m[2] * m[4];
  out[7] = m[2] * m[3] - m[0] * m[5];
  out[8] = m[0] * m[4] - m[1] * m[3];
}
function frob(m: ArrayLike<number>): number {
  let s = 0;
  for (let i = 0; i < 9; i++) s += m[i] * m[i];
  return Math.sqrt(s);
}
function mulVec(m: ArrayLike<number>, v: number[]): number[] {
  return [0, 1, 2].map((i) => m[i * 3] * v[0] + m[i * 3 + 1] * v[1] + m[i * 3 + 2] * v[2]);
}
function dot(a: number[], b: number[]): number {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
function cross(a: number[], b: number[]): number[] {
  return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
}
// a -> a / |a| in place; returns |a| (0 and a untouched when |a| is 0)
function normalize(a: number[]): number {
  const n = Math.hypot(a[0], a[1], a[2]);
  if (n > 0) {
    a[0] /= n;
    a[1] /= n;
    a[2] /= n;
  }
  return n;
}
function writeIdentity<T extends OutVec = Float64Array>(out: T, o: number): T {
  for (let i = 0; i < 9; i++) out[o + i] = i % 4 === 0 ? 1 : 0;
  return out;
}
