// src/model/unit-pack.ts against spec/vectors/pack.json (train/nonstop/ship/pack_vector.py): a pack that
// ship.unit_pack wrote decodes here to the frames ship.unit_pack.unpack gives; a pack of the wrong size or with a
// non-finite value fails naming its file.

import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import type { PackGenre, Packs } from '../../src/model/manifest.ts';
import { kept, readPack } from '../../src/model/unit-pack.ts';

const vec = JSON.parse(readFileSync(resolve(__dirname, '../../spec/vectors/pack.json'), 'utf8'));
const table: PackGenre['table'] = vec.table.map((r: unknown[]) => Object.fromEntries(vec.columns.map((c: string, i: number) => [c, r[i]])));
const genre: PackGenre = { units: 'packs/test.bin', seed: 'packs/test.seed.bin', bpm: 120, meter: 4, source: '', table };
const packs: Packs = { step: vec.step, frame: vec.frame, genres: { test: genre } };
const bytes = () => new Uint8Array(Uint16Array.from(vec.bits).buffer);

describe('unit packs', () => {
  it('keeps the first frame, every step-th from the phase, and the last', () => {
    expect(kept(7, 2, 0)).toEqual([0, 2, 4, 6]);
    expect(kept(7, 2, 1)).toEqual([0, 1, 3, 5, 6]);
    expect(kept(6, 2, 0)).toEqual([0, 2, 4, 5]);
  });

  it("decodes ship.unit_pack's bytes to its frames (to 1e-6), phase 0 and 1", () => {
    expect(new Set(table.map((r) => r.phase))).toEqual(new Set([0, 1]));
    const lib = readPack(bytes(), packs, 'test', genre, 'packs/test.bin');
    expect(lib.units.map((u) => u.tag)).toEqual(table.map((r) => r.tag));
    let worst = 0;
    lib.units.forEach((u, i) => {
      const want: number[][] = vec.frames[i];
      expect(u.frames).toBe(want.length);
      expect(u.genre).toBe('test');
      for (let f = 0; f < u.frames; f++) for (let d = 0; d < 219; d++) worst = Math.max(worst, Math.abs(lib.data[(u.offset + f) * 219 + d] - want[f][d]));
    });
    expect(worst).toBeLessThan(1e-6);
    // the blend between stored frames is not a copy of either: an odd frame of a phase-0 unit lies between them
    const u0 = lib.units[table.findIndex((r) => r.phase === 0)];
    const at = (f: number) => lib.data[(u0.offset + f) * 219 + 217];
    expect(Math.abs(at(1) - (at(0) + at(2)) / 2)).toBeLessThan(1e-3);
    expect(at(1)).not.toBe(at(0));
  });

  it('names the file when the bytes do not match the table or hold a non-finite value', () => {
    const short = bytes().slice(0, -2);
    expect(() => readPack(short, packs, 'test', genre, 'models/packs/test.bin')).toThrow(/models\/packs\/test\.bin: the test units must be \d+ bytes/);
    const bad = bytes();
    new DataView(bad.buffer).setUint16(2 * 5, 0x7c00, true); // +Infinity in float16
    expect(() => readPack(bad, packs, 'test', genre, 'models/packs/test.bin')).toThrow(/models\/packs\/test\.bin: unit u0 holds a non-finite value/);
  });
});
