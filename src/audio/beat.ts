/**
 * Beat tracking on an onset envelope, after Ellis (2007) "Beat tracking by dynamic programming", the method behind
 * librosa.beat.beat_track (written here from the paper's description).
 *
 *   const { bpm, period, beats } = trackBeats(onsetEnvelope, 60);   // beats: frame indices, ascending
 *
 * 1. Tempo: mean over 12 s Hann windows of the envelope's autocorrelation (each window normalised at lag 0), scored
 *    log1p(1e6 * ac) plus a log-normal prior on BPM (centre 120, one octave std); best lag refined by a parabola.
 * 2. Local score: the envelope over its standard deviation, smoothed by a Gaussian of width period / 32.
 * 3. DP: best score of a beat at frame i = local score + max over the previous beat j in [i - 2p, i - p/2] of
 *    (its score - tightness * log((i - j) / p)^2). Backtrack from the last strong local maximum.
 * 4. Trim weak beats at both ends (before the music starts and after it ends).
 * 5. Metrical level: when the points half-way between the beats are about as strong as the beats themselves (a
 *    click track at 180 BPM tracked at 90), the tempo is doubled and steps 2-4 rerun.
 */

export interface BeatOptions {
  startBpm: number; // centre of the tempo prior
  stdOctaves: number; // its width in octaves
  maxBpm: number;
  minBpm: number;
  windowSeconds: number; // autocorrelation window
  tightness: number; // how strongly beat spacing sticks to the period
  offbeatRatio: number; // double the tempo when the half-way points are this strong relative to the beats
  maxDoubledBpm: number; // ... and the doubled tempo is at most this
}

export const defaultBeatOptions: BeatOptions = {
  startBpm: 120,
  stdOctaves: 1,
  maxBpm: 320,
  minBpm: 30,
  windowSeconds: 12,
  tightness: 100,
  offbeatRatio: 0.8,
  maxDoubledBpm: 200,
};

export interface Beats {
  bpm: number;
  period: number; // frames per beat
  beats: number[]; // frame indices
}

/** onset envelope at `fps` -> tempo and beat frames (no beats for a flat envelope). */
export function trackBeats(env: Float64Array, fps: number, options: Partial<BeatOptions> = {}): Beats {
  const opt = { ...defaultBeatOptions, ...options };
  let period = estimatePeriod(env, fps, opt);
  let beats = beatsAtPeriod(env, period, opt.tightness);
  if ((120 * fps) / period <= opt.maxDoubledBpm && offbeatStrength(env, beats) >= opt.offbeatRatio) {
    period /= 2;
    beats = beatsAtPeriod(env, period, opt.tightness);
  }
  return { bpm: (60 * fps) / period, period, beats };
}

// envelope, period, tightness -> beat frames (steps 2-4)
function beatsAtPeriod(env: Float64Array, period: number, tightness: number): number[] {
  const local = localScore(env, period);
  if (!local) return [];
  const { cumulative, backlink } = dynamicProgram(local, period, tightness);
  return trimWeakBeats(backtrack(cumulative, backlink), local);
}

// envelope, beats -> mean envelope half-way between consecutive beats / mean envelope at the beats (each the max
// within +-1 frame); near 1 when the "beat" skips every other equally strong pulse (a metrical level too slow)
export function offbeatStrength(env: Float64Array, beats: number[]): number {
  if (beats.length < 4) return 0;
  const near = (i: number) => Math.max(env[i - 1] ?? 0, env[i] ?? 0, env[i + 1] ?? 0);
  let on = 0;
  let off = 0;
  for (let k = 0; k + 1 < beats.length; k++) {
    on += near(beats[k]);
    off += near(Math.round((beats[k] + beats[k + 1]) / 2));
  }
  return on > 0 ? off / on : 0;
}

/** envelope -> best beat period in frames (fractional) */
export function estimatePeriod(env: Float64Array, fps: number, opt: BeatOptions = defaultBeatOptions): number {
  const minLag = Math.max(1, Math.ceil((60 * fps) / opt.maxBpm));
  const maxLag = Math.floor((60 * fps) / opt.minBpm);
  const ac = meanWindowedAutocorrelation(env, Math.round(opt.windowSeconds * fps), maxLag + 1);
  const score = new Float64Array(maxLag + 2).fill(-Infinity);
  for (let lag = minLag; lag <= maxLag + 1; lag++) {
    const bpm = (60 * fps) / lag;
    const octaves = Math.log2(bpm / opt.startBpm) / opt.stdOctaves;
    score[lag] = Math.log1p(1e6 * Math.max(0, ac[lag])) - 0.5 * octaves * octaves;
  }
  let best = minLag;
  for (let lag = minLag; lag <= maxLag; lag++) if (score[lag] > score[best]) best = lag;
  return best + parabolicOffset(score, best, minLag, maxLag);
}

// (score, best lag) -> sub-frame offset in [-0.5, 0.5] of the parabola through best-1, best, best+1
function parabolicOffset(score: Float64Array, best: number, minLag: number, maxLag: number): number {
  if (best <= minLag || best >= maxLag) return 0;
  const [a, b, c] = [score[best - 1], score[best], score[best + 1]];
  const curve = a - 2 * b + c;
  if (!(curve < 0)) return 0;
  return Math.max(-0.5, Math.min(0.5, (0.5 * (a - c)) / curve));
}

// envelope, window length, lags -> mean over Hann windows (hop window/4) of the autocorrelation / its lag-0 value
function meanWindowedAutocorrelation(env: Float64Array, window: number, lags: number): Float64Array {
  const hann = Float64Array.from({ length: window }, (_, k) => 0.5 - 0.5 * Math.cos((2 * Math.PI * k) / window));
  const hop = Math.max(1, Math.floor(window / 4));
  const mean = new Float64Array(lags + 1);
  const frame = new Float64Array(window);
  let count = 0;
  for (let start = -Math.floor(window / 2); start < env.length - Math.floor(window / 2) || count === 0; start += hop) {
    for (let k = 0; k < window; k++) {
      const i = start + k;
      frame[k] = i >= 0 && i < env.length ? env[i] * hann[k] : 0;
    }
    let zero = 0;
    for (let k = 0; k < window; k++) zero += frame[k] * frame[k];
    count++;
    if (zero <= 0) continue;
    for (let lag = 0; lag <= lags && lag < window; lag++) {
      let acc = 0;
      for (let k = 0; k + lag < window; k++) acc += frame[k] * frame[k + lag];
      mean[lag] += acc / zero;
    }
  }
  for (let lag = 0; lag <= lags; lag++) mean[lag] /= count;
  return mean;
}

// envelope, period -> (envelope / std) convolved with a Gaussian of std period/32; null when the envelope is flat
function localScore(env: Float64Array, period: number): Float64Array | null {
  const n = env.length;
  let mean = 0;
  for (const v of env) mean += v;
  mean /= n;
  let variance = 0;
  for (const v of env) variance += (v - mean) * (v - mean);
  const std = Math.sqrt(variance / Math.max(1, n - 1));
  if (!(std > 0)) return null;
  const half = Math.round(period);
  const kernel = Float64Array.from({ length: 2 * half + 1 }, (_, k) => Math.exp(-0.5 * (((k - half) * 32) / period) ** 2));
  const out = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    let acc = 0;
    for (let k = -half; k <= half; k++) {
      const j = i - k;
      if (j >= 0 && j < n) acc += kernel[k + half] * env[j];
    }
    out[i] = acc / std;
  }
  return out;
}

// local score, period, tightness -> cumulative beat score and the best previous beat of each frame (-1: none)
function dynamicProgram(local: Float64Array, period: number, tightness: number) {
  const n = local.length;
  const cumulative = new Float64Array(n);
  const backlink = new Int32Array(n).fill(-1);
  let maxLocal = 0;
  for (const v of local) if (v > maxLocal) maxLocal = v;
  const startThreshold = 0.01 * maxLocal;
  const nearest = Math.max(1, Math.round(period / 2));
  const farthest = Math.round(2 * period);
  let started = false;
  for (let i = 0; i < n; i++) {
    let best = -Infinity;
    let link = -1;
    for (let j = i - nearest; j >= i - farthest && j >= 0; j--) {
      const r = Math.log((i - j) / period);
      const score = cumulative[j] - tightness * r * r;
      if (score > best) {
        best = score;
        link = j;
      }
    }
    cumulative[i] = local[i] + (link >= 0 ? best : 0);
    if (!started && local[i] < startThreshold) continue;
    started = true;
    backlink[i] = link;
  }
  return { cumulative, backlink };
}

// cumulative score, backlinks -> beat frames, from the last local maximum scoring >= half the median maximum
function backtrack(cumulative: Float64Array, backlink: Int32Array): number[] {
  const n = cumulative.length;
  const maxima: number[] = [];
  for (let i = 0; i < n; i++) {
    const left = i > 0 ? cumulative[i - 1] : -Infinity;
    const right = i + 1 < n ? cumulative[i + 1] : -Infinity;
    if (cumulative[i] > left && cumulative[i] >= right) maxima.push(i);
  }
  if (maxima.length === 0) return [];
  const sorted = maxima.map((i) => cumulative[i]).sort((a, b) => a - b);
  const median = sorted[Math.floor(sorted.length / 2)];
  let last = maxima[maxima.length - 1];
  for (let m = maxima.length - 1; m >= 0; m--) {
    if (cumulative[maxima[m]] >= 0.5 * median) {
      last = maxima[m];
      break;
    }
  }
  const beats: number[] = [];
  for (let i = last; i >= 0; i = backlink[i]) beats.push(i);
  return beats.reverse();
}

// beats, local score -> beats without the weak ones at either end (local score smoothed by a 5-tap Hann,
// threshold half its RMS)
function trimWeakBeats(beats: number[], local: Float64Array): number[] {
  if (beats.length === 0) return beats;
  const taps = [0.25, 0.75, 1, 0.75, 0.25];
  const smooth = (i: number) => {
    let acc = 0;
    for (let k = 0; k < 5; k++) {
      const j = i + k - 2;
      if (j >= 0 && j < local.length) acc += taps[k] * local[j];
    }
    return acc;
  };
  let sq = 0;
  for (const b of beats) sq += smooth(b) ** 2;
  const threshold = 0.5 * Math.sqrt(sq / beats.length);
  let lo = 0;
  let hi = beats.length;
  while (lo < hi && smooth(beats[lo]) <= threshold) lo++;
  while (hi > lo && smooth(beats[hi - 1]) <= threshold) hi--;
  return beats.slice(lo, hi);
}
