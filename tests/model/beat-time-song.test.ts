// The shipped models in beat time on synthetic songs (features computed as the app does, the real graphs):
// a song that speeds up from 90 to 120 BPM is danced faster at its end, each unit joins the dance on a beat of the
// song, and a song without a clear beat still gets a dance, on the steady default grid, and says so.

import { readFileSync } from 'node:fs';
import { readFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import * as ort from 'onnxruntime-web';
import { describe, expect, it } from 'vitest';
import { computeFeatures } from '../../src/audio/features.ts';
import { type GridInfo, generateClip, songGrid } from '../../src/model/generate.ts';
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

// speed signal, frames [a, b), max lag -> autocorrelation at lags 0..max over its value at 0
function autocorrelation(x: Float64Array, a: number, b: number, max: number): Float64Array {
  const ac = new Float64Array(max + 1);
  for (let lag = 0; lag <= max; lag++) {
    let s = 0;
    for (let t = a; t + lag < b; t++) s += x[t] * x[t + lag];
    ac[lag] = s / (b - a - lag);
  }
  return ac.map((v) => v / ac[0]);
}

// early and late autocorrelations, lags [lo, hi] -> the time stretch s (0.7..1.8) that makes early(lag) most like
// late(lag / s): how many times faster the late motion repeats, whichever of its peaks (beat, bar, two bars) is highest
function stretch(early: Float64Array, late: Float64Array, lo: number, hi: number): number {
  let best = 1,
    bestR = -Infinity;
  for (let s = 0.7; s <= 1.8; s += 0.01) {
    let xy = 0,
      xx = 0,
      yy = 0;
    for (let lag = lo; lag <= hi; lag++) {
      const q = lag / s,
        i = Math.floor(q),
        y = late[i] + (q - i) * (late[i + 1] - late[i]);
      xy += early[lag] * y;
      xx += early[lag] ** 2;
      yy += y * y;
    }
    const r = xy / Math.sqrt(xx * yy);
    if (r > bestR) [best, bestR] = [s, r];
  }
  return best;
}

describe.skipIf(!manifest.beatTime)('beat time on the shipped models', () => {
  it('a song speeding up from 90 to 120 BPM: the grid follows its beats, and the end is danced faster', async () => {
    const seconds = 60;
    const beats = beatTimes({ from: 0.5, startBpm: 90, endBpm: 120, seconds });
    const song = drumSong({ beats, meter: 3, seconds });
    const f = computeFeatures(song.samples, song.sampleRate);
    const sg = songGrid(f, 60);
    let info: GridInfo | null = null;
    const clip = await generateClip(store, { features: f, frames: seconds * 60, genre: 'waltz', variant: manifest.appVariant, onGrid: (g) => (info = g) });
    expect(info).not.toBeNull();
    expect(info!.steady).toBe(true);
    // the grid follows the ramp: its beats within 70 ms of the song's own
    const near = beats.filter((t) => t > 3 && t < seconds - 3).map((t) => Math.min(...Array.from(sg.grid.beats, (b) => Math.abs(b / 60 - t))));
    expect(near.filter((d) => d < 0.07).length / near.length).toBeGreaterThan(0.9);
    // the dance's bar (3 beats: 1.9 s at 95 BPM, 1.6 s at 115) shrinks with the tempo: the tempo rises by 4/3 over
    // the song, so the last 20 s are danced at about 1.2x the first 20 s' rate: the stretch that maps the early
    // motion's autocorrelation onto the late one's, pooled over three takes (one take's 20 s hold few bars, and which
    // of them repeats is the take's draw; a single take read 0.99-1.39)
    const early = new Float64Array(241),
      late = new Float64Array(241);
    for (let take = 0; take < 3; take++) {
      const c = take === 0 ? clip : await generateClip(store, { features: f, frames: seconds * 60, genre: 'waltz', variant: manifest.appVariant, take });
      const x = speed(c.data, c.frames);
      autocorrelation(x, 120, 1320, 240).forEach((v, i) => (early[i] += v));
      autocorrelation(x, 2400, 3600, 240).forEach((v, i) => (late[i] += v));
    }
    const ratio = stretch(early, late, 30, 200);
    expect(ratio).toBeGreaterThan(1.08);
    expect(ratio).toBeLessThan(1.45);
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
    let info: GridInfo | null = null;
    const clip = await generateClip(store, { features: f, frames: seconds * 60, genre: 'all', variant: manifest.appVariant, onGrid: (g) => (info = g) });
    expect(info!.steady).toBe(false);
    expect(info!.bpm).toBe(120);
    expect(clip.frames).toBe(seconds * 60);
    const x = speed(clip.data, clip.frames);
    let moving = 0;
    for (let t = 120; t < clip.frames; t++) moving = Math.max(moving, Math.abs(x[t]));
    expect(moving).toBeGreaterThan(1e-3); // it dances, it does not stand still
  });
});
