// Motion clip -> BVH text. SMPL joint names and hierarchy from spec/skeleton.json; rest offsets as OFFSETs;
// root: 6 channels (position, then rotation), every other joint: 3 rotation channels; End Sites on the 5 leaves.
// Units: centimetres (what Blender, Unity, MotionBuilder expect from most BVH files); y up, +z forward, 60 fps.
// Euler order: "Zrotation Xrotation Yrotation" on every joint (R = Rz Rx Ry, as in the Bandai-Namco mocap BVHs),
// degrees. The root OFFSET is 0 and its position channels carry the absolute pelvis position (trans + offset_0),
// so readers that add the root OFFSET and readers that ignore it agree.

import { DIM, type MotionClip, ROT_DIMS, validateClip } from '../motion/motion.ts';
import { orthonormalize } from '../motion/rotations.ts';
import { CHILDREN, JOINT_NAMES, NUM_JOINTS, OFFSETS } from '../motion/skeleton.ts';

export interface BvhOptions {
  /** 'cm' (default) or 'm' */
  units?: 'cm' | 'm';
  /** names the clip in error messages */
  source?: string;
}

export const EULER_CHANNELS = 'Zrotation Xrotation Yrotation';
const DEG = 180 / Math.PI;
const GIMBAL = 1e-7; // cos(x angle) below this: z and y axes coincide
// End Site offsets in metres: past the head top, the finger tips and the toes (SMPL has no joint there).
const END_SITES: Record<string, [number, number, number]> = {
  head: [0, 0.1, 0],
  left_hand: [0.08, 0, 0],
  right_hand: [-0.08, 0, 0],
  left_foot: [0, 0, 0.06],
  right_foot: [0, 0, 0.06],
};

/** A clip -> BVH text. Throws (naming the source, frame and joint) on non-finite values or non-rotation matrices. */
export function toBvh(clip: MotionClip, options: BvhOptions = {}): string {
  const source = options.source ?? 'bvh';
  validateClip(clip, source);
  if (clip.frames < 1) throw new Error(`${source}: a BVH needs at least one frame`);
  const scale = unitScale(options.units ?? 'cm', source);
  const lines: string[] = ['HIERARCHY'];
  writeJoint(0, 0, scale, lines);
  lines.push('MOTION', `Frames: ${clip.frames}`, `Frame Time: ${(1 / clip.fps).toFixed(7)}`);
  const order = depthFirstOrder();
  const euler = new Float64Array(NUM_JOINTS * 3); // previous frame's angles, for continuity
  const values = new Array<string>(6 + (NUM_JOINTS - 1) * 3);
  for (let f = 0; f < clip.frames; f++) {
    lines.push(frameLine(clip, f, order, scale, euler, f === 0, values, source));
  }
  lines.push('');
  return lines.join('\n');
}

// units name -> metres-to-units factor
function unitScale(units: string, source: string): number {
  if (units === 'cm') return 100;
  if (units === 'm') return 1;
  throw new Error(`${source}: units must be 'cm' or 'm', got '${units}'`);
}

// joint j at nesting depth -> its HIERARCHY block (children, End Site) appended to lines
function writeJoint(j: number, depth: number, scale: number, lines: string[]): void {
  const pad = '\t'.repeat(depth),
    name = JOINT_NAMES[j];
  const off = j === 0 ? [0, 0, 0] : [OFFSETS[j * 3], OFFSETS[j * 3 + 1], OFFSETS[j * 3 + 2]];
  lines.push(`${pad}${j === 0 ? 'ROOT' : 'JOINT'} ${name}`, `${pad}{`, `${pad}\tOFFSET ${vec(off, scale)}`);
  lines.push(`${pad}\tCHANNELS ${j === 0 ? `6 Xposition Yposition Zposition ${EULER_CHANNELS}` : `3 ${EULER_CHANNELS}`}`);
  for (const c of CHILDREN[j]) writeJoint(c, depth + 1, scale, lines);
  if (CHILDREN[j].length === 0) {
    const end = END_SITES[name];
    if (!end) throw new Error(`bvh: leaf joint ${name} has no End Site offset`);
    lines.push(`${pad}\tEnd Site`, `${pad}\t{`, `${pad}\t\tOFFSET ${vec(end, scale)}`, `${pad}\t}`);
  }
  lines.push(`${pad}}`);
}

// nothing -> joint indices in the depth-first order of the HIERARCHY (the order of the channel values)
function depthFirstOrder(): number[] {
  const out: number[] = [];
  const visit = (j: number) => {
    out.push(j);
    CHILDREN[j].forEach(visit);
  };
  visit(0);
  return out;
}

// frame f -> one MOTION line; euler holds (and receives) the previous frame's angles
function frameLine(clip: MotionClip, f: number, order: number[], scale: number, euler: Float64Array, first: boolean, values: string[], source: string): string {
  const o = f * DIM,
    d = clip.data;
  for (let a = 0; a < 3; a++) values[a] = num((d[o + ROT_DIMS + a] + OFFSETS[a]) * scale);
  let k = 3;
  for (const j of order) {
    const r = checkedRotation(d, o + j * 9, f, j, source);
    rotationToEulerZXY(r, euler, j * 3, first ? null : euler);
    values[k++] = num(euler[j * 3] * DEG);
    values[k++] = num(euler[j * 3 + 1] * DEG);
    values[k++] = num(euler[j * 3 + 2] * DEG);
  }
  return values.join(' ');
}

// rotation entries at offset -> them, or the nearest rotation when they are not orthonormal to 1e-6; throws if far from one
function checkedRotation(d: Float32Array, offset: number, f: number, j: number, source: string): Float64Array {
  const r = scratchR;
  for (let i = 0; i < 9; i++) r[i] = d[offset + i];
  if (orthonormalityError(r) < 1e-6) return r;
  orthonormalize(d, r, offset, 0);
  let err = 0;
  for (let i = 0; i < 9; i++) err = Math.max(err, Math.abs(r[i] - d[offset + i]));
  if (err > 1e-2) {
    throw new Error(`${source}: frame ${f}, joint ${JOINT_NAMES[j]}: not a rotation matrix (differs from the nearest rotation by ${err.toPrecision(3)})`);
  }
  return r;
}

// 3x3 r -> max |R R^T - I| entry, or Infinity when det <= 0
function orthonormalityError(r: Float64Array): number {
  let e = 0;
  for (let i = 0; i < 3; i++)
    for (let k = i; k < 3; k++) {
      const dot = r[i * 3] * r[k * 3] + r[i * 3 + 1] * r[k * 3 + 1] + r[i * 3 + 2] * r[k * 3 + 2];
      e = Math.max(e, Math.abs(dot - (i === k ? 1 : 0)));
    }
  const det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) + r[2] * (r[3] * r[7] - r[4] * r[6]);
  return det > 0 ? e : Infinity;
}
const scratchR = new Float64Array(9);

/** Rotation (row-major 3x3) -> ZXY Euler angles (radians) with R = Rz(z) Rx(x) Ry(y), written as (z, x, y).
 * Gimbal-safe (at x = +-90 degrees y keeps the previous value and z takes the rest). With `prev` (z, x, y at the
 * same offset), picks the equivalent solution and the 2 pi turns nearest to it, so curves stay continuous. */
export function rotationToEulerZXY(m: ArrayLike<number>, out: Float64Array, outOffset = 0, prev: Float64Array | null = null): Float64Array {
  const pz = prev ? prev[outOffset] : 0,
    px = prev ? prev[outOffset + 1] : 0,
    py = prev ? prev[outOffset + 2] : 0;
  const cx = Math.hypot(m[1], m[4]);
  const x = Math.atan2(m[7], cx);
  let z: number, y: number;
  if (cx > GIMBAL) {
    z = Math.atan2(-m[1], m[4]);
    y = Math.atan2(-m[6], m[8]);
  } else {
    // x = +-90: R depends only on z + y (x > 0) or z - y (x < 0)
    y = py;
    const s = Math.atan2(m[3], m[0]);
    z = m[7] > 0 ? s - y : s + y;
  }
  if (prev) {
    // (z, x, y) and (z + pi, pi - x, y + pi) are the same rotation: take the one nearer to prev
    const a = [near(z, pz), near(x, px), near(y, py)];
    const b = [near(z + Math.PI, pz), near(Math.PI - x, px), near(y + Math.PI, py)];
    const da = (a[0] - pz) ** 2 + (a[1] - px) ** 2 + (a[2] - py) ** 2,
      db = (b[0] - pz) ** 2 + (b[1] - px) ** 2 + (b[2] - py) ** 2;
    const best = db < da ? b : a;
    z = best[0];
    out[outOffset + 1] = best[1];
    y = best[2];
  } else {
    out[outOffset + 1] = x;
  }
  out[outOffset] = z;
  out[outOffset + 2] = y;
  return out;
}

// angle a -> a + 2 pi k nearest to ref
function near(a: number, ref: number): number {
  return a + 2 * Math.PI * Math.round((ref - a) / (2 * Math.PI));
}

// metres vector -> "x y z" in units
function vec(v: ArrayLike<number>, scale: number): string {
  return `${num(v[0] * scale)} ${num(v[1] * scale)} ${num(v[2] * scale)}`;
}

// number -> fixed 6 decimals, never exponent notation, no "-0.000000"
function num(x: number): string {
  const s = x.toFixed(6);
  return s === '-0.000000' ? '0.000000' : s;
}
