// One frame of a 219-vector motion as three.js quaternions and positions, for the renderer and the GLB export.
// The joints and world rotations come from src/motion/fk.ts (the one forward kinematics); this file only converts
// its row-major matrices to quaternions and its flat positions to vectors.
import { Matrix4, Quaternion, Vector3 } from 'three';
import { forwardKinematics } from './fk.ts';
import { DIM, ROT_DIMS } from './motion.ts';
import { NUM_JOINTS } from './skeleton.ts';

/** Per-joint local and world rotations plus world joint positions (metres) of one frame. */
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
const joints = new Float64Array(NUM_JOINTS * 3);
const globals = new Float64Array(NUM_JOINTS * 9);

// (data, float offset of a row-major 3x3) -> quaternion out
function quatFromRowMajor(data: ArrayLike<number>, o: number, out: Quaternion): Quaternion {
  m4.set(data[o], data[o + 1], data[o + 2], 0, data[o + 3], data[o + 4], data[o + 5], 0, data[o + 6], data[o + 7], data[o + 8], 0, 0, 0, 0, 1);
  return out.setFromRotationMatrix(m4).normalize();
}

/** (flat [n * 219] frames, frame index) -> that frame's pose in `out`: FK of fk.ts, as quaternions and vectors. */
export function readPose(data: ArrayLike<number>, frame: number, out: FramePose = createPose()): FramePose {
  const base = frame * DIM;
  forwardKinematics(data, data, joints, base, base + ROT_DIMS, 0, globals);
  for (let j = 0; j < NUM_JOINTS; j++) {
    quatFromRowMajor(data, base + j * 9, out.local[j]);
    quatFromRowMajor(globals, j * 9, out.world[j]);
    out.position[j].fromArray(joints, j * 3);
  }
  return out;
}
