import { Bone, Matrix4, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import skeletonJson from '../../spec/skeleton.json';
import { fkClip, fkFrame, forwardKinematics } from '../../src/motion/fk.ts';
import { createClip, DIM, ROT_DIMS } from '../../src/motion/motion.ts';
import { CHILDREN, JOINT_NAMES, jointIndex, OFFSETS, PARENTS } from '../../src/motion/skeleton.ts';
import { axisAngleToMatrix } from './conversions.ts';
import { maxAbsDiff, randomMotion } from './helpers.ts';

describe('skeleton', () => {
  it('mirrors spec/skeleton.json and knows its leaves', () => {
    expect(JOINT_NAMES).toEqual(skeletonJson.joint_names);
    expect(PARENTS).toEqual(skeletonJson.parents);
    expect(Array.from(OFFSETS)).toEqual(skeletonJson.offsets.flat());
    const leaves = JOINT_NAMES.filter((_, j) => CHILDREN[j].length === 0);
    expect(leaves.sort()).toEqual(['head', 'left_foot', 'left_hand', 'right_foot', 'right_hand']);
    expect(jointIndex('left_wrist')).toBe(20);
    expect(() => jointIndex('tail')).toThrow(/unknown joint name "tail"/);
  });
});

describe('forward kinematics', () => {
  it('rest pose: each joint is trans plus the summed offsets along its chain', () => {
    const trans = [0.3, -0.2, 1.5];
    const rot = createClip(1).data;
    const joints = forwardKinematics(rot, trans);
    for (let j = 0; j < 24; j++) {
      const expected = [...trans];
      for (let k = j; k >= 0; k = PARENTS[k]) for (let a = 0; a < 3; a++) expected[a] += OFFSETS[k * 3 + a];
      expect(maxAbsDiff(joints.subarray(j * 3, j * 3 + 3), expected)).toBeLessThan(1e-15);
    }
  });
  it('root rotation turns the body about the pelvis, not about trans', () => {
    const rot = createClip(1).data;
    axisAngleToMatrix([0, Math.PI / 2, 0], rot, 0, 0); // yaw 90: (x, y, z) -> (z, y, -x)
    const rest = forwardKinematics(createClip(1).data, [0, 0, 0]);
    const turned = forwardKinematics(rot, [0, 0, 0]);
    expect(maxAbsDiff(turned.subarray(0, 3), rest.subarray(0, 3))).toBe(0);
    for (let j = 1; j < 24; j++) {
      const d = [0, 1, 2].map((a) => rest[j * 3 + a] - rest[a]);
      const expected = [rest[0] + d[2], rest[1] + d[1], rest[2] - d[0]];
      expect(maxAbsDiff(turned.subarray(j * 3, j * 3 + 3), expected)).toBeLessThan(1e-12);
    }
  });
  it('matches a three.js bone hierarchy on a random clip, per frame and for the whole clip', () => {
    const clip = randomMotion(40, 5, 2.5);
    const all = fkClip(clip);
    const bones = JOINT_NAMES.map(() => new Bone());
    bones.forEach((b, j) => {
      if (PARENTS[j] >= 0) bones[PARENTS[j]].add(b);
    });
    const m = new Matrix4(),
      v = new Vector3();
    for (let f = 0; f < clip.frames; f++) {
      const o = f * DIM;
      bones.forEach((b, j) => {
        const r = clip.data.subarray(o + j * 9, o + j * 9 + 9);
        m.set(r[0], r[1], r[2], 0, r[3], r[4], r[5], 0, r[6], r[7], r[8], 0, 0, 0, 0, 1);
        b.quaternion.setFromRotationMatrix(m);
        b.position.set(OFFSETS[j * 3], OFFSETS[j * 3 + 1], OFFSETS[j * 3 + 2]);
      });
      bones[0].position.x += clip.data[o + ROT_DIMS];
      bones[0].position.y += clip.data[o + ROT_DIMS + 1];
      bones[0].position.z += clip.data[o + ROT_DIMS + 2];
      bones[0].updateMatrixWorld(true);
      const one = fkFrame(clip, f);
      bones.forEach((b, j) => {
        b.getWorldPosition(v);
        expect(maxAbsDiff(one.subarray(j * 3, j * 3 + 3), [v.x, v.y, v.z])).toBeLessThan(1e-6);
        expect(maxAbsDiff(all.subarray(f * 72 + j * 3, f * 72 + j * 3 + 3), [v.x, v.y, v.z])).toBeLessThan(1e-6);
      });
    }
  });
  it('fkClip reuses a preallocated buffer and rejects a short one; fkFrame rejects a bad frame', () => {
    const clip = randomMotion(3, 1);
    const buf = new Float32Array(3 * 72);
    expect(fkClip(clip, buf)).toBe(buf);
    expect(() => fkClip(clip, new Float32Array(10))).toThrow(/need 216/);
    expect(() => fkFrame(clip, 3)).toThrow(/out of range/);
  });
});
