// Node CLI on the same src/ code as the page: song -> features -> generation (onnxruntime-web, wasm) -> BVH [+ GLB].
//   npm run generate -- song.mp3 --genre waltz --out dance.bvh [--glb out.glb] [--no-banks | --variant rb] [--json]
// Progress on stderr; freezing rate at the end; --json prints a machine-readable summary on stdout. Exit 1 on any error.

import * as ort from 'onnxruntime-web';
import { readFile, writeFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { basename, dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { decodeAudioFile } from '../audio/decode-node.ts';
import { computeFeatures } from '../audio/features.ts';
import { toBvh } from '../export/bvh.ts';
import { freezing } from '../motion/freezing.ts';
import { ManifestError, isVariant, parseManifest, type Variant } from './manifest.ts';
import { openModels, type Ort } from './sessions.ts';
import { checkSong, framesForSong, generateClip, preload } from './generate.ts';

// one wasm thread: on the 2-core machine 2 threads measured slower (41 vs 27 ms per full step)
ort.env.wasm.numThreads = 1;
const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const USAGE = `usage: npm run generate -- SONG --out dance.bvh [--genre all|<genre>] [--glb dance.glb]
                            [--no-banks | --variant baseline|rb|tb|full] [--json] [--models DIR] [--quiet]`;

interface Args {
  song: string;
  out: string;
  glb: string | null;
  genre: string;
  variant: Variant;
  json: boolean;
  quiet: boolean;
  models: string;
}

class UsageError extends Error {}

// argv -> Args, or UsageError
function parseArgs(argv: string[]): Args {
  const a: Partial<Args> = { genre: 'all', variant: 'full', json: false, quiet: false, glb: null, models: join(REPO, 'models') };
  const value = (i: number, flag: string) => {
    const v = argv[i + 1];
    if (v === undefined || v.startsWith('--')) throw new UsageError(`${flag} needs a value`);
    return v;
  };
  let noBanks = false, variantGiven = false;
  for (let i = 0; i < argv.length; i++) {
    const x = argv[i];
    if (x === '--out' || x === '-o') a.out = value(i++, x);
    else if (x === '--glb') a.glb = value(i++, x);
    else if (x === '--genre') a.genre = value(i++, x);
    else if (x === '--models') a.models = resolve(value(i++, x));
    else if (x === '--variant') {
      const v = value(i++, x);
      if (!isVariant(v)) throw new UsageError(`unknown variant "${v}": choose baseline, rb, tb or full`);
      a.variant = v; variantGiven = true;
    } else if (x === '--no-banks') noBanks = true;
    else if (x === '--json') a.json = true;
    else if (x === '--quiet') a.quiet = true;
    else if (x === '--help' || x === '-h') throw new UsageError('');
    else if (x.startsWith('-')) throw new UsageError(`unknown option ${x}`);
    else if (a.song) throw new UsageError(`one song at a time (got "${a.song}" and "${x}")`);
    else a.song = x;
  }
  if (noBanks && variantGiven && a.variant !== 'baseline') throw new UsageError('--no-banks is --variant baseline; give one of them');
  if (noBanks) a.variant = 'baseline';
  if (!a.song) throw new UsageError('no song given');
  if (!a.out) a.out = join(dirname(a.song), basename(a.song).replace(/\.[^.]*$/, '') + '.bvh');
  return a as Args;
}

// (label, done, total) -> a progress bar on stderr (redrawn in place on a terminal, a line per phase otherwise)
function progress(quiet: boolean) {
  const tty = process.stderr.isTTY;
  const finished = new Set<string>();
  let shown = -1;
  return (label: string, done: number, total: number) => {
    if (quiet || finished.has(label)) return;
    const frac = total > 0 ? Math.min(1, done / total) : 1;
    const pct = Math.floor(frac * 100);
    if (frac === 1) finished.add(label);
    if (pct === shown && frac < 1) return;
    shown = frac === 1 ? -1 : pct;
    const bar = '#'.repeat(Math.round(frac * 30)).padEnd(30, '.');
    if (tty) process.stderr.write(`\r${label.padEnd(9)}[${bar}] ${String(pct).padStart(3)}%${frac === 1 ? '\n' : ''}`);
    else if (frac === 1) process.stderr.write(`${label.padEnd(9)}[${bar}] 100%\n`);
  };
}

// Args -> writes the BVH (and GLB), returns the summary
async function main(args: Args) {
  const t0 = performance.now();
  const show = progress(args.quiet);
  const manifestPath = join(args.models, 'manifest.json');
  if (!existsSync(manifestPath)) throw new Error(`${manifestPath}: missing (export the models first: see train/)`);
  let json: unknown;
  try {
    json = JSON.parse(await readFile(manifestPath, 'utf8'));
  } catch (e) {
    throw new ManifestError(manifestPath, `not valid JSON (${(e as Error).message})`);
  }
  const manifest = parseManifest(json, manifestPath);
  if (!manifest.genres[args.genre]) throw new Error(`unknown genre "${args.genre}": choose one of ${Object.keys(manifest.genres).join(', ')}`);

  show('decode', 0, 1);
  const audio = await decodeAudioFile(args.song);
  checkSong(audio.samples, audio.sampleRate, args.song);
  show('decode', 1, 1);
  const tFeat = performance.now();
  const features = computeFeatures(audio.samples, audio.sampleRate, (d) => show('features', d, 1));
  show('features', 1, 1);

  const store = openModels(ort as unknown as Ort, manifest, async (f) => new Uint8Array(await readFile(join(args.models, f))));
  const frames = framesForSong(audio.samples.length, audio.sampleRate, manifest.fps);
  show('models', 0, 1);
  const tLoad = performance.now();
  await preload(store, args.genre, args.variant);
  show('models', 1, 1);
  const tGen = performance.now();
  const clip = await generateClip(store, { features, frames, genre: args.genre, variant: args.variant, onProgress: (d, t) => show('dance', d, t) });
  const tDone = performance.now();

  await writeFile(args.out, toBvh(clip, { source: args.out }));
  if (args.glb) {
    const { toGlb, avatarScene } = await import('../export/glb.ts');
    const avatarPath = join(REPO, 'public/avatar.glb');
    const avatar = existsSync(avatarPath) ? await avatarScene(new Uint8Array(await readFile(avatarPath)).buffer, avatarPath) : undefined;
    await writeFile(args.glb, new Uint8Array(await toGlb(clip, avatar)));
  }
  const fz = freezing(clip, manifest.freezing);
  const seconds = audio.samples.length / audio.sampleRate;
  return {
    song: args.song, out: args.out, glb: args.glb, genre: args.genre, variant: args.variant, models: manifest.version,
    seconds, frames: clip.frames, fps: manifest.fps,
    freeze_rate: fz.rate, frozen_windows: fz.frozen,
    thresholds: { pose: manifest.freezing.poseThreshold, trans: manifest.freezing.transThreshold },
    timing_s: { features: (tLoad - tFeat) / 1000, load_models: (tGen - tLoad) / 1000, generate: (tDone - tGen) / 1000, total: (performance.now() - t0) / 1000 },
    realtime_factor: seconds / ((tDone - tGen) / 1000),
    windows: fz.windows.map((w) => ({ delta_pose: w.deltaPose, delta_trans: w.deltaTrans, frozen: w.frozen })),
  };
}

let args: Args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (e) {
  const msg = (e as Error).message;
  process.stderr.write(`${msg ? `error: ${msg}\n` : ''}${USAGE}\n`);
  process.exit(msg ? 2 : 0);
}
main(args).then(
  (s) => {
    process.stderr.write(`${s.frames} frames (${s.seconds.toFixed(2)} s) -> ${s.out}${s.glb ? ` and ${s.glb}` : ''}; ` +
      `${s.variant}, genre ${s.genre}; ${s.realtime_factor.toFixed(1)}x real time\n` +
      `freezing rate ${(100 * s.freeze_rate).toFixed(1)}% (${s.frozen_windows} of ${s.windows.length} one-second windows)\n`);
    if (args.json) process.stdout.write(JSON.stringify(s) + '\n');
    process.exit(0);
  },
  (e: unknown) => {
    process.stderr.write(`\nerror: ${e instanceof Error ? e.message : String(e)}\n`);
    process.exit(1);
  },
);
