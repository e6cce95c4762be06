// models/manifest.json (the shipped one) parses, names files that exist with the right sizes; bad manifests fail clearly.

import { existsSync, readFileSync, statSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { filesFor, ManifestError, parseManifest, stepGraph, VARIANTS } from '../../src/model/manifest.ts';
import { readBanks, readSeed } from '../../src/model/seed.ts';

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
      expect(b.B.length).toBe(m.N * m.Z);
      const seed = readSeed(new Uint8Array(readFileSync(join(MODELS, m.genres[g].seed))), m, m.genres[g].seed);
      expect(seed[216]).toBe(0); // trans x, z start at 0
      expect(seed[218]).toBe(0);
    }
    for (const v of VARIANTS) expect(statSync(join(MODELS, stepGraph(m, v))).size).toBeGreaterThan(1000);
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
  it('rejects bank and seed files of the wrong size or with NaN', () => {
    const m = parseManifest(raw());
    expect(() => readBanks(new Uint8Array(12), m, 'banks/all.bin')).toThrow(/models\/banks\/all.bin: a bank file .* has 12 bytes/);
    const seed = new Float32Array(m.past * m.dim);
    seed[5] = NaN;
    expect(() => readSeed(new Uint8Array(seed.buffer), m, 'seeds/all.bin')).toThrow(/seeds\/all.bin.*non-finite value at index 5/);
  });
});
