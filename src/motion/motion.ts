// A motion clip in the canonical layout of spec/motion.json: per frame 24 row-major 3x3 local rotations, then trans.
import spec from '../../spec/motion.json';
import { NUM_JOINTS } from './skeleton.ts';

/** Frames per second of every clip (60). */
export const FPS: number = spec.fps;
/** Floats per frame (219). */
export const DIM: number = spec.dim;
/** Rotation floats per frame (216 = 24 * 9); translation follows at this index. */
export const ROT_DIMS: number = spec.rotation_dims;

export interface MotionClip {
  frames: number;
  fps: number; // always FPS
  /** frames * 219 floats */
  data: Float32Array;
}

/** A clip of `frames` identity-rotation frames at trans 0. */
export function createClip(frames: number): MotionClip {
  if (!Number.isInteger(frames) || frames < 0) throw new Error(`motion: frame count must be a non-negative integer, got ${frames}`);
  const data = new Float32Array(frames * DIM);
  for (let f = 0; f < frames; f++)
    for (let j = 0; j < NUM_JOINTS; j++) {
      const o = f * DIM + j * 9;
      data[o] = 1;
      data[o + 4] = 1;
      data[o + 8] = 1;
    }
  return { frames, fps: FPS, data };
}

/** Wraps a flat [frames * 219] array as a clip; throws naming `source` if the length or values are bad. */
export function clipFromData(data: Float32Array, source = 'motion'): MotionClip {
  if (data.length % DIM !== 0) throw new Error(`${source}: length ${data.length} is not a multiple of ${DIM} floats per frame`);
  const clip: MotionClip = { frames: data.length / DIM, fps: FPS, data };
  validateClip(clip, source);
  return clip;
}

/** Throws a clear error (naming `source`, frame and channel) if the clip is malformed or holds NaN/Infinity. */
export function validateClip(clip: MotionClip, source = 'motion'): void {
  if (clip.fps !== FPS) throw new Error(`${source}: fps must be ${FPS}, got ${clip.fps}`);
  if (!Number.isInteger(clip.frames) || clip.frames < 0) throw new Error(`${source}: bad frame count ${clip.frames}`);
  if (clip.data.length !== clip.frames * DIM) {
    throw new Error(`${source}: data has ${clip.data.length} floats, expected ${clip.frames} frames * ${DIM} = ${clip.frames * DIM}`);
  }
  const d = clip.data;
  for (let i = 0; i < d.length; i++) {
    if (!Number.isFinite(d[i])) {
      const f = Math.floor(i / DIM),
        k = i % DIM;
      const what = k < ROT_DIMS ? `joint ${Math.floor(k / 9)} rotation entry ${k % 9}` : `translation ${'xyz'[k - ROT_DIMS]}`;
      throw new Error(`${source}: non-finite value ${d[i]} at frame ${f}, ${what}`);
    }
  }
}

/** Index of frame f's first float in clip.data. */
export function frameOffset(frame: number): number {
  return frame * DIM;
}

/** Copies joint j's local rotation (row-major 3x3) at frame f into out. */
export function rotationAt<T extends Float32Array | Float64Array | number[] = Float64Array>(
  clip: MotionClip,
  frame: number,
  joint: number,
  out: T = new Float64Array(9) as T,
): T {
  checkIndex(clip, frame);
  if (!(Number.isInteger(joint) && joint >= 0 && joint < 24)) throw new Error(`motion: joint ${joint} out of range [0, 24)`);
  const o = frame * DIM + joint * 9;
  for (let i = 0; i < 9; i++) out[i] = clip.data[o + i];
  return out;
}

/** Copies the root translation (metres) at frame f into out. */
export function translationAt<T extends Float32Array | Float64Array | number[] = Float64Array>(
  clip: MotionClip,
  frame: number,
  out: T = new Float64Array(3) as T,
): T {
  checkIndex(clip, frame);
  const o = frame * DIM + ROT_DIMS;
  out[0] = clip.data[o];
  out[1] = clip.data[o + 1];
  out[2] = clip.data[o + 2];
  return out;
}

// (clip, frame) -> throws when frame is outside [0, frames)
function checkIndex(clip: MotionClip, frame: number): void {
  if (!(Number.isInteger(frame) && frame >= 0 && frame < clip.frames)) {
    throw new Error(`motion: frame ${frame} out of range [0, ${clip.frames})`);
  }
}
