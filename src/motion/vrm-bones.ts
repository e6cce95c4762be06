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

/** VRM humanoid finger bones that give each palm's lie: left index, left little, right index, right little (the ring
 * finger where a VRM has no little finger). */
export const VRM_FINGERS: readonly (readonly string[])[] = Object.freeze([
  ['leftIndexProximal'],
  ['leftLittleProximal', 'leftRingProximal'],
  ['rightIndexProximal'],
  ['rightLittleProximal', 'rightRingProximal'],
]);

/** (humanoid bone name -> node or null) -> its finger bones in VRM_FINGERS' order, null where none. */
export function vrmFingers(nodeOf: (vrmName: string) => Object3D | null | undefined): (Object3D | null)[] {
  return VRM_FINGERS.map((names) => names.map((n) => nodeOf(n)).find(Boolean) ?? null);
}
