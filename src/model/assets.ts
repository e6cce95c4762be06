// The shipped models as vite assets, so the production build is self-contained (page and worker alike).
// modelUrls() -> { 'rb.onnx': url, 'banks/all.bin': url, ... }; bundledManifest() -> Manifest (or a clear error).

import { type Manifest, parseManifest } from './manifest.ts';

// '?url&no-inline': always a same-origin file, never a data: URL (the page's CSP allows connect-src 'self' only);
// models/parity/ (export.py's PyTorch outputs for tests/model/parity.test.ts) is not the page's
const urls = import.meta.glob(['../../models/**/*.{onnx,bin}', '!../../models/parity/**'], {
  query: '?url&no-inline',
  import: 'default',
  eager: true,
}) as Record<string, string>;
const manifests = import.meta.glob('../../models/manifest.json', { import: 'default', eager: true }) as Record<string, unknown>;

/** models/<file> -> URL of the emitted asset. */
export function modelUrls(): Record<string, string> {
  const out: Record<string, string> = {};
  for (const [k, v] of Object.entries(urls)) out[k.replace(/^.*?\/models\//, '')] = v;
  return out;
}

/** The manifest built into this bundle, validated. */
export function bundledManifest(): Manifest {
  const json = manifests['../../models/manifest.json'];
  if (json === undefined) throw new Error('models/manifest.json is missing from this build: run the export (train/) and rebuild');
  return parseManifest(json);
}
