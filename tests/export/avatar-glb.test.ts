// "GLB of my avatar": the user's own avatar (VRM, Mixamo FBX) written with the dance on its skinned bones. Read back
// with a plain GLTFLoader and played with an AnimationMixer, every limb points where SMPL forward kinematics says.
import { AnimationMixer, type Object3D, PropertyBinding, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { describe, expect, it } from 'vitest';
import { toAvatarGlb } from '../../src/export/glb.ts';
import { FPS } from '../../src/motion/motion.ts';
import { readPose } from '../../src/motion/pose.ts';
import { loadAvatar } from '../../src/render/avatar.ts';
import { fbx, frameWith, humanoid, type Key, MIXAMO, vrm0, vrm1 } from '../render/rig-fixtures.ts';

const FRAMES = [frameWith(), frameWith([16, [0.2, 0.4, 0.9], 70], [4, [1, 0, 0], 60]), frameWith([19, [0, 1, 0], 90], [1, [1, 0, 0], -50])];
const clip = { frames: FRAMES.length, fps: FPS, data: Float32Array.from(FRAMES.flatMap((f) => [...f])) };
const LIMBS: [number, number, Key, Key][] = [
  [16, 18, 'leftUpperArm', 'leftLowerArm'],
  [19, 21, 'rightLowerArm', 'rightHand'],
  [1, 4, 'leftUpperLeg', 'leftLowerLeg'],
  [4, 7, 'leftLowerLeg', 'leftFoot'],
];

const CASES: { file: string; name: (k: Key) => string; bytes: (name: (k: Key) => string) => ArrayBuffer }[] = [
  { file: 'a-pose.vrm', name: (k) => `J_${k}`, bytes: (name) => vrm1(humanoid({ pose: 'A', twisted: true, name })) },
  { file: 'vrm0.vrm', name: (k) => `J_Bip_${k}`, bytes: (name) => vrm0(humanoid({ pose: 'A', facing: -1, name })) },
  { file: 'mixamo.fbx', name: (k) => `mixamorig:${MIXAMO[k]}`, bytes: (name) => fbx(humanoid({ pose: 'A', units: 100, name }), true, 100) },
];

describe('toAvatarGlb', () => {
  for (const c of CASES) {
    it(`writes ${c.file} with the dance on its own bones`, async () => {
      const glb = await toAvatarGlb(clip, await loadAvatar(c.bytes(c.name), c.file), 'dance');
      const gltf = await new GLTFLoader().parseAsync(glb, '');
      expect(gltf.animations).toHaveLength(1);
      expect(gltf.animations[0].duration).toBeCloseTo(2 / 60, 6);
      const mixer = new AnimationMixer(gltf.scene);
      mixer.clipAction(gltf.animations[0]).play();
      const at = (k: Key): Vector3 => {
        const o: Object3D | undefined = gltf.scene.getObjectByName(PropertyBinding.sanitizeNodeName(c.name(k)));
        if (!o) throw new Error(`no ${c.name(k)} in the written GLB`);
        return o.getWorldPosition(new Vector3());
      };
      for (let f = 0; f < FRAMES.length; f++) {
        mixer.setTime(f / 60);
        gltf.scene.updateMatrixWorld(true);
        const fk = readPose(FRAMES[f], 0);
        for (const [j, k, from, to] of LIMBS) {
          const want = fk.position[k].clone().sub(fk.position[j]).normalize();
          expect(at(to).sub(at(from)).normalize().angleTo(want), `${c.file} frame ${f}: ${from} -> ${to}`).toBeLessThan(2e-3);
        }
      }
    });
  }
});
