import { describe, expect, it } from 'vitest';
import motionSpec from '../../spec/motion.json';
import { clipFromData, createClip, DIM, FPS, frameOffset, rotationAt, translationAt, validateClip } from '../../src/motion/motion.ts';

describe('motion clip', () => {
  it('uses the 219-float layout of spec/motion.json and reads rotations and translation back', () => {
    expect(DIM).toBe(motionSpec.dim);
    const clip = createClip(3);
    expect(clip.data.length).toBe(3 * 219);
    clip.data.set([0.1, 0.2, 0.3], frameOffset(2) + 216);
    clip.data[frameOffset(1) + 5 * 9 + 1] = 0.5;
    expect(Array.from(translationAt(clip, 2))).toEqual([0.1, 0.2, 0.3].map(Math.fround));
    expect(Array.from(rotationAt(clip, 1, 5))).toEqual([1, 0.5, 0, 0, 1, 0, 0, 0, 1]);
    expect(Array.from(rotationAt(clip, 0, 23))).toEqual([1, 0, 0, 0, 1, 0, 0, 0, 1]);
    expect(() => rotationAt(clip, 3, 0)).toThrow(/frame 3 out of range/);
    expect(() => rotationAt(clip, 0, 24)).toThrow(/joint 24 out of range/);
  });
  it('rejects bad lengths and non-finite values, naming the source and place', () => {
    expect(() => clipFromData(new Float32Array(220), 'a.bin')).toThrow(/a.bin: length 220 is not a multiple of 219/);
    const d = createClip(2).data;
    d[219 + 217] = Infinity;
    expect(() => clipFromData(d, 'b.bin')).toThrow(/b.bin: non-finite value Infinity at frame 1, translation y/);
    expect(() => validateClip({ frames: 2, fps: FPS, data: new Float32Array(DIM) })).toThrow(/expected 2 frames/);
    expect(clipFromData(createClip(4).data).frames).toBe(4);
  });
});
