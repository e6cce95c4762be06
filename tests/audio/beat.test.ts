// Beats (the grid's, grid.ts) and onset peaks of the full feature pipeline on synthetic click tracks with noise.
import { describe, expect, it } from 'vitest';
import { computeFeatures, FEATURE_DIM, FEATURE_LAYOUT, FPS } from '../../src/audio/features.ts';
import { trackGrid } from '../../src/audio/grid.ts';
import { clickTrack, fMeasure } from './synth.ts';

// features -> times (s) of frames whose column `name` is 1
function eventTimes(f: { frames: number; data: Float32Array }, name: string): number[] {
  const col = FEATURE_LAYOUT[name].start;
  const out: number[] = [];
  for (let i = 0; i < f.frames; i++) if (f.data[i * FEATURE_DIM + col] === 1) out.push(i / FPS);
  return out;
}

const TOLERANCE = 2 / FPS; // +-2 frames

describe('beat channel on click tracks', () => {
  const tempi = [60, 72, 90, 110, 128, 150, 165, 180];
  for (const [k, bpm] of tempi.entries()) {
    it(`${bpm} BPM with noise: F >= 0.95 at +-2 frames, tempo within 2%`, () => {
      const track = clickTrack({ bpm, seconds: 30, noise: 0.05, offset: 0.31 + 0.037 * k, seed: k + 1 });
      const f = computeFeatures(track.samples, track.sampleRate);
      const beats = eventTimes(f, 'beat');
      const score = fMeasure(track.clickTimes, beats, TOLERANCE);
      expect(score, `beats ${beats.length} vs clicks ${track.clickTimes.length}, tempo ${f.grid.bpm}`).toBeGreaterThanOrEqual(0.95);
      expect(Math.abs(f.grid.bpm / bpm - 1)).toBeLessThan(0.02);
    });
  }

  it('onset peaks land on the clicks (F >= 0.95 at +-2 frames) and not between them', () => {
    const track = clickTrack({ bpm: 100, seconds: 20, noise: 0.05, offset: 0.43, seed: 9 });
    const f = computeFeatures(track.samples, track.sampleRate);
    const peaks = eventTimes(f, 'onset_peak');
    expect(fMeasure(track.clickTimes, peaks, TOLERANCE)).toBeGreaterThanOrEqual(0.95);
    // the envelope at a click frame is far above the envelope half-way between clicks
    const env = (t: number) => f.data[Math.round(t * FPS) * FEATURE_DIM + FEATURE_LAYOUT.onset_envelope.start];
    const on = track.clickTimes.slice(1, -1).map((t) => Math.max(env(t - 1 / FPS), env(t), env(t + 1 / FPS)));
    const off = track.clickTimes.slice(1, -1).map((t) => env(t + 0.3));
    expect(Math.min(...on)).toBeGreaterThan(3 * Math.max(...off));
  });

  it('a flat envelope and silence have no clear beat: the beat column is the steady 120 BPM default grid', () => {
    const flat = trackGrid(new Float64Array(600), FPS, 10);
    expect(flat.clearBeat).toBe(false);
    expect(Array.from(flat.beats.slice(0, 3))).toEqual([0, 0.5, 1]);
    const quiet = new Float32Array(44100 * 5);
    const f = computeFeatures(quiet, 44100);
    expect(f.grid.clearBeat).toBe(false);
    expect(eventTimes(f, 'beat')).toEqual([0, 0.5, 1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5]);
    expect(eventTimes(f, 'onset_peak')).toEqual([]);
  });

  it('a tempo change half-way is followed (beats F >= 0.9 over both halves)', () => {
    const a = clickTrack({ bpm: 100, seconds: 20, noise: 0.03, offset: 0.5, seed: 3 });
    const b = clickTrack({ bpm: 120, seconds: 20, noise: 0.03, offset: 0.3, seed: 4 });
    const samples = new Float32Array(a.samples.length + b.samples.length);
    samples.set(a.samples);
    samples.set(b.samples, a.samples.length);
    const clicks = [...a.clickTimes, ...b.clickTimes.map((t) => t + 20)];
    const f = computeFeatures(samples, 44100);
    // the grid follows the local tempo, so both halves are tracked at their own spacing
    const beats = eventTimes(f, 'beat');
    expect(
      fMeasure(
        clicks.filter((t) => t < 20),
        beats.filter((t) => t < 20),
        0.07,
      ),
    ).toBeGreaterThanOrEqual(0.9);
    expect(
      fMeasure(
        clicks.filter((t) => t >= 20),
        beats.filter((t) => t >= 20),
        0.07,
      ),
    ).toBeGreaterThanOrEqual(0.9);
  });
});
