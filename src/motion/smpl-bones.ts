// SMPL joint mapping of a scene: which node stands for which SMPL joint, by name (spec/skeleton.json's names,
// `pelvis`/`left_hip` style, or the SMPL add-on's `Pelvis`/`L_Hip`, also `m_avg_L_Hip`).
import type { Object3D } from 'three';
import { JOINT_NAMES, NUM_JOINTS } from './skeleton.ts';

/** Node name -> SMPL joint index, or -1 when the name is no SMPL joint. */
export function smplJointOf(name: string): number {
  let n = name
    .replace(/^.*[:|]/, '')
    .replace(/^[mf]_avg_/i, '')
    .toLowerCase()
    .replace(/[\s.-]/g, '_');
  n = n.replace(/^l_/, 'left_').replace(/^r_/, 'right_');
  return JOINT_NAMES.indexOf(n);
}

/** Scene -> per SMPL joint the first node (in traversal order) of that name, null where none; `bonesOnly` keeps bones. */
export function smplNodes(root: Object3D, bonesOnly = true): (Object3D | null)[] {
  const nodes: (Object3D | null)[] = new Array(NUM_JOINTS).fill(null);
  root.traverse((o) => {
    if (bonesOnly && !(o as { isBone?: boolean }).isBone) return;
    const j = smplJointOf(o.name);
    if (j >= 0 && !nodes[j]) nodes[j] = o;
  });
  return nodes;
}
