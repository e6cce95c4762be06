// Own avatars as people have them: Mixamo GLB and FBX, VRM 1.0 and 0.x, in a T-pose or an A-pose, facing +z or -z,
// in metres or centimetres, palms down or forward (fixtures built in tests/render/rig-fixtures.ts). A known SMPL pose
// must turn each limb bone of every rig to the same world direction as the SMPL skeleton's, and each palm to lie as
// SMPL's hand does; a rig that cannot be mapped, a broken VRM and an
// FBX without a skeleton must each give a message naming the file and what is missing.
import { type Object3D, PropertyBinding, type SkinnedMesh, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import { mixamoJointOf } from '../../src/motion/mixamo-bones.ts';
import { readPose } from '../../src/motion/pose.ts';
import { type Dancer, loadAvatar } from '../../src/render/avatar.ts';
import { type FixtureOptions, fbx, frameWith, glb, humanoid, type Key, MIXAMO, vertexOfBone, vrm0, vrm1 } from './rig-fixtures.ts';

// SMPL limb (joint -> the joint its bone points at) and the fixture bones standing for both ends
const LIMBS: [number, number, Key, Key][] = [
  [16, 18, 'leftUpperArm', 'leftLowerArm'],
  [18, 20, 'leftLowerArm', 'leftHand'],
  [20, 22, 'leftHand', 'leftMiddleProximal'],
  [17, 19, 'rightUpperArm', 'rightLowerArm'],
  [19, 21, 'rightLowerArm', 'rightHand'],
  [21, 23, 'rightHand', 'rightMiddleProximal'],
  [1, 4, 'leftUpperLeg', 'leftLowerLeg'],
  [4, 7, 'leftLowerLeg', 'leftFoot'],
  [2, 5, 'rightUpperLeg', 'rightLowerLeg'],
  [5, 8, 'rightLowerLeg', 'rightFoot'],
];

// SMPL wrist joint and the fixture's index and little finger bones of that hand
const PALMS: [number, Key, Key][] = [
  [20, 'leftIndexProximal', 'leftLittleProximal'],
  [21, 'rightIndexProximal', 'rightLittleProximal'],
];

// vector, SMPL pose, wrist joint -> the vector's part across SMPL's hand there (square to the wrist -> hand bone), unit
function acrossHand(v: Vector3, fk: ReturnType<typeof readPose>, wrist: number): Vector3 {
  const along = fk.position[wrist + 2].clone().sub(fk.position[wrist]).normalize();
  return v.addScaledVector(along, -v.dot(along)).normalize();
}

// dancer, its index and little finger bone names, SMPL pose, wrist -> the line across the rig's palm, little finger to index
const palmAcross = (d: Dancer, index: string, little: string, fk: ReturnType<typeof readPose>, wrist: number) =>
  acrossHand(node(d, index).getWorldPosition(new Vector3()).sub(node(d, little).getWorldPosition(new Vector3())), fk, wrist);

// SMPL pose, wrist joint -> the same line on SMPL's hand: +z at rest (palm down, thumb side forward), turned with the wrist
const smplPalmAcross = (fk: ReturnType<typeof readPose>, wrist: number) => acrossHand(new Vector3(0, 0, 1).applyQuaternion(fk.world[wrist]), fk, wrist);

// seeded random -> a frame with every joint rotated up to 0.7 rad
function randomFrame(seed: number): Float32Array {
  let s = seed;
  const rnd = () => ((s = (s * 16807) % 2147483647) / 2147483647) * 2 - 1;
  return frameWith(...Array.from({ length: 24 }, (_, j) => [j, [rnd(), rnd(), rnd()], 40 * rnd()] as [number, [number, number, number], number]));
}

const FRAMES: [string, Float32Array][] = [
  ['the rest pose', frameWith()],
  ['the left shoulder turned 70 deg', frameWith([16, [0.2, 0.4, 0.9], 70])],
  ['the right elbow bent 90 deg', frameWith([19, [0, 1, 0], 90])],
  ['the left hip raised 50 deg', frameWith([1, [1, 0, 0], -50])],
  ['the right knee bent 80 deg', frameWith([5, [1, 0.1, 0], 80])],
  ['a random pose', randomFrame(11)],
];

// dancer, file's bone name -> the node that name became (loaders sanitise names: `mixamorig:Hips` -> `mixamorigHips`)
function node(d: Dancer, name: string): Object3D {
  const o = d.object.getObjectByName(PropertyBinding.sanitizeNodeName(name));
  if (!o) throw new Error(`no node ${name}`);
  return o;
}

interface Case {
  file: string;
  bytes: () => ArrayBuffer;
  name: (k: Key) => string;
  opts: FixtureOptions;
}

const mixamo = (prefix: string) => (k: Key) => `${prefix}${MIXAMO[k]}`;
const CASES: Case[] = [
  {
    file: 'mixamo-t.glb',
    name: mixamo('mixamorig:'),
    opts: { pose: 'T', twisted: true },
    bytes() {
      return glb(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'mixamo-a-cm-back-palms-forward.glb',
    name: mixamo('mixamorig1:'),
    opts: { pose: 'A', facing: -1, units: 100, twisted: true, palms: 'forward' },
    bytes() {
      return glb(humanoid({ ...this.opts, name: this.name }), {}, 100);
    },
  },
  {
    file: 'bare-names-a.glb',
    name: mixamo(''),
    opts: { pose: 'A', twisted: true },
    bytes() {
      return glb(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'mixamo-t-cm-binary.fbx', // as Mixamo's downloads are: binary, in centimetres
    name: mixamo('mixamorig:'),
    opts: { pose: 'T', units: 100 },
    bytes() {
      return fbx(humanoid({ ...this.opts, name: this.name }), true, 100, 'binary');
    },
  },
  {
    file: 'mixamo-a-palms-forward-ascii.fbx',
    name: mixamo('mixamorig:'),
    opts: { pose: 'A', palms: 'forward' },
    bytes() {
      return fbx(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'vrm1-t.vrm',
    name: (k) => `J_${k}`,
    opts: { pose: 'T', twisted: true, omit: ['upperChest'] },
    bytes() {
      return vrm1(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'vrm1-a-palms-forward.vrm',
    name: (k) => `J_${k}`,
    opts: { pose: 'A', twisted: true, palms: 'forward' },
    bytes() {
      return vrm1(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'vrm0-t.vrm',
    name: (k) => `J_Bip_${k}`,
    opts: { pose: 'T', facing: -1 },
    bytes() {
      return vrm0(humanoid({ ...this.opts, name: this.name }));
    },
  },
  {
    file: 'vrm0-a.vrm',
    name: (k) => `J_Bip_${k}`,
    opts: { pose: 'A', facing: -1, twisted: true },
    bytes() {
      return vrm0(humanoid({ ...this.opts, name: this.name }));
    },
  },
];

describe("own avatars: every limb bone turns to the SMPL skeleton's world direction", () => {
  for (const c of CASES) {
    it(`${c.file}`, async () => {
      const dancer = await loadAvatar(c.bytes(), c.file);
      for (const [label, frame] of FRAMES) {
        dancer.pose(frame, 0);
        const fk = readPose(frame, 0);
        for (const [j, k, from, to] of LIMBS) {
          const want = fk.position[k].clone().sub(fk.position[j]).normalize();
          const got = node(dancer, c.name(to))
            .getWorldPosition(new Vector3())
            .sub(node(dancer, c.name(from)).getWorldPosition(new Vector3()))
            .normalize();
          expect(got.angleTo(want), `${c.file}, ${label}: bone ${from} -> ${to}`).toBeLessThan(1e-3);
        }
        for (const [wrist, index, little] of PALMS) {
          // the forearm takes the turn about its length: the hand's own bend (SMPL's wrist joint is not on the forearm's line) leaves 0.7 deg
          expect(palmAcross(dancer, c.name(index), c.name(little), fk, wrist).angleTo(smplPalmAcross(fk, wrist)), `${c.file}, ${label}: ${index}`).toBeLessThan(
            0.02,
          );
        }
      }
    });
  }

  it("keeps the rig's own palm lie when it has no finger bones it knows: a quarter turn off SMPL's on a palms-forward rig", async () => {
    const name = (k: Key) => (/Index|Little/.test(k) ? `Extra_${k}` : `mixamorig:${MIXAMO[k]}`);
    const dancer = await loadAvatar(glb(humanoid({ pose: 'A', palms: 'forward', name })), 'unknown-fingers.glb');
    const frame = frameWith([19, [0, 1, 0], 90]);
    dancer.pose(frame, 0);
    const fk = readPose(frame, 0);
    for (const [wrist, index, little] of PALMS) {
      expect(palmAcross(dancer, name(index), name(little), fk, wrist).angleTo(smplPalmAcross(fk, wrist)), index).toBeGreaterThan(Math.PI / 2 - 0.05);
    }
  });

  it('stands every rig on the floor at a human size, in metres, with the skin following the bones', async () => {
    for (const c of CASES) {
      const dancer = await loadAvatar(c.bytes(), c.file);
      const mesh = dancer.object.getObjectByProperty('isSkinnedMesh', true) as SkinnedMesh;
      dancer.pose(frameWith(), 0);
      const v = new Vector3();
      const ys: number[] = [];
      for (let i = 0; i < mesh.geometry.getAttribute('position').count; i++) ys.push(mesh.getVertexPosition(i, v).applyMatrix4(mesh.matrixWorld).y);
      // the sole triangles on the floor (within the few mm the legs turn to SMPL's rest direction)
      expect(Math.abs(Math.min(...ys)), c.file).toBeLessThan(0.01);
      const head = node(dancer, c.name('head')).getWorldPosition(new Vector3());
      expect(head.y, c.file).toBeGreaterThan(1.3);
      expect(head.y, c.file).toBeLessThan(1.7);
      // the vertex on the left hand's middle knuckle stays 2 cm (fixture units scaled to metres) from that bone
      dancer.pose(frameWith([16, [0.2, 0.4, 0.9], 70]), 0);
      const bones = humanoid({ ...c.opts, name: c.name });
      const i = bones.findIndex((b) => b.key === 'leftMiddleProximal');
      const knuckle = node(dancer, c.name('leftMiddleProximal')).getWorldPosition(new Vector3());
      expect(mesh.getVertexPosition(vertexOfBone(bones, i), v).applyMatrix4(mesh.matrixWorld).distanceTo(knuckle), c.file).toBeCloseTo(0.02, 3);
      expect(knuckle.y, c.file).toBeGreaterThan(1.6); // the arm swung up
    }
  });

  it('turns a VRM 0.x (facing -z) and a Mixamo rig facing -z to face +z like SMPL: the left hand ends at +x', async () => {
    for (const c of CASES.filter((k) => k.opts.facing === -1)) {
      const dancer = await loadAvatar(c.bytes(), c.file);
      dancer.pose(frameWith(), 0);
      expect(node(dancer, c.name('leftHand')).getWorldPosition(new Vector3()).x, c.file).toBeGreaterThan(0.5);
      const foot = node(dancer, c.name('leftFoot')).getWorldPosition(new Vector3());
      expect(node(dancer, c.name('leftToes')).getWorldPosition(new Vector3()).z - foot.z, c.file).toBeGreaterThan(0.05);
    }
  });
});

describe('own avatars that cannot dance get a clear message', () => {
  it('maps Mixamo names with and without the prefix', () => {
    expect(mixamoJointOf('mixamorig:Hips')).toBe(0);
    expect(mixamoJointOf('mixamorig1:LeftArm')).toBe(16);
    expect(mixamoJointOf('mixamorigRightHand')).toBe(21);
    expect(mixamoJointOf('LeftToeBase')).toBe(10);
    expect(mixamoJointOf('Hips_end')).toBe(-1);
  });

  it('names the missing Mixamo bones', async () => {
    const bytes = glb(humanoid({ name: mixamo('mixamorig:'), omit: ['leftLowerArm', 'leftHand', 'leftMiddleProximal'] }));
    await expect(loadAvatar(bytes, 'one-arm.glb')).rejects.toThrow(/^one-arm\.glb: the skeleton has no LeftForeArm, LeftHand bones \(read as Mixamo names/);
  });

  it('names the missing joints of a rig with unknown bone names', async () => {
    const bytes = glb(humanoid({ name: (k) => `Bone_${k}` }));
    await expect(loadAvatar(bytes, 'custom.glb')).rejects.toThrow(
      /^custom\.glb: the skeleton has no pelvis, left_hip, right_hip, spine1, .*, right_wrist bones \(read as SMPL joint names; .*Mixamo names or a VRM humanoid/,
    );
  });

  it('names the missing bones of a VRM humanoid', async () => {
    const bytes = vrm1(humanoid({ name: (k) => `J_${k}` }), ['leftHand']);
    await expect(loadAvatar(bytes, 'no-hand.vrm')).rejects.toThrow(/^no-hand\.vrm: the VRM 1\.0 humanoid has no leftHand bone \(required by VRM\)/);
  });

  it('says a broken VRM, a .vrm without VRM and a broken FBX cannot be read', async () => {
    const whole = new Uint8Array(vrm1(humanoid()));
    const cut = whole.slice(0, whole.length - 200);
    new DataView(cut.buffer).setUint32(8, cut.length, true);
    await expect(loadAvatar(cut.buffer, 'cut.vrm')).rejects.toThrow(/^cut\.vrm: not a readable VRM 1\.0 file \(/);
    await expect(loadAvatar(glb(humanoid({ name: mixamo('mixamorig:') })), 'plain.vrm')).rejects.toThrow(/^plain\.vrm: not a VRM file/);
    const junk = new Uint8Array(200);
    junk.set(new TextEncoder().encode('Kaydara FBX Binary  \0'));
    await expect(loadAvatar(junk.buffer, 'junk.fbx')).rejects.toThrow(/^junk\.fbx: not a readable FBX file \(/);
  });

  it('takes the binary FBX fixture as binary, with compressed arrays, and the ASCII one as text', () => {
    const bin = new Uint8Array(fbx(humanoid({ name: mixamo('mixamorig:') }), true, 100, 'binary'));
    expect(new TextDecoder().decode(bin.subarray(0, 21))).toBe('Kaydara FBX Binary  \0');
    // a double array ('d', length, encoding 1 = zlib, byte count) whose bytes start with a zlib header (0x78)
    const view = new DataView(bin.buffer);
    const zlibArray = (i: number) => bin[i] === 100 && view.getUint32(i + 5, true) === 1 && bin[i + 13] === 0x78;
    expect(bin.some((_, i) => i + 14 < bin.length && zlibArray(i))).toBe(true);
    const text = new TextDecoder().decode(fbx(humanoid({ name: mixamo('mixamorig:') })));
    expect(text.startsWith('; FBX 7.4.0 project file')).toBe(true);
  });

  it('says an FBX without a skeleton has no skinned body', async () => {
    await expect(loadAvatar(fbx(humanoid({ name: mixamo('mixamorig:') }), false), 'statue.fbx')).rejects.toThrow(/^statue\.fbx: no skinned mesh in the file/);
    const binary = fbx(humanoid({ name: mixamo('mixamorig:') }), false, 1, 'binary');
    await expect(loadAvatar(binary, 'statue-binary.fbx')).rejects.toThrow(/^statue-binary\.fbx: no skinned mesh in the file/);
  });
});
