// Forward kinematics exactly as spec/README.md: G_0 = R_0, p_0 = trans + offset_0;
// G_j = G_parent R_j, p_j = p_parent + G_parent offset_j. Writes into caller-owned arrays (render loop, worker).

import { DIM, type MotionClip, ROT_DIMS } from './motion.ts';
import { NUM_JOINTS, OFFSETS, PARENTS } from './skeleton.ts';

type Vec = ArrayLike<number>;
type Out = Float32Array | Float64Array | number[];

/** One pose -> 24 world joint positions (metres), flat [72] at jointsOffset.
 * rot: 24 row-major 3x3 local rotations at rotOffset (216 floats); trans: root translation at transOffset.
 * globals (optional, [216]) receives the world rotations G_j. */
export function forwardKinematics<T extends Out = Float64Array>(
  rot: Vec,
  trans: Vec,
  joints: T = new Float64Array(NUM_JOINTS * 3) as T,
  rotOffset = 0,
  transOffset = 0,
  jointsOffset = 0,
  globals: Float64Array = scratchGlobals,
): T {
  const G = globals;
  for (let i = 0; i < 9; i++) G[i] = rot[rotOffset + i];
  joints[jointsOffset] = trans[transOffset] + OFFSETS[0];
  joints[jointsOffset + 1] = trans[transOffset + 1] + OFFSETS[1];
  joints[jointsOffset + 2] = trans[transOffset + 2] + OFFSETS[2];
  for (let j = 1; j < NUM_JOINTS; j++) {
    const p = PARENTS[j],
      gp = p * 9,
      gj = j * 9,
      r = rotOffset + j * 9;
    const ox = OFFSETS[j * 3],
      oy = OFFSETS[j * 3 + 1],
      oz = OFFSETS[j * 3 + 2];
    const jp = jointsOffset + p * 3,
      jj = jointsOffset + j * 3;
    joints[jj] = joints[jp] + G[gp] * ox + G[gp + 1] * oy + G[gp + 2] * oz;
    joints[jj + 1] = joints[jp + 1] + G[gp + 3] * ox + G[gp + 4] * oy + G[gp + 5] * oz;
    joints[jj + 2] = joints[jp + 2] + G[gp + 6] * ox + G[gp + 7] * oy + G[gp + 8] * oz;
    for (let a = 0; a < 3; a++)
      for (let b = 0; b < 3; b++) {
        G[gj + a * 3 + b] = G[gp + a * 3] * rot[r + b] + G[gp + a * 3 + 1] * rot[r + 3 + b] + G[gp + a * 3 + 2] * rot[r + 6 + b];
      }
  }
  return joints;
}
const scratchGlobals = new Float64Array(NUM_JOINTS * 9);

/** Frame f of a clip -> 24 joint positions, flat [72] at outOffset. */
export function fkFrame<T extends Out = Float64Array>(clip: MotionClip, frame: number, out: T = new Float64Array(NUM_JOINTS * 3) as T, outOffset = 0): T {
  if (!(Number.isInteger(frame) && frame >= 0 && frame < clip.frames)) throw new Error(`fk: frame ${frame} out of range [0, ${clip.frames})`);
  const o = frame * DIM;
  return forwardKinematics(clip.data, clip.data, out, o, o + ROT_DIMS, outOffset);
}

/** Whole clip -> joint positions, flat [frames * 72] (frame-major); pass `out` to reuse a buffer. */
export function fkClip(clip: MotionClip, out: Float32Array = new Float32Array(clip.frames * NUM_JOINTS * 3)): Float32Array {
  if (out.length < clip.frames * NUM_JOINTS * 3) throw new Error(`fk: output holds ${out.length} floats, need ${clip.frames * NUM_JOINTS * 3}`);
  const tmp = scratchJoints;
  for (let f = 0; f < clip.frames; f++) {
    forwardKinematics(clip.data, clip.data, tmp, f * DIM, f * DIM + ROT_DIMS, 0);
    out.set(tmp, f * NUM_JOINTS * 3);
  }
  return out;
}
const scratchJoints = new Float64Array(NUM_JOINTS * 3);
