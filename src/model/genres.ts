// The genres a dance can take, and Auto: the one a song gets when none is picked (spec/genres.json "auto").
//   danceGenres(manifest)                  // every genre with units: the beat-time table's and the packs'
//   const t = songTraits(features, grid);  // meter, clear beat, tempo at a dancer's level, density, brightness, loudness
//   autoGenre(t, danceGenres(m))           // -> { genre, why }: the first rule of spec/genres.json that holds

import featureSpec from '../../spec/features.json';
import genreSpec from '../../spec/genres.json';
import { type Features, FPS } from '../audio/features.ts';
import type { Manifest } from './manifest.ts';

const RULE = genreSpec.auto;
const column = (name: string) => featureSpec.layout.find((l) => l.name === name)!.start;
const ONSET_PEAK = column('onset_peak'),
  MFCC = column('mfcc');

/** The genre a user asks for to let the song pick (spec/genres.json "auto"). */
export const AUTO = 'auto';

/** manifest -> every genre that has units (the beat-time table's and the packs'), sorted */
export function danceGenres(m: Pick<Manifest, 'beatTime' | 'packs'>): string[] {
  const g = new Set<string>();
  for (const u of m.beatTime?.table ?? []) g.add(u.genre);
  for (const p of Object.keys(m.packs?.genres ?? {})) g.add(p);
  return [...g].sort((a, b) => a.localeCompare(b, 'en', { sensitivity: 'base' }));
}

/** manifest, genre -> whether its units come in a pack (fetched when it is picked; chosen by pack-rules.ts) */
export function isPack(m: Pick<Manifest, 'packs'>, genre: string): boolean {
  return m.packs?.genres[genre] !== undefined;
}

/** What Auto reads of a song. */
export interface SongTraits {
  meter: number;
  clearBeat: boolean;
  bpm: number; // the grid's tempo folded into [fold_low, 2 fold_low)
  density: number; // onset peaks a beat
  mfcc1: number; // brightness: lower is brighter
  mfcc0: number; // loudness
}

/** song features and its grid's tempo, meter and clarity -> its traits */
export function songTraits(f: Features, grid: { bpm: number; meter: number; clearBeat: boolean }): SongTraits {
  const D = f.data.length / f.frames;
  let peaks = 0,
    m0 = 0,
    m1 = 0;
  for (let i = 0; i < f.frames; i++) {
    peaks += f.data[i * D + ONSET_PEAK];
    m0 += f.data[i * D + MFCC] / f.frames;
    m1 += f.data[i * D + MFCC + 1] / f.frames;
  }
  const beats = (f.frames / FPS) * (grid.bpm / 60);
  let bpm = grid.bpm;
  while (bpm > 0 && bpm < RULE.fold_low) bpm *= 2;
  while (bpm >= 2 * RULE.fold_low) bpm /= 2;
  return { meter: grid.meter, clearBeat: grid.clearBeat, bpm, density: beats > 0 ? peaks / beats : 0, mfcc1: m1, mfcc0: m0 };
}

type Rule = (typeof RULE.rules)[number] & {
  meter?: number;
  clear_beat?: boolean;
  bpm_min?: number;
  bpm_max?: number;
  dense?: boolean;
  bright?: boolean;
  loud?: boolean;
};

// rule, traits -> whether every condition it states holds
function holds(r: Rule, t: SongTraits): boolean {
  if (r.meter !== undefined && t.meter !== r.meter) return false;
  if (r.clear_beat !== undefined && t.clearBeat !== r.clear_beat) return false;
  if (r.bpm_min !== undefined && t.bpm < r.bpm_min) return false;
  if (r.bpm_max !== undefined && t.bpm >= r.bpm_max) return false;
  if (r.dense !== undefined && t.density >= RULE.dense_onsets !== r.dense) return false;
  if (r.bright !== undefined && t.mfcc1 < RULE.bright_mfcc1 !== r.bright) return false;
  if (r.loud !== undefined && t.mfcc0 >= RULE.loud_mfcc0 !== r.loud) return false;
  return true;
}

/** traits, the genres that have units -> the first rule that holds among those genres: { genre, why } (why names
 * the traits it read); an error where no rule's genre has units */
export function autoGenre(t: SongTraits, genres: string[]): { genre: string; why: string } {
  for (const r of RULE.rules as Rule[]) {
    if (!genres.includes(r.genre) || !holds(r, t)) continue;
    const read = `${t.meter}/4, ${t.clearBeat ? 'clear beat' : 'no clear beat'}, ${t.bpm.toFixed(0)} BPM, ${t.density.toFixed(2)} onsets a beat, mfcc1 ${t.mfcc1.toFixed(0)}, mfcc0 ${t.mfcc0.toFixed(0)}`;
    return { genre: r.genre, why: `${r.why} (${read})` };
  }
  throw new Error(`Auto found no genre: none of spec/genres.json's auto genres has units (these do: ${genres.join(', ')})`);
}
