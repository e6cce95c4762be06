// A skinned GLB avatar whose skeleton uses SMPL joint names, on the stage, driven by 219-vector frames
// (the retargeting itself is src/motion/retarget.ts, shared with the GLB export).
import { Group, Mesh, Object3D, Vector3 } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { retarget } from '../motion/retarget.ts';

/** Anything the stage can show dancing: the skinned avatar or the stick figure. */
export interface Dancer {
  kind: 'avatar' | 'stick';
  object: Object3D;
  /** Shows frame `frame` of a flat [n * 219] world-space motion array. */
  pose(data: ArrayLike<number>, frame: number): void;
  /** World position of the pelvis after the last pose (for the camera). */
  pelvis(out: Vector3): Vector3;
}

/** Wraps a loaded glTF scene as a Dancer; `source` names the file in errors. */
export function avatarFromScene(scene: Object3D, source = 'avatar'): Dancer {
  const object = new Group();
  object.name = 'dancer';
  object.add(scene);
  scene.traverse((o) => {
    if ((o as Mesh).isMesh) { o.castShadow = true; o.frustumCulled = false; }
  });
  const rig = retarget(scene, source);
  return {
    kind: 'avatar',
    object,
    pose(data, frame) {
      rig.pose(data, frame);
      object.updateMatrixWorld(true);
    },
    pelvis(out) {
      return rig.bones[0]!.getWorldPosition(out);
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
