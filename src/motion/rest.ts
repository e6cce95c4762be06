// The SMPL rest pose standing on the floor: the sole height of the rest skeleton and a 219-float frame of it.
import { DIM, ROT_DIMS } from './motion.ts';
import { NUM_JOINTS } from './skeleton.ts';

/** y of the SMPL rest sole when trans = 0 (the floor sits at y = 0 for motions with feet on the floor). */
export const SMPL_SOLE_Y = -1.1636852672391873; // lowest vertex of public/avatar.glb in its rest pose (its extras.soleY, written by train/research/avatar_convert.py)

/** (root x, root z) -> one 219-float frame: identity rotations, trans (x, -SMPL_SOLE_Y, z), so the soles touch y = 0. */
export function restFrame(x = 0, z = 0): Float32Array {
  const f = new Float32Array(DIM);
  for (let j = 0; j < NUM_JOINTS; j++) f.set([1, 0, 0, 0, 1, 0, 0, 0, 1], j * 9);
  f.set([x, -SMPL_SOLE_Y, z], ROT_DIMS);
  return f;
}
