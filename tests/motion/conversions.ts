// Rotation conversions (spec/README.md "Conventions"): axis-angle <-> 3x3 matrix <-> quaternion <-> 6D, for the tests
// (poses built from axis-angle) and pinned against Python's nonstop.rotations by spec/vectors/fk.json. Matrices are
// row-major, act on column vectors. Quaternions are (w, x, y, z). 6D = first two matrix columns [R00,R10,R20, R01,R11,R21].
// Every function reads `src` at `srcOffset` and writes `out` at `outOffset`, so it works inside packed clip arrays.

import type { OutVec, Vec } from '../../src/motion/rotations.ts';

const SMALL = 1e-6; // below this angle (radians) the Taylor series are exact to double precision

/** Axis-angle (rotation vector, radians) -> row-major 3x3 (Rodrigues). */
export function axisAngleToMatrix<T extends OutVec = Float64Array>(aa: Vec, out: T = new Float64Array(9) as T, srcOffset = 0, outOffset = 0): T {
  const x = aa[srcOffset],
    y = aa[srcOffset + 1],
    z = aa[srcOffset + 2];
  const t2 = x * x + y * y + z * z,
    t = Math.sqrt(t2);
  const a = t < SMALL ? 1 - t2 / 6 : Math.sin(t) / t; // sin t / t
  const b = t < SMALL ? 0.5 - t2 / 24 : (1 - Math.cos(t)) / t2; // (1 - cos t) / t^2
  // R = I + a K + b K^2 with K = [v]x, K^2 = v v^T - t^2 I
  const o = outOffset;
  out[o] = 1 + b * (x * x - t2);
  out[o + 1] = b * x * y - a * z;
  out[o + 2] = b * x * z + a * y;
  out[o + 3] = b * x * y + a * z;
  out[o + 4] = 1 + b * (y * y - t2);
  out[o + 5] = b * y * z - a * x;
  out[o + 6] = b * x * z - a * y;
  out[o + 7] = b * y * z + a * x;
  out[o + 8] = 1 + b * (z * z - t2);
  return out;
}

/** Axis-angle -> unit quaternion (w, x, y, z), w >= 0 for angles <= pi. */
export function axisAngleToQuat<T extends OutVec = Float64Array>(aa: Vec, out: T = new Float64Array(4) as T, srcOffset = 0, outOffset = 0): T {
  const t = Math.sqrt(aa[srcOffset] ** 2 + aa[srcOffset + 1] ** 2 + aa[srcOffset + 2] ** 2);
  const s = t < SMALL ? 0.5 - (t * t) / 48 : Math.sin(t / 2) / t; // sin(t/2) / t
  out[outOffset] = Math.cos(t / 2);
  for (let i = 0; i < 3; i++) out[outOffset + 1 + i] = s * aa[srcOffset + i];
  return out;
}

const UNIT = new Float64Array(4);

/** Quaternion at `srcOffset` -> the same divided by its norm (negated too when `shortest` and w < 0), in a scratch
 * array the next call overwrites. Throws on a zero or non-finite quaternion. */
function unitQuat(q: Vec, srcOffset: number, shortest: boolean): Float64Array {
  const w = q[srcOffset],
    x = q[srcOffset + 1],
    y = q[srcOffset + 2],
    z = q[srcOffset + 3];
  const n = Math.hypot(w, x, y, z);
  if (!(n > 0) || !Number.isFinite(n)) throw new Error(`rotations: cannot convert quaternion (${w}, ${x}, ${y}, ${z})`);
  const k = shortest && w < 0 ? -1 / n : 1 / n;
  UNIT[0] = w * k;
  UNIT[1] = x * k;
  UNIT[2] = y * k;
  UNIT[3] = z * k;
  return UNIT;
}

/** Quaternion (w, x, y, z), normalised first -> axis-angle with angle in [0, pi]. */
export function quatToAxisAngle<T extends OutVec = Float64Array>(q: Vec, out: T = new Float64Array(3) as T, srcOffset = 0, outOffset = 0): T {
  const u = unitQuat(q, srcOffset, true); // w >= 0: the same rotation by its shortest angle
  const w = u[0],
    x = u[1],
    y = u[2],
    z = u[3];
  const s = Math.hypot(x, y, z);
  const t = 2 * Math.atan2(s, w);
  const k = s < SMALL ? 2 / w : t / s; // t / sin(t/2)
  out[outOffset] = k * x;
  out[outOffset + 1] = k * y;
  out[outOffset + 2] = k * z;
  return out;
}

/** Quaternion (w, x, y, z), normalised first -> row-major 3x3. */
export function quatToMatrix<T extends OutVec = Float64Array>(q: Vec, out: T = new Float64Array(9) as T, srcOffset = 0, outOffset = 0): T {
  const u = unitQuat(q, srcOffset, false);
  const w = u[0],
    x = u[1],
    y = u[2],
    z = u[3];
  const o = outOffset;
  out[o] = 1 - 2 * (y * y + z * z);
  out[o + 1] = 2 * (x * y - w * z);
  out[o + 2] = 2 * (x * z + w * y);
  out[o + 3] = 2 * (x * y + w * z);
  out[o + 4] = 1 - 2 * (x * x + z * z);
  out[o + 5] = 2 * (y * z - w * x);
  out[o + 6] = 2 * (x * z - w * y);
  out[o + 7] = 2 * (y * z + w * x);
  out[o + 8] = 1 - 2 * (x * x + y * y);
  return out;
}

/** Rotation matrix -> unit quaternion with w >= 0 (Shepperd's method: stable for every angle, pi included). */
export function matrixToQuat<T extends OutVec = Float64Array>(m: Vec, out: T = new Float64Array(4) as T, srcOffset = 0, outOffset = 0): T {
  const o = srcOffset;
  const m00 = m[o],
    m01 = m[o + 1],
    m02 = m[o + 2],
    m10 = m[o + 3],
    m11 = m[o + 4],
    m12 = m[o + 5];
  const m20 = m[o + 6],
    m21 = m[o + 7],
    m22 = m[o + 8];
  const tr = m00 + m11 + m22;
  let w: number, x: number, y: number, z: number;
  if (tr >= m00 && tr >= m11 && tr >= m22) {
    const s = 2 * Math.sqrt(Math.max(1 + tr, 0));
    w = s / 4;
    x = (m21 - m12) / s;
    y = (m02 - m20) / s;
    z = (m10 - m01) / s;
  } else if (m00 >= m11 && m00 >= m22) {
    const s = 2 * Math.sqrt(Math.max(1 + m00 - m11 - m22, 0));
    w = (m21 - m12) / s;
    x = s / 4;
    y = (m01 + m10) / s;
    z = (m02 + m20) / s;
  } else if (m11 >= m22) {
    const s = 2 * Math.sqrt(Math.max(1 + m11 - m00 - m22, 0));
    w = (m02 - m20) / s;
    x = (m01 + m10) / s;
    y = s / 4;
    z = (m12 + m21) / s;
  } else {
    const s = 2 * Math.sqrt(Math.max(1 + m22 - m00 - m11, 0));
    w = (m10 - m01) / s;
    x = (m02 + m20) / s;
    y = (m12 + m21) / s;
    z = s / 4;
  }
  const n = Math.hypot(w, x, y, z) * (w < 0 ? -1 : 1);
  if (!(Math.abs(n) > 0) || !Number.isFinite(n)) throw new Error('rotations: matrixToQuat got a non-finite or zero matrix');
  out[outOffset] = w / n;
  out[outOffset + 1] = x / n;
  out[outOffset + 2] = y / n;
  out[outOffset + 3] = z / n;
  return out;
}

/** Rotation matrix -> axis-angle, angle in [0, pi] (via the quaternion, so it is stable near 0 and pi). */
export function matrixToAxisAngle<T extends OutVec = Float64Array>(m: Vec, out: T = new Float64Array(3) as T, srcOffset = 0, outOffset = 0): T {
  const q = matrixToQuat(m, scratchQ, srcOffset, 0);
  return quatToAxisAngle(q, out, 0, outOffset);
}
const scratchQ = new Float64Array(4);

/** Matrix -> 6D: the first two columns [R00,R10,R20, R01,R11,R21]. */
export function matrixToSixD<T extends OutVec = Float64Array>(m: Vec, out: T = new Float64Array(6) as T, srcOffset = 0, outOffset = 0): T {
  const o = srcOffset;
  out[outOffset] = m[o];
  out[outOffset + 1] = m[o + 3];
  out[outOffset + 2] = m[o + 6];
  out[outOffset + 3] = m[o + 1];
  out[outOffset + 4] = m[o + 4];
  out[outOffset + 5] = m[o + 7];
  return out;
}

/** 6D -> matrix by Gram-Schmidt: c0 = a/|a|, c1 = normalise(b - (c0.b) c0), c2 = c0 x c1. Throws on degenerate input. */
export function sixDToMatrix<T extends OutVec = Float64Array>(d: Vec, out: T = new Float64Array(9) as T, srcOffset = 0, outOffset = 0): T {
  const i = srcOffset;
  let ax = d[i],
    ay = d[i + 1],
    az = d[i + 2];
  let bx = d[i + 3],
    by = d[i + 4],
    bz = d[i + 5];
  const na = Math.hypot(ax, ay, az);
  if (!(na > 1e-12) || !Number.isFinite(na)) throw new Error(`rotations: 6D first column has length ${na}`);
  ax /= na;
  ay /= na;
  az /= na;
  const dot = ax * bx + ay * by + az * bz;
  bx -= dot * ax;
  by -= dot * ay;
  bz -= dot * az;
  const nb = Math.hypot(bx, by, bz);
  if (!(nb > 1e-12) || !Number.isFinite(nb)) throw new Error('rotations: 6D columns are parallel or not finite');
  bx /= nb;
  by /= nb;
  bz /= nb;
  const cx = ay * bz - az * by,
    cy = az * bx - ax * bz,
    cz = ax * by - ay * bx;
  const o = outOffset;
  out[o] = ax;
  out[o + 1] = bx;
  out[o + 2] = cx;
  out[o + 3] = ay;
  out[o + 4] = by;
  out[o + 5] = cy;
  out[o + 6] = az;
  out[o + 7] = bz;
  out[o + 8] = cz;
  return out;
}
