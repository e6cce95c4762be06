// models/manifest.json (the shipped one) parses, names files that exist with the right sizes; bad manifests fail clearly.

import { existsSync, readFileSync, statSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { filesFor, ManifestError, parseManifest, stepGraph, VARIANTS } from '../../src/model/manifest.ts';
import { halfToFloat, readBanks, readSeed, readUnits } from '../../src/model/seed.ts';

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
const raw = () => JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));

describe('shipped manifest', () => {
  it('parses and every file it names is there with the size the contract says', () => {
    const m = parseManifest(raw());
    expect([m.dim, m.past, m.music, m.future, m.window, m.featureDim]).toEqual([219, 120, 240, 20, 120, 35]);
    expect(m.genres.all).toBeDefined();
    expect(VARIANTS).toContain(m.appVariant);
    expect(m.freezing.poseThreshold).toBeGreaterThan(0);
    expect(m.freezing.transThreshold).toBeGreaterThan(0);
    for (const g of Object.keys(m.genres)) {
      for (const v of VARIANTS) for (const f of filesFor(m, g, v)) expect(existsSync(join(MODELS, f)), `models/${f}`).toBe(true);
      const bank = new Uint8Array(readFileSync(join(MODELS, m.genres[g].bank)));
      const b = readBanks(bank, m, m.genres[g].bank);
      expect(b.B.length).toBe(m.codes * m.latentWidth);
      const seed = readSeed(new Uint8Array(readFileSync(join(MODELS, m.genres[g].seed))), m, m.genres[g].seed);
      expect(seed[216]).toBe(0); // trans x, z start at 0
      expect(seed[218]).toBe(0);
    }
    for (const v of VARIANTS) expect(statSync(join(MODELS, stepGraph(m, v))).size).toBeGreaterThan(1000);
  });
  it('the predictors read their shared anchors file (manifest "anchors"): the size it states, fetched with them', () => {
    const m = parseManifest(raw());
    if (!m.anchors) return;
    expect(statSync(join(MODELS, m.anchors.file)).size).toBe(m.anchors.bytes);
    for (const g of m.anchors.graphs) expect(existsSync(join(MODELS, g)), `models/${g}`).toBe(true);
    for (const v of VARIANTS) {
      const files = filesFor(m, 'all', v);
      expect(files.includes(m.anchors.file)).toBe(m.anchors.graphs.includes(files[0]));
    }
  });
  it("the beat-time units decode to finite frames whose rotations are orthonormal to the units' storage (1e-3)", () => {
    const m = parseManifest(raw());
    if (!m.beatTime) return;
    const u = readUnits(new Uint8Array(readFileSync(join(MODELS, m.beatTime.units))), m, m.beatTime.units);
    let worst = 0;
    for (let o = 0; o < u.length; o += 219)
      for (let j = 0; j < 24; j++)
        for (let a = 0; a < 3; a++)
          for (let b = 0; b < 3; b++) {
            const r = o + j * 9;
            const dot = u[r + a * 3] * u[r + b * 3] + u[r + a * 3 + 1] * u[r + b * 3 + 1] + u[r + a * 3 + 2] * u[r + b * 3 + 2];
            worst = Math.max(worst, Math.abs(dot - (a === b ? 1 : 0)));
          }
    expect(worst).toBeLessThan(1e-3);
  });
});

describe('bad manifests', () => {
  const bad = (edit: (j: any) => void) => {
    const j = raw();
    edit(j);
    return () => parseManifest(j, 'x/manifest.json');
  };
  it('names the source and the field', () => {
    expect(() => parseManifest(null, 'x/manifest.json')).toThrow(/x\/manifest.json: "\(root\)" must be an object/);
    expect(
      bad((j) => {
        j.genres = { waltz: j.genres.waltz ?? Object.values(j.genres)[0] };
      }),
    ).toThrow(/must include "all"/);
    expect(
      bad((j) => {
        j.feature_norm.mean = j.feature_norm.mean.slice(1);
      }),
    ).toThrow(/feature_norm.mean/);
    expect(
      bad((j) => {
        j.freezing = {};
      }),
    ).toThrow(/freezing.pose_threshold/);
    expect(
      bad((j) => {
        j.genres.all.banks = '../../etc/passwd';
      }),
    ).toThrow(/genres.all.banks.*relative file name/);
    expect(
      bad((j) => {
        delete j.variants.rb;
      }),
    ).toThrow(/"variants.rb" is missing/);
    expect(
      bad((j) => {
        delete j.variants.full;
        delete j.beat_time;
      }),
    ).toThrow(/"variants.full" is missing/);
    expect(
      bad((j) => {
        j.variants.rb.tb = true;
      }),
    ).toThrow(/variants.rb.tb/);
    expect(
      bad((j) => {
        j.app_variant = 'fast';
      }),
    ).toThrow(/"app_variant" must be one of baseline, rb, tb, full/);
    expect(
      bad((j) => {
        j.dims.music_frames = 200;
      }),
    ).toThrow(/dims.music_frames/);
    expect(
      bad((j) => {
        delete j.bank.latent_width;
      }),
    ).toThrow(/x\/manifest.json: "bank.latent_width" must be a positive integer/);
    expect(
      bad((j) => {
        delete j.dims.prior_tokens;
      }),
    ).toThrow(/"dims.prior_tokens" must be a positive integer/);
    expect(
      bad((j) => {
        j.N = j.bank.codes;
        j.K = j.dims.future;
      }),
    ).toThrow(/one-letter keys of an older exporter: "K" \(now "dims.future"\), "N" \(now "bank.codes"\)/);
    if (raw().anchors) {
      expect(
        bad((j) => {
          j.anchors.tensors[1].offset = 4;
        }),
      ).toThrow(/"anchors.tensors\[1\].offset" must be \d+ \(the tensors follow one another\), got 4/);
    }
    expect(() => parseManifest(raw(), 'x')).not.toThrow(ManifestError);
  });
  it('the app variant danced in beat time needs no frame-time predictor; every other variant does', () => {
    const j = raw();
    if (!j.beat_time) return; // frame-time models: every variant has its predictor (checked above)
    delete j.variants[j.app_variant ?? 'full'];
    const m = parseManifest(j);
    expect(m.predictors[m.appVariant]).toBeUndefined();
    expect(stepGraph(m, m.appVariant)).toBe(m.beatTime!.chooser);
    expect(filesFor(m, 'all', m.appVariant)).not.toContain(undefined);
    const other = VARIANTS.find((v) => v !== m.appVariant)!;
    expect(() => parseManifest({ ...j, app_variant: other }, 'x/manifest.json')).toThrow(`"variants.${m.appVariant}" is missing`);
  });
  it('"noise" (the size of the predictors random input): absent or 0 = none, a non-negative integer, else a clear error', () => {
    const withNoise = (v: unknown) => {
      const j = raw();
      if (v === undefined) delete j.noise;
      else j.noise = v;
      return j;
    };
    expect(parseManifest(withNoise(undefined)).noise).toBe(0);
    expect(parseManifest(withNoise(0)).noise).toBe(0);
    expect(parseManifest(withNoise(16)).noise).toBe(16);
    for (const v of [-1, 1.5, '8', true, [8]]) {
      expect(() => parseManifest(withNoise(v), 'x/manifest.json')).toThrow(
        `x/manifest.json: "noise" must be a non-negative integer (0 or absent: none), got ${JSON.stringify(v)}`,
      );
    }
  });
  it('units: float16 rotations decode exactly (IEEE 754 half), then float32 translations; wrong sizes are named', () => {
    expect([0x3c00, 0xc000, 0x3555, 0x7bff, 0x0001, 0x8000, 0x7c00].map(halfToFloat)).toEqual([1, -2, 0.333251953125, 65504, 2 ** -24, -0, Infinity]);
    expect(halfToFloat(0x7e00)).toBeNaN();
    const m = parseManifest(raw());
    if (!m.beatTime) return;
    const unit = { tag: 'a', genre: 'waltz', beats: 1, bar: 0, period: 1, offset: 0, frames: 2 };
    const two = { ...m, beatTime: { ...m.beatTime, table: [unit], unitsDtype: { rotations: 'float16' as const, translation: 'float32' as const } } };
    const bytes = new Uint8Array(2 * 216 * 2 + 2 * 3 * 4);
    const view = new DataView(bytes.buffer);
    for (let i = 0; i < 2 * 216; i++) view.setUint16(2 * i, i % 2 ? 0xbc00 : 0x3800, true); // -1, 0.5
    for (let i = 0; i < 6; i++) view.setFloat32(2 * 216 * 2 + 4 * i, 0.1 * (i + 1), true);
    const u = readUnits(bytes, two, 'units.bin');
    expect([u[0], u[1], u[215], u[216], u[218], u[219], u[219 + 216], u[437]]).toEqual([
      0.5,
      -1,
      -1,
      Math.fround(0.1),
      Math.fround(0.3),
      0.5,
      Math.fround(0.4),
      Math.fround(0.6),
    ]);
    expect(() => readUnits(bytes.subarray(2), two, 'units.bin')).toThrow(
      'models/units.bin: the units (1 units, 2 frames x 219) must be 888 bytes (rotations as float16, then translations as float32), the file has 886 bytes',
    );
  });
  it('rejects bank and seed files of the wrong size or with NaN', () => {
    const m = parseManifest(raw());
    expect(() => readBanks(new Uint8Array(12), m, 'banks/all.bin')).toThrow(/models\/banks\/all.bin: a bank file .* has 12 bytes/);
    const seed = new Float32Array(m.past * m.dim);
    seed[5] = NaN;
    expect(() => readSeed(new Uint8Array(seed.buffer), m, 'seeds/all.bin')).toThrow(/seeds\/all.bin.*non-finite value at index 5/);
  });
});
