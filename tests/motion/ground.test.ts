// Grounding (spec/motion.json "ground"): the root y is shifted so the lowest ground joint, by src/motion/fk.ts, is neither
// below height_m nor above height_m + band_m; a frame in between is left as it is.
import { describe, expect, it } from 'vitest';
import motionSpec from '../../spec/motion.json';
import skeletonJson from '../../spec/skeleton.json';
import { fkFrame, forwardKinematics } from '../../src/motion/fk.ts';
import { GROUND, groundFrame, lowestGroundY, makeGround } from '../../src/motion/ground.ts';
import { createClip, DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { jointIndex } from '../../src/motion/skeleton.ts';
import { axisAngleToMatrix } from './conversions.ts';
import { randomMotion } from './helpers.ts';

const rule = motionSpec.ground;
const groundIdx = rule.joints.map(jointIndex);

// (frame data, offset) -> lowest y of the spec's ground joints, by fk.ts
function fkLowest(data: Float32Array | Float64Array, o = 0, joints = groundIdx): number {
  const p = forwardKinematics(data, data, new Float64Array(72), o, o + ROT_DIMS);
  return Math.min(...joints.map((j) => p[j * 3 + 1]));
}

describe('grounding', () => {
  it('reads its rule from spec/motion.json: the four foot joints, floor at height_m, a band of band_m above it', () => {
    expect(rule.joints).toEqual(['left_ankle', 'right_ankle', 'left_foot', 'right_foot']);
    expect(GROUND.joints).toEqual(groundIdx);
    expect(GROUND.height).toBe(rule.height_m);
    expect(GROUND.band).toBe(rule.band_m);
    expect(rule.band_m).toBeGreaterThan(0);
    expect(() => makeGround({ joints: ['left_foot', 'tail'], height_m: 0, band_m: 0 })).toThrow(/unknown joint name "tail"/);
    expect(() => makeGround({ joints: ['left_foot'], height_m: 0, band_m: -0.1 })).toThrow(/band_m: expected a number >= 0/);
  });

  it('known answer: rest pose with the root at y = 1.5 comes down to the top of the band, at y = -1 up to the floor (spec/skeleton.json offsets)', () => {
    const clip = createClip(1),
      d = clip.data;
    d.set([0.3, 1.5, -0.7], ROT_DIMS);
    // rest pose: a joint's y is trans y plus the summed y offsets from the pelvis down to it
    const restY = (name: string) => {
      let y = 0;
      for (let j = skeletonJson.joint_names.indexOf(name); j >= 0; j = skeletonJson.parents[j]) y += skeletonJson.offsets[j][1];
      return y;
    };
    const lowest = Math.min(...rule.joints.map(restY));
    expect(lowest).toBe(restY('left_foot')); // the left foot reaches lowest in the SMPL rest pose
    const before = d.slice();
    const shift = groundFrame(d, 0);
    expect(d[ROT_DIMS + 1]).toBeCloseTo(rule.height_m + rule.band_m - lowest, 6);
    expect(shift).toBeCloseTo(rule.height_m + rule.band_m - lowest - 1.5, 6);
    expect(d[ROT_DIMS + 1]).toBeGreaterThan(1); // legs about 1.1 m long: the root comes down from 1.5
    // only the root y changes
    expect(Array.from(d).map((x, i) => (i === ROT_DIMS + 1 ? 0 : x))).toEqual(Array.from(before).map((x, i) => (i === ROT_DIMS + 1 ? 0 : x)));
    expect(Math.abs(fkLowest(d) - rule.height_m - rule.band_m)).toBeLessThan(1e-7);
    d[ROT_DIMS + 1] = -1;
    expect(groundFrame(d, 0)).toBeCloseTo(rule.height_m - lowest + 1, 6);
    expect(Math.abs(fkLowest(d) - rule.height_m)).toBeLessThan(1e-7);
  });

  it('a frame whose lowest joint is inside the band is unchanged', () => {
    const clip = randomMotion(30, 11);
    for (let f = 0; f < clip.frames; f++) {
      const o = f * DIM;
      clip.data[o + ROT_DIMS + 1] += rule.height_m + (f / 29) * rule.band_m - lowestGroundY(clip.data, o); // 0 .. band up
    }
    const inside = clip.data.slice();
    for (let f = 0; f < clip.frames; f++) expect(groundFrame(clip.data, f * DIM)).toBe(0);
    expect(Array.from(clip.data)).toEqual(Array.from(inside));
  });

  it('rotated and bent poses: the lowest of the four joints, by fk.ts, ends at the floor (from below) or the top of the band (from above); nothing else moves', () => {
    const clip = randomMotion(400, 5, 1.4);
    for (let f = 1; f < 400; f += 2) clip.data[f * DIM + ROT_DIMS + 1] -= 2.5; // every other frame starts under the floor
    // some frames crouched: knees bent 100 degrees, hips 70 forward, pelvis pitched; some lying on the side
    for (let f = 0; f < 400; f += 7) {
      const o = f * DIM;
      axisAngleToMatrix([-1.2, 0, 0], clip.data, 0, o + 1 * 9);
      axisAngleToMatrix([-1.2, 0, 0], clip.data, 0, o + 2 * 9);
      axisAngleToMatrix([1.7, 0, 0], clip.data, 0, o + 4 * 9);
      axisAngleToMatrix([1.7, 0.2, 0], clip.data, 0, o + 5 * 9);
      axisAngleToMatrix(f % 2 ? [0.5, 0.3, 0] : [0, 0.4, 1.5], clip.data, 0, o);
    }
    const before = clip.data.slice(),
      lowestJoint = new Set<number>();
    for (let f = 0; f < clip.frames; f++) {
      const o = f * DIM,
        y0 = clip.data[o + ROT_DIMS + 1];
      // grounding reads its joints from fk.ts
      expect(lowestGroundY(clip.data, o)).toBe(fkLowest(clip.data, o));
      const low0 = lowestGroundY(clip.data, o);
      const shift = groundFrame(clip.data, o);
      expect(clip.data[o + ROT_DIMS + 1]).toBeCloseTo(y0 + shift, 6);
      const p = fkFrame(clip, f);
      const ys = groundIdx.map((j) => p[j * 3 + 1]);
      const want = low0 < rule.height_m ? rule.height_m : Math.min(low0, rule.height_m + rule.band_m);
      expect(Math.abs(Math.min(...ys) - want)).toBeLessThan(1e-6);
      if (f % 2 === 1) expect(shift).toBeGreaterThan(0); // the frames put under the floor come up
      lowestJoint.add(groundIdx[ys.indexOf(Math.min(...ys))]);
    }
    // every one of the four joints is the lowest in some frame, so each counts
    expect([...lowestJoint].sort((a, b) => a - b)).toEqual([...groundIdx].sort((a, b) => a - b));
    for (let i = 0; i < before.length; i++) if (i % DIM !== ROT_DIMS + 1) expect(clip.data[i]).toBe(before[i]);
  });

  it('works on float64 frames, at any offset, with another rule (a hand on a 0.25 m table)', () => {
    const clip = randomMotion(3, 2);
    const d = Float64Array.from(clip.data),
      table = makeGround({ joints: ['left_hand'], height_m: 0.25, band_m: 0 });
    expect(table.joints).toEqual([jointIndex('left_hand')]);
    groundFrame(d, 2 * DIM, table);
    expect(fkLowest(d, 2 * DIM, [jointIndex('left_hand')])).toBeCloseTo(0.25, 12);
    expect(Array.from(d.subarray(0, 2 * DIM))).toEqual(Array.from(Float64Array.from(clip.data.subarray(0, 2 * DIM))));
    d[DIM + ROT_DIMS + 1] = 5; // far above the floor: lowered to the top of the band
    groundFrame(d, DIM);
    expect(fkLowest(d, DIM)).toBeCloseTo(rule.height_m + rule.band_m, 12);
  });
});
