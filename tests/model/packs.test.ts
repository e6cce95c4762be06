// The shipped unit packs (the AIST++ genres, manifest "packs") through generate() on synthetic songs: every unit of
// a dance is of its genre, each unit is danced once before any is danced again, a song far from every unit's tempo
// dances at the half or double level and says so, Auto follows spec/genres.json's rule, and a missing or corrupt pack
// fails naming its file while the other genres still dance.

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import genreSpec from '../../spec/genres.json';
import { computeFeatures, type Features } from '../../src/audio/features.ts';
import { type DancedUnit, type GenreChoice, generateClip } from '../../src/model/generate.ts';
import { autoGenre, danceGenres, type SongTraits } from '../../src/model/genres.ts';
import { ManifestError, parseManifest } from '../../src/model/manifest.ts';
import { packLevel } from '../../src/model/pack-rules.ts';
import { type LoadFile, openModels } from '../../src/model/sessions.ts';
import { beatTimes, chord, drumSong } from '../audio/synth.ts';

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
const raw = JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8'));
const manifest = parseManifest(raw);
const fromDisk: LoadFile = async (f) => new Uint8Array(await readFile(join(MODELS, f)));
const packs = Object.keys(manifest.packs?.genres ?? {});

// bpm, seconds, meter -> the synthetic band's features
function song(bpm: number, seconds: number, meter: 3 | 4 = 4): Features {
  const s = drumSong({ beats: beatTimes({ from: 0.5, startBpm: bpm, seconds }), meter, seconds });
  return computeFeatures(s.samples, s.sampleRate);
}

// store, features, genre, seconds -> the dance's genre choice and its units
async function dance(store: ReturnType<typeof openModels>, f: Features, genre: string, seconds: number) {
  let choice: GenreChoice | null = null,
    units: DancedUnit[] = [];
  const clip = await generateClip(store, {
    features: f,
    frames: seconds * 60,
    genre,
    variant: manifest.appVariant,
    onGenre: (g) => (choice = g),
    onUnits: (u) => (units = u),
  });
  return { clip, choice: choice as GenreChoice | null, units };
}

describe.skipIf(!manifest.packs)('the unit packs on the shipped models', () => {
  const store = openModels(ort as any, manifest, fromDisk);
  const f120 = song(120, 40);

  it('the genres are the ten AIST++ packs and the four Tang genres, each with units', () => {
    const g = danceGenres(manifest);
    expect(g).toHaveLength(14);
    for (const x of ['break', 'house', 'krump', 'ballet jazz', 'cha-cha', 'rumba', 'tango', 'waltz']) expect(g).toContain(x);
    expect(g).not.toContain('jazz'); // the frame-time models' genre of that name has no units
    for (const p of packs) expect(manifest.packs!.genres[p].table.length).toBeGreaterThan(50);
  });

  it("every unit of each pack genre's dance is of that genre, and none comes back before every fitting unit has danced", async () => {
    for (const g of packs) {
      const { clip, choice, units } = await dance(store, f120, g, 40);
      expect(clip.frames).toBe(2400);
      expect(choice).toMatchObject({ asked: g, genre: g, level: 1, outside: false });
      const tags = new Set(manifest.packs!.genres[g].table.map((r) => r.tag));
      expect(units.length).toBeGreaterThan(5);
      for (const u of units) {
        expect(u.genre).toBe(g);
        expect(tags.has(u.tag)).toBe(true);
      }
      // 40 s is fewer units than a pack holds: none twice
      expect(new Set(units.map((u) => u.tag)).size).toBe(units.length);
      // units join on the grid's bar lines, one after another
      for (let i = 1; i < units.length; i++) expect(units[i].frame).toBeGreaterThan(units[i - 1].frame);
    }
  }, 120_000);

  it("a genre picked on a song of another meter keeps its own units and count on the song's beats", async () => {
    // house (4/4) on a band in 3/4, which Auto would waltz: house it stays, on the song's own beats
    const waltzy = song(120, 30, 3);
    const { units, choice } = await dance(store, waltzy, 'house', 30);
    expect(choice).toMatchObject({ genre: 'house', level: 1 });
    expect(units.length).toBeGreaterThan(3);
    for (const u of units) expect(u.genre).toBe('house');
  }, 60_000);

  it("a Tang genre's dance draws only that genre's units", async () => {
    const { units, choice } = await dance(store, song(100, 30), 'rumba', 30);
    expect(choice?.level).toBeNull();
    expect(units.length).toBeGreaterThan(3);
    for (const u of units) expect(u.genre).toBe('rumba');
  }, 60_000);

  it("a song far from every unit's tempo dances at the half or double level inside the warp range, and says so", async () => {
    const unitsOf = (g: string) =>
      manifest.packs!.genres[g].table.map((r, i) => ({ tag: r.tag, genre: g, beats: r.beats, bar: r.bar, period: r.period, offset: i, frames: r.frames }));
    expect(packLevel(40, unitsOf('break'))).toMatchObject({ k: 2, outside: false });
    expect(packLevel(220, unitsOf('break'))).toMatchObject({ k: 0.5, outside: false });
    expect(packLevel(240, unitsOf('house'))).toMatchObject({ k: 0.5, outside: false });
    expect(packLevel(120, unitsOf('house'))).toMatchObject({ k: 1, outside: false });
    // house is danced at 110-135 BPM: 40 BPM doubled is still too slow for it, so its nearest units play, and the
    // choice says they play outside their range
    const far = packLevel(40, unitsOf('house'));
    expect(far).toMatchObject({ k: 2, outside: true });
    expect(far.fits.reduce((a, x) => a + x, 0)).toBeGreaterThan(10);
    const slow = await dance(store, song(55, 20), 'house', 20);
    expect(slow.choice).toMatchObject({ genre: 'house', level: 2, outside: false });
    // a 220-BPM grid given as is (the tracker itself would pick its own level of a synthetic band)
    const grid = { beats: Float64Array.from({ length: 80 }, (_, i) => 30 + (i * 3600) / 220), meter: 4, downbeat: 0 };
    let fast: GenreChoice | null = null;
    await generateClip(store, { features: f120, frames: 1200, genre: 'break', variant: manifest.appVariant, grid, onGenre: (g) => (fast = g) });
    expect(fast).toMatchObject({ genre: 'break', level: 0.5, outside: false });
    expect(slow.units.length).toBeGreaterThan(2);
  }, 60_000);

  it('Auto: 3/4 waltzes, no clear beat is lyrical, a fast busy song is house, a slow one hip-hop or krump', async () => {
    const genres = danceGenres(manifest);
    const t = (o: Partial<SongTraits>): SongTraits => ({ meter: 4, clearBeat: true, bpm: 110, density: 0.5, mfcc1: 80, mfcc0: 150, ...o });
    expect(autoGenre(t({ meter: 3, bpm: 130, density: 2 }), genres).genre).toBe('waltz');
    expect(autoGenre(t({ clearBeat: false }), genres).genre).toBe('ballet jazz');
    expect(autoGenre(t({ bpm: 126, density: 1.5 }), genres).genre).toBe('house');
    expect(autoGenre(t({ bpm: 126, density: 0.5 }), genres).genre).toBe('waack');
    expect(autoGenre(t({ bpm: 88, density: 1.5 }), genres).genre).toBe('krump');
    expect(autoGenre(t({ bpm: 88 }), genres).genre).toBe('middle hip-hop');
    expect(autoGenre(t({ density: 1.5, mfcc1: 60 }), genres).genre).toBe('break');
    expect(autoGenre(t({}), genres).genre).toBe('street jazz');
    expect(autoGenre(t({ mfcc0: 230 }), genres).why).toMatch(/^mid-tempo, open and loud \(4\/4, clear beat, 110 BPM/);
    expect(() => autoGenre(t({}), ['cha-cha'])).toThrow(/Auto found no genre/);
    // through generate(): the synthetic band in 3/4 waltzes, a held chord (no clear beat) gets ballet jazz
    expect((await dance(store, song(90, 16, 3), 'auto', 16)).choice).toMatchObject({ asked: 'auto', genre: 'waltz' });
    const lyrical = await dance(store, computeFeatures(chord([220, 277.2, 329.6], 12), 44100), 'auto', 12);
    expect(lyrical.choice).toMatchObject({ asked: 'auto', genre: 'ballet jazz' });
    for (const u of lyrical.units) expect(u.genre).toBe('ballet jazz');
  }, 60_000);

  it("the README's Auto table is spec/genres.json's rules, in order", () => {
    const readme = readFileSync(resolve(__dirname, '../../README.md'), 'utf8');
    const table = readme.split('<!-- auto-rules')[1].split('\n\n')[0];
    const rows = table
      .split('\n')
      .filter((l) => l.startsWith('| ') && !l.startsWith('| genre'))
      .map((l) => l.split('|').map((c) => c.trim()));
    expect(rows.map((r) => [r[1], r[3]])).toEqual(genreSpec.auto.rules.map((r) => [r.genre, r.why]));
  });

  it('an unknown genre lists the genres; a missing or corrupt pack names its file, and the other genres still dance', async () => {
    await expect(generateClip(store, { features: f120, frames: 600, genre: 'polka', variant: manifest.appVariant })).rejects.toThrow(
      /unknown genre "polka": choose one of auto, all, .*ballet jazz.*waltz/,
    );
    const house = manifest.packs!.genres.house.units;
    const broken = openModels(ort as any, manifest, async (f) => {
      if (f === house) throw new Error('ENOENT');
      if (f === manifest.packs!.genres.krump.units) return (await fromDisk(f)).slice(0, 1000);
      return fromDisk(f);
    });
    await expect(generateClip(broken, { features: f120, frames: 600, genre: 'house', variant: manifest.appVariant })).rejects.toThrow(
      `models/${house}: cannot be read`,
    );
    await expect(generateClip(broken, { features: f120, frames: 600, genre: 'krump', variant: manifest.appVariant })).rejects.toThrow(
      /models\/packs\/krump\.bin: the krump units must be \d+ bytes/,
    );
    expect((await dance(broken, f120, 'pop', 10)).units.length).toBeGreaterThan(1);
  }, 60_000);

  it('a pack genre without units does not parse: the manifest names the genre', () => {
    const bad = structuredClone(raw);
    bad.packs.genres.house.table = [];
    expect(() => parseManifest(bad, 'models/manifest.json')).toThrow(ManifestError);
    expect(() => parseManifest(bad, 'models/manifest.json')).toThrow(/packs\.genres\.house\.table.*the genre "house" has none/);
  });
});
