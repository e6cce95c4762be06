// VRM humanoid joint mapping: which VRM humanoid bone (VRM 1.0 names, which three-vrm also gives VRM 0.x files)
// stands for which SMPL joint. Names only; src/render/vrm.ts looks them up in a loaded VRM.
import type { Object3D } from 'three';

/** VRM humanoid bone name per SMPL joint, in SMPL order (upperChest is optional in VRM: spine3 is then unmapped). */
export const VRM_NAMES: readonly string[] = Object.freeze([
  'hips',
  'leftUpperLeg',
  'rightUpperLeg',
  'spine',
  'leftLowerLeg',
  'rightLowerLeg',
  'chest',
  'leftFoot',
  'rightFoot',
  'upperChest',
  'leftToes',
  'rightToes',
  'neck',
  'leftShoulder',
  'rightShoulder',
  'head',
  'leftUpperArm',
  'rightUpperArm',
  'leftLowerArm',
  'rightLowerArm',
  'leftHand',
  'rightHand',
  'leftMiddleProximal',
  'rightMiddleProximal',
]);

/** (humanoid bone name -> node or null) -> per SMPL joint its node, null where the VRM has none. */
export function vrmNodes(nodeOf: (vrmName: string) => Object3D | null | undefined): (Object3D | null)[] {
  return VRM_NAMES.map((n) => nodeOf(n) ?? null);
}
