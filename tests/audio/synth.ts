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

export interface Song {
  samples: Float32Array;
  sampleRate: number;
  beatTimes: number[]; // seconds
  meter: 3 | 4;
}

/** first beat (s), start and end BPM (linear in beat count), length -> beat times that speed up or slow down */
export function beatTimes(o: { from: number; startBpm: number; endBpm?: number; seconds: number }): number[] {
  const end = o.endBpm ?? o.startBpm;
  const times: number[] = [];
  for (let t = o.from; t < o.seconds - 0.05; ) {
    times.push(t);
    const bpm = o.startBpm + ((end - o.startBpm) * t) / o.seconds;
    t += 60 / bpm;
  }
  return times;
}

// out, start sample, length, sample -> adds sample(k) for k < length
function add(out: Float32Array, start: number, length: number, sample: (k: number) => number): void {
  for (let k = 0; k < length && start + k < out.length; k++) if (start + k >= 0) out[start + k] += sample(k);
}

/**
 * beat times, meter, length -> a synthetic band: kick, bass note and a new chord on every downbeat (beat 0 of each
 * bar), a snare on the other beats, a hi-hat on every beat; beat times follow the given list (tempo changes too)
 */
export function drumSong(o: { beats: number[]; meter: 3 | 4; seconds: number; seed?: number; sampleRate?: number }): Song {
  const sr = o.sampleRate ?? 44100;
  const out = new Float32Array(Math.round(o.seconds * sr));
  const rand = seededRandom(o.seed ?? 1);
  for (let i = 0; i < out.length; i++) out[i] = 0.005 * (2 * rand() - 1);
  const roots = [110, 146.83, 164.81, 123.47]; // A, D, E, B: one per bar, in turn
  o.beats.forEach((t, i) => {
    const s = Math.round(t * sr);
    const barStart = i % o.meter === 0;
    add(out, s, Math.round(0.02 * sr), (k) => 0.12 * Math.exp(-k / (0.003 * sr)) * (2 * rand() - 1)); // hat
    if (barStart) {
      const bar = Math.floor(i / o.meter);
      const end = o.beats[i + o.meter] ?? o.seconds;
      const len = Math.round((end - t) * sr);
      const root = roots[bar % roots.length];
      add(out, s, Math.round(0.15 * sr), (k) => 0.7 * Math.exp(-k / (0.04 * sr)) * Math.sin(2 * Math.PI * (50 + 70 * Math.exp(-k / (0.02 * sr))) * (k / sr))); // kick
      add(out, s, len, (k) => 0.25 * Math.exp(-k / (0.6 * sr)) * Math.sin((2 * Math.PI * (root / 2) * k) / sr)); // bass
      add(out, s, len, (k) => {
        const a = Math.min(1, k / (0.01 * sr)) * 0.08;
        return a * (Math.sin((2 * Math.PI * root * 2 * k) / sr) + Math.sin((2 * Math.PI * root * 2.52 * k) / sr) + Math.sin((2 * Math.PI * root * 3 * k) / sr));
      }); // chord (root, major third, fifth, an octave up)
    } else {
      add(out, s, Math.round(0.08 * sr), (k) => 0.25 * Math.exp(-k / (0.015 * sr)) * (2 * rand() - 1 + 0.5 * Math.sin((2 * Math.PI * 200 * k) / sr))); // snare
    }
  });
  return { samples: out, sampleRate: sr, beatTimes: o.beats, meter: o.meter };
}

/** length, seed -> pink noise (Voss-McCartney, 12 rows), peak about 0.5 */
export function pinkNoise(seconds: number, seed = 1, sampleRate = 44100): Float32Array {
  const rand = seededRandom(seed);
  const rows = new Float64Array(12).map(() => 2 * rand() - 1);
  const out = new Float32Array(Math.round(seconds * sampleRate));
  for (let i = 0; i < out.length; i++) {
    const r = Math.min(11, 31 - Math.clz32((i + 1) & -(i + 1))); // trailing zeros of i + 1
    rows[r] = 2 * rand() - 1;
    let acc = 0;
    for (const v of rows) acc += v;
    out[i] = (0.5 * acc) / 12;
  }
  return out;
}

/** length, seed -> speech-like noise: bursts of voiced buzz and hiss, 80-300 ms "syllables" at irregular gaps */
export function speechLike(seconds: number, seed = 1, sampleRate = 44100): Float32Array {
  const rand = seededRandom(seed);
  const out = new Float32Array(Math.round(seconds * sampleRate));
  for (let t = 0.1; t < seconds - 0.4; t += 0.1 + 0.35 * rand()) {
    const len = Math.round((0.08 + 0.22 * rand()) * sampleRate);
    const pitch = 100 + 120 * rand();
    const hiss = rand() < 0.3;
    const amp = 0.2 + 0.3 * rand();
    const s = Math.round(t * sampleRate);
    add(out, s, len, (k) => {
      const env = amp * Math.sin((Math.PI * k) / len);
      const buzz = hiss ? 2 * rand() - 1 : Math.sign(Math.sin((2 * Math.PI * pitch * k) / sampleRate)) * 0.6 + 0.2 * (2 * rand() - 1);
      return env * buzz;
    });
  }
  return out;
}

/**
 * bpm, length, seed -> a quiet steady waltz: a soft bass note on each downbeat and a softer chord on beats 2 and 3
 * (slow attacks, onsets within +-20 ms of the beat), under a steady hiss; its beats are `beatTimes`, meter 3
 */
export function quietWaltz(o: { bpm: number; seconds: number; seed?: number; sampleRate?: number }): Song {
  const sr = o.sampleRate ?? 44100;
  const rand = seededRandom(o.seed ?? 1);
  const out = new Float32Array(Math.round(o.seconds * sr));
  for (let i = 0; i < out.length; i++) out[i] = 0.01 * (2 * rand() - 1); // hiss
  const beats = beatTimes({ from: 0.6, startBpm: o.bpm, seconds: o.seconds });
  const roots = [110, 146.83, 164.81, 123.47];
  const attack = 0.06 * sr;
  const beatLength = Math.round((60 / o.bpm) * sr);
  beats.forEach((time, i) => {
    const s = Math.round((time + 0.02 * (2 * rand() - 1)) * sr);
    const root = roots[Math.floor(i / 3) % roots.length];
    const rise = (k: number) => Math.min(1, k / attack);
    if (i % 3 === 0) {
      add(out, s, 3 * beatLength, (k) => 0.06 * rise(k) * Math.exp(-k / (0.5 * sr)) * Math.sin((2 * Math.PI * (root / 2) * k) / sr)); // bass
      add(out, s, 3 * beatLength, (k) => {
        const a = 0.03 * Math.sin((Math.PI * k) / (3 * beatLength));
        return a * (Math.sin((2 * Math.PI * root * 2 * k) / sr) + Math.sin((2 * Math.PI * root * 2.52 * k) / sr));
      }); // a pad held through the bar
    } else {
      add(out, s, Math.round(0.8 * beatLength), (k) => {
        const a = 0.012 * rise(k) * Math.exp(-k / (0.2 * sr));
        return a * (Math.sin((2 * Math.PI * root * 2 * k) / sr) + Math.sin((2 * Math.PI * root * 2.52 * k) / sr) + Math.sin((2 * Math.PI * root * 3 * k) / sr));
      }); // soft chord
    }
  });
  return { samples: out, sampleRate: sr, beatTimes: beats, meter: 3 };
}

/** length, onsets per second, seed -> soft tone bursts (150-550 Hz, 30 ms attack) at random (Poisson) times over a faint hiss */
export function randomOnsets(seconds: number, rate: number, seed = 1, sampleRate = 44100): Float32Array {
  const rand = seededRandom(seed);
  const out = new Float32Array(Math.round(seconds * sampleRate));
  for (let i = 0; i < out.length; i++) out[i] = 0.003 * (2 * rand() - 1);
  for (let t = 0.2; t < seconds - 0.5; t += -Math.log(1 - rand()) / rate) {
    const f = 150 + 400 * rand();
    const amp = 0.05 + 0.1 * rand();
    const len = Math.round((0.2 + 0.3 * rand()) * sampleRate);
    const attack = 0.03 * sampleRate;
    add(out, Math.round(t * sampleRate), len, (k) => {
      const env = amp * Math.min(1, k / attack) * Math.exp(-k / (0.15 * sampleRate));
      return env * (Math.sin((2 * Math.PI * f * k) / sampleRate) + 0.5 * Math.sin((4 * Math.PI * f * k) / sampleRate));
    });
  }
  return out;
}
