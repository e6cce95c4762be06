// Load and validate models/manifest.json: the one place the runtime learns the window sizes, the bank's and the prior's
// shapes, file names and thresholds.
// parseManifest(json, source) -> Manifest, or a ManifestError naming the source and the bad field.

import { DIM } from '../motion/motion.ts';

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
  /** the variant the app's Nonstop mode and the CLI run by default */
  appVariant: Variant;
  fps: number;
  dim: number; // 219
  past: number; // motion frames given to the predictor (120)
  music: number; // music frames given to the predictor (240)
  future: number; // dims.future: frames predicted per step (20)
  window: number; // bank.window: RefineBank's window (120)
  featureDim: number; // 35: the song features the app computes (spec/features.json)
  /** cycles of the beat-phase channels appended to the features (spec/features.json "beat_phase"); [] for none */
  beatPhase: number[];
  musicDim: number; // the predictor's music input per frame: featureDim + 2 * beatPhase.length
  codes: number; // bank.codes: rows of each bank matrix (RB codes, TB keys, TB values)
  latentWidth: number; // bank.latent_width: width of a latent and of a bank code
  priorTokens: number; // dims.prior_tokens: tokens of TransitBank's prior [B, priorTokens, priorD]
  priorD: number; // dims.prior_d: width of a prior token
  /** D_n: size of the predictors' per-step random input "noise" [B, D_n] (spec/README.md "Takes"); 0: none */
  noise: number;
  genres: Record<string, GenreFiles>; // includes 'all'
  rb: string;
  tb: string;
  /** each frame-time variant's predictor; the app variant has none where "beat_time" is present (the chooser dances
   * it: stepGraph) */
  predictors: Partial<Record<Variant, string>>;
  featureMean: Float32Array; // musicDim values: padding past the song's end
  freezing: { poseThreshold: number; transThreshold: number; groundTruthRate: number | null };
  /** the beat-time dance of the app variant (src/model/beat-time.ts), or null: the variant's predictor steps */
  beatTime: BeatTime | null;
  /** "anchors": initializers the predictors share (their anchor futures and starts), stored once in `file` as ONNX
   * external data that each of `graphs` reads (train/nonstop/ship/store.py); null: every graph holds its own */
  anchors: Anchors | null;
  /** "packs": the genres whose units are fetched apart, when the genre is picked (unit-pack.ts); null: none */
  packs: Packs | null;
}

/** One genre's pack: its units' file and table, its seed, tempo and meter (train/nonstop/ship/aist_units.py). */
export interface PackGenre {
  units: string; // packs/<genre>.bin
  seed: string; // packs/<genre>.seed.bin, a [past, 219] float32 seed as the genres' seeds
  bpm: number; // the units' median tempo
  meter: number;
  source: string; // where the motion comes from, for the credits
  table: { tag: string; beats: number; bar: number; period: number; offset: number; stored: number; phase: number; frames: number; energy: number }[];
}

export interface Packs {
  step: number; // stored frames: every step-th
  frame: number; // float16 values a stored frame (24 quaternions + the root)
  genres: Record<string, PackGenre>;
}

const PACK_COLUMNS = ['tag', 'beats', 'bar', 'period', 'offset', 'stored', 'phase', 'frames', 'energy'];

// value (absent = none) -> the packs, or ManifestError naming the bad field (a genre without units among them)
function packs(source: string, v: unknown): Packs | null {
  if (v === undefined || v === null) return null;
  const p = obj(source, 'packs', v);
  if (p.dtype !== 'float16') throw new ManifestError(source, `"packs.dtype" must be "float16", got ${JSON.stringify(p.dtype)}`);
  if (JSON.stringify(p.columns) !== JSON.stringify(PACK_COLUMNS)) throw new ManifestError(source, `"packs.columns" must be ${JSON.stringify(PACK_COLUMNS)}`);
  const genres: Record<string, PackGenre> = {};
  for (const [g, e] of Object.entries(obj(source, 'packs.genres', p.genres))) {
    const ge = obj(source, `packs.genres.${g}`, e);
    const rows = ge.table;
    if (!Array.isArray(rows) || rows.length === 0)
      throw new ManifestError(source, `"packs.genres.${g}.table" must be a non-empty list of units: the genre "${g}" has none`);
    const table = rows.map((r, i) => {
      const at = `packs.genres.${g}.table[${i}]`;
      if (!Array.isArray(r) || r.length !== PACK_COLUMNS.length || typeof r[0] !== 'string')
        throw new ManifestError(source, `"${at}" must be [${PACK_COLUMNS.join(', ')}]`);
      const [tag, beats, bar, period, offset, stored, phase, frames, energy] = r;
      return {
        tag,
        beats: int(source, `${at}.beats`, beats),
        bar: count(source, `${at}.bar`, bar),
        period: num(source, `${at}.period`, period),
        offset: count(source, `${at}.offset`, offset),
        stored: int(source, `${at}.stored`, stored),
        phase: count(source, `${at}.phase`, phase),
        frames: int(source, `${at}.frames`, frames),
        energy: num(source, `${at}.energy`, energy),
      };
    });
    genres[g] = {
      units: file(source, `packs.genres.${g}.units`, ge.units),
      seed: file(source, `packs.genres.${g}.seed`, ge.seed),
      bpm: num(source, `packs.genres.${g}.bpm`, ge.bpm),
      meter: int(source, `packs.genres.${g}.meter`, ge.meter),
      source: typeof ge.source === 'string' ? ge.source : '',
      table,
    };
  }
  return { step: int(source, 'packs.step', p.step), frame: int(source, 'packs.frame', p.frame), genres };
}

export interface Anchors {
  file: string; // anchors.bin, float32 little-endian
  graphs: string[]; // the graph files that read it
  bytes: number; // its size: the tensors' float32 values one after another
}

// value (absent = none) -> the shared initializers' file, or ManifestError naming the bad field
function anchors(source: string, v: unknown): Anchors | null {
  if (v === undefined || v === null) return null;
  const a = obj(source, 'anchors', v);
  if (a.dtype !== 'float32') throw new ManifestError(source, `"anchors.dtype" must be "float32", got ${JSON.stringify(a.dtype)}`);
  if (!Array.isArray(a.graphs) || a.graphs.length === 0) throw new ManifestError(source, '"anchors.graphs" must be a non-empty list of graph files');
  if (!Array.isArray(a.tensors) || a.tensors.length === 0)
    throw new ManifestError(source, '"anchors.tensors" must be a non-empty list of {name, shape, offset}');
  let bytes = 0;
  a.tensors.forEach((t, i) => {
    const e = obj(source, `anchors.tensors[${i}]`, t);
    if (typeof e.name !== 'string' || !Array.isArray(e.shape)) throw new ManifestError(source, `"anchors.tensors[${i}]" must have a name and a shape`);
    const offset = count(source, `anchors.tensors[${i}].offset`, e.offset);
    if (offset !== bytes) throw new ManifestError(source, `"anchors.tensors[${i}].offset" must be ${bytes} (the tensors follow one another), got ${offset}`);
    bytes += 4 * e.shape.reduce((n: number, d: unknown, k: number) => n * int(source, `anchors.tensors[${i}].shape[${k}]`, d), 1);
  });
  return { file: file(source, 'anchors.file', a.file), graphs: a.graphs.map((g, i) => file(source, `anchors.graphs[${i}]`, g)), bytes };
}

export interface BeatTime {
  chooser: string; // chooser.onnx: motion, music (beat time), prior -> logits over the units
  units: string; // units.bin: every unit's frames in table order, stored as unitsDtype says
  /** "units_dtype": the file holds every frame's 216 rotations, then every frame's 3 translations, in these types;
   * null (absent): float32 frames of 219 (models 0.8.1) */
  unitsDtype: { rotations: FloatType; translation: FloatType } | null;
  table: { tag: string; genre: string; beats: number; bar: number; period: number; offset: number; frames: number }[];
  temperature: number;
  echo: number; // the bar echo's weight in the logits (spec/motion.json "echo")
  genreBpm: Record<string, number>;
  meter: Record<string, number>;
  rb: string; // RefineBank and TransitBank of the beat-time dance (trained on its training list)
  tb: string;
  banks: Record<string, string>; // genre -> its bank file for them
}

export type FloatType = 'float16' | 'float32';

// value -> a stored float type, or ManifestError naming the field
function floatType(source: string, field: string, v: unknown): FloatType {
  if (v !== 'float16' && v !== 'float32') throw new ManifestError(source, `"${field}" must be "float16" or "float32", got ${JSON.stringify(v)}`);
  return v;
}

// value (absent = none) -> the beat-time entry, or ManifestError naming the bad field
function beatTime(source: string, v: unknown, top: { rb: string; tb: string; banks: Record<string, string> }): BeatTime | null {
  if (v === undefined || v === null) return null;
  const b = obj(source, 'beat_time', v);
  const rows = b.table;
  if (!Array.isArray(rows) || rows.length === 0) throw new ManifestError(source, '"beat_time.table" must be a non-empty list of units');
  const table = rows.map((r, i) => {
    if (!Array.isArray(r) || r.length !== 7)
      throw new ManifestError(source, `"beat_time.table[${i}]" must be [tag, genre, beats, bar, period, offset, frames]`);
    const [tag, genre, beats, bar, period, offset, frames] = r;
    if (typeof tag !== 'string' || typeof genre !== 'string') throw new ManifestError(source, `"beat_time.table[${i}]": tag and genre must be strings`);
    return {
      tag,
      genre,
      beats: int(source, `beat_time.table[${i}].beats`, beats),
      bar: count(source, `beat_time.table[${i}].bar`, bar),
      period: num(source, `beat_time.table[${i}].period`, period),
      offset: count(source, `beat_time.table[${i}].offset`, offset),
      frames: int(source, `beat_time.table[${i}].frames`, frames),
    };
  });
  const numbers = (field: string): Record<string, number> => {
    const o = obj(source, `beat_time.${field}`, b[field]);
    return Object.fromEntries(Object.entries(o).map(([k, x]) => [k, num(source, `beat_time.${field}.${k}`, x)]));
  };
  return {
    chooser: file(source, 'beat_time.chooser', b.chooser),
    units: file(source, 'beat_time.units', b.units),
    unitsDtype: unitsDtype(source, b.units_dtype),
    table,
    temperature: num(source, 'beat_time.temperature', b.temperature),
    echo: num(source, 'beat_time.echo', b.echo),
    genreBpm: numbers('genre_bpm'),
    meter: numbers('meter'),
    rb: b.rb === undefined ? top.rb : file(source, 'beat_time.rb', b.rb),
    tb: b.tb === undefined ? top.tb : file(source, 'beat_time.tb', b.tb),
    banks:
      b.banks === undefined
        ? top.banks
        : Object.fromEntries(Object.entries(obj(source, 'beat_time.banks', b.banks)).map(([g, f]) => [g, file(source, `beat_time.banks.${g}`, f)])),
  };
}

// value (absent = float32 frames) -> the units' stored types, or ManifestError naming the field
function unitsDtype(source: string, v: unknown): BeatTime['unitsDtype'] {
  if (v === undefined || v === null) return null;
  const d = obj(source, 'beat_time.units_dtype', v);
  return {
    rotations: floatType(source, 'beat_time.units_dtype.rotations', d.rotations),
    translation: floatType(source, 'beat_time.units_dtype.translation', d.translation),
  };
}

export class ManifestError extends Error {
  constructor(source: string, problem: string) {
    super(`${source}: ${problem}`);
    this.name = 'ManifestError';
  }
}

type Obj = Record<string, unknown>;

// value -> positive integer, or ManifestError naming the field
function int(source: string, field: string, v: unknown): number {
  if (typeof v !== 'number' || !Number.isInteger(v) || v <= 0)
    throw new ManifestError(source, `"${field}" must be a positive integer, got ${JSON.stringify(v)}`);
  return v;
}

// value (absent = 0) -> non-negative integer, or ManifestError naming the field
function count(source: string, field: string, v: unknown): number {
  if (v === undefined || v === null) return 0;
  if (typeof v !== 'number' || !Number.isInteger(v) || v < 0)
    throw new ManifestError(source, `"${field}" must be a non-negative integer (0 or absent: none), got ${JSON.stringify(v)}`);
  return v;
}

// value (absent = none) -> list of beat-phase cycles (positive integers)
function cycles(source: string, v: unknown): number[] {
  if (v === undefined || v === null) return [];
  if (!Array.isArray(v) || !v.every((c) => typeof c === 'number' && Number.isInteger(c) && c > 0)) {
    throw new ManifestError(source, `"beat_phase" must be a list of positive integers (beats per cycle), got ${JSON.stringify(v)}`);
  }
  return v as number[];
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

// the one-letter keys earlier exporters wrote at the top level -> where each lives now
const OLD_KEYS: Record<string, string> = {
  K: '"dims.future"',
  l: '"bank.window"',
  n: '"bank.latents"',
  N: '"bank.codes"',
  Z: '"bank.latent_width"',
  P: '"dims.prior_tokens"',
  D: '"dims.prior_d"',
};

/** Validate a parsed manifest.json (as train/nonstop/ship/export.py writes it) and return the runtime's view of it. */
export function parseManifest(json: unknown, source = 'models/manifest.json'): Manifest {
  const m = obj(source, '(root)', json);
  const old = Object.keys(OLD_KEYS).filter((k) => k in m);
  if (old.length > 0) {
    const now = old.map((k) => `"${k}" (now ${OLD_KEYS[k]})`).join(', ');
    throw new ManifestError(source, `one-letter keys of an older exporter: ${now}; export the models again`);
  }
  const dims = obj(source, 'dims', m.dims);
  const fps = int(source, 'fps', m.fps);
  const dim = int(source, 'dims.motion', dims.motion);
  const featureDim = int(source, 'dims.music', dims.music);
  const past = int(source, 'dims.past', dims.past);
  const music = int(source, 'dims.music_frames', dims.music_frames);
  const future = int(source, 'dims.future', dims.future);
  const priorTokens = int(source, 'dims.prior_tokens', dims.prior_tokens);
  const priorD = int(source, 'dims.prior_d', dims.prior_d);
  const bank = obj(source, 'bank', m.bank);
  const window = int(source, 'bank.window', bank.window);
  const codes = int(source, 'bank.codes', bank.codes);
  const latentWidth = int(source, 'bank.latent_width', bank.latent_width);
  const noise = count(source, 'noise', m.noise);
  const beatPhase = cycles(source, m.beat_phase);
  const musicDim = dims.music_input === undefined ? featureDim : int(source, 'dims.music_input', dims.music_input);
  if (musicDim !== featureDim + 2 * beatPhase.length) {
    throw new ManifestError(
      source,
      `"dims.music_input" must be "dims.music" + 2 x the ${beatPhase.length} beat-phase cycles = ${featureDim + 2 * beatPhase.length}, got ${musicDim}`,
    );
  }
  if (dim !== DIM) throw new ManifestError(source, `"dims.motion" must be ${DIM} (spec/motion.json), got ${dim}`);
  if (window !== past || future >= window)
    throw new ManifestError(source, `window sizes do not fit the generation step: dims.past ${past}, bank.window ${window}, dims.future ${future}`);
  if (music !== 2 * past) throw new ManifestError(source, `"dims.music_frames" must be twice "dims.past" (frames [t-${past}, t+${past})), got ${music}`);

  const rb = file(source, 'rb', m.rb);
  const tb = file(source, 'tb', m.tb);
  const version = String(m.version ?? 'unknown');
  const appVariant = (m.app_variant ?? 'full') as Variant;
  if (!VARIANTS.includes(appVariant)) throw new ManifestError(source, `"app_variant" must be one of ${VARIANTS.join(', ')}, got ${String(m.app_variant)}`);
  const hasBeatTime = m.beat_time !== undefined && m.beat_time !== null;
  const vraw = obj(source, 'variants', m.variants);
  const predictors: Partial<Record<Variant, string>> = {};
  for (const v of VARIANTS) {
    // the app variant danced in beat time never runs a frame-time predictor: its entry may be left out
    if (vraw[v] === undefined && hasBeatTime && v === appVariant) continue;
    if (vraw[v] === undefined) {
      throw new ManifestError(
        source,
        `"variants.${v}" is missing: every variant needs its predictor, except the app variant ("app_variant": ${appVariant}) where "beat_time" is present`,
      );
    }
    const entry = obj(source, `variants.${v}`, vraw[v]);
    predictors[v] = file(source, `variants.${v}.predictor`, entry.predictor);
    for (const mod of ['rb', 'tb'] as const) {
      if (entry[mod] !== undefined && entry[mod] !== VARIANT_MODULES[v][mod]) {
        throw new ManifestError(source, `"variants.${v}.${mod}" is ${entry[mod]}, but spec/README.md says ${VARIANT_MODULES[v][mod]}`);
      }
    }
  }

  const graw = obj(source, 'genres', m.genres);
  const genres: Record<string, GenreFiles> = {};
  for (const [g, e] of Object.entries(graw)) {
    const ge = obj(source, `genres.${g}`, e);
    genres[g] = { bank: file(source, `genres.${g}.banks`, ge.banks), seed: file(source, `genres.${g}.seed`, ge.seed) };
  }
  if (!genres.all) throw new ManifestError(source, 'genres must include "all" (the all-genre bank pair)');

  const mean = obj(source, 'feature_norm', m.feature_norm).mean;
  if (!Array.isArray(mean) || mean.length !== musicDim) throw new ManifestError(source, `"feature_norm.mean" must be ${musicDim} numbers`);
  const featureMean = new Float32Array(musicDim);
  mean.forEach((x, i) => (featureMean[i] = num(source, `feature_norm.mean[${i}]`, x)));

  const fz = obj(source, 'freezing', m.freezing);
  const poseThreshold = num(source, 'freezing.pose_threshold', fz.pose_threshold);
  const transThreshold = num(source, 'freezing.trans_threshold', fz.trans_threshold);
  const groundTruthRate = fz.ground_truth_rate == null ? null : num(source, 'freezing.ground_truth_rate', fz.ground_truth_rate);
  if (fz.window !== undefined && fz.window !== fps) throw new ManifestError(source, `"freezing.window" must be ${fps} frames (spec), got ${fz.window}`);

  return {
    version,
    appVariant,
    fps,
    dim,
    past,
    music,
    future,
    window,
    featureDim,
    beatPhase,
    musicDim,
    codes,
    latentWidth,
    priorTokens,
    priorD,
    noise,
    genres,
    rb,
    tb,
    predictors,
    featureMean,
    freezing: { poseThreshold, transThreshold, groundTruthRate },
    beatTime: beatTime(source, m.beat_time, { rb, tb, banks: Object.fromEntries(Object.entries(genres).map(([g, f]) => [g, f.bank])) }),
    anchors: anchors(source, m.anchors),
    packs: packs(source, m.packs),
  };
}

/** Every file a variant + genre needs, relative to models/: in beat time a pack's genre needs its units and seed
 * alone; a frame-time variant dances a genre without its own bank on the all-genre bank. */
export function filesFor(m: Manifest, genre: string, variant: Variant): string[] {
  const pack = m.packs?.genres[genre];
  if (pack && usesBeatTime(m, variant)) return [pack.units, pack.seed];
  const g = genreFiles(m, m.genres[genre] || !pack ? genre : 'all');
  const use = VARIANT_MODULES[variant];
  if (usesBeatTime(m, variant)) {
    const bt = m.beatTime!;
    return [bt.chooser, bt.units, g.seed, bt.banks[genre] ?? g.bank, bt.rb, bt.tb];
  }
  const pred = stepGraph(m, variant);
  return [
    pred,
    ...(m.anchors?.graphs.includes(pred) ? [m.anchors.file] : []),
    g.seed,
    ...(use.rb || use.tb ? [g.bank] : []),
    ...(use.rb ? [m.rb] : []),
    ...(use.tb ? [m.tb] : []),
  ];
}

/** The graph a variant steps with: the beat-time chooser for the app variant where the manifest has "beat_time",
 * else the variant's predictor (parseManifest makes sure it has one). */
export function stepGraph(m: Pick<Manifest, 'beatTime' | 'appVariant' | 'predictors'>, variant: Variant): string {
  if (usesBeatTime(m, variant)) return m.beatTime!.chooser;
  const p = m.predictors[variant];
  if (p === undefined) throw new Error(`models/manifest.json: variant "${variant}" has no predictor ("variants.${variant}")`);
  return p;
}

/** Files of one genre, or a clear error listing the known genres. */
export function genreFiles(m: Manifest, genre: string): GenreFiles {
  const g = m.genres[genre];
  if (!g) throw new Error(`unknown genre "${genre}": choose one of ${Object.keys(m.genres).join(', ')}`);
  return g;
}

/** Whether a variant dances in beat time: the app variant, where the manifest has "beat_time". */
export function usesBeatTime(m: Pick<Manifest, 'beatTime' | 'appVariant'>, variant: Variant): boolean {
  return m.beatTime !== null && variant === m.appVariant;
}

export function isVariant(v: string): v is Variant {
  return (VARIANTS as readonly string[]).includes(v);
}
