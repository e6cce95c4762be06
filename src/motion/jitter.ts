// Jitter (spec/motion.json "jitter", the same as train/nonstop/eval/quality.py jitter_ratios / jitter): on FK world joint
// positions (src/motion/fk.ts), for every joint and frame t with t + step in the span, the ratio
// |p(t+1) - p(t)| / (|p(t+step) - p(t)| / step); pairs whose chord |p(t+step) - p(t)| is under min_chord_m are
// skipped; the figure is the mean over every kept (joint, t) pair. 1 for smooth straight motion, >> 1 for vibration.
// JitterMeter is fed frame by frame and gives the figure over its last `window` frames; jitter() is a whole clip.
import spec from '../../spec/motion.json';
import { forwardKinematics } from './fk.ts';
import { DIM, FPS, type MotionClip, ROT_DIMS } from './motion.ts';
import { NUM_JOINTS } from './skeleton.ts';

/** The rule and the figures of spec/motion.json "jitter". */
export const JITTER = Object.freeze({
  step: spec.jitter.step,
  minChord: spec.jitter.min_chord_m,
  /** the live meter's window, frames */
  window: Math.round(spec.jitter.window_s * FPS),
  /** ground-truth jitter, and the band a dance should stay in: [smooth, 1.3 x truth] */
  truth: spec.jitter.truth,
  truthBand: spec.jitter.truth_band as [number, number],
});

export interface JitterOptions {
  /** frames from t to the chord's end (default spec step, 10) */
  step?: number;
  /** chords shorter than this (metres) are skipped (default spec min_chord_m, 1e-3) */
  minChord?: number;
  /** the figure covers the last `window` frames fed (default spec window_s * 60; Infinity: every frame fed) */
  window?: number;
}

const P = NUM_JOINTS * 3;

/** Sliding-window jitter: push frames in order, read `value` (the mean ratio over the window, null when none is kept). */
export class JitterMeter {
  readonly step: number;
  readonly minChord: number;
  readonly window: number;
  private readonly past: Float64Array; // the last step + 1 frames' joints, ring of (step + 1) * 72
  private readonly sums: Float64Array; // per chord start t in the window: sum and count of its kept ratios (ring)
  private readonly counts: Float64Array;
  private total = 0; // window = Infinity: running sum and count
  private totalCount = 0;
  private fed = 0;

  constructor(options: JitterOptions = {}) {
    const { step = JITTER.step, minChord = JITTER.minChord, window = JITTER.window } = options;
    if (!(Number.isInteger(step) && step >= 1)) throw new Error(`jitter: step must be an integer >= 1, got ${step}`);
    if (!(minChord >= 0)) throw new Error(`jitter: minChord must be >= 0, got ${minChord}`);
    if (!(window === Infinity || (Number.isInteger(window) && window > step)))
      throw new Error(`jitter: window must be an integer > step (${step}) or Infinity, got ${window}`);
    this.step = step;
    this.minChord = minChord;
    this.window = window;
    this.past = new Float64Array((step + 1) * P);
    const slots = window === Infinity ? 0 : window - step; // chord starts t whose [t, t + step] lies in the window
    this.sums = new Float64Array(slots);
    this.counts = new Float64Array(slots);
  }

  /** Frames fed so far. */
  get frames(): number {
    return this.fed;
  }

  /** Mean ratio over the window's kept pairs; null while none is kept (under step + 1 frames, or nothing moves). */
  get value(): number | null {
    if (this.window === Infinity) return this.totalCount ? this.total / this.totalCount : null;
    let s = 0,
      n = 0;
    for (let i = 0; i < this.sums.length; i++) {
      s += this.sums[i];
      n += this.counts[i];
    }
    return n ? s / n : null;
  }

  /** Kept pairs in the window. */
  get pairs(): number {
    if (this.window === Infinity) return this.totalCount;
    let n = 0;
    for (let i = 0; i < this.counts.length; i++) n += this.counts[i];
    return n;
  }

  /** (flat frames, offset of a 219-float frame) -> the frame's FK joints fed. */
  push(frame: ArrayLike<number>, offset = 0): void {
    const slot = this.fed % (this.step + 1);
    forwardKinematics(frame, frame, this.past, offset, offset + ROT_DIMS, slot * P);
    this.close();
  }

  /** (flat joints, offset of 24 x 3 world positions) -> that frame fed. */
  pushJoints(joints: ArrayLike<number>, offset = 0): void {
    const o = (this.fed % (this.step + 1)) * P;
    for (let i = 0; i < P; i++) this.past[o + i] = joints[offset + i];
    this.close();
  }

  /** Forgets every frame. */
  reset(): void {
    this.fed = 0;
    this.total = this.totalCount = 0;
    this.sums.fill(0);
    this.counts.fill(0);
  }

  // the frame just written -> the ratios of chord start t = frame - step, into the window
  private close(): void {
    const n = this.fed++;
    if (n < this.step) return;
    const t = n - this.step,
      k = this.step + 1,
      past = this.past;
    const a = (t % k) * P,
      b = ((t + 1) % k) * P,
      c = (n % k) * P;
    let s = 0,
      m = 0;
    for (let j = 0; j < P; j += 3) {
      const chord = Math.hypot(past[c + j] - past[a + j], past[c + j + 1] - past[a + j + 1], past[c + j + 2] - past[a + j + 2]);
      if (!(chord >= this.minChord)) continue;
      const one = Math.hypot(past[b + j] - past[a + j], past[b + j + 1] - past[a + j + 1], past[b + j + 2] - past[a + j + 2]);
      s += one / (chord / this.step);
      m++;
    }
    if (this.window === Infinity) {
      this.total += s;
      this.totalCount += m;
      return;
    }
    const slot = t % this.sums.length;
    this.sums[slot] = s;
    this.counts[slot] = m;
  }
}

/** Whole clip (219-float frames, float32 or float64) -> mean jitter ratio over every kept pair (null when none is
 * kept), as quality.jitter. */
export function jitter(clip: Pick<MotionClip, 'frames'> & { data: ArrayLike<number> }, options: Omit<JitterOptions, 'window'> = {}): number | null {
  const meter = new JitterMeter({ ...options, window: Infinity });
  for (let f = 0; f < clip.frames; f++) meter.push(clip.data, f * DIM);
  return meter.value;
}
