// Motion clip -> binary glTF (GLB): the avatar (or a plain SMPL skeleton) with the whole dance as one animation.
// Works in the page and in Node (three's GLTFExporter; Node gets a tiny FileReader below).
import { AnimationClip, Bone, Group, Object3D, Quaternion, QuaternionKeyframeTrack, Vector3, VectorKeyframeTrack } from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { clone as cloneSkinned } from 'three/addons/utils/SkeletonUtils.js';
import { ROT_DIMS, validateClip, type MotionClip } from '../motion/motion.ts';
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
      blob.arrayBuffer().then((b) => { this.result = b; this.onloadend?.(); });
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

/** Joint positions (world, metres) of a parsed GLB's SMPL bones: a check helper for tests and the CLI. */
export function jointWorldPositions(root: Object3D): Vector3[] {
  root.updateMatrixWorld(true);
  const out: Vector3[] = new Array(NUM_JOINTS);
  smplNodes(root, false).forEach((o, j) => { if (o) out[j] = o.getWorldPosition(new Vector3()); });
  return out;
}
