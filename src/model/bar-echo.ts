// The bar echo of the beat-time plan (Python twin: beat.dance.bar_echo + units.echo_profile, pinned by
// spec/vectors/beat.json; spec/motion.json "echo"): a dancer keeps the rhythm of the last bar in the next.
//   const profiles = unitEchoes(lib);                                        // once per dance
//   const e = barEcho(plan, frames, frameOf(b - meter), frameOf(b), meter, profiles);   // at boundary b: (U,)
//
// 1. stepSpeeds: world frames -> the mean joint speed of each frame step (FK).
// 2. echoProfile: speeds over n beats -> the mean in each 1 / bins_per_beat beat, zero-mean, unit-norm.
// 3. unitEchoes: each unit's profile over its first min(beats, bar) beats.
// 4. barEcho: each unit's cosine with the plan's profile over the same beats of the bar before the boundary.

import spec from '../../spec/motion.json';
import { forwardKinematics } from '../motion/fk.ts';
import { DIM as D, ROT_DIMS as ROT } from '../motion/motion.ts';
import { NUM_JOINTS } from '../motion/skeleton.ts';
import type { UnitLibrary } from './units.ts';

const ECHO_BINS = spec.echo.bins_per_beat; // bins per beat of the speed profiles

/** world frames (219 each) f0 - 1 .. f1 - 1 of data -> the mean joint speed of each frame step into f0 .. f1 - 1
 * (FK world joints, m per frame; units.step_speeds) */
export function stepSpeeds(data: ArrayLike<number>, f0: number, f1: number): Float64Array {
  const out = new Float64Array(Math.max(f1 - f0, 0));
  let prev = forwardKinematics(data, data, new Float64Array(NUM_JOINTS * 3), (f0 - 1) * D, (f0 - 1) * D + ROT);
  let cur = new Float64Array(NUM_JOINTS * 3);
  for (let f = f0; f < f1; f++) {
    forwardKinematics(data, data, cur, f * D, f * D + ROT);
    let s = 0;
    for (let j = 0; j < NUM_JOINTS; j++) s += Math.hypot(cur[3 * j] - prev[3 * j], cur[3 * j + 1] - prev[3 * j + 1], cur[3 * j + 2] - prev[3 * j + 2]);
    out[f - f0] = s / NUM_JOINTS;
    [prev, cur] = [cur, prev];
  }
  return out;
}

/** speeds of the steps into a span's frames (it starts on a beat), its frames per beat, its beats n -> (n x ECHO_BINS)
 * the mean speed in each bin of 1 / ECHO_BINS beat (0 where none falls), zero-mean and unit-norm (zeros when flat):
 * the rhythm the bar echo compares (units.echo_profile) */
export function echoProfile(speed: ArrayLike<number>, perBeat: number, beats: number, bins = ECHO_BINS): Float64Array {
  const n = beats * bins;
  const sum = new Float64Array(n),
    count = new Float64Array(n);
  for (let i = 0; i < speed.length; i++) {
    const k = Math.floor((i / perBeat) * bins);
    if (k < n) {
      sum[k] += speed[i];
      count[k]++;
    }
  }
  let mean = 0;
  for (let k = 0; k < n; k++) {
    sum[k] = count[k] > 0 ? sum[k] / count[k] : 0;
    mean += sum[k] / n;
  }
  let norm = 0;
  for (let k = 0; k < n; k++) {
    sum[k] -= mean;
    norm += sum[k] * sum[k];
  }
  norm = Math.sqrt(norm);
  for (let k = 0; k < n; k++) sum[k] = norm > 1e-12 ? sum[k] / norm : 0;
  return sum;
}

/** library -> each unit's echo profile over its first min(beats, bar) beats: the steps into its frames from its first
 * beat on (units.unit_echo); `speeds` (unitSpeeds), where given, are read instead of computed again */
export function unitEchoes(lib: UnitLibrary, speeds?: Float64Array[]): Float64Array[] {
  return lib.units.map((u, i) => {
    const n = Math.min(u.beats, lib.meter[u.genre] ?? 4);
    const m = Math.floor(n * u.period + 0.5);
    return echoProfile(speeds ? speeds[i].subarray(0, m) : stepSpeeds(lib.data.subarray(u.offset * D), 1, m + 1), u.period, n);
  });
}

/** library -> each unit's speeds of the steps into its frames from its first beat to its last stored frame but one
 * (the frames the bar echo and a pack's accent rule read) */
export function unitSpeeds(lib: UnitLibrary): Float64Array[] {
  return lib.units.map((u) => stepSpeeds(lib.data, u.offset + 1, u.offset + u.frames - 1));
}

/** world frames (the first `frames` of data), the last bar's first and last beat as frames, its beats, the units'
 * echo profiles -> each unit's cosine with the same first beats of that bar (beat.dance.bar_echo); zeros where the
 * bar does not lie inside the frames */
export function barEcho(data: ArrayLike<number>, frames: number, start: number, end: number, meter: number, profiles: Float64Array[]): Float64Array {
  const f0 = Math.floor(start + 0.5),
    f1 = Math.floor(end + 0.5);
  const out = new Float64Array(profiles.length);
  if (f0 < 1 || f1 > frames || f1 - f0 < meter) return out;
  const per = (end - start) / meter;
  const sp = stepSpeeds(data, f0, f1);
  const last = new Map<number, Float64Array>();
  profiles.forEach((prof, i) => {
    const n = prof.length / ECHO_BINS;
    if (!last.has(n)) last.set(n, echoProfile(sp.subarray(0, Math.floor(n * per + 0.5)), per, n));
    const l = last.get(n)!;
    let c = 0;
    for (let k = 0; k < prof.length; k++) c += l[k] * prof[k];
    out[i] = c;
  });
  return out;
}
