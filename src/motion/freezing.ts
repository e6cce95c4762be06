// Freezing metric (spec/README.md "Freezing"): non-overlapping 60-frame windows from frame 0 (a short tail is dropped);
// delta_pose = mean over the 59 pairs of the mean over 24 joints of angle(R_{t-1}^T R_t); delta_trans = mean |trans_t - trans_{t-1}|;
// a window is frozen when both are <= their thresholds (from models/manifest.json "freezing").

import spec from '../../spec/motion.json';
import { DIM, type MotionClip, ROT_DIMS } from './motion.ts';
import { geodesicAngle } from './rotations.ts';

/** spec/motion.json "freezing_window": frames per window. */
export const WINDOW: number = spec.freezing_window;

/** The manifest's thresholds (same shape as the parsed manifest's `freezing`). */
export interface FreezingThresholds {
  poseThreshold: number;
  transThreshold: number;
}

export interface FreezingWindow {
  /** mean per-joint geodesic angle between consecutive frames, radians */
  deltaPose: number;
  /** mean root displacement between consecutive frames, metres */
  deltaTrans: number;
  frozen: boolean;
}

export interface FreezingResult {
  windows: FreezingWindow[];
  frozen: number;
  rate: number;
}

/** Two frames (219 floats each, at their offsets) -> mean over the 24 joints of the geodesic angle between them. */
export function framePoseDelta(a: ArrayLike<number>, b: ArrayLike<number>, aOffset = 0, bOffset = 0): number {
  let s = 0;
  for (let j = 0; j < 24; j++) s += geodesicAngle(a, b, aOffset + j * 9, bOffset + j * 9);
  return s / 24;
}

/** Two frames -> distance between their root translations, metres. */
export function frameTransDelta(a: ArrayLike<number>, b: ArrayLike<number>, aOffset = 0, bOffset = 0): number {
  const i = aOffset + ROT_DIMS,
    k = bOffset + ROT_DIMS;
  return Math.hypot(b[k] - a[i], b[k + 1] - a[i + 1], b[k + 2] - a[i + 2]);
}

/** Incremental meter: feed frames as they arrive, read the windows and the running frozen rate. */
export class FreezingMeter {
  readonly thresholds: FreezingThresholds;
  readonly windows: FreezingWindow[] = [];
  frozen = 0;
  private readonly prev = new Float64Array(DIM);
  private inWindow = 0; // frames of the current window seen so far
  private sumPose = 0;
  private sumTrans = 0;
  private framesSeen = 0;

  constructor(thresholds: FreezingThresholds) {
    checkThresholds(thresholds);
    this.thresholds = { poseThreshold: thresholds.poseThreshold, transThreshold: thresholds.transThreshold };
  }

  /** Fraction of completed windows that are frozen (0 before the first window completes). */
  get rate(): number {
    return this.windows.length === 0 ? 0 : this.frozen / this.windows.length;
  }

  /** Adds one frame (219 floats at offset); returns the window it completes, else null. Throws on non-finite values. */
  push(frame: ArrayLike<number>, offset = 0): FreezingWindow | null {
    checkFrame(frame, offset, this.framesSeen);
    this.framesSeen++;
    if (this.inWindow > 0) {
      // a pair inside the current window
      this.sumPose += framePoseDelta(this.prev, frame, 0, offset);
      this.sumTrans += frameTransDelta(this.prev, frame, 0, offset);
    }
    for (let i = 0; i < DIM; i++) this.prev[i] = frame[offset + i];
    if (++this.inWindow < WINDOW) return null;
    return this.closeWindow();
  }

  /** Adds frames [from, to) of a clip; returns the windows they complete. */
  pushClip(clip: MotionClip, from = 0, to = clip.frames): FreezingWindow[] {
    const done: FreezingWindow[] = [];
    for (let f = from; f < to; f++) {
      const w = this.push(clip.data, f * DIM);
      if (w) done.push(w);
    }
    return done;
  }

  /** Forgets every frame and window. */
  reset(): void {
    this.windows.length = 0;
    this.frozen = 0;
    this.inWindow = this.framesSeen = 0;
    this.sumPose = this.sumTrans = 0;
  }

  // current window sums -> a finished window, appended to this.windows
  private closeWindow(): FreezingWindow {
    const deltaPose = this.sumPose / (WINDOW - 1),
      deltaTrans = this.sumTrans / (WINDOW - 1);
    const frozen = deltaPose <= this.thresholds.poseThreshold && deltaTrans <= this.thresholds.transThreshold;
    const w = { deltaPose, deltaTrans, frozen };
    this.windows.push(w);
    if (frozen) this.frozen++;
    this.inWindow = 0;
    this.sumPose = this.sumTrans = 0;
    return w;
  }
}

/** Whole clip -> per-window deltas and flags, count and rate of frozen windows. */
export function freezing(clip: MotionClip, thresholds: FreezingThresholds): FreezingResult {
  const meter = new FreezingMeter(thresholds);
  meter.pushClip(clip);
  return { windows: meter.windows, frozen: meter.frozen, rate: meter.rate };
}

// thresholds -> throws unless both are finite and >= 0
function checkThresholds(t: FreezingThresholds): void {
  for (const k of ['poseThreshold', 'transThreshold'] as const) {
    if (!(Number.isFinite(t?.[k]) && t[k] >= 0)) throw new Error(`freezing: threshold ${k} must be a finite number >= 0, got ${t?.[k]}`);
  }
}

// frame values -> throws naming the frame and entry when one is missing or not finite
function checkFrame(frame: ArrayLike<number>, offset: number, index: number): void {
  if (frame.length < offset + DIM) throw new Error(`freezing: frame ${index} needs ${DIM} floats from offset ${offset}, array has ${frame.length}`);
  for (let i = 0; i < DIM; i++) {
    if (!Number.isFinite(frame[offset + i])) throw new Error(`freezing: frame ${index} has non-finite value ${frame[offset + i]} at entry ${i}`);
  }
}
