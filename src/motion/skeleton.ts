// SMPL 24-joint skeleton, read from spec/skeleton.json (the numbers live there, never here).
import spec from '../../spec/skeleton.json';

export const NUM_JOINTS: number = spec.joint_names.length;

/** SMPL joint names in SMPL order. */
export const JOINT_NAMES: readonly string[] = Object.freeze([...spec.joint_names]);

/** Parent index per joint; -1 for the root (pelvis). Parents always come before their children. */
export const PARENTS: readonly number[] = Object.freeze([...spec.parents]);

/** Parent-relative rest offsets, metres, flat [24 * 3] (x, y, z per joint). offsets[0] is the rest pelvis position. */
export const OFFSETS: Float64Array = new Float64Array(spec.offsets.flat());

/** Children of each joint, in joint order. */
export const CHILDREN: readonly (readonly number[])[] = Object.freeze(
  JOINT_NAMES.map((_, j) => Object.freeze(PARENTS.flatMap((p, c) => (p === j ? [c] : [])))),
);

/** Joint index by SMPL name; throws on an unknown name. */
export function jointIndex(name: string): number {
  const j = JOINT_NAMES.indexOf(name);
  if (j < 0) throw new Error(`skeleton: unknown joint name "${name}" (expected one of ${JOINT_NAMES.join(', ')})`);
  return j;
}

// skeleton.json -> throws unless it is a 24-joint tree in topological order with finite offsets
function checkSkeleton(): void {
  const where = 'spec/skeleton.json';
  if (JOINT_NAMES.length !== NUM_JOINTS || PARENTS.length !== NUM_JOINTS || OFFSETS.length !== NUM_JOINTS * 3) {
    throw new Error(`${where}: expected ${NUM_JOINTS} joint names, parents and offsets`);
  }
  PARENTS.forEach((p, j) => {
    if (j === 0 ? p !== -1 : !(p >= 0 && p < j)) throw new Error(`${where}: joint ${j} has parent ${p}; parents must precede children`);
  });
  if (!OFFSETS.every(Number.isFinite)) throw new Error(`${where}: offsets must be finite numbers`);
}
checkSkeleton();
