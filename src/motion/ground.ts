// Grounding of spec/motion.json "ground": one frame (24 local rotations + root translation, in world space) ->
// the same frame with root translation y shifted so the lowest of the ground joints (FK of src/motion/fk.ts) is at height_m.
// Only the y of the chain pelvis -> hips -> knees -> ankles -> feet is computed: row 1 of each world rotation G_j and
// p_j.y, the same operations in the same order as forwardKinematics, so the numbers are bit-identical to fk.ts.
import spec from '../../spec/motion.json';
import { OFFSETS, PARENTS, jointIndex } from './skeleton.ts';
import { ROT_DIMS } from './motion.ts';

const TY = ROT_DIMS + 1; // root translation y within a frame (217)

export interface Ground {
  /** The joints whose lowest y is put on the floor, SMPL indices. */
  joints: readonly number[];
  /** Floor height, metres. */
  height: number;
  /** Ground joints and their ancestors, parents first (the only joints FK needs). */
  chain: Int32Array;
  /** Per chain entry: index in `chain` of the parent (-1 for the root). */
  parentSlot: Int32Array;
  /** Per chain entry: 1 if it is a ground joint. */
  isGround: Uint8Array;
}

/** ({ joints: names, height_m }) -> the grounding rule, with the FK chain it needs; throws on an unknown joint name. */
export function makeGround(rule: { joints: readonly string[]; height_m: number }): Ground {
  if (!Array.isArray(rule.joints) || rule.joints.length === 0) throw new Error('spec/motion.json ground.joints: expected a non-empty list of joint names');
  if (!Number.isFinite(rule.height_m)) throw new Error(`spec/motion.json ground.height_m: expected a finite number, got ${rule.height_m}`);
  const joints = rule.joints.map(jointIndex);
  const need = new Set<number>();
  for (let j of joints) for (; j >= 0 && !need.has(j); j = PARENTS[j]) need.add(j);
  const chain = Int32Array.from([...need].sort((a, b) => a - b)); // parents precede children (skeleton.ts checks it)
  const parentSlot = Int32Array.from(chain, (j) => (PARENTS[j] < 0 ? -1 : chain.indexOf(PARENTS[j])));
  const isGround = Uint8Array.from(chain, (j) => +joints.includes(j));
  return { joints, height: rule.height_m, chain, parentSlot, isGround };
}

/** The rule of spec/motion.json "ground". */
export const GROUND: Ground = makeGround(spec.ground);

// scratch: per chain slot, row 1 of the world rotation (3) and the world y (1); sized for the whole skeleton
const rowY = new Float64Array(24 * 3), posY = new Float64Array(24);

/** (frames buffer, offset of a frame's first float) -> lowest world y (metres) of the ground joints of that frame. */
export function lowestGroundY(data: ArrayLike<number>, o: number, g: Ground = GROUND): number {
  const { chain, parentSlot, isGround } = g;
  let low = Infinity;
  for (let s = 0; s < chain.length; s++) {
    const j = chain[s], r = o + j * 9, ps = parentSlot[s];
    let y: number;
    if (ps < 0) {
      // root: G_0 = R_0, p_0 = trans + offset_0
      rowY[s * 3] = data[r + 3]; rowY[s * 3 + 1] = data[r + 4]; rowY[s * 3 + 2] = data[r + 5];
      y = data[o + TY] + OFFSETS[j * 3 + 1];
    } else {
      // p_j = p_parent + G_parent offset_j; G_j = G_parent R_j (row 1 only)
      const a = rowY[ps * 3], b = rowY[ps * 3 + 1], c = rowY[ps * 3 + 2];
      y = posY[ps] + a * OFFSETS[j * 3] + b * OFFSETS[j * 3 + 1] + c * OFFSETS[j * 3 + 2];
      rowY[s * 3] = a * data[r] + b * data[r + 3] + c * data[r + 6];
      rowY[s * 3 + 1] = a * data[r + 1] + b * data[r + 4] + c * data[r + 7];
      rowY[s * 3 + 2] = a * data[r + 2] + b * data[r + 5] + c * data[r + 8];
    }
    posY[s] = y;
    if (isGround[s] && y < low) low = y;
  }
  return low;
}

/** (frames buffer, offset of a frame's first float) -> that frame's root y shifted in place so its lowest ground joint
 * is at the floor height; returns the shift (metres). */
export function groundFrame(data: Float32Array | Float64Array, o: number, g: Ground = GROUND): number {
  const shift = g.height - lowestGroundY(data, o, g);
  data[o + TY] += shift;
  return shift;
}
