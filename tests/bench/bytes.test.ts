// bench/bytes.ts: what the page fetches of models/ before its first moving frame is what generate() loads for the app
// variant and one genre; what the build ships is every model file of every set (models/fact/ too) but their parity/.

import { existsSync, readFileSync, statSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { firstFrameFiles, GOAL_BYTES, modelBytes, shippedFiles } from '../../bench/bytes.ts';
import { filesFor, parseManifest } from '../../src/model/manifest.ts';

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
const m = parseManifest(JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8')));
const size = (f: string) => statSync(join(MODELS, f)).size;

describe('model bytes', () => {
  it("the first moving frame needs the app variant's files for one genre, no other variant's", () => {
    const files = firstFrameFiles(m, 'all');
    expect(files).toEqual([...new Set(filesFor(m, 'all', m.appVariant))]);
    if (m.beatTime) {
      expect(files).toEqual(expect.arrayContaining([m.beatTime.chooser, m.beatTime.units, m.beatTime.rb, m.beatTime.tb, m.genres.all.seed]));
      for (const p of Object.values(m.predictors)) expect(files).not.toContain(p);
    }
    expect(firstFrameFiles(m, 'waltz')).toContain(m.genres.waltz.seed);
    // a pack's genre: its units and seed alone, no graph
    for (const [g, p] of Object.entries(m.packs?.genres ?? {})) expect(firstFrameFiles(m, g)).toEqual([p.units, p.seed]);
  });

  it('counts those files and every model file the build ships (parity/ stays out of it)', () => {
    const b = modelBytes(MODELS);
    expect(b.firstFrame).toBe(firstFrameFiles(m, 'all').reduce((n, f) => n + size(f), 0));
    const shipped = shippedFiles(MODELS);
    expect(shipped).toEqual(expect.arrayContaining(filesFor(m, 'all', 'baseline')));
    expect(shipped.some((f) => f.split('/').includes('parity'))).toBe(false);
    if (existsSync(join(MODELS, 'fact/manifest.json'))) expect(shipped).toContain('fact/predictor_baseline.onnx');
    expect(b.models).toBe(shipped.reduce((n, f) => n + size(f), 0));
    expect(b.firstFrame).toBeLessThan(b.models);
    expect(b.goal).toBe(GOAL_BYTES);
    expect(b.largest.bytes).toBeGreaterThanOrEqual(b.firstFrame);
    console.log(
      `before the first moving frame ${(b.firstFrame / 1e6).toFixed(2)} MB (${b.firstFrameFiles.join(', ')}); shipped ${(b.models / 1e6).toFixed(2)} MB`,
    );
  });
});
