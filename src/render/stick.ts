// Fallback dancer: a stick figure of the SMPL skeleton (spheres at joints, cylinders along bones).
import { CylinderGeometry, Group, Mesh, MeshStandardMaterial, Quaternion, SphereGeometry, Vector3 } from 'three';
import { createPose, readPose } from '../motion/pose.ts';
import { NUM_JOINTS, PARENTS } from '../motion/skeleton.ts';
import type { Dancer } from './avatar.ts';

const UP = new Vector3(0, 1, 0);

/** A stick-figure Dancer (used when the avatar cannot be loaded). */
export function createStickFigure(color = 0x4f6bed): Dancer {
  const object = new Group();
  object.name = 'dancer';
  const material = new MeshStandardMaterial({ color, roughness: 0.5 });
  const joints = Array.from({ length: NUM_JOINTS }, (_, j) => addMesh(object, new SphereGeometry(j === 15 ? 0.1 : 0.035, 16, 12), material));
  const bones = PARENTS.map((p) => (p < 0 ? null : addMesh(object, new CylinderGeometry(0.03, 0.03, 1, 10), material)));
  const pose = createPose();
  const dir = new Vector3();
  const q = new Quaternion();
  return {
    kind: 'stick',
    object,
    pose(data, frame) {
      readPose(data, frame, pose);
      for (let j = 0; j < NUM_JOINTS; j++) {
        joints[j].position.copy(pose.position[j]);
        const bone = bones[j];
        if (!bone) continue;
        // cylinder from parent joint to this joint
        const a = pose.position[PARENTS[j]],
          b = pose.position[j];
        dir.subVectors(b, a);
        const len = Math.max(dir.length(), 1e-4);
        bone.position.addVectors(a, b).multiplyScalar(0.5);
        bone.quaternion.copy(q.setFromUnitVectors(UP, dir.divideScalar(len)));
        bone.scale.set(1, len, 1);
      }
    },
    pelvis(out) {
      return out.copy(pose.position[0]);
    },
  };
}

// (parent, geometry, material) -> a shadow-casting mesh added to parent
function addMesh(parent: Group, geometry: SphereGeometry | CylinderGeometry, material: MeshStandardMaterial): Mesh {
  const mesh = new Mesh(geometry, material);
  mesh.castShadow = true;
  parent.add(mesh);
  return mesh;
}
