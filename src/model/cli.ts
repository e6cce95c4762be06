// Node CLI on the same src/ code as the page: song -> features -> generation (onnxruntime-web, wasm) -> BVH [+ GLB].
//   npm run generate -- song.mp3 --genre waltz --out dance.bvh [--glb out.glb] [--no-banks | --variant rb] [--json]
// Evaluation options: --seed seed.npy (120 ground-truth frames instead of the genre's seed), --start S (the dance and
// its features begin S seconds into the song), --frames N (exactly N frames), --features song.npy (precomputed
// `npm run features` output: the song is then only read for its duration, and not at all when --frames is given).
// --take N picks one of many dances for the same song (the predictors' noise input, spec/README.md "Takes"; default 0).
// Progress on stderr; freezing rate at the end; --json prints a machine-readable summary on stdout. Exit 1 on any error.

import { existsSync } from 'node:fs';
import { readFile, writeFile } from 'node:fs/promises';
import { basename, dirname, isAbsolute, join, relative, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import * as ort from 'onnxruntime-web';
import { decodeAudioFile } from '../audio/decode-node.ts';
import { computeFeatures, type Features, featuresFrom } from '../audio/features.ts';
import type { BeatGrid } from '../audio/grid.ts';
import { decodeNpy } from '../audio/npy.ts';
import { toBvh } from '../export/bvh.ts';
import { freezing } from '../motion/freezing.ts';
import { checkGenre, checkSong, type DancedUnit, frameGenre, framesForSong, type GenreChoice, generateClip, MAX_SECONDS, preload } from './generate.ts';
import { AUTO } from './genres.ts';
import { isVariant, type Manifest, ManifestError, parseManifest, type Variant } from './manifest.ts';
import { MAX_TAKE } from './noise.ts';
import { type Ort, openModels } from './sessions.ts';

// one wasm thread: on the 2-core machine 2 threads measured slower (41 vs 27 ms per full step)
ort.env.wasm.numThreads = 1;
const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '../..');
const USAGE = `usage: npm run generate -- SONG --out dance.bvh [--genre auto|all|<genre>] [--glb dance.glb]
                            [--no-banks | --variant baseline|rb|tb|full] [--json] [--models DIR] [--quiet]
                            [--seed seed.npy] [--start SECONDS] [--frames N] [--features song.npy] [--take N]
  --genre     auto (default): the song picks one by spec/genres.json's rule; all: the Tang ballroom genres by tempo;
              or a genre with units, e.g. house, krump, "middle hip-hop", waltz (a wrong name lists them)
  --variant   default: the manifest's app_variant (what the page's Nonstop mode runs)
  --take      which take of the dance, 0..4294967295 (default 0): same song + same take = the same dance
              (models with a noise input only; others dance every take alike)
  --seed      float32 (120, 219) world-space frames (rotmat row-major + trans) used as the seed
  --start     the dance starts this many seconds into the song (features and output both begin there)
  --frames    generate exactly N frames (default: to the song's end)
  --features  float32 (T, 35) features of the song from npm run features; SONG may then be left out if --frames is given`;

interface Args {
  song: string | null;
  out: string;
  glb: string | null;
  genre: string;
  variant: Variant | null; // null: the manifest's app_variant
  json: boolean;
  quiet: boolean;
  models: string;
  seed: string | null;
  start: number;
  frames: number | null;
  features: string | null;
  take: number;
}

class UsageError extends Error {}

// argv -> Args, or UsageError
function parseArgs(argv: string[]): Args {
  const a: Partial<Args> = {
    song: null,
    genre: AUTO,
    variant: null,
    json: false,
    quiet: false,
    glb: null,
    models: join(REPO, 'models'),
    seed: null,
    start: 0,
    frames: null,
    features: null,
    take: 0,
  };
  const value = (i: number, flag: string) => {
    const v = argv[i + 1];
    if (v === undefined || v.startsWith('--')) throw new UsageError(`${flag} needs a value`);
    return v;
  };
  let noBanks = false,
    variantGiven = false;
  for (let i = 0; i < argv.length; i++) {
    const x = argv[i];
    if (x === '--out' || x === '-o') a.out = value(i++, x);
    else if (x === '--glb') a.glb = value(i++, x);
    else if (x === '--genre') a.genre = value(i++, x);
    else if (x === '--models') a.models = resolve(value(i++, x));
    else if (x === '--seed') a.seed = value(i++, x);
    else if (x === '--features') a.features = value(i++, x);
    else if (x === '--start') {
      const v = value(i++, x),
        s = Number(v);
      if (!/^\s*[0-9.eE+]+\s*$/.test(v) || !Number.isFinite(s) || s < 0) throw new UsageError(`--start "${v}": give seconds, a number >= 0`);
      a.start = s;
    } else if (x === '--frames') {
      const v = value(i++, x),
        n = Number(v);
      if (!/^\d+$/.test(v) || n < 1) throw new UsageError(`--frames "${v}": give a whole number of frames`);
      a.frames = n;
    } else if (x === '--take') {
      const v = value(i++, x),
        n = Number(v);
      if (!/^\d+$/.test(v) || n > MAX_TAKE) throw new UsageError(`--take "${v}": give a take number, a whole number from 0 to ${MAX_TAKE}`);
      a.take = n;
    } else if (x === '--variant') {
      const v = value(i++, x);
      if (!isVariant(v)) throw new UsageError(`unknown variant "${v}": choose baseline, rb, tb or full`);
      a.variant = v;
      variantGiven = true;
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
  if (!a.song && !a.features) throw new UsageError('no song given');
  if (!a.song && a.frames === null) throw new UsageError('--features without a song needs --frames (the song gives the duration otherwise)');
  if (!a.out && !a.song) throw new UsageError('--out is needed when no song is given');
  if (!a.out) a.out = join(dirname(a.song!), `${basename(a.song!).replace(/\.[^.]*$/, '')}.bvh`);
  return a as Args;
}

// (.npy path, manifest) -> the seed override: float32 (past, 219); throws naming the file
async function readSeedNpy(path: string, m: Manifest): Promise<Float32Array> {
  const { data, shape } = decodeNpy(await readBytes(path, 'seed'), path);
  if (shape.length !== 2 || shape[0] !== m.past || shape[1] !== m.dim) {
    throw new Error(`${path}: a seed must be float32 (${m.past}, ${m.dim}) world-space frames, the file holds (${shape.join(', ')})`);
  }
  const bad = data.findIndex((x) => !Number.isFinite(x));
  if (bad >= 0) throw new Error(`${path}: the seed holds a non-finite value at frame ${Math.floor(bad / m.dim)}, column ${bad % m.dim}`);
  return data;
}

// (.npy path, manifest) -> precomputed song features: float32 (T, 35); throws naming the file
async function readFeaturesNpy(path: string, m: Manifest): Promise<Features> {
  const { data, shape } = decodeNpy(await readBytes(path, 'features'), path);
  if (shape.length !== 2 || shape[1] !== m.featureDim || shape[0] < 1) {
    throw new Error(`${path}: features must be float32 (T, ${m.featureDim}) from npm run features, the file holds (${shape.join(', ')})`);
  }
  const bad = data.findIndex((x) => !Number.isFinite(x));
  if (bad >= 0) throw new Error(`${path}: the features hold a non-finite value at frame ${Math.floor(bad / m.featureDim)}`);
  return featuresFrom(data, shape[0]);
}

// (path, what) -> bytes, or an error naming the file
async function readBytes(path: string, what: string): Promise<Uint8Array> {
  if (!existsSync(path)) throw new Error(`${path}: ${what} file not found`);
  return new Uint8Array(await readFile(path));
}

// (features, first frame) -> the features from that frame on (a view), with the grid of that part of the song
function fromFrame(f: Features, first: number, dim: number): Features {
  const k = Math.min(first, f.frames);
  return k === 0 ? f : featuresFrom(f.data.subarray(k * dim), f.frames - k);
}

// the grid generate() danced to -> the summary's "grid": {bpm, meter, clear_beat}
function summaryGrid(g: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null): { bpm: number; meter: number; clear_beat: boolean } | null {
  return g && { bpm: g.bpm, meter: g.meter, clear_beat: g.clearBeat };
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
  const manifest = await readManifest(args.models);
  checkGenre(manifest, args.genre, args.variant ?? manifest.appVariant);

  const fps = manifest.fps;
  const seed = args.seed ? await readSeedNpy(args.seed, manifest) : undefined;
  const given = args.features ? await readFeaturesNpy(args.features, manifest) : null;

  // the song: decoded for its features, or (with --features) only for its duration when --frames is not given
  let songFrames: number | null = null,
    songSeconds: number | null = null,
    all = given;
  const tFeat = performance.now();
  if (!given || args.frames === null) {
    show('decode', 0, 1);
    const audio = await decodeAudioFile(args.song!);
    checkSong(audio.samples, audio.sampleRate, args.song!);
    show('decode', 1, 1);
    songSeconds = audio.samples.length / audio.sampleRate;
    songFrames = framesForSong(audio.samples.length, audio.sampleRate, fps);
    if (given && Math.abs(given.frames - songFrames) > 2) {
      throw new Error(
        `${args.features}: ${given.frames} feature frames, but ${args.song} is ${songFrames} frames (${songSeconds.toFixed(2)} s) long: features of another song?`,
      );
    }
    if (!all) all = computeFeatures(audio.samples, audio.sampleRate, (d) => show('features', d, 1));
    show('features', 1, 1);
  } else if (args.song && !existsSync(args.song)) throw new Error(`${args.song}: file not found`);

  // --start and --frames -> the first feature frame and the output length
  const first = Math.round(args.start * fps);
  const source = args.features ?? args.song!;
  const available = songFrames ?? all!.frames;
  if (first >= available) throw new Error(`${source}: --start ${args.start} s is past the song's end (${(available / fps).toFixed(2)} s)`);
  const frames = args.frames ?? songFrames! - first;
  if (frames < manifest.past) {
    throw new Error(
      args.frames !== null
        ? `--frames ${frames}: the seed alone is ${manifest.past} frames; give at least ${manifest.past}`
        : `${source}: from --start ${args.start} s the song has ${(frames / fps).toFixed(2)} s left; Nonstop needs at least ${manifest.past / fps} s`,
    );
  }
  if (frames > MAX_SECONDS * fps) throw new Error(`--frames ${frames}: the limit is ${MAX_SECONDS * fps} (${MAX_SECONDS / 60} min)`);
  const features = fromFrame(all!, first, manifest.featureDim);

  // messages name a file by its path from the repository (models/..., models/fact/...), or by its absolute path
  const rel = relative(REPO, args.models);
  const folder = rel && !rel.startsWith('..') && !isAbsolute(rel) ? rel : args.models;
  const store = openModels(ort as unknown as Ort, manifest, async (f) => new Uint8Array(await readFile(join(args.models, f))), folder);
  show('models', 0, 1);
  const tLoad = performance.now();
  const variant = args.variant ?? manifest.appVariant;
  await preload(store, args.genre, variant);
  show('models', 1, 1);
  const tGen = performance.now();
  let grid: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null = null;
  let danced: GenreChoice | null = null;
  let units: DancedUnit[] = [];
  const clip = await generateClip(store, {
    features,
    frames,
    seed,
    take: args.take,
    genre: args.genre,
    variant,
    onProgress: (d, t) => show('dance', d, t),
    onGrid: (g) => (grid = g),
    onGenre: (g) => (danced = g),
    onUnits: (u) => (units = u),
  });
  const tDone = performance.now();

  await writeFile(args.out, toBvh(clip, { source: args.out }));
  if (args.glb) {
    const { toGlb, avatarScene } = await import('../export/glb.ts');
    const avatarPath = join(REPO, 'public/avatar.glb');
    const avatar = existsSync(avatarPath) ? await avatarScene(new Uint8Array(await readFile(avatarPath)).buffer, avatarPath) : undefined;
    await writeFile(args.glb, new Uint8Array(await toGlb(clip, avatar)));
  }
  const fz = freezing(clip, manifest.freezing);
  const seconds = clip.frames / fps;
  return {
    song: args.song,
    out: args.out,
    glb: args.glb,
    genre: (danced as GenreChoice | null)?.genre ?? frameGenre(manifest, args.genre, variant),
    genre_asked: args.genre,
    genre_why: (danced as GenreChoice | null)?.why ?? null,
    beat_level: (danced as GenreChoice | null)?.level ?? null,
    outside_warp: (danced as GenreChoice | null)?.outside ?? false,
    units,
    variant,
    models: manifest.version,
    seconds,
    song_seconds: songSeconds,
    start: first / fps,
    seed: args.seed,
    features: args.features,
    take: args.take,
    noise: manifest.noise,
    grid: summaryGrid(grid),
    frames: clip.frames,
    fps,
    freeze_rate: fz.rate,
    frozen_windows: fz.frozen,
    thresholds: { pose: manifest.freezing.poseThreshold, trans: manifest.freezing.transThreshold },
    timing_s: { features: (tLoad - tFeat) / 1000, load_models: (tGen - tLoad) / 1000, generate: (tDone - tGen) / 1000, total: (performance.now() - t0) / 1000 },
    realtime_factor: seconds / ((tDone - tGen) / 1000),
    windows: fz.windows.map((w) => ({ delta_pose: w.deltaPose, delta_trans: w.deltaTrans, frozen: w.frozen })),
  };
}

// models folder -> its manifest, parsed, or an error naming the file
async function readManifest(models: string): Promise<Manifest> {
  const manifestPath = join(models, 'manifest.json');
  if (!existsSync(manifestPath)) throw new Error(`${manifestPath}: missing (export the models first: see train/)`);
  let json: unknown;
  try {
    json = JSON.parse(await readFile(manifestPath, 'utf8'));
  } catch (e) {
    throw new ManifestError(manifestPath, `not valid JSON (${(e as Error).message})`);
  }
  return parseManifest(json, manifestPath);
}

// a pack's beat level, outside the warp or not -> the words the summary gives it ('' for the song's own beats)
function levelWords(level: number | null, outside: boolean): string {
  const at = level === 0.5 ? ', danced at half time (every other beat)' : level === 2 ? ', danced at double time (half beats)' : '';
  return at + (outside ? ', its units warped past their tempo range (no unit fits this tempo)' : '');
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
    process.stderr.write(
      `${s.frames} frames (${s.seconds.toFixed(2)} s${s.start ? ` from ${s.start.toFixed(2)} s` : ''}) -> ${s.out}${s.glb ? ` and ${s.glb}` : ''}; ` +
        `${s.variant}, genre ${s.genre}${s.genre_why && s.genre_asked === AUTO ? ` (auto: ${s.genre_why})` : ''}${levelWords(s.beat_level, s.outside_warp)}${s.take ? `, take ${s.take}${s.noise ? '' : ' (these models have no noise input: every take is the same dance)'}` : ''}; ${s.realtime_factor.toFixed(1)}x real time\n` +
        `freezing rate ${(100 * s.freeze_rate).toFixed(1)}% (${s.frozen_windows} of ${s.windows.length} one-second windows)\n` +
        (s.grid
          ? s.grid.clear_beat
            ? `beat time: ${s.grid.bpm.toFixed(1)} BPM, ${s.grid.meter}/4\n`
            : 'no clear beat: danced to a steady 120 BPM grid\n'
          : ''),
    );
    if (args.json) process.stdout.write(`${JSON.stringify(s)}\n`);
    process.exit(0);
  },
  (e: unknown) => {
    process.stderr.write(`\nerror: ${e instanceof Error ? e.message : String(e)}\n`);
    process.exit(1);
  },
);
