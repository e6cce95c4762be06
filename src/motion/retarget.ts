// Retargeting: a skinned scene whose skeleton uses SMPL joint names, driven by 219-vector frames. Each bone takes the
// SMPL world rotation (src/motion/pose.ts, i.e. fk.ts) on top of its own rest world rotation; the pelvis takes the SMPL
// pelvis position, scaled by the ratio of rest pelvis heights above the sole. Used by the renderer and the GLB export.
import { Box3, Quaternion, Vector3, type Bone, type Mesh, type Object3D, type SkinnedMesh } from 'three';
import { createPose, readPose, type FramePose } from './pose.ts';
import { SMPL_SOLE_Y } from './rest.ts';
import { JOINT_NAMES, NUM_JOINTS, OFFSETS } from './skeleton.ts';
import { smplNodes } from './smpl-bones.ts';

/** A bound scene: its SMPL bones (null where it has none) and how to pose them. */
export interface Retarget {
  /** bone per SMPL joint, in SMPL order */
  bones: (Bone | null)[];
  /** poses the bones with frame `frame` of a flat [n * 219] world-space motion array */
  pose(data: ArrayLike<number>, frame: number): void;
}

const REQUIRED = ['pelvis', 'spine1', 'left_hip', 'right_hip', 'head'];

/** (scene, name for errors) -> the scene bound to SMPL, its rest pose stood on the floor (the scene's y moves); throws
 * naming `source` when there is no skinned mesh, a required bone is missing or the avatar cannot be sized. */
export function retarget(root: Object3D, source = 'avatar'): Retarget {
  const bind = bindSkeleton(root, source);
  const pose: FramePose = createPose();
  const pelvisOffset = new Vector3(OFFSETS[0], OFFSETS[1] - SMPL_SOLE_Y, OFFSETS[2]);
  const tq = new Quaternion(), pq = new Quaternion(), tp = new Vector3();
  return {
    bones: bind.bones,
    pose(data, frame) {
      readPose(data, frame, pose);
      for (let j = 0; j < NUM_JOINTS; j++) {
        const bone = bind.bones[j];
        if (!bone) continue;
        // world target = SMPL world rotation applied on top of the bone's rest world rotation
        tq.multiplyQuaternions(pose.world[j], bind.restWorld[j]);
        bone.parent!.updateWorldMatrix(true, false);
        bone.parent!.getWorldQuaternion(pq);
        bone.quaternion.copy(pq.invert().multiply(tq));
        if (j === 0) {
          // SMPL pelvis (floor-relative) scaled to the avatar, then into the pelvis parent's frame
          tp.copy(pose.position[0]).sub(pelvisOffset).multiplyScalar(bind.scale).add(bind.pelvisRest);
          bone.position.copy(bone.parent!.worldToLocal(tp));
        }
      }
      root.updateMatrixWorld(true);
    },
  };
}

interface Binding {
  bones: (Bone | null)[];
  restWorld: Quaternion[];
  pelvisRest: Vector3;
  scale: number;
}

// loaded scene -> one bone per SMPL joint (the first bone of that name), rest rotations, scale; or throws naming what is missing
function bindSkeleton(root: Object3D, source: string): Binding {
  let skinned = false;
  root.traverse((o) => { skinned ||= !!(o as SkinnedMesh).isSkinnedMesh; });
  if (!skinned) throw new Error(`${source}: no skinned mesh in the file (a body skinned to SMPL-named bones is needed)`);
  const bones = smplNodes(root) as (Bone | null)[];
  const missing = JOINT_NAMES.filter((n, j) => !bones[j] && REQUIRED.includes(n));
  if (missing.length) throw new Error(`${source}: the skeleton has no ${missing.join(', ')} bone (SMPL joint names expected)`);
  root.updateMatrixWorld(true);
  const restWorld = bones.map((b) => (b ? b.getWorldQuaternion(new Quaternion()) : new Quaternion()));
  const pelvisRest = bones[0]!.getWorldPosition(new Vector3());
  const sole = soleOf(root, source);
  // scale SMPL translations by the ratio of pelvis heights above the sole
  const scale = (pelvisRest.y - sole) / (OFFSETS[1] - SMPL_SOLE_Y);
  if (!(scale > 0.05 && scale < 50)) throw new Error(`${source}: cannot size the avatar (pelvis ${pelvisRest.y.toFixed(3)} vs sole ${sole.toFixed(3)})`);
  root.position.y -= sole; // stand the rest pose on the floor
  root.updateMatrixWorld(true);
  return { bones, restWorld, pelvisRest: bones[0]!.getWorldPosition(new Vector3()), scale };
}

// object -> lowest world y of its meshes in the bind pose
function soleOf(root: Object3D, source: string): number {
  const box = new Box3();
  root.traverse((o) => {
    const m = o as Mesh;
    if (!m.isMesh) return;
    m.geometry.computeBoundingBox();
    box.union(m.geometry.boundingBox!.clone().applyMatrix4((m as SkinnedMesh).isSkinnedMesh ? (m as SkinnedMesh).bindMatrix.clone().premultiply(m.parent!.matrixWorld) : m.matrixWorld));
  });
  if (box.isEmpty()) throw new Error(`${source}: the file has no mesh`);
  return box.min.y;
}
