// Jitter (spec/motion.json "jitter"): src/motion/jitter.ts against the Python-written spec/vectors/jitter.json
// (quality.jitter over a whole clip and over a sliding window, to 1e-6), plus the rule's known answers.
import { existsSync, readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import motionSpec from '../../spec/motion.json';
import { forwardKinematics } from '../../src/motion/fk.ts';
import { JITTER, JitterMeter, jitter } from '../../src/motion/jitter.ts';
import { createClip, DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { axisAngleToMatrix } from './conversions.ts';
import { randomMotion } from './helpers.ts';

const path = fileURLToPath(new URL('../../spec/vectors/jitter.json', import.meta.url));
const TOL = 1e-6;

interface Vector {
  step: number;
  min_chord_m: number;
  window_frames: number;
  axis_angle: number[][][];
  trans: number[][];
  clip: { jitter: number | null; pairs: number };
  windows: { frames: number; jitter: number | null; pairs: number }[];
}

// (frames, frame -> [axis-angle per joint, trans]) -> flat float64 219-float frames
function frames(n: number, at: (f: number) => [number[][], number[]]): Float64Array {
  const d = new Float64Array(n * DIM);
  for (let f = 0; f < n; f++) {
    const [aa, trans] = at(f);
    aa.forEach((r, j) => axisAngleToMatrix(r, d, 0, f * DIM + j * 9));
    d.set(trans, f * DIM + ROT_DIMS);
  }
  return d;
}

describe('spec/vectors/jitter.json', () => {
  it('uses the spec rule, and jitter.ts matches quality.jitter on the whole clip and after every frame of a sliding window', () => {
    expect(existsSync(path), `${path} is missing: run cd train && ../.venv/bin/python -m nonstop.ship.jitter_vector`).toBe(true);
    const v: Vector = JSON.parse(readFileSync(path, 'utf8'));
    expect([v.step, v.min_chord_m]).toEqual([motionSpec.jitter.step, motionSpec.jitter.min_chord_m]);
    const T = v.trans.length;
    const data = frames(T, (f) => [v.axis_angle[f], v.trans[f]]);
    const whole = jitter({ frames: T, data });
    expect(v.clip.jitter).not.toBeNull();
    expect(Math.abs(whole! - v.clip.jitter!)).toBeLessThan(TOL);
    const meter = new JitterMeter({ window: v.window_frames });
    let worst = 0,
      nulls = 0;
    for (let f = 0; f < T; f++) {
      meter.push(data, f * DIM);
      const want = v.windows[f];
      expect(want.frames).toBe(f + 1);
      expect(meter.pairs, `pairs after ${f + 1} frames`).toBe(want.pairs);
      if (want.jitter === null) {
        expect(meter.value, `after ${f + 1} frames`).toBeNull();
        nulls++;
        continue;
      }
      const d = Math.abs(meter.value! - want.jitter);
      worst = Math.max(worst, d);
      expect(d, `after ${f + 1} frames`).toBeLessThan(TOL);
    }
    expect(nulls).toBe(v.step); // the first `step` frames hold no pair
    console.log(`jitter.json: ${T} frames, clip jitter ${whole!.toFixed(4)}, worst window difference ${worst.toExponential(2)}`);
  });
});

describe('jitter', () => {
  it('reads its rule from spec/motion.json: the live window is window_s at 60 fps, the band is [1, 1.3 x truth]', () => {
    expect(JITTER.step).toBe(10);
    expect(JITTER.minChord).toBe(0.001);
    expect(JITTER.window).toBe(motionSpec.jitter.window_s * 60);
    expect(JITTER.truthBand[0]).toBe(1);
    expect(JITTER.truthBand[1]).toBeCloseTo(1.3 * JITTER.truth, 2);
  });

  it('is 1 for a body gliding on a straight line at constant speed, large for a trembling one, null when nothing moves', () => {
    const rest = Array.from({ length: 24 }, () => [0, 0, 0]);
    expect(jitter({ frames: 60, data: frames(60, (f) => [rest, [0.01 * f, 1, 0.004 * f]]) })).toBeCloseTo(1, 12);
    // a 2 cm walk per second with a 1 cm sideways tremble every other frame: the one-frame path dwarfs the chord
    const shaky = jitter({ frames: 60, data: frames(60, (f) => [rest, [0.01 * (f % 2), 1, (0.02 * f) / 60]]) });
    expect(shaky).toBeGreaterThan(5);
    expect(jitter(createClip(60))).toBeNull(); // standing still: every chord is skipped
    expect(jitter(randomMotion(10, 3))).toBeNull(); // under step + 1 frames: no pair
  });

  it('the meter forgets frames older than its window, takes joints as well as frames, and resets', () => {
    const clip = randomMotion(120, 9, 0.5);
    const last = { frames: 40, data: clip.data.subarray(80 * DIM) };
    const meter = new JitterMeter({ window: 40 }),
      byJoints = new JitterMeter({ window: 40 });
    const joints = new Float64Array(72);
    for (let f = 0; f < 120; f++) {
      meter.push(clip.data, f * DIM);
      byJoints.pushJoints(forwardKinematics(clip.data, clip.data, joints, f * DIM, f * DIM + ROT_DIMS));
    }
    expect(meter.value).toBeCloseTo(jitter(last)!, 12);
    expect(byJoints.value).toBe(meter.value);
    expect(meter.frames).toBe(120);
    meter.reset();
    expect([meter.value, meter.pairs, meter.frames]).toEqual([null, 0, 0]);
    expect(() => new JitterMeter({ window: 10 })).toThrow(/window must be an integer > step/);
  });
});
