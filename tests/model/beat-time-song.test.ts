// The shipped models in beat time on synthetic songs (features computed as the app does, the real graphs):
// a song that speeds up from 90 to 120 BPM is danced in its bars to the end, each unit joins the dance on a beat of the
// song, and a song without a clear beat still gets a dance, on the steady default grid, and says so.

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { computeFeatures } from '../../src/audio/features.ts';
import type { BeatGrid } from '../../src/audio/grid.ts';
import { generateClip, songGrid } from '../../src/model/generate.ts';
import { parseManifest } from '../../src/model/manifest.ts';
import { type LoadFile, openModels } from '../../src/model/sessions.ts';
import { forwardKinematics } from '../../src/motion/fk.ts';
import { beatTimes, chord, drumSong } from '../audio/synth.ts';

const MODELS = process.env.NONSTOP_MODELS_DIR ?? resolve(__dirname, '../../models');
const manifest = parseManifest(JSON.parse(readFileSync(join(MODELS, 'manifest.json'), 'utf8')));
const fromDisk: LoadFile = async (f) => new Uint8Array(await readFile(join(MODELS, f)));
const store = openModels(ort as any, manifest, fromDisk);

// clip -> mean joint speed per frame (FK world joints), its 1-s moving average removed
function speed(data: Float32Array, frames: number): Float64Array {
  const pos = new Float64Array(frames * 72);
  for (let f = 0; f < frames; f++)
    forwardKinematics(data.subarray(f * 219, f * 219 + 216), data.subarray(f * 219 + 216, f * 219 + 219), pos.subarray(f * 72, f * 72 + 72));
  const v = new Float64Array(frames);
  for (let f = 1; f < frames; f++) {
    let s = 0;
    for (let j = 0; j < 24; j++) {
      const a = (f * 24 + j) * 3,
        b = ((f - 1) * 24 + j) * 3;
      s += Math.hypot(pos[a] - pos[b], pos[a + 1] - pos[b + 1], pos[a + 2] - pos[b + 2]);
    }
    v[f] = s / 24;
  }
  const out = new Float64Array(frames);
  for (let f = 0; f < frames; f++) {
    let s = 0,
      n = 0;
    for (let k = Math.max(0, f - 30); k < Math.min(frames, f + 30); k++, n++) s += v[k];
    out[f] = v[f] - s / n;
  }
  return out;
}

// speed signal, frames [a, b), beat frames (ascending), beats a bar, first downbeat's index -> the share of the
// signal's variance there that its mean at each of 24 places in the bar explains (1: every bar alike; about 0 when
// the motion keeps another time)
function barLocked(x: Float64Array, a: number, b: number, beats: ArrayLike<number>, meter: number, downbeat: number): number {
  const sum = new Float64Array(24),
    n = new Float64Array(24),
    bin = new Int32Array(b - a).fill(-1);
  let j = 0;
  for (let f = a; f < b; f++) {
    while (j < beats.length - 2 && beats[j + 1] <= f) j++;
    if (f < beats[0] || f >= beats[beats.length - 1]) continue;
    const beat = j + (f - beats[j]) / (beats[j + 1] - beats[j]);
    const phase = ((((beat - downbeat) % meter) + meter) % meter) / meter;
    bin[f - a] = Math.min(23, Math.floor(phase * 24));
    sum[bin[f - a]] += x[f];
    n[bin[f - a]]++;
  }
  let m = 0,
    c = 0;
  for (let f = a; f < b; f++) if (bin[f - a] >= 0) [m, c] = [m + x[f], c + 1];
  m /= c;
  let total = 0,
    explained = 0;
  for (let f = a; f < b; f++) {
    if (bin[f - a] < 0) continue;
    total += (x[f] - m) ** 2;
    explained += (sum[bin[f - a]] / n[bin[f - a]] - m) ** 2;
  }
  return explained / total;
}

describe.skipIf(!manifest.beatTime)('beat time on the shipped models', () => {
  it('a song speeding up from 90 to 120 BPM: the grid follows its beats, and the dance keeps its bars to the end', async () => {
    const seconds = 60;
    const beats = beatTimes({ from: 0.5, startBpm: 90, endBpm: 120, seconds });
    const song = drumSong({ beats, meter: 3, seconds });
    const f = computeFeatures(song.samples, song.sampleRate);
    const sg = songGrid(f, 60);
    let info: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null = null;
    const clip = await generateClip(store, { features: f, frames: seconds * 60, genre: 'waltz', variant: manifest.appVariant, onGrid: (g) => (info = g) });
    expect(info).not.toBeNull();
    expect(info!.clearBeat).toBe(true);
    // the grid follows the ramp: its beats within 70 ms of the song's own
    const near = beats.filter((t) => t > 3 && t < seconds - 3).map((t) => Math.min(...Array.from(sg.grid.beats, (b) => Math.abs(b / 60 - t))));
    expect(near.filter((d) => d < 0.07).length / near.length).toBeGreaterThan(0.9);
    const x = speed(clip.data, clip.frames);
    const g = sg.grid;
    // the first 30 beats' tempo carried on from the first downbeat
    const steady = Float64Array.from({ length: 200 }, (_, i) => g.beats[g.downbeat] + i * ((g.beats[g.downbeat + 30] - g.beats[g.downbeat]) / 30));
    // the last 20 s (about 110-120 BPM) keep the song's bars: their speed is far more alike at one place in the song's
    // bar than at one place in a bar of the first 30 beats' tempo carried on (a dance that kept its first tempo would
    // lock to that one instead; takes 0-5 read 0.17-0.32 against 0.02-0.10)
    const locked = barLocked(x, 2400, 3600, g.beats, 3, g.downbeat),
      kept = barLocked(x, 2400, 3600, steady, 3, 0);
    expect(locked).toBeGreaterThan(0.12);
    expect(locked).toBeGreaterThan(2 * kept);
  });

  it('takes: the same take is the same dance, another take another one on the same grid', async () => {
    const seconds = 20;
    const song = drumSong({ beats: beatTimes({ from: 0.5, startBpm: 96, seconds }), meter: 3, seconds });
    const f = computeFeatures(song.samples, song.sampleRate);
    const req = { features: f, frames: seconds * 60, genre: 'waltz', variant: manifest.appVariant };
    const a = (await generateClip(store, { ...req, take: 7 })).data,
      b = (await generateClip(store, { ...req, take: 7 })).data,
      c = (await generateClip(store, { ...req, take: 8 })).data;
    expect(Array.from(b)).toEqual(Array.from(a));
    let d = 0;
    for (let i = 120 * 219; i < a.length; i++) d = Math.max(d, Math.abs(c[i] - a[i]));
    expect(d).toBeGreaterThan(1e-2);
  });

  it('a held chord (no clear beat): a whole dance on the steady default grid, and the grid says so', async () => {
    const seconds = 12;
    const f = computeFeatures(chord([220, 277.2, 329.6], seconds), 44100);
    let info: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null = null;
    const clip = await generateClip(store, { features: f, frames: seconds * 60, genre: 'all', variant: manifest.appVariant, onGrid: (g) => (info = g) });
    expect(info!.clearBeat).toBe(false);
    expect(info!.bpm).toBe(120);
    expect(clip.frames).toBe(seconds * 60);
    const x = speed(clip.data, clip.frames);
    let moving = 0;
    for (let t = 120; t < clip.frames; t++) moving = Math.max(moving, Math.abs(x[t]));
    expect(moving).toBeGreaterThan(1e-3); // it dances, it does not stand still
  });
});
