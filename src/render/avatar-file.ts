// Avatar file bytes -> a scene and how its skeleton maps to SMPL, by format: VRM 0.x / 1.0 (normalised humanoid
// bones), FBX (three's FBXLoader; Mixamo bone names) or any other glTF/GLB (SMPL or Mixamo bone names, found by
// src/motion/retarget.ts). Every unreadable file becomes one error that names the file and says what is wrong.
// The VRM and FBX readers load on first use, so the page's own GLB avatar does not wait for them.
import type { Object3D } from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import type { RigOptions } from '../motion/retarget.ts';

/** A parsed avatar file. */
export interface AvatarFile {
  scene: Object3D;
  /** what was read, for messages: 'VRM 1.0', 'VRM 0.x', 'FBX' or 'glTF' */
  format: string;
  rig: RigOptions;
}

/** (file bytes, file name) -> its scene and rig; throws a message naming the file on a file that cannot be read. */
export async function readAvatarFile(bytes: ArrayBuffer, source: string): Promise<AvatarFile> {
  if (isFbx(bytes, source)) return readFbx(bytes, source);
  const json = gltfJson(bytes);
  const vrm = json && vrmVersionOf(json);
  if (/\.vrm$/i.test(source) && !json) throw new Error(`${source}: not a readable VRM file (no glTF data in it could be read: broken or cut short?)`);
  if (/\.vrm$/i.test(source) && !vrm) throw new Error(`${source}: not a VRM file (a glTF without the VRMC_vrm or VRM extension)`);
  return vrm ? readVrm(bytes, source, vrm) : readGltf(bytes, source);
}

// (bytes, name) -> whether the file is FBX (binary magic, ASCII header or the .fbx name)
function isFbx(bytes: ArrayBuffer, source: string): boolean {
  const head = new TextDecoder().decode(new Uint8Array(bytes, 0, Math.min(bytes.byteLength, 64)));
  return head.startsWith('Kaydara FBX Binary') || /^\s*; FBX/.test(head) || /\.fbx$/i.test(source);
}

/** (GLB/glTF JSON chunk) -> the VRM version the file declares, or null for a plain glTF. */
function vrmVersionOf(json: { extensions?: Record<string, unknown>; extensionsUsed?: string[] }): '0.x' | '1.0' | null {
  if (json.extensions?.VRMC_vrm || json.extensionsUsed?.includes('VRMC_vrm')) return '1.0';
  if (json.extensions?.VRM || json.extensionsUsed?.includes('VRM')) return '0.x';
  return null;
}

// GLB or glTF JSON bytes -> its JSON document, or null when the bytes are neither
function gltfJson(bytes: ArrayBuffer): { extensions?: Record<string, unknown>; extensionsUsed?: string[] } | null {
  try {
    const view = new DataView(bytes);
    if (bytes.byteLength >= 20 && view.getUint32(0, true) === 0x46546c67) {
      const length = view.getUint32(12, true);
      return JSON.parse(new TextDecoder().decode(new Uint8Array(bytes, 20, length)));
    }
    return JSON.parse(new TextDecoder().decode(bytes));
  } catch {
    return null;
  }
}

// FBX bytes -> its scene (Mixamo names are found by name); a file FBXLoader cannot parse becomes a clear error
async function readFbx(bytes: ArrayBuffer, source: string): Promise<AvatarFile> {
  const { FBXLoader } = await import('three/addons/loaders/FBXLoader.js');
  let scene: Object3D;
  try {
    scene = new FBXLoader().parse(bytes, '');
  } catch (e) {
    throw new Error(`${source}: not a readable FBX file (${(e as Error).message ?? e})`);
  }
  return { scene, format: 'FBX', rig: {} };
}

// VRM bytes -> its scene facing +z and its normalised humanoid rig; three-vrm's complaints become clear errors
async function readVrm(bytes: ArrayBuffer, source: string, version: '0.x' | '1.0'): Promise<AvatarFile> {
  const { vrmRig, withVrm } = await import('./vrm.ts');
  let gltf: Awaited<ReturnType<GLTFLoader['parseAsync']>>;
  try {
    gltf = await withVrm(new GLTFLoader()).parseAsync(bytes, '');
  } catch (e) {
    const message = String((e as Error).message ?? e);
    const missing = /required but not exist: (.*)$/.exec(message);
    if (missing) throw new Error(`${source}: the VRM ${version} humanoid has no ${missing[1]} bone${missing[1].includes(',') ? 's' : ''} (required by VRM)`);
    throw new Error(`${source}: not a readable VRM ${version} file (${message})`);
  }
  const { scene, rig } = vrmRig(gltf, source);
  return { scene, format: `VRM ${version}`, rig };
}

// glTF/GLB bytes -> its scene (SMPL or Mixamo names are found by name)
async function readGltf(bytes: ArrayBuffer, source: string): Promise<AvatarFile> {
  try {
    return { scene: (await new GLTFLoader().parseAsync(bytes, '')).scene, format: 'glTF', rig: {} };
  } catch (e) {
    throw new Error(`${source}: not a readable glTF/GLB file (${(e as Error).message ?? e})`);
  }
}
