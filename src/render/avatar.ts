// A skinned avatar (GLB with SMPL or Mixamo bone names, VRM 0.x / 1.0, Mixamo FBX) on the stage, driven by 219-vector
// frames (reading the file is src/render/avatar-file.ts; the retargeting is src/motion/retarget.ts, shared with the
// GLB export).
import { Group, type Mesh, type Object3D, type Vector3 } from 'three';
import { type RigOptions, retarget } from '../motion/retarget.ts';
import { readAvatarFile } from './avatar-file.ts';
import { type CpuSkin, skinOnCpu } from './cpu-skin.ts';

/** Anything the stage can show dancing: the skinned avatar or the stick figure. */
export interface Dancer {
  kind: 'avatar' | 'stick';
  object: Object3D;
  /** Shows frame `frame` of a flat [n * 219] world-space motion array. */
  pose(data: ArrayLike<number>, frame: number): void;
  /** World position of the pelvis after the last pose (for the camera). */
  pelvis(out: Vector3): Vector3;
  /** From now on skins its body on the CPU, drawing that share of its triangles (src/render/cpu-skin.ts: cheaper
   * where WebGL runs in software). */
  skinOnCpu?(triangles?: number): Promise<void>;
}

/** Wraps a loaded scene as a Dancer; `source` names the file in errors, `rig` says how its bones are found. */
export function avatarFromScene(scene: Object3D, source = 'avatar', rig: RigOptions = {}): Dancer {
  const object = new Group();
  object.name = 'dancer';
  object.add(scene);
  scene.traverse((o) => {
    if ((o as Mesh).isMesh) {
      o.castShadow = true;
      o.frustumCulled = false;
    }
  });
  const bound = retarget(scene, source, rig);
  let cpu: CpuSkin | null = null;
  return {
    kind: 'avatar',
    object,
    pose(data, frame) {
      bound.pose(data, frame); // updates the scene's world matrices (the wrapping group never moves)
      cpu?.update();
    },
    pelvis(out) {
      return bound.bones[0]!.getWorldPosition(out);
    },
    skinOnCpu(triangles = 1) {
      object.updateMatrixWorld(true);
      cpu ??= skinOnCpu(object, triangles);
      cpu.update();
      return cpu.thinned;
    },
  };
}

/** Loads an avatar file (URL or bytes: GLB, VRM or FBX) and binds it; throws a clear error naming `source` on a bad
 * file or a rig that cannot be mapped. */
export async function loadAvatar(input: string | ArrayBuffer, source = typeof input === 'string' ? input : 'avatar file'): Promise<Dancer> {
  let bytes = input;
  if (typeof bytes === 'string') {
    const res = await fetch(bytes);
    if (!res.ok) throw new Error(`${source}: HTTP ${res.status}`);
    bytes = await res.arrayBuffer();
  }
  const file = await readAvatarFile(bytes, source);
  return avatarFromScene(file.scene, source, file.rig);
}
