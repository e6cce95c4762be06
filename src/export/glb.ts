// Motion clip -> binary glTF (GLB): the avatar (or a plain SMPL skeleton) with the whole dance as one animation; or
// the user's own avatar (any rig the page can dance: VRM, Mixamo FBX/GLB) with the dance on its skinned bones.
// Works in the page and in Node (three's GLTFExporter; Node gets a tiny FileReader below).
import {
  AnimationClip,
  Bone,
  type Color,
  Group,
  type Material,
  type Mesh,
  MeshStandardMaterial,
  type Object3D,
  Quaternion,
  QuaternionKeyframeTrack,
  type SkinnedMesh,
  type Texture,
  Vector3,
  VectorKeyframeTrack,
} from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { clone as cloneSkinned } from 'three/addons/utils/SkeletonUtils.js';
import { type MotionClip, ROT_DIMS, validateClip } from '../motion/motion.ts';
import { createPose, readPose } from '../motion/pose.ts';
import { restFrame } from '../motion/rest.ts';
import { retarget } from '../motion/retarget.ts';
import { JOINT_NAMES, NUM_JOINTS, OFFSETS, PARENTS } from '../motion/skeleton.ts';
import { smplNodes } from '../motion/smpl-bones.ts';

interface Rig {
  root: Object3D;
  /** bone per SMPL joint (null where the avatar has none) */
  bones: (Object3D | null)[];
  pose(data: ArrayLike<number>, frame: number): void;
}

// (nothing) -> a bare SMPL skeleton whose joint j takes R_j as its local rotation and the pelvis trans + offset_0
function plainSkeleton(): Rig {
  const root = new Group();
  root.name = 'nonstop';
  const bones = JOINT_NAMES.map((n, j) => {
    const b = new Bone();
    b.name = n;
    b.position.set(OFFSETS[j * 3], OFFSETS[j * 3 + 1], OFFSETS[j * 3 + 2]);
    return b;
  });
  bones.forEach((b, j) => (PARENTS[j] < 0 ? root : bones[PARENTS[j]]).add(b));
  const p = createPose();
  return {
    root,
    bones,
    pose(data, frame) {
      readPose(data, frame, p);
      for (let j = 0; j < NUM_JOINTS; j++) bones[j].quaternion.copy(p.local[j]);
      bones[0].position.copy(p.position[0]);
    },
  };
}

// pristine avatar scene -> a retargeted copy under one root node (its rest pose kept as the GLB's bind pose)
function avatarRig(avatar: Object3D): Rig {
  const scene = cloneSkinned(avatar);
  const root = new Group();
  root.name = 'dancer';
  root.add(scene);
  const rig = retarget(scene, 'avatar');
  return { root, bones: rig.bones, pose: (d, f) => rig.pose(d, f) };
}

// rig + clip -> one AnimationClip: a quaternion track per joint bone, a position track for the pelvis
function sampleAnimation(rig: Rig, clip: MotionClip, name: string): AnimationClip {
  const n = clip.frames;
  const times = new Float32Array(n).map((_, f) => f / clip.fps);
  const rot = rig.bones.map((b) => (b ? new Float32Array(n * 4) : null));
  const pos = new Float32Array(n * 3);
  const prev = rig.bones.map(() => new Quaternion());
  const q = new Quaternion();
  for (let f = 0; f < n; f++) {
    rig.pose(clip.data, f);
    rig.bones.forEach((b, j) => {
      if (!b) return;
      q.copy(b.quaternion);
      // keep consecutive keys in the same hemisphere so interpolation takes the short way
      if (f > 0 && q.dot(prev[j]) < 0) q.set(-q.x, -q.y, -q.z, -q.w);
      prev[j].copy(q);
      rot[j]!.set([q.x, q.y, q.z, q.w], f * 4);
    });
    rig.bones[0]!.position.toArray(pos, f * 3);
  }
  const tracks = [
    ...rig.bones.flatMap((b, j) => (b ? [new QuaternionKeyframeTrack(`${b.name}.quaternion`, times, rot[j]!)] : [])),
    new VectorKeyframeTrack(`${rig.bones[0]!.name}.position`, times, pos),
  ];
  return new AnimationClip(name, n > 1 ? (n - 1) / clip.fps : 0, tracks);
}

// Node has Blob but no FileReader, which GLTFExporter uses to read its own output
function ensureFileReader(): void {
  if (typeof globalThis.FileReader !== 'undefined') return;
  class NodeFileReader {
    result: ArrayBuffer | string | null = null;
    onloadend: (() => void) | null = null;
    readAsArrayBuffer(blob: Blob) {
      blob.arrayBuffer().then((b) => {
        this.result = b;
        this.onloadend?.();
      });
    }
    readAsDataURL(blob: Blob) {
      blob.arrayBuffer().then((b) => {
        this.result = `data:${blob.type || 'application/octet-stream'};base64,${Buffer.from(b).toString('base64')}`;
        this.onloadend?.();
      });
    }
  }
  (globalThis as unknown as { FileReader: unknown }).FileReader = NodeFileReader;
}

/** Parses avatar GLB bytes (e.g. public/avatar.glb) into a pristine scene to hand to toGlb. */
export async function avatarScene(bytes: ArrayBuffer, source = 'avatar.glb'): Promise<Object3D> {
  try {
    return (await new GLTFLoader().parseAsync(bytes, '')).scene;
  } catch (e) {
    throw new Error(`${source}: not a readable glTF/GLB file (${(e as Error).message ?? e})`);
  }
}

/** The clip as a GLB: `avatar` (a pristine scene with SMPL-named bones) or a plain SMPL skeleton, one animation. */
export async function toGlb(clip: MotionClip, avatar?: Object3D, name = 'nonstop'): Promise<ArrayBuffer> {
  validateClip(clip, 'toGlb');
  if (clip.frames < 1) throw new Error('toGlb: the clip has no frames');
  const rig = avatar ? avatarRig(avatar) : plainSkeleton();
  const animation = sampleAnimation(rig, clip, name);
  // leave the exported nodes in the bind pose (identity rotations, feet on the floor where the dance starts): the
  // animation carries the dance
  rig.pose(restFrame(clip.data[ROT_DIMS], clip.data[ROT_DIMS + 2]), 0);
  ensureFileReader();
  const out = await new GLTFExporter().parseAsync(rig.root, { binary: true, animations: [animation] });
  if (!(out instanceof ArrayBuffer)) throw new Error('toGlb: the exporter did not return binary glTF');
  return out;
}

/** An own avatar, already bound and posable (the page's Dancer fits): its root and how to pose it with a frame. */
export interface PosedAvatar {
  object: Object3D;
  pose(data: ArrayLike<number>, frame: number): void;
}

// avatar root -> every bone its skinned meshes are bound to, once each
function skinBones(root: Object3D): Bone[] {
  const bones = new Set<Bone>();
  root.traverse((o) => {
    if ((o as SkinnedMesh).isSkinnedMesh) (o as SkinnedMesh).skeleton.bones.forEach((b) => bones.add(b));
  });
  return [...bones];
}

// posable avatar + its skinned bones + clip -> one AnimationClip with a track for each rotation and position the dance
// changes (tracks name bones by uuid, which the exporter resolves)
function sampleBones(avatar: PosedAvatar, bones: Bone[], clip: MotionClip, name: string): AnimationClip {
  const n = clip.frames;
  const times = new Float32Array(n).map((_, f) => f / clip.fps);
  const rot = bones.map(() => new Float32Array(n * 4)),
    pos = bones.map(() => new Float32Array(n * 3));
  const moved = bones.map(() => ({ rot: false, pos: false }));
  const q = new Quaternion();
  for (let f = 0; f < n; f++) {
    avatar.pose(clip.data, f);
    bones.forEach((b, i) => {
      q.copy(b.quaternion);
      // keep consecutive keys in the same hemisphere so interpolation takes the short way
      if (f > 0 && q.x * rot[i][f * 4 - 4] + q.y * rot[i][f * 4 - 3] + q.z * rot[i][f * 4 - 2] + q.w * rot[i][f * 4 - 1] < 0) q.set(-q.x, -q.y, -q.z, -q.w);
      rot[i].set([q.x, q.y, q.z, q.w], f * 4);
      b.position.toArray(pos[i], f * 3);
      if (f > 0) {
        moved[i].rot ||= Math.abs(q.dot(new Quaternion().fromArray(rot[i], 0))) < 1 - 1e-9;
        moved[i].pos ||= b.position.distanceToSquared(new Vector3().fromArray(pos[i], 0)) > 1e-12;
      }
    });
  }
  const tracks = bones.flatMap((b, i) => [
    ...(moved[i].rot || n === 1 ? [new QuaternionKeyframeTrack(`${b.uuid}.quaternion`, times, rot[i])] : []),
    ...(moved[i].pos ? [new VectorKeyframeTrack(`${b.uuid}.position`, times, pos[i])] : []),
  ]);
  return new AnimationClip(name, n > 1 ? (n - 1) / clip.fps : 0, tracks);
}

// avatar root -> its shader materials (VRM's MToon, which GLTFExporter cannot write) replaced by standard materials
// with the same colour, colour map and transparency
function standardMaterials(root: Object3D): void {
  const plain = (m: Material): Material => {
    if (!(m as { isShaderMaterial?: boolean }).isShaderMaterial) return m;
    const toon = m as Material & { color?: Color; map?: Texture | null };
    return new MeshStandardMaterial({
      name: m.name,
      color: toon.color,
      map: toon.map ?? null,
      transparent: m.transparent,
      opacity: m.opacity,
      alphaTest: m.alphaTest,
      side: m.side,
      roughness: 1,
      metalness: 0,
    });
  };
  root.traverse((o) => {
    const mesh = o as Mesh;
    if (mesh.isMesh) mesh.material = Array.isArray(mesh.material) ? mesh.material.map(plain) : plain(mesh.material);
  });
}

/** The clip on the user's own avatar as a GLB: `avatar` freshly loaded and bound (it is posed and its materials are
 * changed), every skinned bone the dance moves animated, the nodes left in the rest pose. */
export async function toAvatarGlb(clip: MotionClip, avatar: PosedAvatar, name = 'nonstop'): Promise<ArrayBuffer> {
  validateClip(clip, 'toAvatarGlb');
  if (clip.frames < 1) throw new Error('toAvatarGlb: the clip has no frames');
  const bones = skinBones(avatar.object);
  if (!bones.length) throw new Error('toAvatarGlb: the avatar has no skinned bones');
  const animation = sampleBones(avatar, bones, clip, name);
  avatar.pose(restFrame(clip.data[ROT_DIMS], clip.data[ROT_DIMS + 2]), 0);
  standardMaterials(avatar.object);
  ensureFileReader();
  const out = await new GLTFExporter().parseAsync(avatar.object, { binary: true, animations: [animation] });
  if (!(out instanceof ArrayBuffer)) throw new Error('toAvatarGlb: the exporter did not return binary glTF');
  return out;
}

/** Joint positions (world, metres) of a parsed GLB's SMPL bones: a check helper for tests and the CLI. */
export function jointWorldPositions(root: Object3D): Vector3[] {
  root.updateMatrixWorld(true);
  const out: Vector3[] = new Array(NUM_JOINTS);
  smplNodes(root, false).forEach((o, j) => {
    if (o) out[j] = o.getWorldPosition(new Vector3());
  });
  return out;
}
