// Grounding of spec/motion.json "ground": one frame (24 local rotations + root translation, in world space) ->
// the same frame with root translation y shifted so the lowest of the ground joints (FK of src/motion/fk.ts) is neither
// below height_m nor above height_m + band_m (a frame in between is left as it is).
import spec from '../../spec/motion.json';
import { forwardKinematics } from './fk.ts';
import { ROT_DIMS } from './motion.ts';
import { jointIndex, NUM_JOINTS } from './skeleton.ts';

const TY = ROT_DIMS + 1; // root translation y within a frame (217)

export interface Ground {
  /** The joints whose lowest y is put on the floor, SMPL indices. */
  joints: readonly number[];
  /** Floor height, metres. */
  height: number;
  /** How far above the floor the lowest joint may be before the frame is lowered, metres. */
  band: number;
}

/** ({ joints: names, height_m, band_m }) -> the grounding rule; throws on an unknown joint name. */
export function makeGround(rule: { joints: readonly string[]; height_m: number; band_m: number }): Ground {
  if (!Array.isArray(rule.joints) || rule.joints.length === 0) throw new Error('spec/motion.json ground.joints: expected a non-empty list of joint names');
  if (!Number.isFinite(rule.height_m)) throw new Error(`spec/motion.json ground.height_m: expected a finite number, got ${rule.height_m}`);
  if (!(rule.band_m >= 0)) throw new Error(`spec/motion.json ground.band_m: expected a number >= 0, got ${rule.band_m}`);
  return { joints: rule.joints.map(jointIndex), height: rule.height_m, band: rule.band_m };
}

/** The rule of spec/motion.json "ground". */
export const GROUND: Ground = makeGround(spec.ground);

const joints = new Float64Array(NUM_JOINTS * 3);

/** (frames buffer, offset of a frame's first float) -> lowest world y (metres) of the ground joints of that frame. */
export function lowestGroundY(data: ArrayLike<number>, o: number, g: Ground = GROUND): number {
  forwardKinematics(data, data, joints, o, o + ROT_DIMS);
  let low = Infinity;
  for (const j of g.joints) low = Math.min(low, joints[j * 3 + 1]);
  return low;
}

/** (frames buffer, offset of a frame's first float) -> that frame's root y shifted in place so its lowest ground joint
 * is inside [floor height, floor height + band]; returns the shift (metres; 0 for a frame already inside). */
export function groundFrame(data: Float32Array | Float64Array, o: number, g: Ground = GROUND): number {
  const low = lowestGroundY(data, o, g) - g.height;
  const shift = low < 0 ? -low : low > g.band ? g.band - low : 0;
  data[o + TY] += shift;
  return shift;
}
