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

// node name -> the Mixamo bone name without its `mixamorig:` / `mixamorig1:` / sanitised `mixamorig` prefix
const bare = (name: string) => name.replace(/^mixamorig\d*[:_]?/i, '');

/** Node name -> SMPL joint index, or -1 when the name is no Mixamo joint. */
export function mixamoJointOf(name: string): number {
  return MIXAMO_NAMES.indexOf(bare(name));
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

/** Mixamo's first finger bones that give each palm's lie: left index, left little, right index, right little (the ring
 * finger where a rig has no little finger). */
export const MIXAMO_FINGERS: readonly (readonly string[])[] = Object.freeze([
  ['LeftHandIndex1'],
  ['LeftHandPinky1', 'LeftHandRing1'],
  ['RightHandIndex1'],
  ['RightHandPinky1', 'RightHandRing1'],
]);

/** Scene -> its finger bones in MIXAMO_FINGERS' order, by Mixamo name (null where none). */
export function mixamoFingers(root: Object3D): (Object3D | null)[] {
  const byName = new Map<string, Object3D>();
  root.traverse((o) => {
    const name = bare(o.name);
    if ((o as { isBone?: boolean }).isBone && !byName.has(name)) byName.set(name, o);
  });
  return MIXAMO_FINGERS.map((names) => names.map((n) => byName.get(n)).find(Boolean) ?? null);
}
