// The rules that choose among a pack's units (the AIST++ genres: manifest "packs", spec/motion.json "packs"): no
// network scores these units yet, so every part of the choice is one of these rules, each named here.
//   const lv = packLevel(songBpm, lib.units);             // the song's beat level and the units that play at it
//   entryLogits(plan, T, framesPerBeat, lib, out);        // continuity: the plan's last pose and velocity vs each entry
//   energyLogits(loudness, lib.energy, out);              // the music's part: loud bars get the genre's big units
//   accentLogits(music, accents, out);                    // and its accents: a unit that moves most on the beats
//                                                         // the song hits hardest
// The Planner (beat-time.ts) adds the bar echo and draws the take's next normal over them, each unit once before any
// unit again.

import spec from '../../spec/motion.json';
import { GROUND, type Ground } from '../motion/ground.ts';
import { DIM as D, FPS } from '../motion/motion.ts';
import { echoProfile } from './bar-echo.ts';
import type { Unit } from './units.ts';

const RULES = spec.packs;
const SLOWEST = spec.warp.slowest,
  FASTEST = spec.warp.fastest;
/** a pack's dance is grounded only where a foot would go below the floor: its units keep their own height, so a jump
 * stays a jump (spec/motion.json packs.keep_jumps; the Tang genres' loop pulls a frame back to within ground.band_m) */
export const PACK_GROUND: Ground = RULES.keep_jumps ? { ...GROUND, band: Infinity } : GROUND;

/** the bar echo's weight among a pack's rules (spec/motion.json packs.echo_weight; the Tang units' is the manifest's) */
export const PACK_ECHO: number = RULES.echo_weight;
const LEVELS = [1, 0.5, 2]; // the song's beats, every other beat, half beats: ties go to the first

/** the beat level a pack dances a song at: k (1/2, 1, 2), the units whose own tempo fits song BPM x k within the
 * warp range (spec/motion.json "warp"), and whether none did and the nearest were taken instead */
export interface PackLevel {
  k: number;
  fits: Uint8Array;
  outside: boolean;
}

/** song tempo, units -> the song's own beats where at least min_units units fit the warp range there, else every
 * other beat, else half beats on the same terms (a dancer steps on the song's beat where the moves allow); where no
 * level has that many, the level where the most fit; where none fits at any level, the level and the quarter of the
 * units nearest in tempo (outside: true) */
export function packLevel(songBpm: number, units: Unit[]): PackLevel {
  const bpm = units.map((u) => (60 * FPS) / u.period);
  let best: PackLevel | null = null,
    bestN = 0;
  for (const k of LEVELS) {
    const fits = Uint8Array.from(bpm, (b) => (SLOWEST <= (songBpm * k) / b && (songBpm * k) / b <= FASTEST ? 1 : 0));
    const n = fits.reduce((a, x) => a + x, 0);
    if (n >= Math.min(RULES.min_units, units.length)) return { k, fits, outside: false };
    if (n > bestN) [best, bestN] = [{ k, fits, outside: false }, n];
  }
  if (best) return best;
  // nothing fits: the level whose tempo is nearest the units' median, and the quarter of units nearest it
  const sorted = [...bpm].sort((a, b) => a - b);
  const mid = sorted[Math.floor(sorted.length / 2)];
  const k = LEVELS.reduce((a, x) => (Math.abs(Math.log((songBpm * x) / mid)) < Math.abs(Math.log((songBpm * a) / mid)) ? x : a));
  const dist = bpm.map((b) => Math.abs(Math.log((songBpm * k) / b)));
  const cut = [...dist].sort((a, b) => a - b)[Math.max(Math.floor(dist.length / 4) - 1, 0)];
  return { k, fits: Uint8Array.from(dist, (d) => (d <= cut ? 1 : 0)), outside: true };
}

// frame data at frame f (its offset o = f * D) -> the pose the entry rule compares: the root's tilt (its rotation's
// middle row, unchanged by a turn about y) and the 23 body joints' rotations
function poseDistance(a: Float32Array, oa: number, b: Float32Array, ob: number): number {
  let s = 0;
  for (let d = 3; d < 6; d++) s += (a[oa + d] - b[ob + d]) ** 2;
  for (let d = 9; d < D - 3; d++) s += (a[oa + d] - b[ob + d]) ** 2;
  return s;
}

// the same on velocities: (a[f] - a[f-1]) x pa against (b[g] - b[g-1]) x pb, each per beat
function velocityDistance(a: Float32Array, oa: number, pa: number, b: Float32Array, ob: number, pb: number): number {
  let s = 0;
  const one = (d: number) => ((a[oa + d] - a[oa - D + d]) * pa - (b[ob + d] - b[ob - D + d]) * pb) ** 2;
  for (let d = 3; d < 6; d++) s += one(d);
  for (let d = 9; d < D - 3; d++) s += one(d);
  return s;
}

/** plan frames, its length T, its frames a beat now, the units and their frames -> out[u] = -(pose distance +
 * velocity_weight x velocity distance) / entry_temperature between the plan's last frame and unit u's first beat
 * (its frame 1): a unit that starts where the dance is and moving as it moves needs the least blend at the seam */
export function entryLogits(plan: Float32Array, T: number, perBeat: number, units: Unit[], data: Float32Array, out: Float64Array): void {
  const o = (T - 1) * D;
  for (let u = 0; u < units.length; u++) {
    const e = (units[u].offset + 1) * D;
    const d = poseDistance(plan, o, data, e) + RULES.velocity_weight * velocityDistance(plan, o, perBeat, data, e, units[u].period);
    out[u] = -d / RULES.entry_temperature;
  }
}

/** each unit's energy (its mean joint speed), the music's loudness over the coming unit as a z-score against the
 * song's bars -> out[u] += energy_weight x z x the unit's z-score among the pack's units: a loud stretch draws the
 * genre's bigger moves and a quiet one its calmer ones */
export function energyLogits(z: number, energy: Float64Array, out: Float64Array): void {
  let m = 0,
    v = 0;
  for (const e of energy) m += e / energy.length;
  for (const e of energy) v += (e - m) ** 2 / energy.length;
  const sd = Math.sqrt(v) || 1;
  for (let u = 0; u < energy.length; u++) out[u] += RULES.energy_weight * z * ((energy[u] - m) / sd);
}

// values -> the same zero-mean and unit-norm (zeros when flat)
function unitNorm(x: Float64Array): Float64Array {
  const m = x.reduce((a, v) => a + v, 0) / Math.max(x.length, 1);
  let n = 0;
  for (let i = 0; i < x.length; i++) n += (x[i] - m) ** 2;
  n = Math.sqrt(n);
  return x.map((v) => (n > 1e-12 ? (v - m) / n : 0));
}

/** units, their speeds (bar-echo.ts unitSpeeds) -> each unit's accent profile: its mean joint speed in each of its
 * beats, zero-mean and unit-norm (bar-echo.ts echoProfile at one bin a beat) */
export function unitAccents(units: Unit[], speeds: Float64Array[]): Float64Array[] {
  return units.map((u, i) => echoProfile(speeds[i], u.period, u.beats, 1));
}

/** song features (frames x dim), the frames of the coming beats (beats + 1) -> the song's accent profile over them:
 * its mean onset envelope (feature 0) in each beat, zero-mean and unit-norm */
export function musicAccents(feat: Float32Array, frames: number, dim: number, beatFrames: ArrayLike<number>): Float64Array {
  const out = new Float64Array(beatFrames.length - 1);
  for (let k = 0; k < out.length; k++) {
    const a = Math.max(Math.floor(beatFrames[k]), 0),
      b = Math.min(Math.floor(beatFrames[k + 1]), frames);
    let s = 0;
    for (let f = a; f < b; f++) s += feat[f * dim];
    out[k] = b > a ? s / (b - a) : 0;
  }
  return unitNorm(out);
}

/** the song's accent profile over the coming beats, each unit's -> out[u] += accent_weight x their cosine over the
 * unit's beats (the music's profile taken over as many beats as the unit has) */
export function accentLogits(music: Map<number, Float64Array>, accents: Float64Array[], out: Float64Array): void {
  for (let u = 0; u < accents.length; u++) {
    const m = music.get(accents[u].length);
    if (!m) continue;
    let c = 0;
    for (let k = 0; k < m.length; k++) c += m[k] * accents[u][k];
    out[u] += RULES.accent_weight * c;
  }
}

/** song features (frames x dim), the loudness column, the frames of each bar's first beat -> each bar's mean
 * loudness, and a function from a frame span to its loudness as a z-score against those bars */
export function loudness(feat: Float32Array, frames: number, dim: number, barFrames: ArrayLike<number>): (f0: number, f1: number) => number {
  const col = RULES.loudness_column;
  const mean = (f0: number, f1: number) => {
    const a = Math.max(Math.floor(f0), 0),
      b = Math.min(Math.ceil(f1), frames);
    let s = 0;
    for (let f = a; f < b; f++) s += feat[f * dim + col];
    return b > a ? s / (b - a) : NaN;
  };
  const bars: number[] = [];
  for (let i = 0; i + 1 < barFrames.length; i++) {
    const x = mean(barFrames[i], barFrames[i + 1]);
    if (Number.isFinite(x)) bars.push(x);
  }
  const m = bars.reduce((a, x) => a + x, 0) / Math.max(bars.length, 1);
  const sd = Math.sqrt(bars.reduce((a, x) => a + (x - m) ** 2, 0) / Math.max(bars.length, 1)) || 1;
  return (f0, f1) => {
    const x = mean(f0, f1);
    return Number.isFinite(x) ? Math.max(Math.min((x - m) / sd, RULES.z_clip), -RULES.z_clip) : 0;
  };
}
