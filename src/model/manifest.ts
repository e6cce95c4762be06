// Load and validate models/manifest.json: the one place the runtime learns N, Z, P, D, file names and thresholds.
// parseManifest(json, source) -> Manifest, or a ManifestError naming the source and the bad field.

export type Variant = 'baseline' | 'rb' | 'tb' | 'full';
export const VARIANTS: readonly Variant[] = ['baseline', 'rb', 'tb', 'full'];

/** Which modules a variant runs around its predictor. */
export const VARIANT_MODULES: Record<Variant, { rb: boolean; tb: boolean }> = {
  baseline: { rb: false, tb: false },
  rb: { rb: true, tb: false },
  tb: { rb: false, tb: true },
  full: { rb: true, tb: true },
};

export interface GenreFiles {
  bank: string; // banks/<genre>.bin, relative to models/
  seed: string; // seeds/<genre>.bin
}

export interface Manifest {
  version: string;
  fps: number;
  dim: number; // 219
  past: number; // motion frames given to the predictor (120)
  music: number; // music frames given to the predictor (240)
  future: number; // K, frames predicted per step (20)
  window: number; // l, RefineBank window (120)
  featureDim: number; // 35
  N: number;
  Z: number;
  P: number;
  D: number;
  genres: Record<string, GenreFiles>; // includes 'all'
  rb: string;
  tb: string;
  predictors: Record<Variant, string>;
  featureMean: Float32Array; // padding past the song's end
  freezing: { poseThreshold: number; transThreshold: number; groundTruthRate: number | null };
}

export class ManifestError extends Error {
  constructor(source: string, problem: string) {
    super(`${source}: ${problem}`);
    this.name = 'ManifestError';
  }
}

type Obj = Record<string, unknown>;

// first present key of obj among names -> its value (or undefined)
function pick(obj: Obj, ...names: string[]): unknown {
  for (const n of names) if (obj[n] !== undefined) return obj[n];
  return undefined;
}

// value -> positive integer, or ManifestError naming the field
function int(source: string, field: string, v: unknown): number {
  if (typeof v !== 'number' || !Number.isInteger(v) || v <= 0) throw new ManifestError(source, `"${field}" must be a positive integer, got ${JSON.stringify(v)}`);
  return v;
}

// value -> finite number
function num(source: string, field: string, v: unknown): number {
  if (typeof v !== 'number' || !Number.isFinite(v)) throw new ManifestError(source, `"${field}" must be a finite number, got ${JSON.stringify(v)}`);
  return v;
}

// value -> safe relative file path under models/
function file(source: string, field: string, v: unknown): string {
  if (typeof v !== 'string' || v === '' || v.startsWith('/') || v.includes('..') || v.includes('\\')) {
    throw new ManifestError(source, `"${field}" must be a relative file name inside models/, got ${JSON.stringify(v)}`);
  }
  return v;
}

// value -> object
function obj(source: string, field: string, v: unknown): Obj {
  if (v === null || typeof v !== 'object' || Array.isArray(v)) throw new ManifestError(source, `"${field}" must be an object`);
  return v as Obj;
}

/** Validate a parsed manifest.json and return the runtime's view of it. */
export function parseManifest(json: unknown, source = 'models/manifest.json'): Manifest {
  const m = obj(source, '(root)', json);
  const dims = (m.dims && typeof m.dims === 'object' ? (m.dims as Obj) : m) as Obj;
  const get = (...names: string[]) => pick(dims, ...names) ?? pick(m, ...names);
  const fps = int(source, 'fps', get('fps'));
  const dim = int(source, 'dim', get('dim', 'motion_dim'));
  const past = int(source, 'past_frames', get('past_frames', 'past'));
  const music = int(source, 'music_frames', get('music_frames', 'music'));
  const future = int(source, 'K', get('K', 'future_frames'));
  const window = int(source, 'l', get('l', 'window'));
  const featureDim = int(source, 'feature_dim', get('feature_dim', 'features_dim', 'music_dim') ?? 35);
  const N = int(source, 'N', get('N'));
  const Z = int(source, 'Z', get('Z'));
  const P = int(source, 'P', get('P'));
  const D = int(source, 'D', get('D', 'd_model'));
  if (dim !== 219) throw new ManifestError(source, `"dim" must be 219 (spec/motion.json), got ${dim}`);
  if (window !== past || future >= window) throw new ManifestError(source, `window sizes do not fit the generation step: past ${past}, l ${window}, K ${future}`);
  if (music !== 2 * past) throw new ManifestError(source, `"music_frames" must be twice "past_frames" (frames [t-${past}, t+${past})), got ${music}`);

  const files = (m.files && typeof m.files === 'object' ? (m.files as Obj) : m) as Obj;
  const rb = file(source, 'rb', pick(files, 'rb'));
  const tb = file(source, 'tb', pick(files, 'tb'));

  const vraw = obj(source, 'variants', pick(m, 'variants') ?? pick(files, 'variants'));
  const predictors = {} as Record<Variant, string>;
  for (const v of VARIANTS) {
    const entry = vraw[v];
    const f = entry && typeof entry === 'object' ? pick(entry as Obj, 'predictor', 'file') : entry;
    predictors[v] = file(source, `variants.${v}`, f);
  }

  const graw = obj(source, 'genres', m.genres);
  const genres: Record<string, GenreFiles> = {};
  for (const [g, e] of Object.entries(graw)) {
    const ge = obj(source, `genres.${g}`, e);
    genres[g] = { bank: file(source, `genres.${g}.bank`, ge.bank), seed: file(source, `genres.${g}.seed`, ge.seed) };
  }
  if (!genres.all) throw new ManifestError(source, 'genres must include "all" (the all-genre bank pair)');

  const fraw = obj(source, 'features', pick(m, 'features', 'feature_stats'));
  const mean = fraw.mean;
  if (!Array.isArray(mean) || mean.length !== featureDim) throw new ManifestError(source, `"features.mean" must be ${featureDim} numbers`);
  const featureMean = new Float32Array(featureDim);
  mean.forEach((x, i) => (featureMean[i] = num(source, `features.mean[${i}]`, x)));

  const fz = obj(source, 'freezing', m.freezing);
  const poseThreshold = num(source, 'freezing.pose_threshold', pick(fz, 'pose_threshold', 'delta_pose'));
  const transThreshold = num(source, 'freezing.trans_threshold', pick(fz, 'trans_threshold', 'delta_trans'));
  const gt = pick(fz, 'gt_rate', 'ground_truth_rate', 'groundtruth_rate');
  const groundTruthRate = gt === undefined ? null : num(source, 'freezing.gt_rate', gt);

  const version = String(m.version ?? 'unknown');
  return { version, fps, dim, past, music, future, window, featureDim, N, Z, P, D, genres, rb, tb, predictors, featureMean,
    freezing: { poseThreshold, transThreshold, groundTruthRate } };
}

/** Every file a variant + genre needs, relative to models/. */
export function filesFor(m: Manifest, genre: string, variant: Variant): string[] {
  const g = genreFiles(m, genre);
  const use = VARIANT_MODULES[variant];
  return [m.predictors[variant], g.seed, ...(use.rb || use.tb ? [g.bank] : []), ...(use.rb ? [m.rb] : []), ...(use.tb ? [m.tb] : [])];
}

/** Files of one genre, or a clear error listing the known genres. */
export function genreFiles(m: Manifest, genre: string): GenreFiles {
  const g = m.genres[genre];
  if (!g) throw new Error(`unknown genre "${genre}": choose one of ${Object.keys(m.genres).join(', ')}`);
  return g;
}

export function isVariant(v: string): v is Variant {
  return (VARIANTS as readonly string[]).includes(v);
}
