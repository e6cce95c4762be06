// The beat-time dance (the Python twin is train/nonstop/beat/dance.py + units.py, pinned by spec/vectors/beat.json):
// a plan of units laid on the song's beat grid, each chosen by the chooser graph and time-warped onto its beats.
//   const plan = new Planner(units, features, grid, seed, genre, take, choose);   await plan.extend(frames);
//   plan.data holds world frames [0, plan.frames); generate.ts feeds them through RefineBank K frames at a time.
//
// 1. levelGrid: the beat level (every other beat, every beat, half beats) nearest the genre's own tempo.
//    The grid is counted in the genre's meter, and the first boundary is the seed's last beat where a unit can start.
// 2. At each unit boundary (beat b): choose(past, music) -> logits over the units, plus the bar echo (how well each
//    unit's first beats keep the rhythm of the plan's last bar) times the manifest's weight times how much the music's
//    next bar repeats its last (musicRepeat); the genre's units that
//    start at b's place in the bar, other than the unit drawn last, are allowed; the take's next normal draws one.
// 3. warp: the unit at every song frame from two frames before beat b to beat b + L; attach: turned to the plan's
//    facing, its floor travel added, a critically damped offset from the plan's last pose and velocity. b += L.
// A pack's library (the AIST++ genres: lib.energy set, TS only) takes three other steps: 1. packLevel picks the beat
// level where its units fit the warp range; 2. the pack's rules score the units (pack-rules.ts) in place of the
// chooser graph, and each unit is drawn once before any again; 3. after attach its planted feet are locked
// (motion/foot-lock.ts).

import genreSpec from '../../spec/genres.json';
import spec from '../../spec/motion.json';
import type { FrameGrid } from '../audio/grid.ts';
import { median } from '../audio/phase.ts';
import { lockFeet, plantedFeet } from '../motion/foot-lock.ts';
import { DIM as D, FPS, ROT_DIMS as ROT } from '../motion/motion.ts';
import { barEcho, unitEchoes, unitSpeeds } from './bar-echo.ts';
import { accentLogits, energyLogits, entryLogits, loudness, musicAccents, type PackLevel, packLevel, unitAccents } from './pack-rules.ts';
import type { Unit, UnitLibrary } from './units.ts';

const PAST = spec.past_frames; // the chooser's past frames (120)
const MUSIC = spec.music_frames; // its music frames (240)
const K = spec.future_frames; // frames per generation step (20)
export const PER_BEAT = MUSIC / 16; // music frames per beat in the chooser's input (15): beats [b - 4, b + 12)
export const BEFORE = 4;
const PHRASE_BARS = 4;
const ECHO_FLOOR = spec.echo.repeat_floor; // the music's repeat counts above it (musicRepeat)

/** grid + beat coordinate -> frame: piecewise linear in the beats, extended by the first / last interval */
export function gridFrame(g: FrameGrid, beta: number): number {
  const b = g.beats;
  const i = Math.min(Math.max(Math.floor(beta), 0), b.length - 2);
  return b[i] + (beta - i) * (b[i + 1] - b[i]);
}

// (x, m) -> x mod m in [0, m)
function mod(x: number, m: number): number {
  return ((x % m) + m) % m;
}

/** grid -> its tempo in BPM (median interval) */
export function gridBpm(g: FrameGrid, fps = FPS): number {
  const d = new Float64Array(g.beats.length - 1);
  for (let i = 0; i < d.length; i++) d[i] = g.beats[i + 1] - g.beats[i];
  return (60 * fps) / median(d);
}

/** grid + target tempo -> the grid at the beat level nearest it (every other beat, half beats, or as it is) */
export function levelGrid(g: FrameGrid, bpmTarget: number): FrameGrid {
  const r = gridBpm(g) / bpmTarget;
  return atLevel(g, r > Math.SQRT2 && g.beats.length >= 4 ? 0.5 : r < Math.SQRT1_2 ? 2 : 1);
}

/** grid, level k -> every other beat (1/2, counted from the downbeat), half beats (2), or the grid (1) */
export function atLevel(g: FrameGrid, k: number): FrameGrid {
  if (k === 0.5 && g.beats.length >= 4) {
    const start = g.downbeat % 2;
    const beats = new Float64Array(Math.ceil((g.beats.length - start) / 2));
    for (let i = 0; i < beats.length; i++) beats[i] = g.beats[start + 2 * i];
    return { beats, meter: g.meter % 2 === 0 ? g.meter / 2 : g.meter, downbeat: Math.floor((g.downbeat - start) / 2) };
  }
  if (k === 2) {
    const n = g.beats.length;
    const beats = new Float64Array(2 * n - 1);
    for (let i = 0; i < n; i++) beats[2 * i] = g.beats[i];
    for (let i = 0; i < n - 1; i++) beats[2 * i + 1] = (g.beats[i] + g.beats[i + 1]) / 2;
    return { beats, meter: g.meter * 2, downbeat: g.downbeat * 2 };
  }
  return g;
}

/** grid + each genre's tempo and meter -> the genre for "all": waltz in 3/4, else the 4/4 genre nearest the song's
 * tempo at any beat level (x 1/2, 1, 2) */
export function pickGenre(g: FrameGrid, lib: UnitLibrary): string {
  const genres = Object.keys(lib.genreBpm)
    .filter((x) => x !== 'all')
    .sort();
  if (g.meter === 3 && genres.includes(genreSpec.in_three)) return genreSpec.in_three; // the waltz rule (spec/genres.json)
  const song = gridBpm(g);
  const four = genres.filter((x) => (lib.meter[x] ?? 4) === 4);
  let best = '',
    bestD = Infinity;
  for (const x of four.length ? four : genres) {
    const d = Math.min(...[-1, 0, 1].map((k) => Math.abs(Math.log2((song * 2 ** k) / lib.genreBpm[x]))));
    if (d < bestD) [best, bestD] = [x, d];
  }
  return best;
}

/** levelled grid + the genre's meter (undefined: the grid's) -> the grid counted in the genre's bars from its
 * downbeat: a cha-cha is counted in 4 where the tracker heard 3, a halved 4/4 grid (2 beats a bar) in 4 */
export function countIn(g: FrameGrid, meter: number | undefined): FrameGrid {
  return meter === undefined || meter === g.meter ? g : { beats: g.beats, meter, downbeat: g.downbeat };
}

/** the seed's last beat b -> [the latest beat b' <= b, at most a bar back, where one of the genre's units starts at
 * its place in the bar; b - b'] (beat.dance.join_count): the seed's place in the bar is chance, and a 4/4 dance whose
 * seed ends on beat 2 or 4 would otherwise find no unit there, draw from every place in the bar and stay off the count */
export function joinCount(lib: UnitLibrary, genre: string, g: FrameGrid, b: number): [number, number] {
  const starts = new Set<number>();
  for (const u of lib.units) if (genre === 'all' || u.genre === genre) starts.add(u.bar % cycleOf(u, lib));
  const meter = lib.meter[genre] ?? g.meter;
  for (let back = 0; back < Math.min(g.meter, b + 1); back++) if (starts.has(mod(b - back - g.downbeat, g.meter) % meter)) return [b - back, back];
  return [b, 0];
}

/** song features (frames x dim, raw), grid, beat b -> out (240 x (35 + 8)): the 35 features at beats [b - 4, b + 12)
 * in steps of 1/15 beat (linear, clamped to the song), then sin/cos of the beat, bar and 4-bar phrase phases and the
 * meter as two flags (3, other) */
export function beatMusic(feat: Float32Array, frames: number, dim: number, g: FrameGrid, b: number, out: Float32Array): void {
  const F = dim + 8;
  const cycles = [1, g.meter, PHRASE_BARS * g.meter];
  for (let i = 0; i < MUSIC; i++) {
    const beta = b - BEFORE + i / PER_BEAT;
    const pos = Math.min(Math.max(gridFrame(g, beta), 0), frames - 1);
    const i0 = Math.floor(pos),
      i1 = Math.min(i0 + 1, frames - 1),
      a = pos - i0;
    const o = i * F;
    for (let d = 0; d < dim; d++) out[o + d] = feat[i0 * dim + d] * (1 - a) + feat[i1 * dim + d] * a;
    const rel = beta - g.downbeat;
    for (let j = 0; j < 3; j++) {
      const c = (2 * Math.PI * mod(rel, cycles[j])) / cycles[j];
      out[o + dim + 2 * j] = Math.sin(c);
      out[o + dim + 2 * j + 1] = Math.cos(c);
    }
    out[o + dim + 6] = g.meter === 3 ? 1 : 0;
    out[o + dim + 7] = g.meter === 3 ? 0 : 1;
  }
}

/** the chooser's music input at a boundary (beatMusic, rows of dim + 8) + the bar's beats -> how much the music's next
 * bar repeats its last: the correlation c of the onset envelope (feature 0) over the min(meter, BEFORE) beats before
 * the boundary with the same beats after it, read above spec "echo".repeat_floor: max(c - floor, 0) / (1 - floor), 0
 * where flat (beat.dance.music_repeat) */
export function musicRepeat(music: ArrayLike<number>, dim: number, meter: number): number {
  const F = dim + 8,
    n = Math.min(meter, BEFORE) * PER_BEAT,
    c = BEFORE * PER_BEAT;
  let ma = 0,
    mb = 0;
  for (let i = 0; i < n; i++) {
    ma += music[(c - n + i) * F] / n;
    mb += music[(c + i) * F] / n;
  }
  let ab = 0,
    aa = 0,
    bb = 0;
  for (let i = 0; i < n; i++) {
    const a = music[(c - n + i) * F] - ma,
      b = music[(c + i) * F] - mb;
    ab += a * b;
    aa += a * a;
    bb += b * b;
  }
  const den = Math.sqrt(aa * bb);
  return den > 1e-12 ? Math.max(ab / den - ECHO_FLOOR, 0) / (1 - ECHO_FLOOR) : 0;
}

/** the count a unit's first beat keeps: its genre's bar (3 or 4 beats) */
function cycleOf(u: Unit, lib: UnitLibrary): number {
  return lib.meter[u.genre] ?? 4;
}

/** library, genre ('all': any), bar position (null: any) -> allowed units: the genre's starting at that place in the
 * bar, or all the genre's if none does */
export function allowedUnits(lib: UnitLibrary, genre: string, bar: number | null): Uint8Array {
  const U = lib.units.length;
  const g = new Uint8Array(U);
  let any = false;
  for (let u = 0; u < U; u++) {
    if (genre === 'all' || lib.units[u].genre === genre) {
      g[u] = 1;
      any = true;
    }
  }
  if (!any) g.fill(1);
  if (bar === null) return g;
  const m = new Uint8Array(U);
  let some = false;
  for (let u = 0; u < U; u++) {
    const c = cycleOf(lib.units[u], lib);
    if (g[u] && lib.units[u].bar % c === bar % c) m[u] = 1;
    if (m[u]) some = true;
  }
  return some ? m : g;
}

/** frame k = 1, 2, ... of a critically damped blend at rate 1/frames -> the weights of the pose offset and of the
 * velocity offset, (1 + k/f) e^(-k/f) and k e^(-k/f) (units.blend_curve) */
function damped(k: number, frames: number): [number, number] {
  const e = Math.exp(-k / frames);
  return [(1 + k / frames) * e, k * e];
}

/** erf by Abramowitz & Stegun 7.1.26 (|error| < 1.5e-7), as beat.dance._erf */
export function erf(x: number): number {
  const sign = x < 0 ? -1 : 1;
  const ax = Math.abs(x);
  const t = 1 / (1 + 0.3275911 * ax);
  const y = 1 - ((((1.061405429 * t - 1.453152027) * t + 1.421413741) * t - 0.284496736) * t + 0.254829592) * t * Math.exp(-ax * ax);
  return sign * y;
}

/** logits, allowed, the step's normal, temperature -> the pick (inverse CDF of softmax(logits / T) over the allowed
 * units at Phi(noise)) and the probabilities */
export function draw(logits: ArrayLike<number>, allowed: Uint8Array, noise: number, temperature: number): { pick: number; probs: Float64Array } {
  const U = allowed.length;
  const p = new Float64Array(U);
  let mx = -Infinity;
  for (let u = 0; u < U; u++) if (allowed[u]) mx = Math.max(mx, logits[u] / temperature);
  let sum = 0;
  for (let u = 0; u < U; u++) {
    p[u] = allowed[u] ? Math.exp(logits[u] / temperature - mx) : 0;
    sum += p[u];
  }
  for (let u = 0; u < U; u++) p[u] /= sum;
  const uu = 0.5 * (1 + erf(noise / Math.SQRT2));
  let c = 0,
    pick = 0;
  for (let u = 0; u < U; u++) {
    c += p[u];
    if (c < uu) pick++;
  }
  pick = Math.min(pick, U - 1);
  while (!allowed[pick]) pick--;
  return { pick, probs: p };
}

/** unit + the song frames of its beats (L + 1) -> the unit at every integer song frame f in [ceil(g0) - 2, ceil(gL)),
 * and that first frame (units.warp) */
export function warp(lib: UnitLibrary, u: Unit, g: Float64Array): { data: Float32Array; first: number } {
  const f0 = Math.ceil(g[0] - 1e-9) - 2,
    f1 = Math.ceil(g[g.length - 1] - 1e-9);
  const n = f1 - f0;
  const out = new Float32Array(n * D);
  const x = lib.data;
  const base = u.offset * D;
  let j = 0;
  for (let k = 0; k < n; k++) {
    const f = f0 + k;
    let beta: number;
    if (f < g[0]) beta = (f - g[0]) / (g[1] - g[0]);
    else {
      while (j < g.length - 2 && g[j + 1] <= f) j++;
      beta = j + (f - g[j]) / (g[j + 1] - g[j]);
      if (beta > g.length - 1) beta = g.length - 1;
    }
    const s = Math.min(Math.max(1 + beta * u.period, 0), u.frames - 1.000001);
    const i = Math.floor(s),
      a = s - i;
    const o0 = base + i * D,
      o1 = o0 + D;
    for (let d = 0; d < D; d++) out[k * D + d] = Math.fround((1 - a) * x[o0 + d] + a * x[o1 + d]);
  }
  return { data: out, first: f0 };
}

// root rotation (row-major 3x3 at x[o..o+9)) -> (s, c): the turn about y that takes +z to its facing
function yaw(x: ArrayLike<number>, o: number): [number, number] {
  const fx = x[o + 2],
    fz = x[o + 8];
  const n = Math.max(Math.hypot(fx, fz), 1e-6);
  return [fx / n, fz / n];
}

/** plan (its last two frames end at `end`), warped frames w and the row r that is the plan's next frame -> the rows
 * from r on written to out at `end`, continuing the plan (units.attach, entry = rows r-2, r-1) */
export function attach(plan: Float32Array, end: number, w: Float32Array, r: number, rows: number, out: Float32Array, blend = 8, transBlend = 16): void {
  const L = (end - 1) * D,
    Pv = (end - 2) * D,
    E1 = (r - 1) * D;
  // Y = yaw(last) yaw(entry)^T: a turn about y by the difference of the two facings
  const [s1, c1] = yaw(plan, L),
    [s2, c2] = yaw(w, E1);
  const c = c1 * c2 + s1 * s2,
    s = s1 * c2 - c1 * s2;
  // turned copy of rows [r-2, r + rows) of w: root rotation Y R0, floor position relative to the entry's, turned
  const n = rows + 2;
  const t = new Float64Array(n * D);
  const ex = w[E1 + ROT],
    ez = w[E1 + ROT + 2];
  for (let k = 0; k < n; k++) {
    const src = (r - 2 + k) * D,
      o = k * D;
    for (let d = 9; d < ROT; d++) t[o + d] = w[src + d];
    for (let col = 0; col < 3; col++) {
      const a0 = w[src + col],
        a1 = w[src + 3 + col],
        a2 = w[src + 6 + col];
      t[o + col] = c * a0 + s * a2;
      t[o + 3 + col] = a1;
      t[o + 6 + col] = -s * a0 + c * a2;
    }
    const px = w[src + ROT] - ex,
      pz = w[src + ROT + 2] - ez;
    t[o + ROT] = c * px + s * pz;
    t[o + ROT + 1] = w[src + ROT + 1];
    t[o + ROT + 2] = -s * px + c * pz;
  }
  // offsets at the seam: the plan's last pose and velocity minus the entry's (turned)
  const x0 = new Float64Array(ROT),
    v0 = new Float64Array(ROT);
  for (let d = 0; d < ROT; d++) {
    x0[d] = plan[L + d] - t[D + d];
    v0[d] = plan[L + d] - plan[Pv + d] - (t[D + d] - t[d]);
  }
  const tvx = plan[L + ROT] - plan[Pv + ROT] - t[2 * D + ROT],
    tvz = plan[L + ROT + 2] - plan[Pv + ROT + 2] - t[2 * D + ROT + 2];
  for (let k = 0; k < rows; k++) {
    const [wp, wv] = damped(k + 1, blend);
    const wt = damped(k + 1, transBlend)[1];
    const i = (k + 2) * D,
      o = (end + k) * D;
    for (let d = 0; d < ROT; d++) out[o + d] = t[i + d] + wp * x0[d] + wv * v0[d];
    out[o + ROT] = t[i + ROT] + plan[L + ROT] + wt * tvx;
    out[o + ROT + 1] = t[i + ROT + 1];
    out[o + ROT + 2] = t[i + ROT + 2] + plan[L + ROT + 2] + wt * tvz;
  }
}

/** The chooser: past (120 x 219, recentred on its first frame) and beat-time music (240 x 43) -> logits over the units. */
export type Choose = (past: Float32Array, music: Float32Array) => Promise<ArrayLike<number>>;

/** plan, frame f, reach -> RefineBank's share of frame f: 1 on a seam (a unit's first frame), falling as a raised
 * cosine to 0 at `reach` frames from the nearest seam, 0 beyond (beat.dance.seam_weight); the plan must hold the
 * seams up to f + reach */
export function seamWeight(plan: Planner, f: number, reach: number): number {
  let d = Infinity;
  for (let i = plan.drawn.length - 1; i >= 0; i--) {
    const s = plan.drawn[i].frame;
    if (f - s >= reach) break; // seams only grow along the plan
    d = Math.min(d, Math.abs(f - s));
  }
  return d < reach ? 0.5 * (1 + Math.cos((Math.PI * d) / reach)) : 0;
}

/** clip frames [t-2, t) and plan frames [t-2, t + n) -> fresh (n frames, in fresh's own reference) plus a critically
 * damped offset on the rotations from the clip's last pose and velocity to the plan's, gone within about `blend`
 * frames */
export function dampInto(clip: Float32Array, plan: Float32Array, t: number, n: number, fresh: Float32Array, blend = 8): void {
  const a = (t - 1) * D,
    b = (t - 2) * D;
  for (let k = 0; k < n; k++) {
    const [wp, wv] = damped(k + 1, blend);
    const o = k * D;
    for (let d = 0; d < ROT; d++) {
      const x0 = clip[a + d] - plan[a + d],
        v0 = clip[a + d] - clip[b + d] - (plan[a + d] - plan[b + d]);
      fresh[o + d] = fresh[o + d] + wp * x0 + wv * v0;
    }
  }
}

/** The plan: seed + units drawn and attached on the grid, extended on demand. */
export class Planner {
  readonly data: Float32Array;
  frames: number;
  readonly drawn: { unit: number; beat: number; frame: number }[] = []; // frame: where it joins the plan
  private grid: FrameGrid;
  private b: number;
  private back: number;
  private readonly genre: string;
  private readonly past = new Float32Array(PAST * D);
  private readonly music: Float32Array;
  private readonly echoes: Float64Array[] | null; // the units' echo profiles, with a bar echo weight
  /** a pack's library (lib.energy set): the level it dances at and the units that fit it; null otherwise */
  readonly level: PackLevel | null = null;
  private readonly used = new Set<number>(); // a pack's units drawn since each was last drawn
  private readonly loud: ((f0: number, f1: number) => number) | null = null;
  private readonly accents: Float64Array[] | null = null; // a pack's units' accent profiles

  constructor(
    readonly lib: UnitLibrary,
    private readonly feat: Float32Array,
    private readonly featFrames: number,
    private readonly featDim: number,
    grid: FrameGrid,
    seed: Float32Array,
    capacity: number,
    genre: string,
    private readonly noise: () => number,
    private readonly choose: Choose | null,
  ) {
    this.genre = genre === 'all' ? pickGenre(grid, lib) : genre;
    if (lib.energy) {
      this.level = packLevel(gridBpm(grid), lib.units);
      grid = countIn(atLevel(grid, this.level.k), lib.meter[this.genre]);
    } else grid = countIn(levelGrid(grid, lib.genreBpm[this.genre] ?? lib.genreBpm.all), lib.meter[this.genre]);
    if (!lib.energy && !choose) throw new Error('the beat-time plan needs a chooser for units without a pack');
    const T = seed.length / D;
    let maxLen = 0;
    for (const u of lib.units) maxLen = Math.max(maxLen, u.frames);
    const maxPeriod = Math.max(...Array.from(grid.beats.slice(1), (x, i) => x - grid.beats[i]));
    this.data = new Float32Array((capacity + 64 + Math.ceil((maxLen / Math.min(...lib.units.map((u) => u.period))) * maxPeriod)) * D);
    this.data.set(seed, 0);
    this.frames = T;
    // the grid reaches back before the seed's end and on past the song's end
    let b = upperBound(grid.beats, T) - 1;
    if (b < grid.meter) {
      const step = grid.beats[1] - grid.beats[0];
      const k = Math.max(Math.ceil((grid.beats[0] - T) / step), 0) + grid.meter; // a bar of beats before the seed's end
      const beats = new Float64Array(k + grid.beats.length);
      for (let i = 0; i < k; i++) beats[i] = grid.beats[0] - step * (k - i);
      beats.set(grid.beats, k);
      grid = { beats, meter: grid.meter, downbeat: grid.downbeat + k };
      b = upperBound(grid.beats, T) - 1;
    }
    const n = grid.beats.length;
    const step = grid.beats[n - 1] - grid.beats[n - 2];
    const need = Math.ceil((capacity + K + 1 - grid.beats[n - 1]) / step) + 20;
    if (need > 0) {
      const beats = new Float64Array(n + need);
      beats.set(grid.beats, 0);
      for (let i = 1; i <= need; i++) beats[n - 1 + i] = grid.beats[n - 1] + step * i;
      grid = { beats, meter: grid.meter, downbeat: grid.downbeat };
    }
    this.grid = grid;
    [this.b, this.back] = joinCount(lib, this.genre, grid, b);
    this.music = new Float32Array(MUSIC * (featDim + 8));
    // a pack's units' speeds serve both the bar echo and the accent rule (one FK pass over their frames)
    const speeds = lib.energy ? unitSpeeds(lib) : undefined;
    this.echoes = lib.echo ? unitEchoes(lib, speeds) : null;
    if (speeds) {
      const bars: number[] = [];
      for (let i = grid.downbeat; i < grid.beats.length; i += grid.meter) bars.push(grid.beats[i]);
      this.loud = loudness(feat, featFrames, featDim, bars);
      this.accents = unitAccents(lib.units, speeds);
    }
  }

  // a pack's rules at the boundary (pack-rules.ts): entry, accent and energy logits over its units
  private packLogits(T: number): Float64Array {
    const lib = this.lib,
      g = this.grid;
    const out = new Float64Array(lib.units.length);
    const perBeat = gridFrame(g, this.b + 1) - gridFrame(g, this.b);
    entryLogits(this.data, T, perBeat, lib.units, lib.data, out);
    const z = new Map<number, number>(),
      hits = new Map<number, Float64Array>();
    for (const u of lib.units) {
      if (z.has(u.beats)) continue;
      z.set(u.beats, this.loud!(gridFrame(g, this.b), gridFrame(g, this.b + u.beats)));
      const beats = Array.from({ length: u.beats + 1 }, (_, k) => gridFrame(g, this.b + k));
      hits.set(u.beats, musicAccents(this.feat, this.featFrames, this.featDim, beats));
    }
    accentLogits(hits, this.accents!, out);
    const e = new Float64Array(lib.units.length);
    for (const [beats, zb] of z) {
      e.fill(0);
      energyLogits(zb, lib.energy!, e);
      for (let u = 0; u < e.length; u++) if (lib.units[u].beats === beats) out[u] += e[u];
    }
    return out;
  }

  // a pack's allowed units: those that fit its level, each once before any again
  private packAllowed(allowed: Uint8Array): void {
    const fits = this.level!.fits;
    let fresh = 0;
    for (let u = 0; u < allowed.length; u++) {
      allowed[u] &= fits[u];
      if (allowed[u] && !this.used.has(u)) fresh++;
    }
    if (fresh === 0) {
      for (let u = 0; u < allowed.length; u++) if (allowed[u]) this.used.delete(u);
      return;
    }
    for (let u = 0; u < allowed.length; u++) if (this.used.has(u)) allowed[u] = 0;
  }

  /** draws and attaches units until the plan holds at least `frames` frames */
  async extend(frames: number): Promise<void> {
    const lib = this.lib,
      g = this.grid;
    while (this.frames < frames) {
      const T = this.frames;
      const p0 = (T - PAST) * D;
      this.past.set(this.data.subarray(p0, T * D));
      const rx = this.past[ROT],
        rz = this.past[ROT + 2];
      for (let f = 0; f < PAST; f++) {
        this.past[f * D + ROT] -= rx;
        this.past[f * D + ROT + 2] -= rz;
      }
      beatMusic(this.feat, this.featFrames, this.featDim, g, this.b, this.music);
      let logits: ArrayLike<number> = this.level ? this.packLogits(T) : await this.choose!(this.past, this.music);
      const echoW = this.echoes ? lib.echo * musicRepeat(this.music, this.featDim, g.meter) : 0;
      if (echoW > 0) {
        // the echo's FK over the last bar only where the music repeats it (under the floor its weight is 0)
        const e = barEcho(this.data, T, gridFrame(g, this.b - g.meter), gridFrame(g, this.b), g.meter, this.echoes!);
        for (let u = 0; u < e.length; u++) e[u] = logits[u] + echoW * e[u];
        logits = e;
      }
      const allowed = allowedUnits(lib, this.genre, mod(this.b - g.downbeat, g.meter));
      if (this.level) this.packAllowed(allowed);
      // the first unit starts `back` beats inside the seed: it must reach past the seed's end
      for (let u = 0; u < allowed.length && this.back > 0; u++) if (lib.units[u].beats <= this.back) allowed[u] = 0;
      this.back = 0;
      // no unit twice in a row (the Tang 2018 dances repeat a CAU at 0.8% of their boundaries)
      const last = this.drawn.length ? this.drawn[this.drawn.length - 1].unit : -1;
      if (last >= 0 && allowed.reduce((a, x) => a + x, 0) > 1) allowed[last] = 0;
      const { pick } = draw(logits, allowed, this.noise(), lib.temperature);
      const u = lib.units[pick];
      const beats = new Float64Array(u.beats + 1);
      for (let i = 0; i <= u.beats; i++) beats[i] = gridFrame(g, this.b + i);
      const w = warp(lib, u, beats);
      const r = T - w.first;
      const rows = w.data.length / D - r;
      attach(this.data, T, w.data, r, rows, this.data);
      // a pack's unit: its planted feet stay put through the blend into it (spec/motion.json "foot_lock")
      if (this.level) lockFeet(this.data, T, rows, plantedFeet(w.data, r, rows, FPS));
      this.frames = T + rows;
      this.drawn.push({ unit: pick, beat: this.b, frame: T });
      this.used.add(pick);
      this.b += u.beats;
    }
  }
}

// sorted array, x -> the first index whose value is > x
function upperBound(a: Float64Array, x: number): number {
  let lo = 0,
    hi = a.length;
  while (lo < hi) {
    const m = (lo + hi) >> 1;
    if (a[m] <= x) lo = m + 1;
    else hi = m;
  }
  return lo;
}
