// The generation loop of spec/README.md, environment-agnostic: seed, then steps of K frames (TB -> predictor -> RB),
// orthonormalise, undo the recentring, ground (spec/motion.json "ground"), append, until ceil(duration * fps) frames.
// In beat time (the manifest's "beat_time", for the app variant) the plan of beat-time.ts takes the predictor's
// place: units chosen on the song's beat grid (audio/grid.ts) and warped onto its beats, then RB as above.
// Frames are yielded as they appear. The seed is used as given; only generated frames are grounded. When the manifest
// has "noise" > 0 each step also feeds the predictor the next D_n normals of the request's take (noise.ts).
// generate(store, request) -> AsyncGenerator<{ start, data }>; generateClip(store, request) -> MotionClip.

import featureSpec from '../../spec/features.json';
import type { Features } from '../audio/features.ts';
import { type BeatGrid, type FrameGrid, inFrames } from '../audio/grid.ts';
import { musicInput } from '../audio/phase.ts';
import { GROUND, type Ground, groundFrame } from '../motion/ground.ts';
import { DIM, FPS, type MotionClip, ROT_DIMS } from '../motion/motion.ts';
import { orthonormalize } from '../motion/rotations.ts';
import { NUM_JOINTS } from '../motion/skeleton.ts';
import { type Choose, dampInto, gridBpm, Planner, seamWeight } from './beat-time.ts';
import { AUTO, autoGenre, danceGenres, isPack, songTraits } from './genres.ts';
import { genreFiles, type Manifest, stepGraph, usesBeatTime, VARIANT_MODULES, type Variant } from './manifest.ts';
import { checkTake, TakeNoise } from './noise.ts';
import { PACK_ECHO, PACK_GROUND } from './pack-rules.ts';
import type { Banks } from './seed.ts';
import type { ModelStore, Ort, Session } from './sessions.ts';
import type { UnitLibrary } from './units.ts';

/** the beat column of a feature row (spec/features.json) */
const BEAT_COLUMN = featureSpec.layout.find((l) => l.name === 'beat')!.start;
/** root translation x and z within a frame (spec/motion.json: the rotations, then trans x, y, z) */
const TX = ROT_DIMS,
  TZ = ROT_DIMS + 2;
/** one joint's rotation channels (its 3x3); the root's are a frame's first JOINT */
const JOINT = ROT_DIMS / NUM_JOINTS;

/** Shortest song: the seed alone covers the first 2 s. */
export const MIN_SECONDS = 2;
/** Longest song. 15 min = 54,000 frames: 47 MB of motion + 159 MB of 44.1 kHz samples in the page (see bench/). */
export const MAX_SECONDS = 15 * 60;
/** Peak below this (-80 dBFS) is silence: there is nothing to dance to. */
export const SILENCE_PEAK = 1e-4;

export interface GenerateRequest {
  features: Features;
  frames: number; // output length: ceil(duration * fps)
  genre: string; // a genre with units (genres.ts danceGenres), 'auto' (spec/genres.json "auto"), or 'all' (the Tang genres by tempo)
  variant: Variant;
  seed?: Float32Array; // optional [past*219] world-space frames used instead of the genre's seed (e.g. ground truth)
  grid?: FrameGrid; // beat time: the beat grid (frames) used instead of the one tracked from the features
  take?: number; // which take (0..2^32-1, default 0): seeds the predictor's noise input; ignored by models without one
  onProgress?: (done: number, total: number) => void;
  /** beat time: called once with the song's grid (a song without a clear beat is danced on a steady default grid) */
  onGrid?: (grid: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'>) => void;
  /** beat time: called once with the genre danced (Auto's pick and why), and for a pack the song's beat level */
  onGenre?: (g: GenreChoice) => void;
  /** beat time: called once the dance is whole, with every unit it danced in order (its genre, and the song frame
   * where it joined) */
  onUnits?: (units: DancedUnit[]) => void;
  signal?: AbortSignal;
  out?: Float32Array; // optional frames * 219 buffer to write the clip into
}

/** The genre a dance takes: as asked, or Auto's pick and why; a pack's beat level (1: the song's beats, 1/2: every
 * other beat, 2: half beats) and whether its units had to play outside the warp range. */
export interface GenreChoice {
  asked: string;
  genre: string;
  why: string;
  level: number | null;
  outside: boolean;
}

/** A unit in a dance: its tag, its genre, the beat of the (levelled) grid it starts on and the frame it joins at. */
export interface DancedUnit {
  tag: string;
  genre: string;
  beat: number;
  frame: number;
}

export interface FrameChunk {
  start: number; // first frame index
  data: Float32Array; // (n * 219) world-space frames; a view into the clip buffer, stable after yield
}

/** Number of output frames for a song: exactly ceil(seconds * fps). */
export function framesForSong(samples: number, sampleRate: number, fps: number): number {
  return Math.ceil((samples * fps) / sampleRate - 1e-9);
}

/** Throws a clear error naming `name` when a decoded song cannot be danced to (too short, too long, silent). */
export function checkSong(samples: Float32Array, sampleRate: number, name: string): void {
  if (!(sampleRate > 0) || !Number.isFinite(sampleRate)) throw new Error(`${name}: bad sample rate ${sampleRate}`);
  const seconds = samples.length / sampleRate;
  if (seconds < MIN_SECONDS) throw new Error(`${name}: the song is ${seconds.toFixed(2)} s long; Nonstop needs at least ${MIN_SECONDS} s`);
  if (seconds > MAX_SECONDS) throw new Error(`${name}: the song is ${(seconds / 60).toFixed(1)} min long; the limit is ${MAX_SECONDS / 60} min`);
  let peak = 0;
  for (let i = 0; i < samples.length; i++) {
    const a = Math.abs(samples[i]);
    if (a > peak) peak = a;
    if (Number.isNaN(a)) throw new Error(`${name}: decoded audio holds NaN at sample ${i}`);
  }
  if (peak < SILENCE_PEAK) throw new Error(`${name}: the song is silent (peak ${peak.toExponential(1)}); there is nothing to dance to`);
}

// features -> throws if the buffer length or a value is wrong
function checkFeatures(f: Features, m: Manifest): void {
  if (f.data.length !== f.frames * m.featureDim) throw new Error(`features: ${f.data.length} floats for ${f.frames} frames of ${m.featureDim}`);
  for (let i = 0; i < f.data.length; i++) {
    if (!Number.isFinite(f.data[i])) throw new Error(`features: non-finite value at frame ${Math.floor(i / m.featureDim)}`);
  }
}

// seed override -> throws if its length or a value is wrong
function checkSeed(seed: Float32Array, m: Manifest): void {
  if (seed.length !== m.past * m.dim) throw new Error(`seed: ${seed.length} floats, expected ${m.past} frames x ${m.dim}`);
  for (let i = 0; i < seed.length; i++) {
    if (!Number.isFinite(seed[i])) throw new Error(`seed: non-finite value at frame ${Math.floor(i / m.dim)}, column ${i % m.dim}`);
  }
}

// (buffer, the graph's path for the message) -> throws if any value is not finite
function checkFinite(x: Float32Array, file: string, t: number, frames: number): void {
  for (let i = 0; i < x.length; i++) {
    if (!Number.isFinite(x[i])) throw new Error(`${file} gave a non-finite value at the step for frames [${t}, ${t + frames}); generation stopped`);
  }
}

// (clip, frames [a, a+n), ref x/z) -> out: those frames with trans x,z minus the reference
function recentre(src: Float32Array, srcFrame: number, n: number, out: Float32Array, outFrame: number, rx: number, rz: number): void {
  out.set(src.subarray(srcFrame * DIM, (srcFrame + n) * DIM), outFrame * DIM);
  for (let f = 0; f < n; f++) {
    const o = (outFrame + f) * DIM;
    out[o + TX] -= rx;
    out[o + TZ] -= rz;
  }
}

// (music input frames x musicDim, window start s) -> music buffer: frames [s, s + len), padded with the manifest
// mean past the end
function fillMusic(song: Float32Array, frames: number, s: number, out: Float32Array, m: Manifest): void {
  const F = m.musicDim;
  const len = out.length / F;
  const have = Math.max(0, Math.min(len, frames - s));
  out.set(song.subarray(s * F, (s + have) * F), 0);
  for (let i = have; i < len; i++) out.set(m.featureMean, i * F);
}

// session + feeds -> the named output's data (float32)
async function run(s: Session, feeds: Record<string, unknown>, output: string): Promise<Float32Array> {
  const out = await s.run(feeds as Parameters<Session['run']>[0]);
  return out[output].data as Float32Array;
}

/** The predictor's noise input for one generate() call: `data` ([D_n], wrapped by `tensor` [1, D_n]) is refilled
 * from `source` (the take's normals) at every step. */
export interface StepNoise<T> {
  tensor: T;
  data: Float32Array;
  source: TakeNoise;
}

/** One step's predictor feeds: motion and music, prior (tb/full) when given, and when `noise` is given (manifest
 * "noise" > 0) the step's noise vector: the take's next D_n normals, written into noise.data before it is fed. */
export function stepFeeds<T>(motion: T, music: T, prior: T | null, noise: StepNoise<T> | null): Record<string, T> {
  const feeds: Record<string, T> = { motion, music };
  if (prior) feeds.prior = prior;
  if (noise) {
    noise.source.fill(noise.data);
    feeds.noise = noise.tensor;
  }
  return feeds;
}

// (store, genre, variant) -> the sessions, banks and seed that variant needs (memoised in the store); in beat time
// the chooser takes the predictor's place and the units come too
function loadAll(store: ModelStore, genre: string, variant: Variant) {
  const m = store.manifest,
    beat = usesBeatTime(m, variant);
  if (beat && isPack(m, genre)) {
    // a pack's genre: its units and seed; its rules choose (pack-rules.ts), and no RefineBank or TransitBank has
    // learned its motion
    const p = m.packs!.genres[genre];
    return Promise.all([null, null, null, null, store.seed(p.seed), null, store.pack(genre)]);
  }
  const use = beat ? { rb: true, tb: true } : VARIANT_MODULES[variant],
    g = genreFiles(m, genre);
  const bt = beat ? m.beatTime! : null;
  return Promise.all([
    store.session(stepGraph(m, variant), bt ? 'chooser' : use.tb ? 'predictorPrior' : 'predictor'),
    use.rb ? store.session(bt ? bt.rb : m.rb, 'rb') : null,
    use.tb ? store.session(bt ? bt.tb : m.tb, 'tb') : null,
    use.rb || use.tb ? store.banks(bt ? (bt.banks[genre] ?? g.bank) : g.bank) : null,
    store.seed(g.seed),
    beat ? store.units(m.beatTime!.units) : null,
    null,
  ]);
}

/** The song's beat grid in frames (the features' grid, audio/grid.ts) and whether it has a clear beat. */
export function songGrid(f: Features, fps: number): { grid: FrameGrid; clearBeat: boolean; bpm: number; meter: number } {
  const g = f.grid;
  return { grid: inFrames(g, fps), clearBeat: g.clearBeat, bpm: g.bpm, meter: g.meter };
}

/** Loads (once) what generate() will need for this genre and variant. */
export async function preload(store: ModelStore, genre: string, variant: Variant): Promise<void> {
  if (genre === AUTO && usesBeatTime(store.manifest, variant)) return; // Auto's genre is known once the song is
  await loadAll(store, frameGenre(store.manifest, genre, variant), variant);
}

/** manifest, genre asked, variant -> the genre whose files a frame-time variant loads (its own bank where it has
 * one, else the all-genre bank: those models have no units); the beat-time variant's genre as asked */
export function frameGenre(m: Manifest, genre: string, variant: Variant): string {
  if (usesBeatTime(m, variant)) return genre;
  return m.genres[genre] ? genre : 'all';
}

/** manifest, genre, variant -> the seed file a dance of it starts from (a pack's own, else the genre's); null for
 * Auto in beat time, whose genre is known once the song is */
export function seedFile(m: Manifest, genre: string, variant: Variant): string | null {
  if (usesBeatTime(m, variant) && genre === AUTO) return null;
  if (usesBeatTime(m, variant) && isPack(m, genre)) return m.packs!.genres[genre].seed;
  return genreFiles(m, frameGenre(m, genre, variant)).seed;
}

/** manifest, genre asked ('auto' included), song -> the genre danced and why (beat time) */
export function resolveGenre(m: Manifest, asked: string, f: Features, sg: { bpm: number; meter: number; clearBeat: boolean }): { genre: string; why: string } {
  if (asked !== AUTO) return { genre: asked, why: asked === 'all' ? 'the Tang genres by tempo' : 'picked' };
  return autoGenre(songTraits(f, sg), danceGenres(m));
}

/** Generates `frames` frames: the genre's seed (or `req.seed`), then K-frame steps. Yields each chunk as soon as it is ready. */
export async function* generate(store: ModelStore, req: GenerateRequest): AsyncGenerator<FrameChunk> {
  const m = store.manifest;
  const beat = usesBeatTime(checkRequest(m, req), req.variant);
  // the predictor's music input: the features followed by their beat phase (spec/features.json "beat_phase"); in beat
  // time the plan reads the features in beat time instead
  const song = beat ? null : musicInput(req.features.data, req.features.frames, m.featureDim, BEAT_COLUMN, m.beatPhase);
  if (req.seed) checkSeed(req.seed, m);
  const take = checkTake(req.take ?? 0);
  // load everything first, so a missing or corrupt file fails before any frame is shown
  const named = graphNames(store, req.variant, beat);
  const sg = beat ? (req.grid ? { grid: req.grid, bpm: gridBpm(req.grid), meter: req.grid.meter, clearBeat: true } : songGrid(req.features, m.fps)) : null;
  const pick = sg ? resolveGenre(m, req.genre, req.features, sg) : { genre: frameGenre(m, req.genre, req.variant), why: '' };
  const [predictor, rb, tb, banks, seed, units, pack] = await loadAll(store, pick.genre, req.variant);
  const s = stepper(store, req, { predictor, rb, tb, banks, beat, take, song, named });
  const clip = s.clip;
  clip.set(req.seed ?? seed, 0);
  req.onProgress?.(m.past, req.frames);
  yield { start: 0, data: clip.subarray(0, m.past * m.dim) };
  if (sg) {
    req.onGrid?.({ bpm: req.grid ? 0 : sg.bpm, meter: sg.meter, clearBeat: sg.clearBeat });
    s.plan = beatPlan(
      s,
      sg.grid,
      pick.genre,
      seed,
      pack
        ? {
            ...pack,
            genreBpm: { [pick.genre]: m.packs!.genres[pick.genre].bpm },
            meter: { [pick.genre]: m.packs!.genres[pick.genre].meter },
            temperature: 1,
            echo: PACK_ECHO,
          }
        : null,
      units,
      take,
    );
    req.onGenre?.({ asked: req.genre, ...pick, level: s.plan.level?.k ?? null, outside: s.plan.level?.outside ?? false });
  }
  for (let t = m.past; t < req.frames; t += m.future) {
    if (req.signal?.aborted) throw new Error('generation cancelled');
    const n = Math.min(m.future, req.frames - t);
    await step(s, t, n);
    req.onProgress?.(t + n, req.frames);
    yield { start: t, data: clip.subarray(t * m.dim, (t + n) * m.dim) };
  }
  const plan = s.plan;
  if (plan) {
    const units = plan.lib.units;
    req.onUnits?.(
      plan.drawn.filter((d) => d.frame < req.frames).map((d) => ({ tag: units[d.unit].tag, genre: units[d.unit].genre, beat: d.beat, frame: d.frame })),
    );
  }
}

// (manifest, request) -> the manifest, once the variant, genre, length and features are known good (throws otherwise)
function checkRequest(m: Manifest, req: GenerateRequest): Manifest {
  if (!VARIANT_MODULES[req.variant]) throw new Error(`unknown variant "${req.variant}": choose baseline, rb, tb or full`);
  checkGenre(m, req.genre, req.variant); // an unknown genre fails here, before any file is read
  const T = m.past;
  if (!Number.isInteger(req.frames) || req.frames < T) throw new Error(`cannot generate ${req.frames} frames: the seed alone is ${T} frames (${T / m.fps} s)`);
  checkFeatures(req.features, m);
  return m;
}

/** manifest, genre, variant -> throws a clear error listing the genres for an unknown one: those with units (and
 * auto, all) in beat time, the manifest's genres for a frame-time variant (any of those too: they dance it on the
 * all-genre bank) */
export function checkGenre(m: Manifest, genre: string, variant: Variant): void {
  if (!usesBeatTime(m, variant)) {
    if (genre !== AUTO && !m.genres[genre] && !danceGenres(m).includes(genre)) genreFiles(m, genre);
    return;
  }
  const known = [AUTO, 'all', ...danceGenres(m)];
  if (!known.includes(genre)) throw new Error(`unknown genre "${genre}": choose one of ${known.join(', ')}`);
}

// (store, variant, beat time?) -> each graph's path for the messages (its model set's folder; the beat-time dance's
// own RefineBank and TransitBank, as loadAll opens them), named once rather than every step
function graphNames(store: ModelStore, variant: Variant, beat: boolean): GraphNames {
  const m = store.manifest;
  const bt = beat ? m.beatTime! : null;
  return { pred: `${store.folder}/${stepGraph(m, variant)}`, rb: `${store.folder}/${bt?.rb ?? m.rb}`, tb: `${store.folder}/${bt?.tb ?? m.tb}` };
}

interface GraphNames {
  pred: string;
  rb: string;
  tb: string;
}

type Tensor = InstanceType<Ort['Tensor']>;

/** One generate() call's graphs and its preallocated buffers with the tensors that wrap them (ort copies input data
 * on every run); `plan` is the beat-time plan (null otherwise). */
interface Stepper {
  m: Manifest;
  ort: Ort;
  req: GenerateRequest;
  clip: Float32Array;
  song: Float32Array | null; // the predictor's music input (null in beat time)
  named: GraphNames;
  predictor: Session | null; // null: a pack's rules choose
  rb: Session | null;
  tb: Session | null;
  past: Float32Array;
  music: Float32Array;
  win: Float32Array;
  future: Float32Array;
  seamShare: Float64Array; // beat time: RefineBank's share of each of the step's frames
  pastT: Tensor;
  musicT: Tensor;
  winT: Tensor;
  bankT: Tensor | null;
  keysT: Tensor | null;
  valuesT: Tensor | null;
  noise: StepNoise<Tensor> | null;
  plan: Planner | null;
}

interface Loaded {
  predictor: Session | null;
  rb: Session | null;
  tb: Session | null;
  banks: Banks | null;
  beat: boolean;
  take: number;
  song: Float32Array | null;
  named: GraphNames;
}

// (store, request, what loadAll gave) -> the call's stepper: the clip buffer (req.out, checked) and the step buffers
function stepper(store: ModelStore, req: GenerateRequest, l: Loaded): Stepper {
  const m = store.manifest,
    ort = store.ort;
  const D = m.dim,
    T = m.past,
    K = m.future,
    L = m.window,
    F = m.musicDim;
  const clip = req.out ?? new Float32Array(req.frames * D);
  if (clip.length !== req.frames * D) throw new Error(`output buffer holds ${clip.length} floats, expected ${req.frames} x ${D}`);
  const past = new Float32Array(T * D),
    music = new Float32Array(m.music * F),
    win = new Float32Array(L * D);
  const banks = l.banks;
  const bank = (x: Float32Array) => new ort.Tensor('float32', x, [m.codes, m.latentWidth]);
  // one PRNG per call, seeded with the take; each step (in order, from the first after the seed) takes the next D_n
  const noiseData = m.noise > 0 && !l.beat ? new Float32Array(m.noise) : null; // beat time: the plan draws the take
  return {
    m,
    ort,
    req,
    clip,
    song: l.song,
    named: l.named,
    predictor: l.predictor,
    rb: l.rb,
    tb: l.tb,
    past,
    music,
    win,
    future: new Float32Array(K * D),
    seamShare: new Float64Array(K),
    pastT: new ort.Tensor('float32', past, [1, T, D]),
    musicT: new ort.Tensor('float32', music, [1, m.music, F]),
    winT: new ort.Tensor('float32', win, [1, L, D]),
    bankT: banks && bank(banks.B),
    keysT: banks && bank(banks.K),
    valuesT: banks && bank(banks.V),
    noise: noiseData && { tensor: new ort.Tensor('float32', noiseData, [1, m.noise]), data: noiseData, source: new TakeNoise(l.take) },
    plan: null,
  };
}

// (stepper, grid, genre, the genre's seed, a pack's library or the beat-time table's frames, take) -> the beat-time
// plan of units on the song's grid; each unit is chosen from the plan's past (with TB's prior) and the music around
// its first beat by the chooser graph, or by the pack's rules
function beatPlan(s: Stepper, grid: FrameGrid, genre: string, seed: Float32Array, pack: UnitLibrary | null, units: Float32Array | null, take: number): Planner {
  const { m, req } = s;
  const bt = m.beatTime!;
  const lib: UnitLibrary = pack ?? { units: bt.table, data: units!, genreBpm: bt.genreBpm, meter: bt.meter, temperature: bt.temperature, echo: bt.echo };
  const normal = new Float32Array(1),
    takeNoise = new TakeNoise(take);
  const plan: Planner = new Planner(
    lib,
    req.features.data,
    req.features.frames,
    m.featureDim,
    grid,
    req.seed ?? seed,
    req.frames,
    genre,
    () => {
      takeNoise.fill(normal);
      return normal[0];
    },
    pack ? null : chooser(s, () => plan.frames),
  );
  return plan;
}

// (stepper, the plan's length now) -> the plan's choice of the next unit: TB's prior on the plan's past, then the
// chooser's logits on that past and the music around the unit's first beat
function chooser(s: Stepper, planFrames: () => number): Choose {
  const { m, tb, predictor, named } = s;
  const T = m.past,
    D = m.dim,
    F = m.musicDim;
  const choicePast = new Float32Array(T * D),
    choiceMusic = new Float32Array(m.music * F);
  const choicePastT = new s.ort.Tensor('float32', choicePast, [1, T, D]);
  const choiceMusicT = new s.ort.Tensor('float32', choiceMusic, [1, m.music, F]);
  return async (p: Float32Array, music: Float32Array) => {
    choicePast.set(p);
    choiceMusic.set(music);
    const prior = (await tb!.run({ past: choicePastT, keys: s.keysT!, values: s.valuesT! })).prior;
    const logits = await run(predictor!, { motion: choicePastT, music: choiceMusicT, prior }, 'logits');
    checkFinite(logits, named.pred, planFrames(), 0);
    return logits;
  };
}
// (stepper, first frame t, frames n) -> clip frames [t, t + n): steps 1 to 4 of spec/README.md's loop
async function step(s: Stepper, t: number, n: number): Promise<void> {
  const { m, req, clip } = s;
  const D = m.dim,
    T = m.past;
  // 1. past = frames [t-T, t) recentred on frame t-T; music = music input [t-T, t+T)
  const rx = clip[(t - T) * D + TX],
    rz = clip[(t - T) * D + TZ];
  recentre(clip, t - T, T, s.past, 0, rx, rz);
  if (s.song) fillMusic(s.song, req.features.frames, t - T, s.music, m);
  // 2. prior (tb/full), then the predictor (+ this step's noise when the manifest has "noise"); in beat time, the
  // plan's next K frames in the same reference
  const fresh = s.plan ? await planned(s, s.plan, t, rx, rz) : await predicted(s, t, n);
  // 3. rb/full (in beat time, near a seam), 4. append
  const out = await refine(s, t, n, fresh, rx, rz);
  append(clip, out.fresh, out.from, t, n, out.ox, out.oz, D, s.plan?.level ? PACK_GROUND : GROUND);
}

// (stepper, plan, t, reference) -> the plan's frames [t, t + K) recentred on the reference, in the future buffer
async function planned(s: Stepper, plan: Planner, t: number, rx: number, rz: number): Promise<Float32Array> {
  const K = s.m.future;
  await plan.extend(t + 2 * K); // the seams within K frames of this step's are drawn
  recentre(plan.data, t, K, s.future, 0, rx, rz);
  return s.future;
}

// (stepper, t, n) -> the predictor's K frames relative to frame t-T, after TB's prior (tb/full)
async function predicted(s: Stepper, t: number, n: number): Promise<Float32Array> {
  let prior: unknown = null;
  if (s.tb) {
    const out = await s.tb.run({ past: s.pastT, keys: s.keysT!, values: s.valuesT! });
    checkFinite(out.prior.data as Float32Array, s.named.tb, t, n);
    prior = out.prior;
  }
  const fresh = await run(s.predictor!, stepFeeds<unknown>(s.pastT, s.musicT, prior, s.noise), 'future'); // [K, D] relative to frame t-T
  checkFinite(fresh, s.named.pred, t, n);
  return fresh;
}

// 3. rb/full: window = frames [t-(L-K), t) ++ future, recentred on its first frame; keep refined[L-K, L). In beat
// time the plan plays from the clip's last pose and velocity, and only frames within K of a seam take RefineBank's
// body (the joints below the root), by seamWeight's share; the root's rotation and translation stay the plan's
// (beat.dance.refine). (stepper, t, n, fresh frames, their reference) -> the frames to append from `from` on, and
// the reference (ox, oz) to undo
async function refine(s: Stepper, t: number, n: number, fresh: Float32Array, rx: number, rz: number): Promise<Refined> {
  const { m, plan, clip } = s;
  const K = m.future;
  let share = 0;
  if (plan) for (let k = 0; k < n; k++) share = Math.max(share, (s.seamShare[k] = seamWeight(plan, t + k, K)));
  if (!s.rb || (plan && !(share > 0))) {
    if (plan) dampInto(clip, plan.data, t, n, fresh);
    return { fresh, from: 0, ox: rx, oz: rz };
  }
  const keep = m.window - K;
  const w = await refineWindow(s, s.rb, t, n, fresh, keep);
  if (!plan) return { fresh: w.refined, from: keep, ox: rx + w.wx, oz: rz + w.wz };
  dampInto(clip, plan.data, t, n, fresh);
  blendBody(fresh, w.refined, s.seamShare, n, keep, m.dim);
  return { fresh, from: 0, ox: rx, oz: rz };
}

interface Refined {
  fresh: Float32Array;
  from: number;
  ox: number;
  oz: number;
}

// (stepper, RefineBank, t, n, fresh, frames kept from the past) -> RefineBank's output on the window past[T-keep, T)
// ++ fresh recentred on its first frame, and that frame's x, z
async function refineWindow(s: Stepper, rb: Session, t: number, n: number, fresh: Float32Array, keep: number) {
  const { m, win } = s;
  const D = m.dim,
    T = m.past,
    K = m.future;
  win.set(s.past.subarray((T - keep) * D, T * D), 0);
  win.set(fresh.subarray(0, K * D), keep * D);
  const wx = win[TX],
    wz = win[TZ];
  for (let f = 0; f < m.window; f++) {
    win[f * D + TX] -= wx;
    win[f * D + TZ] -= wz;
  }
  const refined = await run(rb, { motion: s.winT, bank: s.bankT! }, 'refined');
  checkFinite(refined, s.named.rb, t, n);
  return { refined, wx, wz };
}

// (plan's frames, RefineBank's window output, each frame's share, n, window offset) -> fresh's body joints (not the
// root's rotation, nor the translation) blended towards RefineBank's by each frame's share
function blendBody(fresh: Float32Array, refined: Float32Array, share: Float64Array, n: number, keep: number, D: number): void {
  for (let k = 0; k < n; k++) {
    const w = share[k],
      o = k * D,
      r = (keep + k) * D;
    for (let d = JOINT; d < ROT_DIMS; d++) fresh[o + d] = w * refined[r + d] + (1 - w) * fresh[o + d];
  }
}

// 4. orthonormalise, undo the recentring, ground (lowest foot joint at the floor), append the first n of the K new
// frames; the next step reads its past back from the clip, so it sees the grounded frames
function append(clip: Float32Array, fresh: Float32Array, from: number, t: number, n: number, ox: number, oz: number, D: number, ground: Ground = GROUND): void {
  const dst = t * D;
  clip.set(fresh.subarray(from * D, (from + n) * D), dst);
  for (let f = 0; f < n; f++) {
    const o = dst + f * D;
    for (let j = 0; j < NUM_JOINTS; j++) orthonormalize(clip, clip, o + j * 9, o + j * 9);
    clip[o + TX] += ox;
    clip[o + TZ] += oz;
    groundFrame(clip, o, ground);
  }
}

/** Runs generate() to the end and returns the whole clip. */
export async function generateClip(store: ModelStore, req: GenerateRequest): Promise<MotionClip> {
  const data = new Float32Array(req.frames * store.manifest.dim);
  for await (const _ of generate(store, { ...req, out: data }));
  return { frames: req.frames, fps: FPS, data };
}
