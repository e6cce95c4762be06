// What the page downloads of models/: the files it fetches before its first moving frame, and every model file the
// production build ships, of every model set (src/model/assets.ts bundles them; the manifests are inside the bundle).
// The A/B's comparison (models/fact/ by default) is fetched only after that frame, so it is not in the first figure.
//   firstFrameFiles(manifest, genre) -> the files generate() loads for the app variant and one genre (filesFor, as
//   loadAll reads them); modelBytes(models dir, genre) -> their bytes, the shipped total, and the goal.

import { readdirSync, readFileSync, statSync } from 'node:fs';
import { join, relative } from 'node:path';
import { danceGenres } from '../src/model/genres.ts';
import { filesFor, type Manifest, parseManifest } from '../src/model/manifest.ts';

/** The most the page should fetch of models/ before its first moving frame, for any genre (issue 28: each genre's
 * files are fetched when it is picked, so the build may ship more than this; it ships no file the page cannot
 * fetch). */
export const GOAL_BYTES = 10e6;

/** (manifest, genre) -> the files the page fetches before the app variant's first moving frame, relative to models/:
 * its graphs, the genre's seed and banks, and in beat time the units (and any file a graph reads as external data). */
export function firstFrameFiles(m: Manifest, genre: string): string[] {
  return [...new Set(filesFor(m, genre, m.appVariant))];
}

/** models dir -> every file the production build bundles: *.onnx and *.bin under it (models/fact/ too) but any set's
 * parity/ (src/model/assets.ts), relative to it */
export function shippedFiles(models: string): string[] {
  const out: string[] = [];
  const walk = (dir: string) => {
    for (const e of readdirSync(dir, { withFileTypes: true })) {
      const p = join(dir, e.name);
      if (e.isDirectory()) {
        if (e.name !== 'parity') walk(p);
      } else if (/\.(onnx|bin)$/.test(e.name)) out.push(relative(models, p));
    }
  };
  walk(models);
  return out.sort();
}

export interface ModelBytes {
  firstFrame: number; // bytes of firstFrameFiles
  firstFrameFiles: string[];
  largest: { genre: string; bytes: number }; // the genre whose first moving frame needs the most
  models: number; // bytes of shippedFiles
  goal: number; // GOAL_BYTES
}

/** (models dir, genre) -> what the page fetches before its first moving frame and what the build ships, in bytes. */
export function modelBytes(models: string, genre = 'all'): ModelBytes {
  const m = parseManifest(JSON.parse(readFileSync(join(models, 'manifest.json'), 'utf8')), join(models, 'manifest.json'));
  const size = (f: string) => statSync(join(models, f)).size;
  const files = firstFrameFiles(m, genre);
  const bytesOf = (g: string) => firstFrameFiles(m, g).reduce((n, f) => n + size(f), 0);
  const largest = ['all', ...danceGenres(m)].map((g) => ({ genre: g, bytes: bytesOf(g) })).reduce((a, b) => (b.bytes > a.bytes ? b : a));
  return {
    firstFrame: bytesOf(genre),
    firstFrameFiles: files,
    largest,
    models: shippedFiles(models).reduce((n, f) => n + size(f), 0),
    goal: GOAL_BYTES,
  };
}
