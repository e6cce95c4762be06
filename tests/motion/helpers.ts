// Test helpers: a seeded random generator and random rotations / plausible motions built with our own code.

import { createClip, DIM, type MotionClip, ROT_DIMS } from '../../src/motion/motion.ts';
/** Deterministic uniform [0, 1) generator: the one the audio fixtures use. */
import { seededRandom as rng } from '../audio/synth.ts';
import { axisAngleToMatrix } from './conversions.ts';

export { rng };

/** Random unit axis times an angle. */
export function randomAxisAngle(rand: () => number, angle: number): number[] {
  const z = 2 * rand() - 1,
    phi = 2 * Math.PI * rand(),
    r = Math.sqrt(1 - z * z);
  return [r * Math.cos(phi) * angle, r * Math.sin(phi) * angle, z * angle];
}

/** Random rotation matrix with angle uniform in [0, maxAngle]. */
export function randomRotation(rand: () => number, maxAngle = Math.PI): Float64Array {
  return axisAngleToMatrix(randomAxisAngle(rand, rand() * maxAngle));
}

/** A random but plausible clip: every joint swings smoothly (sinusoids of axis-angle, up to `amp` rad),
 * the root turns around fully and walks; some frames put joints near gimbal lock of the BVH Euler order. */
export function randomMotion(frames: number, seed: number, amp = 1.2): MotionClip {
  const rand = rng(seed);
  const clip = createClip(frames);
  const phase = Array.from({ length: 24 * 3 }, () => [rand() * 6.28, 0.5 + 2 * rand(), amp * rand()]);
  for (let f = 0; f < frames; f++) {
    const t = f / 60,
      o = f * DIM;
    for (let j = 0; j < 24; j++) {
      const aa = [0, 1, 2].map((k) => {
        const [p, w, a] = phase[j * 3 + k];
        return a * Math.sin(w * t + p);
      });
      if (j === 0) aa[1] += 2.5 * t; // root yaw keeps turning through +-90 and 180 degrees
      axisAngleToMatrix(aa, clip.data, 0, o + j * 9);
    }
    clip.data[o + ROT_DIMS] = 0.5 * Math.sin(t);
    clip.data[o + ROT_DIMS + 1] = 0.9 + 0.1 * Math.sin(3 * t);
    clip.data[o + ROT_DIMS + 2] = 0.3 * t;
  }
  return clip;
}

/** Largest absolute difference between two arrays (over the first n entries). */
export function maxAbsDiff(a: ArrayLike<number>, b: ArrayLike<number>, n = Math.min(a.length, b.length)): number {
  let m = 0;
  for (let i = 0; i < n; i++) m = Math.max(m, Math.abs(a[i] - b[i]));
  return m;
}
