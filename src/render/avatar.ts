// A skinned GLB avatar whose skeleton uses SMPL joint names, driven by 219-vector frames (retargeted by world-space rest).
import { Bone, Box3, Group, Mesh, Object3D, Quaternion, SkinnedMesh, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { JOINT_NAMES, NUM_JOINTS, OFFSETS } from '../motion/skeleton.ts';
import { createPose, readPose, SMPL_SOLE_Y, type FramePose } from './pose.ts';

/** Anything the stage can show dancing: the skinned avatar or the stick figure. */
export interface Dancer {
  kind: 'avatar' | 'stick';
  object: Object3D;
  /** Shows frame `frame` of a flat [n * 219] world-space motion array. */
  pose(data: ArrayLike<number>, frame: number): void;
  /** World position of the pelvis after the last pose (for the camera). */
  pelvis(out: Vector3): Vector3;
}

/** Bone name -> SMPL joint index, for `pelvis`/`left_hip` style and SMPL add-on `Pelvis`/`L_Hip` (also `m_avg_L_Hip`). */
export function smplJointOf(boneName: string): number {
  let n = boneName.replace(/^.*[:|]/, '').replace(/^[mf]_avg_/i, '').toLowerCase().replace(/[\s.-]/g, '_');
  n = n.replace(/^l_/, 'left_').replace(/^r_/, 'right_');
  return JOINT_NAMES.indexOf(n);
}

interface Binding {
  bones: (Bone | null)[];
  restWorld: Quaternion[];
  pelvisRest: Vector3;
  scale: number;
}

// loaded scene -> one bone per SMPL joint (the first bone of that name) or throws naming what is missing
function bindSkeleton(root: Object3D, source: string): Binding {
  let skinned = false;
  root.traverse((o) => { skinned ||= !!(o as SkinnedMesh).isSkinnedMesh; });
  if (!skinned) throw new Error(`${source}: no skinned mesh in the file (a body skinned to SMPL-named bones is needed)`);
  const bones: (Bone | null)[] = new Array(NUM_JOINTS).fill(null);
  root.traverse((o) => {
    if ((o as Bone).isBone) {
      const j = smplJointOf(o.name);
      if (j >= 0 && !bones[j]) bones[j] = o as Bone;
    }
  });
  const missing = JOINT_NAMES.filter((_, j) => !bones[j] && ['pelvis', 'spine1', 'left_hip', 'right_hip', 'head'].includes(JOINT_NAMES[j]));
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

const tq = new Quaternion();
const pq = new Quaternion();
const tp = new Vector3();

/** Wraps a loaded glTF scene as a Dancer; `source` names the file in errors. */
export function avatarFromScene(scene: Object3D, source = 'avatar'): Dancer {
  const object = new Group();
  object.name = 'dancer';
  object.add(scene);
  scene.traverse((o) => {
    if ((o as Mesh).isMesh) { o.castShadow = true; o.frustumCulled = false; }
  });
  const bind = bindSkeleton(scene, source);
  const pose: FramePose = createPose();
  const pelvisOffset = new Vector3(OFFSETS[0], OFFSETS[1] - SMPL_SOLE_Y, OFFSETS[2]);
  return {
    kind: 'avatar',
    object,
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
      object.updateMatrixWorld(true);
    },
    pelvis(out) {
      return bind.bones[0]!.getWorldPosition(out);
    },
  };
}

/** Loads a GLB (URL or bytes) and binds it; throws a clear error naming `source` on a bad file. */
export async function loadAvatar(input: string | ArrayBuffer, source = typeof input === 'string' ? input : 'avatar file'): Promise<Dancer> {
  const loader = new GLTFLoader();
  let gltf;
  try {
    gltf = typeof input === 'string' ? await loader.loadAsync(input) : await loader.parseAsync(input, '');
  } catch (e) {
    throw new Error(`${source}: not a readable glTF/GLB file (${(e as Error).message ?? e})`);
  }
  return avatarFromScene(gltf.scene, source);
}
