// Bank and seed files (spec/README.md): raw float32 little-endian, checked for size and finiteness.
// `folder` (default models) is the model set the file belongs to, for the messages.
// readBanks(bytes, manifest, file) -> { B, K, V } each [codes, latentWidth] (manifest "bank");
// readSeed(bytes, manifest, file) -> [past*219] world space;
// readUnits(bytes, manifest, file) -> every beat-time unit's frames [sum of the table's frames * 219], float32 (stored
// as manifest beat_time.units_dtype says: float16 rotations are decoded here).

import { ROT_DIMS } from '../motion/motion.ts';
import type { FloatType, Manifest } from './manifest.ts';

export interface Banks {
  B: Float32Array; // RefineBank codes [codes, latentWidth]
  K: Float32Array; // TransitBank keys [codes, latentWidth]
  V: Float32Array; // TransitBank values [codes, latentWidth]
}

// bytes -> float32 view (copied when unaligned); throws naming the file if the size is wrong or a value is not finite
function floats(bytes: Uint8Array, expected: number, file: string, what: string, folder: string): Float32Array {
  if (bytes.byteLength !== expected * 4) {
    throw new Error(`${folder}/${file}: ${what} must be ${expected} float32 (${expected * 4} bytes), the file has ${bytes.byteLength} bytes`);
  }
  const aligned = bytes.byteOffset % 4 === 0 ? bytes : bytes.slice();
  const f = new Float32Array(aligned.buffer, aligned.byteOffset, expected);
  for (let i = 0; i < f.length; i++) {
    if (!Number.isFinite(f[i])) throw new Error(`${folder}/${file}: ${what} holds a non-finite value at index ${i}`);
  }
  return f;
}

/** Three [codes, latentWidth] matrices in a row (manifest "bank"): B, K, V. */
export function readBanks(bytes: Uint8Array, m: Manifest, file: string, folder = 'models'): Banks {
  const nz = m.codes * m.latentWidth;
  const all = floats(bytes, 3 * nz, file, `a bank file (3 x [bank.codes ${m.codes}, bank.latent_width ${m.latentWidth}])`, folder);
  return { B: all.subarray(0, nz), K: all.subarray(nz, 2 * nz), V: all.subarray(2 * nz) };
}

/** A [past, 219] world-space seed motion (trans x,z start at 0). */
export function readSeed(bytes: Uint8Array, m: Manifest, file: string, folder = 'models'): Float32Array {
  return floats(bytes, m.past * m.dim, file, `a seed motion ([${m.past}, ${m.dim}])`, folder);
}

/** IEEE 754 half-precision bits -> their value (exact in float32). */
export function halfToFloat(h: number): number {
  const sign = h & 0x8000 ? -1 : 1,
    e = (h >> 10) & 0x1f,
    f = h & 0x3ff;
  if (e === 0) return sign * f * 2 ** -24; // zero and subnormals
  if (e === 31) return f ? NaN : sign * Infinity;
  return sign * (1024 + f) * 2 ** (e - 25);
}

// (little-endian bytes of rows x width values of `type`) -> out[start + r * stride + k] = value r * width + k
function scatter(bytes: Uint8Array, type: FloatType, rows: number, width: number, stride: number, start: number, out: Float32Array): void {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  let i = 0;
  for (let r = 0; r < rows; r++) {
    const o = start + r * stride;
    for (let k = 0; k < width; k++, i++) out[o + k] = type === 'float16' ? halfToFloat(view.getUint16(2 * i, true)) : view.getFloat32(4 * i, true);
  }
}

/** The beat-time units (manifest "beat_time"): every unit's frames in table order [frames * 219], float32. Stored as
 * "units_dtype" says: every frame's rotations, then every frame's translations (float16 or float32 each); absent:
 * float32 frames. */
export function readUnits(bytes: Uint8Array, m: Manifest, file: string, folder = 'models'): Float32Array {
  const table = m.beatTime?.table ?? [];
  const last = table[table.length - 1];
  const frames = last ? last.offset + last.frames : 0;
  const what = `the units (${table.length} units, ${frames} frames x ${m.dim})`;
  const dtype = m.beatTime?.unitsDtype;
  if (!dtype) return floats(bytes, frames * m.dim, file, what, folder);
  const size = (t: FloatType) => (t === 'float16' ? 2 : 4);
  const rot = frames * ROT_DIMS * size(dtype.rotations),
    expected = rot + frames * (m.dim - ROT_DIMS) * size(dtype.translation);
  if (bytes.byteLength !== expected) {
    throw new Error(
      `${folder}/${file}: ${what} must be ${expected} bytes (rotations as ${dtype.rotations}, then translations as ${dtype.translation}), the file has ${bytes.byteLength} bytes`,
    );
  }
  const out = new Float32Array(frames * m.dim);
  scatter(bytes.subarray(0, rot), dtype.rotations, frames, ROT_DIMS, m.dim, 0, out);
  scatter(bytes.subarray(rot), dtype.translation, frames, m.dim - ROT_DIMS, m.dim, ROT_DIMS, out);
  for (let i = 0; i < out.length; i++) {
    if (!Number.isFinite(out[i])) throw new Error(`${folder}/${file}: ${what} holds a non-finite value at frame ${Math.floor(i / m.dim)}, column ${i % m.dim}`);
  }
  return out;
}
