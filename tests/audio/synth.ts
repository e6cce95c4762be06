/**
 * Synthetic test audio (never committed audio files): click tracks, chords, seeded noise.
 *
 *   const { samples, clickTimes } = clickTrack({ bpm: 120, seconds: 20, noise: 0.02 });
 */

/** seed -> uniform [0, 1) generator (mulberry32), so fixtures are the same on every run */
export function seededRandom(seed: number): () => number {
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

export interface ClickTrack {
  samples: Float32Array;
  sampleRate: number;
  clickTimes: number[]; // seconds
}

/** bpm, length, white-noise level, start offset -> clicks (20 ms decaying 1.5 kHz + noise bursts) on the beat */
export function clickTrack(o: { bpm: number; seconds: number; noise?: number; offset?: number; sampleRate?: number; seed?: number }): ClickTrack {
  const sr = o.sampleRate ?? 44100;
  const n = Math.round(o.seconds * sr);
  const rand = seededRandom(o.seed ?? 1);
  const samples = new Float32Array(n);
  const noise = o.noise ?? 0;
  for (let i = 0; i < n; i++) samples[i] = noise * (2 * rand() - 1);
  const clickTimes: number[] = [];
  const clickLen = Math.round(0.02 * sr);
  for (let t = o.offset ?? 0.5; t < o.seconds - 0.05; t += 60 / o.bpm) {
    clickTimes.push(t);
    const s = Math.round(t * sr);
    for (let k = 0; k < clickLen && s + k < n; k++) {
      const env = Math.exp(-k / (0.004 * sr));
      samples[s + k] += 0.6 * env * (Math.sin((2 * Math.PI * 1500 * k) / sr) + 0.5 * (2 * rand() - 1));
    }
  }
  return { samples, sampleRate: sr, clickTimes };
}

/** frequencies (Hz), seconds -> sum of equal sines, peak 0.8 */
export function chord(freqs: number[], seconds: number, sampleRate = 44100): Float32Array {
  const n = Math.round(seconds * sampleRate);
  const out = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    let acc = 0;
    for (const f of freqs) acc += Math.sin((2 * Math.PI * f * i) / sampleRate);
    out[i] = (0.8 * acc) / freqs.length;
  }
  return out;
}

/** reference and estimated event times (s), tolerance (s) -> F-measure with one-to-one greedy matching */
export function fMeasure(reference: number[], estimated: number[], tolerance: number): number {
  if (reference.length === 0 && estimated.length === 0) return 1;
  if (reference.length === 0 || estimated.length === 0) return 0;
  const used = new Array<boolean>(estimated.length).fill(false);
  let hits = 0;
  for (const r of reference) {
    let best = -1;
    let bestDist = Infinity;
    for (let j = 0; j < estimated.length; j++) {
      const d = Math.abs(estimated[j] - r);
      if (!used[j] && d <= tolerance && d < bestDist) {
        best = j;
        bestDist = d;
      }
    }
    if (best >= 0) {
      used[best] = true;
      hits++;
    }
  }
  const precision = hits / estimated.length;
  const recall = hits / reference.length;
  return precision + recall === 0 ? 0 : (2 * precision * recall) / (precision + recall);
}
