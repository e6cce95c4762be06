// Humanoid avatar files built in code for the rig tests: one small skeleton (not SMPL's proportions) in a T-pose or an
// A-pose, palms down or forward, facing +z or -z, in metres or centimetres, written as a GLB (optionally with the VRM 1.0 VRMC_vrm or the
// VRM 0.x VRM extension) or as an FBX, ASCII or binary. Every bone carries one small triangle of the body, skinned to it alone.
import { Matrix4, Quaternion, Vector3 } from 'three';
import { SMPL_SOLE_Y } from '../../src/motion/rest.ts';
import { type FbxNode, type FbxValue, fbxBytes } from './fbx-writer.ts';

/** The fixture's bones, named by their VRM humanoid names, parents first. */
export const KEYS = [
  'hips',
  'spine',
  'chest',
  'upperChest',
  'neck',
  'head',
  'leftShoulder',
  'leftUpperArm',
  'leftLowerArm',
  'leftHand',
  'leftMiddleProximal',
  'leftIndexProximal',
  'leftLittleProximal',
  'rightShoulder',
  'rightUpperArm',
  'rightLowerArm',
  'rightHand',
  'rightMiddleProximal',
  'rightIndexProximal',
  'rightLittleProximal',
  'leftUpperLeg',
  'leftLowerLeg',
  'leftFoot',
  'leftToes',
  'rightUpperLeg',
  'rightLowerLeg',
  'rightFoot',
  'rightToes',
] as const;
export type Key = (typeof KEYS)[number];

const PARENT: Record<Key, Key | null> = {
  hips: null,
  spine: 'hips',
  chest: 'spine',
  upperChest: 'chest',
  neck: 'upperChest',
  head: 'neck',
  leftShoulder: 'upperChest',
  leftUpperArm: 'leftShoulder',
  leftLowerArm: 'leftUpperArm',
  leftHand: 'leftLowerArm',
  leftMiddleProximal: 'leftHand',
  leftIndexProximal: 'leftHand',
  leftLittleProximal: 'leftHand',
  rightShoulder: 'upperChest',
  rightUpperArm: 'rightShoulder',
  rightLowerArm: 'rightUpperArm',
  rightHand: 'rightLowerArm',
  rightMiddleProximal: 'rightHand',
  rightIndexProximal: 'rightHand',
  rightLittleProximal: 'rightHand',
  leftUpperLeg: 'hips',
  leftLowerLeg: 'leftUpperLeg',
  leftFoot: 'leftLowerLeg',
  leftToes: 'leftFoot',
  rightUpperLeg: 'hips',
  rightLowerLeg: 'rightUpperLeg',
  rightFoot: 'rightLowerLeg',
  rightToes: 'rightFoot',
};

// T-pose world positions in metres, facing +z, left = +x (longer arms, shorter legs than SMPL), palms down: the index
// finger straight forward (+z) of the little finger
const T_POSE: Record<Key, [number, number, number]> = {
  hips: [0, 0.9, 0],
  spine: [0, 1.0, -0.01],
  chest: [0, 1.12, 0],
  upperChest: [0, 1.25, 0],
  neck: [0, 1.4, 0],
  head: [0, 1.5, 0.01],
  leftShoulder: [0.04, 1.35, 0],
  leftUpperArm: [0.17, 1.36, 0],
  leftLowerArm: [0.47, 1.36, 0],
  leftHand: [0.75, 1.36, 0],
  leftMiddleProximal: [0.84, 1.36, 0],
  leftIndexProximal: [0.82, 1.36, 0.035],
  leftLittleProximal: [0.82, 1.36, -0.035],
  rightShoulder: [-0.04, 1.35, 0],
  rightUpperArm: [-0.17, 1.36, 0],
  rightLowerArm: [-0.47, 1.36, 0],
  rightHand: [-0.75, 1.36, 0],
  rightMiddleProximal: [-0.84, 1.36, 0],
  rightIndexProximal: [-0.82, 1.36, 0.035],
  rightLittleProximal: [-0.82, 1.36, -0.035],
  leftUpperLeg: [0.1, 0.85, 0],
  leftLowerLeg: [0.1, 0.47, 0],
  leftFoot: [0.1, 0.08, 0],
  leftToes: [0.1, 0.02, 0.13],
  rightUpperLeg: [-0.1, 0.85, 0],
  rightLowerLeg: [-0.1, 0.47, 0],
  rightFoot: [-0.1, 0.08, 0],
  rightToes: [-0.1, 0.02, 0.13],
};

/** Mixamo's bone names (without the `mixamorig:` prefix) for the fixture's bones. */
export const MIXAMO: Record<Key, string> = {
  hips: 'Hips',
  spine: 'Spine',
  chest: 'Spine1',
  upperChest: 'Spine2',
  neck: 'Neck',
  head: 'Head',
  leftShoulder: 'LeftShoulder',
  leftUpperArm: 'LeftArm',
  leftLowerArm: 'LeftForeArm',
  leftHand: 'LeftHand',
  leftMiddleProximal: 'LeftHandMiddle1',
  leftIndexProximal: 'LeftHandIndex1',
  leftLittleProximal: 'LeftHandPinky1',
  rightShoulder: 'RightShoulder',
  rightUpperArm: 'RightArm',
  rightLowerArm: 'RightForeArm',
  rightHand: 'RightHand',
  rightMiddleProximal: 'RightHandMiddle1',
  rightIndexProximal: 'RightHandIndex1',
  rightLittleProximal: 'RightHandPinky1',
  leftUpperLeg: 'LeftUpLeg',
  leftLowerLeg: 'LeftLeg',
  leftFoot: 'LeftFoot',
  leftToes: 'LeftToeBase',
  rightUpperLeg: 'RightUpLeg',
  rightLowerLeg: 'RightLeg',
  rightFoot: 'RightFoot',
  rightToes: 'RightToeBase',
};

export interface FixtureOptions {
  pose?: 'T' | 'A';
  /** 'forward': each hand turned a quarter turn about the forearm from palm down to palm forward (thumb side up) */
  palms?: 'down' | 'forward';
  /** +1: faces +z (left hand at +x); -1: faces -z as VRM 0.x does */
  facing?: 1 | -1;
  /** units per metre (100 for a centimetre rig) */
  units?: number;
  /** bones left out (their children hang from the nearest kept ancestor) */
  omit?: Key[];
  /** bone name in the file for each kept bone */
  name?: (key: Key) => string;
  /** give the bones non-identity local rest rotations (as exporters do); FBX fixtures keep identity */
  twisted?: boolean;
}

export interface FixtureBone {
  key: Key;
  name: string;
  parent: number;
  world: Vector3;
  rotation: Quaternion;
}

/** (options) -> the fixture's bones with world rest positions and world rest rotations, parents first. */
export function humanoid(o: FixtureOptions = {}): FixtureBone[] {
  const pose = o.pose ?? 'T',
    facing = o.facing ?? 1,
    units = o.units ?? 1;
  const world = new Map<Key, Vector3>(KEYS.map((k) => [k, new Vector3(...T_POSE[k])]));
  if (o.palms === 'forward') {
    swing(world, 'leftHand', new Vector3(1, 0, 0), -90);
    swing(world, 'rightHand', new Vector3(1, 0, 0), -90);
  }
  if (pose === 'A') {
    // arms 40 deg down from the upper arm joint, legs 6 deg apart from the hip joint
    swing(world, 'leftUpperArm', new Vector3(0, 0, 1), -40);
    swing(world, 'rightUpperArm', new Vector3(0, 0, 1), 40);
    swing(world, 'leftUpperLeg', new Vector3(0, 0, 1), 6);
    swing(world, 'rightUpperLeg', new Vector3(0, 0, 1), -6);
  }
  const kept = KEYS.filter((k) => !o.omit?.includes(k));
  const bones: FixtureBone[] = [];
  kept.forEach((key, i) => {
    let p = PARENT[key];
    while (p && !kept.includes(p)) p = PARENT[p];
    const w = world
      .get(key)!
      .clone()
      .multiply(new Vector3(facing, 1, facing))
      .multiplyScalar(units);
    const rotation = o.twisted ? new Quaternion().setFromAxisAngle(new Vector3(1, (i % 3) - 1, 2).normalize(), 0.4 + 0.13 * i) : new Quaternion();
    if (facing < 0) rotation.premultiply(new Quaternion().setFromAxisAngle(new Vector3(0, 1, 0), Math.PI));
    bones.push({ key, name: (o.name ?? ((k) => k))(key), parent: p ? kept.indexOf(p) : -1, world: w, rotation });
  });
  return bones;
}

// positions, bone, axis, degrees -> the bone's descendants (not itself) turned about it
function swing(world: Map<Key, Vector3>, key: Key, axis: Vector3, deg: number): void {
  const origin = world.get(key)!.clone();
  const q = new Quaternion().setFromAxisAngle(axis, (deg * Math.PI) / 180);
  const below = (k: Key): boolean => {
    const p = PARENT[k];
    return p === key || (!!p && below(p));
  };
  for (const k of KEYS) if (below(k)) world.get(k)!.sub(origin).applyQuaternion(q).add(origin);
}

// bones -> per bone the local translation and rotation that give its world rest
function locals(bones: FixtureBone[]): { t: Vector3; q: Quaternion }[] {
  return bones.map((b) => {
    if (b.parent < 0) return { t: b.world.clone(), q: b.rotation.clone() };
    const p = bones[b.parent];
    const inv = p.rotation.clone().invert();
    return { t: b.world.clone().sub(p.world).applyQuaternion(inv), q: inv.multiply(b.rotation) };
  });
}

// bones -> body triangles: three vertices around each bone, skinned to it; plus a sole triangle at y = 0 on each foot
function body(bones: FixtureBone[], units: number): { pos: number[]; bone: number[] } {
  const pos: number[] = [],
    bone: number[] = [];
  const s = 0.02 * units;
  bones.forEach((b, i) => {
    for (const d of [
      [s, 0, 0],
      [0, s, 0],
      [0, 0, s],
    ]) {
      pos.push(b.world.x + d[0], b.world.y + d[1], b.world.z + d[2]);
      bone.push(i);
    }
    if (b.key === 'leftFoot' || b.key === 'rightFoot') {
      for (const d of [
        [s, 0],
        [-s, 0],
        [0, s],
      ]) {
        pos.push(b.world.x + d[0], 0, b.world.z + d[1]);
        bone.push(i);
      }
    }
  });
  return { pos, bone };
}

/** Index of the vertex skinned to bone `i` that sits on the bone (the first of its triangle), offset by +x. */
export const vertexOfBone = (bones: FixtureBone[], i: number) =>
  3 * i + 3 * bones.slice(0, i).filter((b) => b.key === 'leftFoot' || b.key === 'rightFoot').length;

/** (bones, glTF extensions to add, units) -> GLB bytes: the skeleton, one skinned mesh, and the extensions. */
export function glb(bones: FixtureBone[], extensions: Record<string, unknown> = {}, units = 1): ArrayBuffer {
  const loc = locals(bones);
  const { pos, bone } = body(bones, units);
  const n = pos.length / 3;
  const joints = new Uint16Array(n * 4),
    weights = new Float32Array(n * 4);
  bone.forEach((b, v) => {
    joints[v * 4] = b;
    weights[v * 4] = 1;
  });
  const ibm = new Float32Array(bones.length * 16);
  bones.forEach((b, i) => ibm.set(new Matrix4().compose(b.world, b.rotation, new Vector3(1, 1, 1)).invert().elements, i * 16));
  const parts = [new Float32Array(pos), joints, weights, ibm];
  const views: { buffer: number; byteOffset: number; byteLength: number }[] = [];
  let offset = 0;
  for (const p of parts) {
    views.push({ buffer: 0, byteOffset: offset, byteLength: p.byteLength });
    offset += Math.ceil(p.byteLength / 4) * 4;
  }
  const bin = new Uint8Array(offset);
  parts.forEach((p, i) => bin.set(new Uint8Array(p.buffer, p.byteOffset, p.byteLength), views[i].byteOffset));
  const min = [0, 1, 2].map((c) => Math.min(...pos.filter((_, i) => i % 3 === c)));
  const max = [0, 1, 2].map((c) => Math.max(...pos.filter((_, i) => i % 3 === c)));
  const json = {
    asset: { version: '2.0', generator: 'nonstop rig fixture' },
    extensionsUsed: Object.keys(extensions),
    extensions,
    scene: 0,
    scenes: [{ nodes: [0, bones.length] }],
    nodes: [
      ...bones.map((b, i) => ({
        name: b.name,
        translation: loc[i].t.toArray(),
        rotation: loc[i].q.toArray(),
        ...(bones.some((c) => c.parent === i) ? { children: bones.flatMap((c, k) => (c.parent === i ? [k] : [])) } : {}),
      })),
      { name: 'body', mesh: 0, skin: 0 },
    ],
    meshes: [{ name: 'body', primitives: [{ attributes: { POSITION: 0, JOINTS_0: 1, WEIGHTS_0: 2 }, mode: 4 }] }],
    skins: [{ joints: bones.map((_, i) => i), inverseBindMatrices: 3, skeleton: 0 }],
    accessors: [
      { bufferView: 0, componentType: 5126, count: n, type: 'VEC3', min, max },
      { bufferView: 1, componentType: 5123, count: n, type: 'VEC4' },
      { bufferView: 2, componentType: 5126, count: n, type: 'VEC4' },
      { bufferView: 3, componentType: 5126, count: bones.length, type: 'MAT4' },
    ],
    bufferViews: views,
    buffers: [{ byteLength: bin.byteLength }],
  };
  return packGlb(json, bin);
}

/** (JSON document, binary chunk) -> GLB bytes (chunks padded to 4 bytes). */
export function packGlb(json: unknown, bin: Uint8Array): ArrayBuffer {
  let text = JSON.stringify(json);
  while (text.length % 4) text += ' ';
  const jsonBytes = new TextEncoder().encode(text);
  const total = 12 + 8 + jsonBytes.length + 8 + bin.byteLength;
  const out = new Uint8Array(total);
  const view = new DataView(out.buffer);
  view.setUint32(0, 0x46546c67, true);
  view.setUint32(4, 2, true);
  view.setUint32(8, total, true);
  view.setUint32(12, jsonBytes.length, true);
  view.setUint32(16, 0x4e4f534a, true);
  out.set(jsonBytes, 20);
  const b = 20 + jsonBytes.length;
  view.setUint32(b, bin.byteLength, true);
  view.setUint32(b + 4, 0x004e4942, true);
  out.set(bin, b + 8);
  return out.buffer;
}

/** (bones, skip these VRM bones in the humanoid) -> a VRM 1.0 file: the GLB with VRMC_vrm naming the humanoid bones. */
export function vrm1(bones: FixtureBone[], leaveOut: Key[] = []): ArrayBuffer {
  const humanBones = Object.fromEntries(bones.flatMap((b, i) => (leaveOut.includes(b.key) ? [] : [[b.key, { node: i }]])));
  return glb(bones, {
    VRMC_vrm: {
      specVersion: '1.0',
      meta: { name: 'fixture', version: '1', authors: ['nonstop tests'], licenseUrl: 'https://vrm.dev/licenses/1.0/', avatarPermission: 'onlyAuthor' },
      humanoid: { humanBones },
    },
  });
}

/** (bones) -> a VRM 0.x file: the GLB with the VRM extension (humanoid bone list, meta). */
export function vrm0(bones: FixtureBone[]): ArrayBuffer {
  return glb(bones, {
    VRM: {
      exporterVersion: 'nonstop tests',
      specVersion: '0.0',
      meta: { title: 'fixture', version: '1', author: 'nonstop tests', allowedUserName: 'OnlyAuthor', licenseName: 'Other' },
      humanoid: { humanBones: bones.map((b, i) => ({ bone: b.key, node: i, useDefaultValues: true })) },
    },
  });
}

/** (bones, units, encoding) -> an FBX 7.4 file, ASCII or binary (as Mixamo's downloads are): LimbNode models, one
 * mesh skinned by a Skin deformer with a cluster per bone; `skinned: false` leaves the deformers (and so the skeleton
 * binding) out. */
export function fbx(bones: FixtureBone[], skinned = true, units = 1, encoding: 'ascii' | 'binary' = 'ascii'): ArrayBuffer {
  const loc = locals(bones);
  const { pos, bone } = body(bones, units);
  const int = (name: string, v: number): FbxNode => ({ name, props: [{ int: v }] });
  const P = (...props: FbxValue[]): FbxNode => ({ name: 'P', props });
  const C = (child: number, parent: number): FbxNode => ({ name: 'C', props: ['OO', { long: child }, { long: parent }] });
  const tris = Array.from({ length: pos.length / 9 }, (_, t) => [3 * t, 3 * t + 1, -(3 * t + 2) - 1]).flat();
  const objects: FbxNode[] = [
    {
      name: 'Geometry',
      props: [{ long: 100 }, { name: 'body', cls: 'Geometry' }, 'Mesh'],
      children: [{ name: 'Vertices', props: [{ doubles: pos }] }, { name: 'PolygonVertexIndex', props: [{ ints: tris }] }, int('GeometryVersion', 124)],
    },
    { name: 'Model', props: [{ long: 200 }, { name: 'body', cls: 'Model' }, 'Mesh'], children: [int('Version', 232), { name: 'Properties70', children: [] }] },
  ];
  const connections = [C(200, 0), C(100, 200)];
  bones.forEach((b, i) => {
    const t = loc[i].t;
    objects.push({
      name: 'Model',
      props: [{ long: 1000 + i }, { name: b.name, cls: 'Model' }, 'LimbNode'],
      children: [int('Version', 232), { name: 'Properties70', children: [P('Lcl Translation', 'Lcl Translation', '', 'A', t.x, t.y, t.z)] }],
    });
    connections.push(C(1000 + i, b.parent < 0 ? 0 : 1000 + b.parent));
  });
  if (skinned) {
    objects.push({ name: 'Deformer', props: [{ long: 300 }, { name: '', cls: 'Deformer' }, 'Skin'], children: [int('Version', 101)] });
    connections.push(C(300, 100));
    bones.forEach((b, i) => {
      const idx = bone.flatMap((k, v) => (k === i ? [v] : []));
      const link = new Matrix4().makeTranslation(b.world.x, b.world.y, b.world.z);
      objects.push({
        name: 'Deformer',
        props: [{ long: 2000 + i }, { name: '', cls: 'SubDeformer' }, 'Cluster'],
        children: [
          int('Version', 100),
          { name: 'Indexes', props: [{ ints: idx }] },
          { name: 'Weights', props: [{ doubles: idx.map(() => 1) }] },
          { name: 'Transform', props: [{ doubles: link.clone().invert().toArray() }] },
          { name: 'TransformLink', props: [{ doubles: link.toArray() }] },
        ],
      });
      connections.push(C(2000 + i, 300), C(1000 + i, 2000 + i));
    });
  }
  const axes: [string, number][] = [
    ['UpAxis', 1],
    ['UpAxisSign', 1],
    ['FrontAxis', 2],
    ['FrontAxisSign', 1],
    ['CoordAxis', 0],
    ['CoordAxisSign', 1],
  ];
  const global = [...axes.map(([k, v]) => P(k, 'int', 'Integer', '', { int: v })), P('UnitScaleFactor', 'double', 'Number', '', 1)];
  return fbxBytes(
    [
      { name: 'FBXHeaderExtension', children: [int('FBXHeaderVersion', 1003), int('FBXVersion', 7400)] },
      { name: 'GlobalSettings', children: [int('Version', 1000), { name: 'Properties70', children: global }] },
      { name: 'Objects', children: objects },
      { name: 'Connections', children: connections },
    ],
    encoding,
  );
}

/** (joint, axis, degrees) pairs -> one 219-float frame: those joints rotated locally, every other joint at rest. */
export function frameWith(...turns: [number, [number, number, number], number][]): Float32Array {
  const f = new Float32Array(219);
  for (let j = 0; j < 24; j++) f.set([1, 0, 0, 0, 1, 0, 0, 0, 1], j * 9);
  for (const [j, axis, deg] of turns) {
    const e = new Matrix4().makeRotationAxis(new Vector3(...axis).normalize(), (deg * Math.PI) / 180).elements; // column-major
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++) f[j * 9 + r * 3 + c] = e[c * 4 + r];
  }
  f.set([0.1, -SMPL_SOLE_Y, -0.2], 216);
  return f;
}
