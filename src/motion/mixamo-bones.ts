// Mixamo joint mapping of a scene: which bone stands for which SMPL joint, by Mixamo's names (`mixamorig:Hips`,
// `mixamorig1:LeftArm`, the loaders' sanitised `mixamorigHips`, or the bare `Hips`).
import type { Object3D } from 'three';
import { NUM_JOINTS } from './skeleton.ts';

/** Mixamo bone name per SMPL joint, in SMPL order (SMPL's hand joint is the middle finger's first knuckle). */
export const MIXAMO_NAMES: readonly string[] = Object.freeze([
  'Hips',
  'LeftUpLeg',
  'RightUpLeg',
  'Spine',
  'LeftLeg',
  'RightLeg',
  'Spine1',
  'LeftFoot',
  'RightFoot',
  'Spine2',
  'LeftToeBase',
  'RightToeBase',
  'Neck',
  'LeftShoulder',
  'RightShoulder',
  'Head',
  'LeftArm',
  'RightArm',
  'LeftForeArm',
  'RightForeArm',
  'LeftHand',
  'RightHand',
  'LeftHandMiddle1',
  'RightHandMiddle1',
]);

/** Node name -> SMPL joint index, or -1 when the name is no Mixamo joint. */
export function mixamoJointOf(name: string): number {
  return MIXAMO_NAMES.indexOf(name.replace(/^mixamorig\d*[:_]?/i, ''));
}

/** Scene -> per SMPL joint the first bone (in traversal order) with that Mixamo name, null where none. */
export function mixamoNodes(root: Object3D): (Object3D | null)[] {
  const nodes: (Object3D | null)[] = new Array(NUM_JOINTS).fill(null);
  root.traverse((o) => {
    if (!(o as { isBone?: boolean }).isBone) return;
    const j = mixamoJointOf(o.name);
    if (j >= 0 && !nodes[j]) nodes[j] = o;
  });
  return nodes;
}
