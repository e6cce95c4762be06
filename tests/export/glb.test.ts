// toGlb: the GLB parses back with one animation of the clip's duration, 24 joint tracks, and it replays the dance.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { AnimationMixer, Matrix4, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { describe, expect, it } from 'vitest';
import { avatarScene, jointWorldPositions, toGlb } from '../../src/export/glb.ts';
import { FPS, type MotionClip } from '../../src/motion/motion.ts';
import { readPose } from '../../src/motion/pose.ts';
import { SMPL_SOLE_Y } from '../../src/motion/rest.ts';
import { JOINT_NAMES, NUM_JOINTS } from '../../src/motion/skeleton.ts';

// frames -> a clip swinging every joint about its own axis and walking forward (feet-on-floor height)
function swingClip(frames: number): MotionClip {
  const data = new Float32Array(frames * 219);
  const m = new Matrix4();
  for (let f = 0; f < frames; f++) {
    for (let j = 0; j < NUM_JOINTS; j++) {
      const axis = new Vector3(Math.sin(j + 1), Math.cos(j + 1), 0.5).normalize();
      m.makeRotationAxis(axis, 0.6 * Math.sin(2 * Math.PI * (f / 60) * 0.7 + j));
      const e = m.elements;
      for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) data[f * 219 + j * 9 + r * 3 + c] = e[c * 4 + r];
    }
    data.set([0.2 * Math.sin(f / 40), -SMPL_SOLE_Y + 0.03 * Math.sin(f / 9), f * 0.004], f * 219 + 216);
  }
  return { frames, fps: FPS, data };
}

// GLB bytes -> parsed gltf (three's loader, in Node)
const parse = (b: ArrayBuffer) => new GLTFLoader().parseAsync(b, '');

// gltf + time -> world joint positions after the mixer plays the animation to `t` seconds
function jointsAt(gltf: Awaited<ReturnType<typeof parse>>, t: number) {
  const mixer = new AnimationMixer(gltf.scene);
  mixer.clipAction(gltf.animations[0]).play();
  mixer.setTime(t);
  return jointWorldPositions(gltf.scene);
}

describe('toGlb', () => {
  const clip = swingClip(150);

  it('plain skeleton: one animation of the right duration with 24 joint rotation tracks that replay FK', async () => {
    const glb = await toGlb(clip);
    expect(new DataView(glb).getUint32(0, true)).toBe(0x46546c67);
    const gltf = await parse(glb);
    expect(gltf.animations).toHaveLength(1);
    const anim = gltf.animations[0];
    expect(anim.duration).toBeCloseTo(149 / 60, 3);
    const rotTracks = anim.tracks.filter((t) => t.name.endsWith('.quaternion'));
    expect(new Set(rotTracks.map((t) => t.name.split('.')[0]))).toEqual(new Set(JOINT_NAMES));
    expect(rotTracks.every((t) => t.times.length === 150)).toBe(true);
    const got = jointsAt(gltf, 90 / 60);
    const fk = readPose(clip.data, 90);
    for (let j = 0; j < NUM_JOINTS; j++) expect(got[j].distanceTo(fk.position[j])).toBeLessThan(1e-4);
  });

  it('with the avatar: a skinned mesh plus the animation, joints follow the same FK', async () => {
    const bytes = readFileSync(resolve(__dirname, '../../public/avatar.glb'));
    const avatar = await avatarScene(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
    const glb = await toGlb(clip, avatar);
    expect(glb.byteLength).toBeGreaterThan(500_000);
    const gltf = await parse(glb);
    let skinned = 0;
    gltf.scene.traverse((o) => {
      if ((o as { isSkinnedMesh?: boolean }).isSkinnedMesh) skinned++;
    });
    expect(skinned).toBe(1);
    expect(gltf.animations).toHaveLength(1);
    expect(gltf.animations[0].duration).toBeCloseTo(149 / 60, 3);
    expect(gltf.animations[0].tracks.filter((t) => t.name.endsWith('.quaternion'))).toHaveLength(24);
    for (const f of [0, 37, 149]) {
      const got = jointsAt(gltf, f / 60);
      const fk = readPose(clip.data, f);
      for (let j = 0; j < NUM_JOINTS; j++) expect(got[j].distanceTo(fk.position[j])).toBeLessThan(1e-3);
    }
  });

  it('rejects a clip holding NaN, naming the frame', async () => {
    const bad = swingClip(10);
    bad.data[3 * 219 + 5] = NaN;
    await expect(toGlb(bad)).rejects.toThrow(/toGlb: non-finite value NaN at frame 3/);
  });
});
