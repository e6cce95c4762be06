// Bank and seed files (spec/README.md): raw float32 little-endian, checked for size and finiteness.
// readBanks(bytes, manifest, file) -> { B, K, V } each [N,Z]; readSeed(bytes, manifest, file) -> [past*219] world space;
// readUnits(bytes, manifest, file) -> every beat-time unit's frames [sum of the table's frames * 219].

import type { Manifest } from './manifest.ts';

export interface Banks {
  B: Float32Array; // RefineBank codes [N,Z]
  K: Float32Array; // TransitBank keys [N,Z]
  V: Float32Array; // TransitBank values [N,Z]
}

// bytes -> float32 view (copied when unaligned); throws naming the file if the size is wrong or a value is not finite
function floats(bytes: Uint8Array, expected: number, file: string, what: string): Float32Array {
  if (bytes.byteLength !== expected * 4) {
    throw new Error(`models/${file}: ${what} must be ${expected} float32 (${expected * 4} bytes), the file has ${bytes.byteLength} bytes`);
  }
  const aligned = bytes.byteOffset % 4 === 0 ? bytes : bytes.slice();
  const f = new Float32Array(aligned.buffer, aligned.byteOffset, expected);
  for (let i = 0; i < f.length; i++) {
    if (!Number.isFinite(f[i])) throw new Error(`models/${file}: ${what} holds a non-finite value at index ${i}`);
  }
  return f;
}

/** Three [N,Z] matrices in a row: B, K, V. */
export function readBanks(bytes: Uint8Array, m: Manifest, file: string): Banks {
  const nz = m.N * m.Z;
  const all = floats(bytes, 3 * nz, file, `a bank file (3 x [N=${m.N}, Z=${m.Z}])`);
  return { B: all.subarray(0, nz), K: all.subarray(nz, 2 * nz), V: all.subarray(2 * nz) };
}

/** A [past, 219] world-space seed motion (trans x,z start at 0). */
export function readSeed(bytes: Uint8Array, m: Manifest, file: string): Float32Array {
  return floats(bytes, m.past * m.dim, file, `a seed motion ([${m.past}, ${m.dim}])`);
}

/** The beat-time units (manifest "beat_time"): every unit's frames in table order. */
export function readUnits(bytes: Uint8Array, m: Manifest, file: string): Float32Array {
  const table = m.beatTime?.table ?? [];
  const last = table[table.length - 1];
  const frames = last ? last.offset + last.frames : 0;
  return floats(bytes, frames * m.dim, file, `the units (${table.length} units, ${frames} frames x ${m.dim})`);
}
