// One forward kinematics: what the renderer poses (src/motion/pose.ts, the stick figure, the avatar's bones) and the
// joints of an exported GLB (plain skeleton and avatar, parsed back and played) equal src/motion/fk.ts, and so the
// Python FK, on every pose of spec/vectors/fk.json, to 1e-5 m.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { AnimationMixer, LoopOnce, type Object3D, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { describe, expect, it } from 'vitest';
import { avatarScene, jointWorldPositions, toGlb } from '../../src/export/glb.ts';
import { forwardKinematics } from '../../src/motion/fk.ts';
import { DIM, FPS, type MotionClip, ROT_DIMS } from '../../src/motion/motion.ts';
import { readPose } from '../../src/motion/pose.ts';
import { JOINT_NAMES, NUM_JOINTS } from '../../src/motion/skeleton.ts';
import { loadAvatar } from '../../src/render/avatar.ts';
import { createStickFigure } from '../../src/render/stick.ts';

const TOL = 1e-5;
const poses: { rotmat: number[][]; trans: number[]; joints: number[][] }[] = JSON.parse(
  readFileSync(fileURLToPath(new URL('../../spec/vectors/fk.json', import.meta.url)), 'utf8'),
).poses;
const avatarBytes = () => {
  const b = readFileSync(fileURLToPath(new URL('../../public/avatar.glb', import.meta.url)));
  return b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength);
};

// the fk.json poses as one clip, a frame each (float32, as the app holds motion)
const clip: MotionClip = { frames: poses.length, fps: FPS, data: new Float32Array(poses.length * DIM) };
poses.forEach((p, f) => {
  clip.data.set(p.rotmat.flat(), f * DIM);
  clip.data.set(p.trans, f * DIM + ROT_DIMS);
});

// (frame, joint -> world position) -> largest distance to fk.json's joints over the frame's 24 joints
function worst(f: number, at: (j: number) => Vector3): number {
  let d = 0;
  for (let j = 0; j < NUM_JOINTS; j++) d = Math.max(d, at(j).distanceTo(new Vector3(...poses[f].joints[j])));
  return d;
}

// parsed GLB scene + animation -> frame f -> joint world positions after the mixer plays it to frame f's key time
function player(scene: Object3D, animation: import('three').AnimationClip) {
  const mixer = new AnimationMixer(scene);
  const action = mixer.clipAction(animation).setLoop(LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const times = animation.tracks[0].times;
  return (f: number) => {
    mixer.setTime(times[f]);
    return jointWorldPositions(scene);
  };
}

describe('one FK (spec/vectors/fk.json)', () => {
  it('fk.ts on the float32 clip matches the vector', () => {
    const joints = new Float64Array(NUM_JOINTS * 3);
    for (let f = 0; f < clip.frames; f++) {
      forwardKinematics(clip.data, clip.data, joints, f * DIM, f * DIM + ROT_DIMS);
      expect(
        worst(f, (j) => new Vector3().fromArray(joints, j * 3)),
        `frame ${f}`,
      ).toBeLessThan(TOL);
    }
  });

  it('the renderer: readPose, the stick figure and the avatar bones put every joint where fk.ts does', async () => {
    const stick = createStickFigure();
    const avatar = await loadAvatar(avatarBytes(), 'avatar.glb');
    const bones = JOINT_NAMES.map((n) => avatar.object.getObjectByName(n)!);
    let maxAvatar = 0;
    for (let f = 0; f < clip.frames; f++) {
      const pose = readPose(clip.data, f);
      expect(
        worst(f, (j) => pose.position[j]),
        `readPose frame ${f}`,
      ).toBeLessThan(TOL);
      stick.pose(clip.data, f);
      expect(
        worst(f, (j) => stick.object.children[j].position),
        `stick frame ${f}`,
      ).toBeLessThan(TOL);
      avatar.pose(clip.data, f);
      const d = worst(f, (j) => bones[j].getWorldPosition(new Vector3()));
      maxAvatar = Math.max(maxAvatar, d);
      expect(d, `avatar frame ${f}`).toBeLessThan(TOL);
    }
    console.log(`fk consumers: avatar bones within ${maxAvatar.toExponential(2)} m of fk.json`);
  });

  for (const withAvatar of [false, true]) {
    it(`the GLB export (${withAvatar ? 'avatar' : 'plain skeleton'}), parsed back and played, has fk.ts's joints at every frame`, async () => {
      const glb = await toGlb(clip, withAvatar ? await avatarScene(avatarBytes()) : undefined);
      const gltf = await new GLTFLoader().parseAsync(glb, '');
      const at = player(gltf.scene, gltf.animations[0]);
      let max = 0;
      for (let f = 0; f < clip.frames; f++) {
        const got = at(f);
        const d = worst(f, (j) => got[j]);
        max = Math.max(max, d);
        expect(d, `GLB frame ${f}`).toBeLessThan(TOL);
      }
      console.log(`fk consumers: GLB (${withAvatar ? 'avatar' : 'plain'}) joints within ${max.toExponential(2)} m of fk.json`);
    });
  }
});
