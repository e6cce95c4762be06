// One frame of a 219-vector motion as three.js quaternions and positions (SMPL skeleton of spec/skeleton.json).
import { Matrix4, Quaternion, Vector3 } from 'three';
import { DIM, ROT_DIMS } from '../motion/motion.ts';
import { NUM_JOINTS, OFFSETS, PARENTS } from '../motion/skeleton.ts';

/** Scene y of the SMPL rest sole when trans = 0 (the floor sits at y = 0 for motions with feet on the floor). */
export const SMPL_SOLE_Y = -1.1637; // lowest vertex of public/avatar.glb in its rest pose (tools/avatar/convert.py prints it)

/** Per-joint local and world rotations plus world joint positions of one frame. */
export interface FramePose {
  local: Quaternion[];
  world: Quaternion[];
  position: Vector3[];
}

/** An empty pose to fill with readPose. */
export function createPose(): FramePose {
  const make = <T>(f: () => T) => Array.from({ length: NUM_JOINTS }, f);
  return { local: make(() => new Quaternion()), world: make(() => new Quaternion()), position: make(() => new Vector3()) };
}

const m4 = new Matrix4();
const v3 = new Vector3();

// (data, float offset of a row-major 3x3) -> quaternion out
function quatFromRowMajor(data: ArrayLike<number>, o: number, out: Quaternion): Quaternion {
  m4.set(data[o], data[o + 1], data[o + 2], 0, data[o + 3], data[o + 4], data[o + 5], 0, data[o + 6], data[o + 7], data[o + 8], 0, 0, 0, 0, 1);
  return out.setFromRotationMatrix(m4).normalize();
}

/** Forward kinematics of frame `frame` of a flat [n * 219] array into `out` (spec/README.md "Forward kinematics"). */
export function readPose(data: ArrayLike<number>, frame: number, out: FramePose = createPose()): FramePose {
  const base = frame * DIM;
  for (let j = 0; j < NUM_JOINTS; j++) {
    const q = quatFromRowMajor(data, base + j * 9, out.local[j]);
    const p = PARENTS[j];
    v3.set(OFFSETS[j * 3], OFFSETS[j * 3 + 1], OFFSETS[j * 3 + 2]);
    if (p < 0) {
      out.world[j].copy(q);
      out.position[j].set(data[base + ROT_DIMS], data[base + ROT_DIMS + 1], data[base + ROT_DIMS + 2]).add(v3);
    } else {
      out.world[j].multiplyQuaternions(out.world[p], q);
      out.position[j].copy(v3.applyQuaternion(out.world[p])).add(out.position[p]);
    }
  }
  return out;
}
