// The committed avatar and the retargeting: bones follow SMPL forward kinematics, for our GLB and for a user rig.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { Bone, BufferAttribute, BufferGeometry, Group, Matrix4, MeshBasicMaterial, Quaternion, Skeleton, SkinnedMesh, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import { readPose } from '../../src/motion/pose.ts';
import { SMPL_SOLE_Y } from '../../src/motion/rest.ts';
import { JOINT_NAMES, NUM_JOINTS, OFFSETS, PARENTS } from '../../src/motion/skeleton.ts';
import { smplJointOf } from '../../src/motion/smpl-bones.ts';
import { avatarFromScene, loadAvatar } from '../../src/render/avatar.ts';
import { createStickFigure } from '../../src/render/stick.ts';

const GLB = resolve(__dirname, '../../public/avatar.glb');

// seeded random -> one frame of 219 floats with random joint rotations (up to `amp` rad) and a translation
function randomFrame(seed: number, amp = 0.8): Float32Array {
  let s = seed;
  const rnd = () => ((s = (s * 16807) % 2147483647) / 2147483647) * 2 - 1;
  const f = new Float32Array(219);
  const m = new Matrix4();
  for (let j = 0; j < 24; j++) {
    const axis = new Vector3(rnd(), rnd(), rnd()).normalize();
    m.makeRotationAxis(axis, amp * rnd());
    const e = m.elements; // column-major
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) f[j * 9 + r * 3 + c] = e[c * 4 + r];
  }
  f.set([0.3 * rnd(), -SMPL_SOLE_Y + 0.05 * rnd(), 0.3 * rnd()], 216);
  return f;
}

// dancer object -> world position of the bone named `name`
function boneWorld(root: Group | ReturnType<typeof createStickFigure>['object'], name: string): Vector3 {
  const b = root.getObjectByName(name);
  if (!b) throw new Error(`no bone ${name}`);
  return b.getWorldPosition(new Vector3());
}

describe('public/avatar.glb', () => {
  const bytes = readFileSync(GLB);

  it('is a small GLB with one skinned body bound to the 24 SMPL joints', async () => {
    expect(bytes.byteLength).toBeLessThan(2_000_000);
    expect(bytes.readUInt32LE(0)).toBe(0x46546c67);
    const dancer = await loadAvatar(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), 'avatar.glb');
    const meshes: SkinnedMesh[] = [];
    dancer.object.traverse((o) => {
      if ((o as SkinnedMesh).isSkinnedMesh) meshes.push(o as SkinnedMesh);
    });
    expect(meshes).toHaveLength(1);
    expect(meshes[0].skeleton.bones.map((b) => b.name)).toEqual([...JOINT_NAMES]);
    const w = meshes[0].geometry.getAttribute('skinWeight');
    for (let i = 0; i < w.count; i += 97) expect(w.getX(i) + w.getY(i) + w.getZ(i) + w.getW(i)).toBeCloseTo(1, 5);
  });

  it('puts every joint where SMPL forward kinematics says, for random poses', async () => {
    const dancer = await loadAvatar(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
    for (const seed of [1, 7, 42]) {
      const frame = randomFrame(seed);
      dancer.pose(frame, 0);
      const fk = readPose(frame, 0);
      for (let j = 0; j < NUM_JOINTS; j++) {
        expect(boneWorld(dancer.object as Group, JOINT_NAMES[j]).distanceTo(fk.position[j])).toBeLessThan(1e-4);
      }
      expect(dancer.pelvis(new Vector3()).distanceTo(fk.position[0])).toBeLessThan(1e-4);
    }
  });

  it('skins the mesh: the rest pose stands on the floor and a raised arm moves the hand vertices up', async () => {
    const dancer = await loadAvatar(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength));
    const mesh = dancer.object.getObjectByProperty('type', 'SkinnedMesh') as SkinnedMesh;
    const rest = new Float32Array(219);
    for (let j = 0; j < 24; j++) rest.set([1, 0, 0, 0, 1, 0, 0, 0, 1], j * 9);
    rest.set([0, -SMPL_SOLE_Y, 0], 216);
    const skinned = () => {
      mesh.updateMatrixWorld(true);
      const v = new Vector3(),
        out: Vector3[] = [];
      for (let i = 0; i < mesh.geometry.getAttribute('position').count; i += 7) out.push(mesh.getVertexPosition(i, v).applyMatrix4(mesh.matrixWorld).clone());
      return out;
    };
    dancer.pose(rest, 0);
    const a = skinned();
    expect(Math.min(...a.map((p) => p.y))).toBeCloseTo(0, 2);
    expect(Math.max(...a.map((p) => p.y))).toBeGreaterThan(1.55);
    // rotate the left shoulder +90 deg about z: the left arm (x > 0.5) swings up to y > 1.7
    const up = rest.slice();
    up.set([0, -1, 0, 1, 0, 0, 0, 0, 1], 16 * 9);
    dancer.pose(up, 0);
    const b = skinned();
    const handIdx = a.map((p, i) => (p.x > 0.65 ? i : -1)).filter((i) => i >= 0);
    expect(handIdx.length).toBeGreaterThan(20);
    for (const i of handIdx) expect(b[i].y).toBeGreaterThan(1.7);
  });
});

describe('retargeting a user GLB skeleton (SMPL add-on names, non-identity rests)', () => {
  // SMPL skeleton built with random bone rest rotations, scaled by 1.1, under an extra armature node
  function userRig(style: 'addon' | 'lower'): Group {
    const scale = 1.1;
    const rest = Array.from({ length: 24 }, (_, j) => new Quaternion().setFromAxisAngle(new Vector3(1, j % 3, 2).normalize(), 0.3 + 0.1 * j));
    const worldRest: Quaternion[] = [];
    const bones: Bone[] = [];
    const toAddon = (n: string) =>
      n
        .replace(/^left_/, 'L_')
        .replace(/^right_/, 'R_')
        .replace(/^./, (c) => c.toUpperCase())
        .replace(/_(.)/g, (m) => m.toUpperCase());
    for (let j = 0; j < 24; j++) {
      const b = new Bone();
      b.name = style === 'addon' ? `m_avg_${toAddon(JOINT_NAMES[j])}` : JOINT_NAMES[j];
      worldRest[j] = rest[j];
      const p = PARENTS[j];
      const off = new Vector3(OFFSETS[j * 3], OFFSETS[j * 3 + 1], OFFSETS[j * 3 + 2]).multiplyScalar(scale);
      if (p < 0) {
        b.position.copy(off.add(new Vector3(0, -SMPL_SOLE_Y * scale, 0)));
        b.quaternion.copy(rest[j]);
      } else {
        const inv = worldRest[p].clone().invert();
        b.position.copy(off.applyQuaternion(inv));
        b.quaternion.copy(inv.multiply(rest[j]));
        bones[p].add(b);
      }
      bones.push(b);
    }
    const geo = new BufferGeometry();
    geo.setAttribute('position', new BufferAttribute(new Float32Array([0, 0, 0, 0.1, 1.8 * scale, 0, -0.1, 0.9, 0]), 3));
    geo.setAttribute('skinIndex', new BufferAttribute(new Uint16Array(12), 4));
    geo.setAttribute('skinWeight', new BufferAttribute(new Float32Array([1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0]), 4));
    const mesh = new SkinnedMesh(geo, new MeshBasicMaterial());
    const armature = new Group();
    armature.add(bones[0], mesh);
    armature.updateMatrixWorld(true);
    mesh.bind(new Skeleton(bones));
    const root = new Group();
    root.add(armature);
    return root;
  }

  it('maps both SMPL naming styles', () => {
    expect(smplJointOf('Pelvis')).toBe(0);
    expect(smplJointOf('L_Hip')).toBe(1);
    expect(smplJointOf('m_avg_R_Collar')).toBe(14);
    expect(smplJointOf('left_wrist')).toBe(20);
    expect(smplJointOf('Spine3')).toBe(9);
    expect(smplJointOf('tail')).toBe(-1);
  });

  for (const style of ['addon', 'lower'] as const) {
    it(`drives a ${style}-named rig so its joints follow scaled SMPL FK and bones rotate on top of their rest`, () => {
      const rig = userRig(style);
      const boneByJoint: Bone[] = [];
      rig.traverse((o) => {
        if ((o as Bone).isBone) boneByJoint[smplJointOf(o.name)] = o as Bone;
      });
      expect(boneByJoint.filter(Boolean)).toHaveLength(24);
      const dancer = avatarFromScene(rig, 'user.glb');
      const frame = randomFrame(5);
      dancer.pose(frame, 0);
      const fk = readPose(frame, 0);
      const pelvisRest = new Vector3(OFFSETS[0], OFFSETS[1] - SMPL_SOLE_Y, OFFSETS[2]);
      for (let j = 0; j < NUM_JOINTS; j++) {
        // user rig is SMPL scaled by 1.1 about the floor, so joints = 1.1 * (FK relative to the rest pelvis) + 1.1 * rest pelvis
        const expected = fk.position[j]
          .clone()
          .sub(fk.position[0])
          .multiplyScalar(1.1)
          .add(fk.position[0].clone().sub(pelvisRest).multiplyScalar(1.1))
          .add(pelvisRest.clone().multiplyScalar(1.1));
        expect(boneByJoint[j].getWorldPosition(new Vector3()).distanceTo(expected)).toBeLessThan(1e-3);
      }
      // and each bone's world rotation is the SMPL world rotation on top of its rest world rotation
      const q = new Quaternion();
      for (const j of [0, 4, 18]) {
        const want = fk.world[j].clone().multiply(new Quaternion().setFromAxisAngle(new Vector3(1, j % 3, 2).normalize(), 0.3 + 0.1 * j));
        expect(Math.abs(boneByJoint[j].getWorldQuaternion(q).dot(want))).toBeCloseTo(1, 5);
      }
    });
  }

  it('rejects a GLB without a mappable skeleton or without a skinned body, naming the file', () => {
    const g = new Group();
    const b = new Bone();
    b.name = 'Hips';
    g.add(b);
    expect(() => avatarFromScene(g, 'bones.glb')).toThrow(/bones\.glb: no skinned mesh/);
    const geo = new BufferGeometry();
    geo.setAttribute('position', new BufferAttribute(new Float32Array(9), 3));
    geo.setAttribute('skinIndex', new BufferAttribute(new Uint16Array(12), 4));
    geo.setAttribute('skinWeight', new BufferAttribute(new Float32Array(12).fill(0.25), 4));
    const mesh = new SkinnedMesh(geo, new MeshBasicMaterial());
    g.add(mesh);
    mesh.bind(new Skeleton([b]));
    // its one bone is named like Mixamo's pelvis, so the message names the Mixamo bones it lacks
    expect(() => avatarFromScene(g, 'robot.glb')).toThrow(/robot\.glb: the skeleton has no LeftUpLeg, RightUpLeg, Spine, .* bones \(read as Mixamo names/);
  });
});

describe('stick figure', () => {
  it('places its joint spheres at the FK positions', () => {
    const stick = createStickFigure();
    const frame = randomFrame(3);
    stick.pose(frame, 0);
    const fk = readPose(frame, 0);
    expect(stick.pelvis(new Vector3()).distanceTo(fk.position[0])).toBeLessThan(1e-6);
    const spheres = stick.object.children.slice(0, 24);
    spheres.forEach((s, j) => expect(s.position.distanceTo(fk.position[j])).toBeLessThan(1e-6));
  });
});
