// A loaded VRM (0.x or 1.0, through @pixiv/three-vrm's loader plugin) as a rig for src/motion/retarget.ts: its
// normalised humanoid bones stand for the SMPL joints (identity rotations in a T-pose, so the rest-pose differences of
// the model's own bones drop out), and after each pose three-vrm copies them to the skinned bones. VRM 0.x faces -z:
// it is turned to +z like VRM 1.0 and SMPL.

import { type VRM, VRMLoaderPlugin, VRMUtils } from '@pixiv/three-vrm';
import type { Object3D } from 'three';
import type { GLTF, GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import type { RigOptions } from '../motion/retarget.ts';
import { VRM_NAMES, vrmFingers, vrmNodes } from '../motion/vrm-bones.ts';

/** A VRM's scene and how its bones map to SMPL. */
export interface VrmRig {
  scene: Object3D;
  version: '0.x' | '1.0';
  rig: RigOptions;
}

/** (glTF loader) -> the same loader, reading VRM extensions into gltf.userData.vrm. */
export function withVrm(loader: GLTFLoader): GLTFLoader {
  return loader.register((parser) => new VRMLoaderPlugin(parser));
}

/** (parsed glTF with userData.vrm, file name for errors) -> the VRM's scene facing +z and its rig; throws naming the file. */
export function vrmRig(gltf: GLTF, source: string): VrmRig {
  const vrm = gltf.userData.vrm as VRM | undefined;
  if (!vrm?.humanoid) throw new Error(`${source}: the file declares VRM but has no usable VRM humanoid`);
  const version = vrm.meta?.metaVersion === '0' ? '0.x' : '1.0';
  VRMUtils.rotateVRM0(vrm);
  const humanoid = vrm.humanoid;
  const nodeOf = (n: string) => humanoid.getNormalizedBoneNode(n as Parameters<typeof humanoid.getNormalizedBoneNode>[0]);
  return {
    scene: vrm.scene,
    version,
    rig: {
      bones: vrmNodes(nodeOf),
      fingers: vrmFingers(nodeOf),
      names: VRM_NAMES,
      naming: 'VRM humanoid',
      afterPose: () => humanoid.update(),
    },
  };
}
