// The model sets this build holds, as vite assets, so the production build is self-contained (page and worker alike).
// A model set is a folder with its own manifest.json: models/ (what the page dances as Nonstop) and models/fact/ (the
// paper's FACT, for the A/B). A file's URL is only a name: nothing is fetched until a worker opens that set.
// modelUrls(set) -> { 'rb.onnx': url, 'banks/all.bin': url, ... }; bundledManifest(set) -> Manifest (or a clear error).

import { type Manifest, parseManifest } from './manifest.ts';

/** The model sets of this build, each named by its folder. */
export const MODEL_SETS = ['models', 'models/fact'] as const;
export type ModelSet = (typeof MODEL_SETS)[number];

// '?url&no-inline': always a same-origin file, never a data: URL (the page's CSP allows connect-src 'self' only);
// a set's parity/ (export.py's PyTorch outputs for tests/model/parity.test.ts) is not the page's
const urls = import.meta.glob(['../../models/**/*.{onnx,bin}', '!../../models/**/parity/**'], {
  query: '?url&no-inline',
  import: 'default',
  eager: true,
}) as Record<string, string>;
// one manifest per set of MODEL_SETS (vite needs the paths written out)
const manifests = import.meta.glob<unknown>(['../../models/manifest.json', '../../models/fact/manifest.json'], {
  import: 'default',
  eager: true,
});

// glob key ('../../models/fact/rb.onnx') -> the set holding that file (the deepest folder of MODEL_SETS it lies in)
// and its path inside the set
function place(key: string): { set: ModelSet; file: string } | null {
  const path = key.replace(/^(\.\.\/)+/, '');
  const set = [...MODEL_SETS].sort((a, b) => b.length - a.length).find((s) => path.startsWith(`${s}/`));
  return set ? { set, file: path.slice(set.length + 1) } : null;
}

/** set -> { file inside the set: URL of the emitted asset }, for that set's files only. */
export function modelUrls(set: ModelSet): Record<string, string> {
  const out: Record<string, string> = {};
  for (const [k, v] of Object.entries(urls)) {
    const p = place(k);
    if (p?.set === set) out[p.file] = v;
  }
  return out;
}

/** set -> its manifest built into this bundle, validated. */
export function bundledManifest(set: ModelSet): Manifest {
  const json = manifests[`../../${set}/manifest.json`];
  if (json === undefined) throw new Error(`${set}/manifest.json is missing from this build: run the export (train/) and rebuild`);
  return parseManifest(json, `${set}/manifest.json`);
}
