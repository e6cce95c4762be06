// Retargeting: a skinned scene whose skeleton maps to the 24 SMPL joints (SMPL or Mixamo bone names, or nodes handed
// in, e.g. a VRM's normalised humanoid bones), driven by 219-vector frames. Each bone takes the SMPL world rotation
// (src/motion/pose.ts, i.e. fk.ts) on top of its own rest world rotation; the limb bones (hip to knee to ankle, shoulder
// to elbow to wrist) first turn from the rig's rest direction to SMPL's, so an A-pose rig dances like a T-pose one
// (each bone's children follow its turn), and where the rig has finger bones each forearm also turns about its length
// until the palm lies as SMPL's does (palm down, thumb side forward), so a rig whose rest holds the palms forward still
// turns its hands as SMPL does; torso, neck, head and collars keep the rig's own upright rest, so its anatomy is not
// bent to SMPL's joint placement. A rig facing away from +z is turned to face +z first. The pelvis takes the
// SMPL pelvis position, scaled by the ratio of rest pelvis heights above the sole. Used by the renderer and the GLB export.
import { Box3, type Mesh, type Object3D, Quaternion, type SkinnedMesh, Vector3 } from 'three';
import { MIXAMO_NAMES, mixamoFingers, mixamoNodes } from './mixamo-bones.ts';
import { createPose, type FramePose, readPose } from './pose.ts';
import { SMPL_SOLE_Y } from './rest.ts';
import { JOINT_NAMES, NUM_JOINTS, OFFSETS, PARENTS } from './skeleton.ts';
import { smplNodes } from './smpl-bones.ts';

/** A bound scene: its SMPL bones (null where it has none) and how to pose them. */
export interface Retarget {
  /** node per SMPL joint, in SMPL order */
  bones: (Object3D | null)[];
  /** poses the bones with frame `frame` of a flat [n * 219] world-space motion array */
  pose(data: ArrayLike<number>, frame: number): void;
}

/** How the rig's bones are found; by default by name (SMPL or Mixamo names, whichever names more joints). */
export interface RigOptions {
  /** node per SMPL joint, in SMPL order (null where none), instead of looking bones up by name */
  bones?: (Object3D | null)[];
  /** the rig's own bone name per SMPL joint and what they are ('VRM humanoid'), for the missing-bones message */
  names?: readonly string[];
  naming?: string;
  /** the first bones of the left index, left little, right index and right little fingers (null where none), which
   * give each palm's lie; by default looked up by Mixamo name */
  fingers?: (Object3D | null)[];
  /** runs after each pose, before the world matrices update (a VRM copies its normalised bones to its skinned ones) */
  afterPose?: () => void;
}

/** The joints a rig must have to dance: pelvis, spine, head and every limb joint down to the wrists and ankles. */
export const REQUIRED_JOINTS: readonly string[] = Object.freeze([
  'pelvis',
  'spine1',
  'head',
  'left_hip',
  'right_hip',
  'left_knee',
  'right_knee',
  'left_ankle',
  'right_ankle',
  'left_shoulder',
  'right_shoulder',
  'left_elbow',
  'right_elbow',
  'left_wrist',
  'right_wrist',
]);

// limb joint -> the joint its bone points at, whose rest direction it takes from SMPL
const LIMB_CHILD: Record<string, string> = {
  left_hip: 'left_knee',
  right_hip: 'right_knee',
  left_knee: 'left_ankle',
  right_knee: 'right_ankle',
  left_shoulder: 'left_elbow',
  right_shoulder: 'right_elbow',
  left_elbow: 'left_wrist',
  right_elbow: 'right_wrist',
  left_wrist: 'left_hand',
  right_wrist: 'right_hand',
};
// forearm joint -> the fingers (indices into RigOptions.fingers: index, little) whose line across the palm it turns to
// SMPL's: across a rest SMPL palm (down, thumb side forward) from the little finger to the index points +z on both hands
const FOREARM_FINGERS: Record<string, [number, number]> = { left_elbow: [0, 1], right_elbow: [2, 3] };
const PALM_ACROSS = new Vector3(0, 0, 1);

/** (scene, name for errors, how to find its bones) -> the scene bound to SMPL, its rest pose stood on the floor (the
 * scene's y moves, and it turns to face +z); throws naming `source` when there is no skinned mesh, a required bone is
 * missing (naming them all) or the avatar cannot be sized. */
export function retarget(root: Object3D, source = 'avatar', options: RigOptions = {}): Retarget {
  const bind = bindSkeleton(root, source, options);
  const pose: FramePose = createPose();
  const pelvisOffset = new Vector3(OFFSETS[0], OFFSETS[1] - SMPL_SOLE_Y, OFFSETS[2]);
  const tq = new Quaternion(),
    pq = new Quaternion(),
    tp = new Vector3();
  return {
    bones: bind.bones,
    pose(data, frame) {
      readPose(data, frame, pose);
      for (let j = 0; j < NUM_JOINTS; j++) {
        const bone = bind.bones[j];
        if (!bone) continue;
        // world target = SMPL world rotation applied on top of the bone's rest world rotation turned to SMPL's rest
        tq.multiplyQuaternions(pose.world[j], bind.restTurn[j]).multiply(bind.restWorld[j]);
        bone.parent!.updateWorldMatrix(true, false);
        bone.parent!.getWorldQuaternion(pq);
        bone.quaternion.copy(pq.invert().multiply(tq));
        if (j === 0) {
          // SMPL pelvis (floor-relative) scaled to the avatar, then into the pelvis parent's frame
          tp.copy(pose.position[0]).sub(pelvisOffset).multiplyScalar(bind.scale).add(bind.pelvisRest);
          bone.position.copy(bone.parent!.worldToLocal(tp));
        }
      }
      options.afterPose?.();
      root.updateMatrixWorld(true);
    },
  };
}

interface Binding {
  bones: (Object3D | null)[];
  restWorld: Quaternion[];
  /** per joint: the turn from the rig's rest direction to SMPL's (identity off the limbs, inherited down a limb) */
  restTurn: Quaternion[];
  pelvisRest: Vector3;
  scale: number;
}

// loaded scene -> one bone per SMPL joint, the scene turned to face +z, rest rotations and turns, scale; or throws
// naming what is missing
function bindSkeleton(root: Object3D, source: string, options: RigOptions): Binding {
  let skinned = false;
  root.traverse((o) => {
    skinned ||= !!(o as SkinnedMesh).isSkinnedMesh;
  });
  if (!skinned) throw new Error(`${source}: no skinned mesh in the file (a body skinned to a humanoid skeleton is needed)`);
  const { bones, names, naming } = options.bones
    ? { bones: options.bones, names: options.names ?? JOINT_NAMES, naming: options.naming ?? 'given' }
    : namedBones(root);
  const missing = JOINT_NAMES.flatMap((n, j) => (!bones[j] && REQUIRED_JOINTS.includes(n) ? [names[j]] : []));
  if (missing.length) {
    throw new Error(
      `${source}: the skeleton has no ${missing.join(', ')} bone${missing.length > 1 ? 's' : ''} (read as ${naming} names; ` +
        'a skeleton with SMPL joint names, Mixamo names or a VRM humanoid can dance)',
    );
  }
  faceForward(root, bones);
  inMetres(root, bones[0]!, source);
  root.updateMatrixWorld(true);
  const restWorld = bones.map((b) => (b ? b.getWorldQuaternion(new Quaternion()) : new Quaternion()));
  const restTurn = restTurns(bones, options.fingers ?? (options.bones ? [] : mixamoFingers(root)));
  const pelvisRest = bones[0]!.getWorldPosition(new Vector3());
  const sole = soleOf(root, source);
  // scale SMPL translations by the ratio of pelvis heights above the sole
  const scale = (pelvisRest.y - sole) / (OFFSETS[1] - SMPL_SOLE_Y);
  if (!(scale > 0.05 && scale < 50)) throw new Error(`${source}: cannot size the avatar (pelvis ${pelvisRest.y.toFixed(3)} vs sole ${sole.toFixed(3)})`);
  root.position.y -= sole; // stand the rest pose on the floor
  root.updateMatrixWorld(true);
  return { bones, restWorld, restTurn, pelvisRest: bones[0]!.getWorldPosition(new Vector3()), scale };
}

// scene -> its bones per SMPL joint by SMPL or Mixamo names (whichever names more joints), their names and the naming
function namedBones(root: Object3D): { bones: (Object3D | null)[]; names: readonly string[]; naming: string } {
  const smpl = smplNodes(root),
    mixamo = mixamoNodes(root);
  const count = (b: (Object3D | null)[]) => b.filter(Boolean).length;
  return count(mixamo) > count(smpl) ? { bones: mixamo, names: MIXAMO_NAMES, naming: 'Mixamo' } : { bones: smpl, names: JOINT_NAMES, naming: 'SMPL joint' };
}

// scene + bones -> the scene turned about its parent's y so the left hip lies towards +x as in SMPL, when the rig faces
// more than 30 deg away from +z (a VRM 0.x or a rig exported facing -z); small asymmetries are left alone
function faceForward(root: Object3D, bones: (Object3D | null)[]): void {
  root.updateMatrixWorld(true);
  const v = bones[1]!.getWorldPosition(new Vector3()).sub(bones[2]!.getWorldPosition(new Vector3()));
  // angle about +y of a horizontal vector, measured from +x
  const yaw = (x: number, z: number) => Math.atan2(-z, x);
  let turn = yaw(OFFSETS[3] - OFFSETS[6], OFFSETS[5] - OFFSETS[8]) - yaw(v.x, v.z);
  turn = Math.atan2(Math.sin(turn), Math.cos(turn));
  if (Math.abs(turn) > Math.PI / 6) root.quaternion.premultiply(new Quaternion().setFromAxisAngle(new Vector3(0, 1, 0), turn));
}

// scene + its pelvis bone -> the scene scaled by 1/100 when the rig stands in centimetres (Mixamo's FBX files: a
// pelvis more than 20 times as high above the sole as SMPL's)
function inMetres(root: Object3D, pelvis: Object3D, source: string): void {
  root.updateMatrixWorld(true);
  const height = pelvis.getWorldPosition(new Vector3()).y - soleOf(root, source);
  if (height > 20 * (OFFSETS[1] - SMPL_SOLE_Y)) root.scale.multiplyScalar(0.01);
}

// bones and finger bones in their (world-updated) rest -> per joint the turn taking the rig's rest to SMPL's, in world
// space: down each limb, the parent's turn followed by the least turn from the bone's direction (towards its limb
// child) so turned to SMPL's rest direction, and on a forearm then the turn about its length that lays the palm as
// SMPL's; joints off the limbs, or without the child bone, take their parent's turn
function restTurns(bones: (Object3D | null)[], fingers: (Object3D | null)[]): Quaternion[] {
  const turns: Quaternion[] = [];
  const a = new Vector3(),
    b = new Vector3(),
    swing = new Quaternion();
  for (let j = 0; j < NUM_JOINTS; j++) {
    turns[j] = PARENTS[j] < 0 ? new Quaternion() : turns[PARENTS[j]].clone();
    const child = LIMB_CHILD[JOINT_NAMES[j]];
    const c = child ? JOINT_NAMES.indexOf(child) : -1;
    if (c < 0 || !bones[j] || !bones[c]) continue;
    bones[c]!.getWorldPosition(a).sub(bones[j]!.getWorldPosition(b)).applyQuaternion(turns[j]);
    if (a.lengthSq() < 1e-12) continue;
    b.set(OFFSETS[c * 3], OFFSETS[c * 3 + 1], OFFSETS[c * 3 + 2]).normalize();
    turns[j].premultiply(swing.setFromUnitVectors(a.normalize(), b));
    const palm = FOREARM_FINGERS[JOINT_NAMES[j]];
    if (palm) turns[j].premultiply(palmTwist(fingers[palm[0]], fingers[palm[1]], turns[j], b));
  }
  return turns;
}

// index and little finger bones, the forearm's turn so far, its SMPL direction -> the turn about that direction that
// takes the turned line from little finger to index, across the palm, to SMPL's (identity without both fingers)
function palmTwist(index: Object3D | null | undefined, little: Object3D | null | undefined, turn: Quaternion, axis: Vector3): Quaternion {
  const twist = new Quaternion();
  if (!index || !little) return twist;
  const across = index.getWorldPosition(new Vector3()).sub(little.getWorldPosition(new Vector3())).applyQuaternion(turn);
  across.addScaledVector(axis, -across.dot(axis));
  const want = PALM_ACROSS.clone().addScaledVector(axis, -PALM_ACROSS.dot(axis));
  if (across.lengthSq() < 1e-12 || want.lengthSq() < 1e-12) return twist;
  return twist.setFromUnitVectors(across.normalize(), want.normalize());
}

// object -> lowest world y of its meshes in the bind pose
function soleOf(root: Object3D, source: string): number {
  const box = new Box3();
  root.traverse((o) => {
    const m = o as Mesh;
    if (!m.isMesh) return;
    m.geometry.computeBoundingBox();
    box.union(
      m.geometry
        .boundingBox!.clone()
        .applyMatrix4((m as SkinnedMesh).isSkinnedMesh ? (m as SkinnedMesh).bindMatrix.clone().premultiply(m.parent!.matrixWorld) : m.matrixWorld),
    );
  });
  if (box.isEmpty()) throw new Error(`${source}: the file has no mesh`);
  return box.min.y;
}
