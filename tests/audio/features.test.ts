// The 35 features: layout from spec, frame timing, Meyda equality for MFCC/chroma, chroma of a chord, determinism,
// bad input.
import { readFileSync } from 'node:fs';
import Meyda from 'meyda';
import { describe, expect, it } from 'vitest';
import { computeFeatures, FEATURE_DIM, FEATURE_LAYOUT, FPS, frameCount, meydaBanks } from '../../src/audio/features.ts';
import { chord, clickTrack, seededRandom } from './synth.ts';

const spec = JSON.parse(readFileSync(new URL('../../spec/features.json', import.meta.url), 'utf8'));

// features, frame, slot -> that slot's values
function row(f: { data: Float32Array }, frame: number, name: string): number[] {
  const { start, size } = FEATURE_LAYOUT[name];
  return Array.from(f.data.subarray(frame * FEATURE_DIM + start, frame * FEATURE_DIM + start + size));
}

describe('feature layout and shape', () => {
  it('follows spec/features.json: 60 fps, 35 values, slots tile the row', () => {
    expect(FPS).toBe(spec.fps);
    expect(FEATURE_DIM).toBe(spec.dim);
    const slots = Object.values(FEATURE_LAYOUT).sort((a, b) => a.start - b.start);
    let next = 0;
    for (const s of slots) {
      expect(s.start).toBe(next);
      next += s.size;
    }
    expect(next).toBe(FEATURE_DIM);
    expect(FEATURE_LAYOUT.mfcc.size).toBe(20);
    expect(FEATURE_LAYOUT.chroma.size).toBe(12);
  });

  it('one frame per 1/60 s whose centre is inside the song; all values finite', () => {
    expect(frameCount(44100, 44100)).toBe(60);
    expect(frameCount(44101, 44100)).toBe(61);
    expect(frameCount(1, 44100)).toBe(1);
    const rand = seededRandom(5);
    const samples = Float32Array.from({ length: 44100 * 3 + 100 }, () => 0.2 * (2 * rand() - 1));
    const f = computeFeatures(samples, 44100);
    expect(f.frames).toBe(181);
    expect(f.data.length).toBe(181 * 35);
    expect(f.data.every(Number.isFinite)).toBe(true);
    // one-hot channels hold only 0 and 1
    for (const name of ['onset_peak', 'beat']) {
      for (let i = 0; i < f.frames; i++) expect([0, 1]).toContain(row(f, i, name)[0]);
    }
  });

  it('frame i is centred at i/60 s: a single click at 1.0 s peaks the onset envelope at frame 60 +-1', () => {
    for (const t of [1.0, 1.0 + 0.4 / 60]) {
      const samples = new Float32Array(44100 * 2);
      const s = Math.round(t * 44100);
      for (let k = 0; k < 400; k++) samples[s + k] = Math.exp(-k / 80) * Math.sin(k * 0.7);
      const f = computeFeatures(samples, 44100);
      const env = Array.from({ length: f.frames }, (_, i) => row(f, i, 'onset_envelope')[0]);
      const peak = env.indexOf(Math.max(...env));
      expect(Math.abs(peak - t * 60)).toBeLessThanOrEqual(1);
    }
  });

  it('other sample rates give the same frame grid', () => {
    const a = clickTrack({ bpm: 120, seconds: 10, sampleRate: 22050 });
    const f = computeFeatures(a.samples, 22050);
    expect(f.frames).toBe(600);
    expect(Math.abs(f.grid.bpm - 120)).toBeLessThan(2);
  });
});

describe("MFCC and chroma are Meyda's", () => {
  it('equal Meyda.extract on the same frames (relative 1e-4)', () => {
    const rand = seededRandom(11);
    const sr = 44100;
    const samples = chord([220, 330, 523.25], 2);
    for (let i = 0; i < samples.length; i++) samples[i] += 0.1 * (2 * rand() - 1);
    const f = computeFeatures(samples, sr);
    meydaBanks(2048, sr); // sets Meyda up exactly as computeFeatures does
    for (const frame of [0, 7, 60, 119]) {
      const centre = Math.round((frame * sr) / 60);
      const buf = new Float32Array(2048);
      for (let k = 0; k < 2048; k++) {
        const j = centre - 1024 + k;
        buf[k] = j >= 0 && j < samples.length ? samples[j] : 0;
      }
      const ref = Meyda.extract(['mfcc', 'chroma'], buf) as unknown as { mfcc: number[]; chroma: number[] };
      const ours = { mfcc: row(f, frame, 'mfcc'), chroma: row(f, frame, 'chroma') };
      const scale = Math.max(...ref.mfcc.map(Math.abs));
      ref.mfcc.forEach((v, k) => expect(Math.abs(ours.mfcc[k] - v)).toBeLessThanOrEqual(1e-4 * scale));
      ref.chroma.forEach((v, k) => expect(Math.abs(ours.chroma[k] - v)).toBeLessThanOrEqual(1e-4));
    }
  });

  it('chroma of an A major triad (A4, C#5, E5) peaks at A, C# and E', () => {
    const f = computeFeatures(chord([440, 554.37, 659.26], 2), 44100);
    const mean = new Array(12).fill(0);
    for (let i = 10; i < f.frames - 10; i++) row(f, i, 'chroma').forEach((v, k) => (mean[k] += v));
    const names = ['C', 'C#', 'D', 'D#', 'E', 'F', 'F#', 'G', 'G#', 'A', 'A#', 'B'];
    const top = mean
      .map((v, k) => [v, k])
      .sort((a, b) => b[0] - a[0])
      .slice(0, 3)
      .map(([, k]) => names[k]);
    expect(top.sort()).toEqual(['A', 'C#', 'E']);
  });

  it('MFCC 0 tracks loudness and silence gives zero MFCC and chroma', () => {
    const loud = computeFeatures(chord([300], 1), 44100);
    const quiet = computeFeatures(
      chord([300], 1).map((v) => v * 0.01),
      44100,
    );
    expect(row(loud, 30, 'mfcc')[0]).toBeGreaterThan(row(quiet, 30, 'mfcc')[0] + 10);
    const silent = computeFeatures(new Float32Array(44100), 44100);
    expect(row(silent, 30, 'mfcc').every((v) => v === 0)).toBe(true);
    expect(row(silent, 30, 'chroma').every((v) => v === 0)).toBe(true);
  });
});

describe('determinism and bad input', () => {
  it('the same samples give bit-identical features', () => {
    const a = clickTrack({ bpm: 97, seconds: 8, noise: 0.05, seed: 2 });
    const f1 = computeFeatures(a.samples, 44100);
    const f2 = computeFeatures(a.samples.slice(), 44100);
    expect(Buffer.from(f1.data.buffer).equals(Buffer.from(f2.data.buffer))).toBe(true);
  });

  it('reports progress from 0 to 1', () => {
    const seen: number[] = [];
    computeFeatures(new Float32Array(44100 * 20), 44100, (d) => seen.push(d));
    expect(seen[0]).toBe(0);
    expect(seen[seen.length - 1]).toBe(1);
    expect(seen.every((v, i) => i === 0 || v >= seen[i - 1])).toBe(true);
  });

  it('throws clear errors for empty, non-finite or mis-rated input', () => {
    expect(() => computeFeatures(new Float32Array(0), 44100)).toThrow(/no samples/);
    const nan = new Float32Array(1000);
    nan[500] = NaN;
    expect(() => computeFeatures(nan, 44100)).toThrow(/sample 500 is not finite/);
    expect(() => computeFeatures(new Float32Array(10), 0)).toThrow(/sample rate/);
  });
});
