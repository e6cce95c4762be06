// The beat phase the predictors read (src/audio/phase.ts) against spec/vectors/phase.json, written by the Python twin
// (train/nonstop/phase.py; train/tests/test_phase_vector.py checks the same file).
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import featureSpec from '../../spec/features.json';
import { beatPhase, musicInput } from '../../src/audio/phase.ts';

interface Case {
  name: string;
  frames: number;
  beats: number[];
  phase: number[];
}
const VEC: { cycles: number[]; cases: Case[] } = JSON.parse(readFileSync(fileURLToPath(new URL('../../spec/vectors/phase.json', import.meta.url)), 'utf8'));
const DIM = 35,
  BEAT = featureSpec.layout.find((l) => l.name === 'beat')!.start;

// frames, beat frames -> feature rows (frames x 35) with only the beat column set
function features(frames: number, beats: number[]): Float32Array {
  const f = new Float32Array(frames * DIM);
  for (const b of beats) f[b * DIM + BEAT] = 1;
  return f;
}

describe('beat phase (spec/vectors/phase.json)', () => {
  it('reads the cycles of spec/features.json', () => {
    expect(VEC.cycles).toEqual(featureSpec.beat_phase.cycles);
    expect(featureSpec.music_dim).toBe(DIM + 2 * VEC.cycles.length);
  });
  for (const c of VEC.cases) {
    it(`reproduces case "${c.name}" to 1e-6`, () => {
      const got = beatPhase(features(c.frames, c.beats), c.frames, DIM, BEAT, VEC.cycles);
      expect(got.length).toBe(c.phase.length);
      let worst = 0;
      for (let i = 0; i < got.length; i++) worst = Math.max(worst, Math.abs(got[i] - c.phase[i]));
      expect(worst).toBeLessThan(1e-6);
    });
  }
  it('music input = each feature row followed by its phase', () => {
    const c = VEC.cases.find((x) => x.name === 'uneven')!,
      f = features(c.frames, c.beats);
    f[5 * DIM + 3] = 0.25;
    const m = musicInput(f, c.frames, DIM, BEAT, VEC.cycles),
      W = DIM + 2 * VEC.cycles.length;
    expect(m.length).toBe(c.frames * W);
    expect(m[5 * W + 3]).toBe(0.25);
    expect(m[7 * W + DIM + 1]).toBeCloseTo(c.phase[7 * 8 + 1], 6);
    expect(musicInput(f, c.frames, DIM, BEAT, [])).toBe(f); // a manifest without beat phase reads the features alone
  });
});
