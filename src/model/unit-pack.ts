// A genre's unit pack (manifest "packs", written by train/nonstop/ship/aist_units.py with ship/unit_pack.py, pinned
// by spec/vectors/pack.json): the units stored every `step`-th frame on their source frames, each stored frame 24
// quaternions (w, x, y, z) then the root translation in float16, decoded here back to every 60-fps frame.
//   const lib = readPack(bytes, pack, genre, file);   // -> a UnitLibrary of that genre's units alone

import type { PackGenre, Packs } from './manifest.ts';
import { halfToFloat } from './seed.ts';
import type { Unit } from './units.ts';

const JOINTS = 24;
const D = JOINTS * 9 + 3; // a decoded frame: 24 row-major 3x3 rotations, then the root translation
const Q = JOINTS * 4; // a stored frame's quaternion values; the translation follows

/** frames n, step, phase -> the frame indices stored: 0, every step-th from phase, and n - 1 (unit_pack.kept) */
export function kept(n: number, step: number, phase: number): number[] {
  const at = new Set<number>([0]);
  for (let i = phase % step; i < n; i += step) at.add(i);
  at.add(n - 1);
  return [...at].sort((a, b) => a - b);
}

// quaternion (w, x, y, z) at q[o..o+4), normalised -> row-major 3x3 at out[p..p+9) (rotations.quat_to_matrix)
function quatToMatrix(q: Float64Array, o: number, out: Float32Array, p: number): void {
  const n = Math.hypot(q[o], q[o + 1], q[o + 2], q[o + 3]) || 1;
  const w = q[o] / n,
    x = q[o + 1] / n,
    y = q[o + 2] / n,
    z = q[o + 3] / n;
  out[p] = 1 - 2 * (y * y + z * z);
  out[p + 1] = 2 * (x * y - w * z);
  out[p + 2] = 2 * (x * z + w * y);
  out[p + 3] = 2 * (x * y + w * z);
  out[p + 4] = 1 - 2 * (x * x + z * z);
  out[p + 5] = 2 * (y * z - w * x);
  out[p + 6] = 2 * (x * z - w * y);
  out[p + 7] = 2 * (y * z + w * x);
  out[p + 8] = 1 - 2 * (x * x + y * y);
}

/** stored frames (m x frame, float32 values), frames n, step, phase -> out[n * 219] from frame `at`: each frame
 * blended linearly between its stored neighbours, quaternions renormalised (unit_pack.decode) */
export function decodeUnit(stored: Float32Array, frame: number, n: number, step: number, phase: number, out: Float32Array, at: number): void {
  const idx = kept(n, step, phase);
  if (idx.length * frame !== stored.length) throw new Error(`a unit of ${n} frames stores ${idx.length} frames, got ${stored.length / frame}`);
  const x = new Float64Array(frame);
  let j = 0;
  for (let f = 0; f < n; f++) {
    while (j < idx.length - 2 && idx[j + 1] <= f) j++;
    const a = idx.length > 1 ? Math.min(Math.max((f - idx[j]) / (idx[j + 1] - idx[j]), 0), 1) : 0;
    const o0 = j * frame,
      o1 = Math.min(j + 1, idx.length - 1) * frame;
    for (let c = 0; c < frame; c++) x[c] = stored[o0 + c] * (1 - a) + stored[o1 + c] * a;
    const o = (at + f) * D;
    for (let k = 0; k < JOINTS; k++) quatToMatrix(x, 4 * k, out, o + 9 * k);
    for (let c = 0; c < 3; c++) out[o + JOINTS * 9 + c] = x[Q + c];
  }
}

/** A genre's units, decoded: what the plan draws from (beat-time.ts) once the genre is picked. */
export interface PackLibrary {
  units: Unit[];
  data: Float32Array; // every unit's frames * 219, end to end
  energy: Float64Array; // each unit's mean joint speed (m/s) at its own tempo
}

/** pack bytes + the manifest's pack entry and this genre's -> its units decoded; an error naming the file where the
 * bytes do not match the table or hold a non-finite value */
export function readPack(bytes: Uint8Array, packs: Packs, genre: string, g: PackGenre, file: string): PackLibrary {
  const F = packs.frame;
  const rows = g.table;
  const need = rows.reduce((s, r) => Math.max(s, r.offset + r.stored), 0) * F * 2;
  if (bytes.byteLength !== need) throw new Error(`${file}: the ${genre} units must be ${need} bytes (manifest packs table), the file has ${bytes.byteLength}`);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const total = rows.reduce((s, r) => s + r.frames, 0);
  const data = new Float32Array(total * D);
  const units: Unit[] = [];
  let at = 0;
  for (const r of rows) {
    const stored = new Float32Array(r.stored * F);
    for (let i = 0; i < stored.length; i++) {
      const v = halfToFloat(view.getUint16(2 * (r.offset * F + i), true));
      if (!Number.isFinite(v)) throw new Error(`${file}: unit ${r.tag} holds a non-finite value`);
      stored[i] = v;
    }
    decodeUnit(stored, F, r.frames, packs.step, r.phase, data, at);
    units.push({ tag: r.tag, genre, beats: r.beats, bar: r.bar, period: r.period, offset: at, frames: r.frames });
    at += r.frames;
  }
  return { units, data, energy: Float64Array.from(rows, (r) => r.energy) };
}
