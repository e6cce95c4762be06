// The build's model sets (src/model/assets.ts): each set's files are its own, named inside its folder (models/ holds
// none of models/fact/'s, and no set's parity/ is bundled), and each set's manifest is its own.
import { existsSync } from 'node:fs';
import { join, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { bundledManifest, MODEL_SETS, modelUrls } from '../../src/model/assets.ts';
import { filesFor, VARIANTS } from '../../src/model/manifest.ts';

const ROOT = resolve(import.meta.dirname, '../..');
const HAS_SETS = MODEL_SETS.every((s) => existsSync(join(ROOT, s, 'manifest.json')));

describe.skipIf(!HAS_SETS)('model sets of the build', () => {
  it("lists each set's own files, every file each of its variants needs, and no parity/", () => {
    for (const set of MODEL_SETS) {
      const urls = modelUrls(set),
        m = bundledManifest(set);
      expect(Object.keys(urls).some((f) => f.split('/').includes('parity'))).toBe(false);
      for (const v of VARIANTS) for (const f of filesFor(m, 'all', v)) expect(urls, `${set}/${f}`).toHaveProperty([f]);
    }
    expect(Object.keys(modelUrls('models')).some((f) => f.startsWith('fact/'))).toBe(false);
    expect(modelUrls('models/fact')['rb.onnx']).not.toBe(modelUrls('models')['rb.onnx']);
  });

  it("reads each set's manifest: models/ dances in beat time, models/fact/ steps frame-time predictors only", () => {
    expect(bundledManifest('models').beatTime).not.toBeNull();
    const fact = bundledManifest('models/fact');
    expect(fact.beatTime).toBeNull();
    expect(fact.noise).toBe(0);
  });
});
