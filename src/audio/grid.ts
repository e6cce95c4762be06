/**
 * The song's grid: tempo, meter (3 or 4 beats per bar), beat times that follow tempo changes, and the first
 * downbeat, from the onset envelope and (for bars) the chroma of the 35 music features. One implementation for the
 * page and the CLI; the `beat` feature column is the frames of `beats` (features.ts).
 *
 *   const grid = trackGrid(env, 60, seconds, chroma);   // env: onset envelope per frame; chroma: frames x 12 or null
 *   // grid.beats[i] in s; bar position of beat i = ((i - grid.downbeat) % grid.meter + grid.meter) % grid.meter
 *
 * 1. Novelty: the envelope minus its 1-s moving average, negative parts dropped.
 * 2. Tempogram: autocorrelation of the novelty in 10-s windows (hop 1 s), each normalised at lag 0; the global
 *    curve is their mean.
 * 3. Beat and bar lag jointly: every beat lag L in the BPM range and meter m in {3, 4} is scored by the mean of the
 *    curve at L, 2L .. mL (every beat of a bar a pulse) plus its value at the bar lag mL and 2mL (the bar repeats),
 *    plus log-normal priors on beat rate and bar length. This is what resolves octave and 3:2 errors: a waltz read
 *    at 4/3 of its tempo has no peak at 4 of those beats.
 * 4. Local period: per window, the lag within +-35% of L that scores best on its own curve at l and 2l, smoothed
 *    along the song by a dynamic program that penalises jumps (a tempo ramp is followed, an octave jump is not).
 *    Clear beat or not: strength (beat clarity) is the mean over windows of the autocorrelation at the local period.
 *    A song has a clear beat when something starts (onset level at least spec "grid".min_onset_db) and either its
 *    clarity reaches clarity_threshold or its bars repeat over the whole song: the novelty's autocorrelation over
 *    the song at 1 .. repeat_bars bars (bar = 3 or 4 median local periods, each lag within +-repeat_tolerance)
 *    exceeds that half a bar off by repeat_threshold. A quiet waltz whose beat is soft in every 8-s window still
 *    repeats its bar for minutes; speech, noise and random onsets repeat nothing at a fixed lag. Otherwise the song
 *    gets a steady default grid.
 * 5. Beats: Ellis (2007) dynamic program with the local period at each frame; a beat level whose half-way points
 *    are as strong as its beats (the fast level skipped) is halved once, within the BPM range.
 * 6. Meter and downbeat: the meter is the m in {3, 4} whose lag-m correlation of the onset at each beat
 *    (standardised) is higher; the downbeat is the bar position with the highest mean chroma change into the beat
 *    (1 - cosine of the mean chroma of the beat before and the beat after, standardised; the onset without chroma).
 */
import featureSpec from '../../spec/features.json';

/** The song's beat grid as tracked: its tempo and meter, its beat times in seconds, its first downbeat, and whether
 * the song has a clear beat (<stem>.grid.json writes `clearBeat` as "clear_beat", see src/audio/cli.ts). */
export interface BeatGrid {
  bpm: number; // tempo of the beat level
  meter: number; // beats per bar: 3 or 4
  beats: Float64Array; // beat times in seconds, ascending; they follow tempo changes and rubato
  downbeat: number; // index into beats of the first downbeat
  clearBeat: boolean; // false when the song has no clear beat: then beats is the steady default grid
  strength: number; // beat clarity (step 4); a song under clarity_threshold has a clear beat when its bars repeat
}

/** A beat grid in frames: what the beat-time dance is planned on (src/model/beat-time.ts; the Python twin is
 * train/nonstop/beat/dance.py's grid). Its meter may be another than the tracker's once levelled (2, 6, 8). */
export interface FrameGrid {
  beats: Float64Array; // beat frames at 60 fps, ascending
  meter: number;
  downbeat: number; // index of the first downbeat
}

/** a tracked grid, fps -> the same grid in frames (beat times x fps) */
export function inFrames(g: BeatGrid, fps: number): FrameGrid {
  return { beats: Float64Array.from(g.beats, (s) => s * fps), meter: g.meter, downbeat: g.downbeat };
}

export interface GridOptions {
  minBpm: number;
  maxBpm: number;
  beatCentreBpm: number; // centre of the beat-rate prior
  beatStdOctaves: number;
  barCentreSeconds: number; // centre of the bar-length prior
  barStdOctaves: number;
  priorWeight: number; // weight of the two priors against the tempogram values
  songWindowSeconds: number; // tempogram window and hop for the song's tempo and meter
  songHopSeconds: number;
  windowSeconds: number; // tempogram window and hop for the local tempo
  hopSeconds: number;
  localRange: number; // local period within (1 +- localRange) of the global one
  jumpPenalty: number; // local-period DP: cost per octave of change between windows
  tightness: number; // beat DP: how strongly beat spacing sticks to the local period
  offbeatRatio: number; // halve the beat period when half-way points are this strong relative to the beats
}

const spec = featureSpec.grid;

export const defaultGridOptions: GridOptions = {
  minBpm: 50,
  maxBpm: 220,
  beatCentreBpm: 110,
  beatStdOctaves: 1,
  barCentreSeconds: 2.2,
  barStdOctaves: 1.2,
  priorWeight: 0.2,
  songWindowSeconds: 16,
  songHopSeconds: 8,
  windowSeconds: 8,
  hopSeconds: 1,
  localRange: 0.35,
  jumpPenalty: 8,
  tightness: 100,
  offbeatRatio: 0.9,
};

/** onset envelope at fps, song length (s), chroma (frames x 12, or null) -> the song's grid */
export function trackGrid(
  env: Float64Array,
  fps: number,
  seconds: number,
  chroma: ArrayLike<number> | null = null,
  options: Partial<GridOptions> = {},
): BeatGrid {
  const opt = { ...defaultGridOptions, ...options };
  const x = novelty(env, fps);
  const maxLag = (60 * fps) / opt.minBpm;
  const [songWindow, songHop, songLags] = [Math.round(opt.songWindowSeconds * fps), Math.round(opt.songHopSeconds * fps), Math.ceil(8 * maxLag) + 2];
  const song = tempogram(x, songWindow, songHop, songLags);
  const harmony = chroma ? tempogram(novelty(chromaChange(chroma, env.length, fps), fps), songWindow, songHop, songLags).mean : null;
  const pick = pickBeatAndBar(song.mean, harmony, fps, opt);
  if (!pick) return defaultGrid(seconds, 0);
  const localLags = Math.ceil(2 * (1 + opt.localRange) * pick.lag) + 2;
  const gram = tempogram(x, Math.round(opt.windowSeconds * fps), Math.round(opt.hopSeconds * fps), localLags);
  let period = localPeriods(gram, pick.lag, env.length, opt);
  const starts = onsetLevel(env) >= spec.min_onset_db;
  const strength = starts ? clarity(gram, period) : 0;
  const clear = strength >= spec.clarity_threshold || (starts && barRepetition(x, period) >= spec.repeat_threshold);
  if (!clear) return defaultGrid(seconds, strength);
  let beats = beatFrames(env, period, opt.tightness);
  const doubledBpm = (2 * 60 * fps) / pick.lag;
  if (doubledBpm <= opt.maxBpm && offbeatStrength(env, beats) >= opt.offbeatRatio) {
    period = period.map((p) => p / 2);
    beats = beatFrames(env, period, opt.tightness);
  }
  if (beats.length < 4) return defaultGrid(seconds, strength);
  const bpm = (60 * fps) / typicalInterval(beats);
  const bar = meterAndDownbeat(beats, env, chroma);
  return { bpm, meter: bar.meter, beats: Float64Array.from(beats, (b) => b / fps), downbeat: bar.downbeat, clearBeat: true, strength };
}

/** features (frames x dim, the layout of spec/features.json) -> the grid of that song */
export function gridFromFeatures(data: Float32Array, frames: number): BeatGrid {
  const dim = featureSpec.dim;
  const slot = (name: string) => featureSpec.layout.find((l) => l.name === name)!;
  const onset = slot('onset_envelope').start;
  const chroma = slot('chroma');
  const env = Float64Array.from({ length: frames }, (_, i) => data[i * dim + onset]);
  const c = new Float64Array(frames * chroma.size);
  for (let i = 0; i < frames; i++) for (let k = 0; k < chroma.size; k++) c[i * chroma.size + k] = data[i * dim + chroma.start + k];
  return trackGrid(env, featureSpec.fps, frames / featureSpec.fps, c);
}

/** song length (s), strength -> the steady default grid: spec "grid" BPM and meter, from 0 s to the end */
export function defaultGrid(seconds: number, strength: number): BeatGrid {
  const step = 60 / spec.default_bpm;
  const beats = Float64Array.from({ length: Math.max(1, Math.floor(seconds / step) + 1) }, (_, i) => i * step);
  return { bpm: spec.default_bpm, meter: spec.default_meter as 3 | 4, beats, downbeat: 0, clearBeat: false, strength };
}

// envelope, fps -> envelope minus its centred 1-s moving average, clipped at 0
function novelty(env: Float64Array, fps: number): Float64Array {
  const half = Math.round(fps / 2);
  const n = env.length;
  const prefix = new Float64Array(n + 1);
  for (let i = 0; i < n; i++) prefix[i + 1] = prefix[i] + env[i];
  const out = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    const lo = Math.max(0, i - half);
    const hi = Math.min(n, i + half + 1);
    out[i] = Math.max(0, env[i] - (prefix[hi] - prefix[lo]) / (hi - lo));
  }
  return out;
}

interface Tempogram {
  local: Float64Array[]; // per window: autocorrelation / its lag-0 value, lags 0 .. lags-1
  centres: number[]; // frame at each window's centre
  mean: Float64Array; // mean over windows
}

// chroma (frames x 12), frames, fps -> 1 - cosine between the summed chroma of the 0.1 s before and after each frame
function chromaChange(chroma: ArrayLike<number>, frames: number, fps: number): Float64Array {
  const bands = 12;
  const prefix = new Float64Array((frames + 1) * bands);
  for (let t = 0; t < frames; t++) for (let k = 0; k < bands; k++) prefix[(t + 1) * bands + k] = prefix[t * bands + k] + (chroma[t * bands + k] ?? 0);
  const half = Math.max(1, Math.round(0.1 * fps));
  const out = new Float64Array(frames);
  for (let t = half; t + half <= frames; t++) {
    let dot = 0;
    let na = 0;
    let nb = 0;
    for (let k = 0; k < bands; k++) {
      const a = prefix[t * bands + k] - prefix[(t - half) * bands + k];
      const b = prefix[(t + half) * bands + k] - prefix[t * bands + k];
      dot += a * b;
      na += a * a;
      nb += b * b;
    }
    out[t] = na > 0 && nb > 0 ? 1 - dot / Math.sqrt(na * nb) : 0;
  }
  return out;
}

// novelty, window and hop (frames), lags -> autocorrelation (unbiased, window mean removed, normalised at lag 0) of
// each window, and their mean
function tempogram(x: Float64Array, windowFrames: number, hopFrames: number, maxLags: number): Tempogram {
  const window = Math.max(2, Math.min(x.length, windowFrames));
  const lags = Math.max(2, Math.min(Math.floor(0.6 * window), maxLags));
  const mean = new Float64Array(lags);
  const local: Float64Array[] = [];
  const centres: number[] = [];
  const w = new Float64Array(window);
  for (let start = 0; start === 0 || start + window <= x.length; start += hopFrames) {
    let m = 0;
    for (let k = 0; k < window; k++) m += x[start + k] ?? 0;
    m /= window;
    for (let k = 0; k < window; k++) w[k] = (x[start + k] ?? 0) - m;
    const ac = new Float64Array(lags);
    let zero = 0;
    for (let k = 0; k < window; k++) zero += w[k] * w[k];
    if (zero > 0) {
      for (let lag = 1; lag < lags; lag++) {
        let acc = 0;
        for (let k = 0; k + lag < window; k++) acc += w[k] * w[k + lag];
        ac[lag] = (acc * window) / ((window - lag) * zero);
      }
      ac[0] = 1;
    }
    local.push(ac);
    centres.push(start + window / 2);
    for (let lag = 0; lag < lags; lag++) mean[lag] += ac[lag];
    if (window >= x.length) break;
  }
  for (let lag = 0; lag < lags; lag++) mean[lag] /= local.length;
  return { local, centres, mean };
}

// curve, fractional lag -> linear interpolation (0 outside)
function at(curve: Float64Array, lag: number): number {
  const i = Math.floor(lag);
  if (i < 0 || i + 1 >= curve.length) return 0;
  const f = lag - i;
  return curve[i] * (1 - f) + curve[i + 1] * f;
}

interface Pick {
  lag: number; // beat period in frames
  strength: number; // mean of the curve at the beat lags of one bar and at the bar lag
}

// song tempogram of the onsets and of the chroma change (or null), fps -> the best beat lag (joint with its bar)
function pickBeatAndBar(curve: Float64Array, harmony: Float64Array | null, fps: number, opt: GridOptions): Pick | null {
  const minLag = (60 * fps) / opt.maxBpm;
  const maxLag = (60 * fps) / opt.minBpm;
  const score = (lag: number, meter: number) => {
    const pulse = at(curve, lag);
    let bar = at(curve, meter * lag) + 0.5 * at(curve, 2 * meter * lag);
    // harmony repeating at the bar and two bars, and not already at one beat or half a bar (a bar read too long)
    if (harmony) bar += at(harmony, meter * lag) + 0.5 * at(harmony, 2 * meter * lag) - Math.max(at(harmony, lag), at(harmony, (meter * lag) / 2));
    const beatOct = Math.log2((60 * fps) / lag / opt.beatCentreBpm) / opt.beatStdOctaves;
    const barOct = Math.log2((meter * lag) / fps / opt.barCentreSeconds) / opt.barStdOctaves;
    return { fit: pulse + bar, prior: -opt.priorWeight * (beatOct * beatOct + barOct * barOct), pulse };
  };
  let best: Pick | null = null;
  let bestTotal = -Infinity;
  for (let lag = minLag; lag <= maxLag; lag += 0.25) {
    for (const meter of [3, 4]) {
      if (2 * meter * lag >= curve.length - 1) continue;
      const s = score(lag, meter);
      const total = s.fit + s.prior;
      if (total > bestTotal) {
        bestTotal = total;
        best = { lag, strength: s.pulse };
      }
    }
  }
  return best ? { ...best, lag: refineLag(curve, best.lag) } : null;
}

// curve, lag -> the lag of the curve's local maximum within +-6% (parabola through the top three)
function refineLag(curve: Float64Array, lag: number): number {
  const lo = Math.max(1, Math.floor(lag * 0.94));
  const hi = Math.min(curve.length - 2, Math.ceil(lag * 1.06));
  let best = Math.round(lag);
  for (let l = lo; l <= hi; l++) if (curve[l] > curve[best]) best = l;
  const [a, b, c] = [curve[best - 1], curve[best], curve[best + 1]];
  const bend = a - 2 * b + c;
  return bend < 0 ? best + Math.max(-0.5, Math.min(0.5, (0.5 * (a - c)) / bend)) : best;
}

// tempogram, global beat lag, frames -> beat period (frames) at every frame, following the local tempo
function localPeriods(gram: Tempogram, lag: number, frames: number, opt: GridOptions): Float64Array {
  const lo = lag * (1 - opt.localRange);
  const hi = Math.min(lag * (1 + opt.localRange), (gram.mean.length - 2) / 2);
  const candidates: number[] = [];
  for (let l = lo; l <= hi; l += 0.5) candidates.push(l);
  const windows = gram.local.length;
  const cost = new Float64Array(windows * candidates.length);
  const from = new Int32Array(windows * candidates.length);
  const windowFit = (w: number, l: number) => at(gram.local[w], l) + 0.5 * at(gram.local[w], 2 * l);
  for (let w = 0; w < windows; w++) {
    for (let c = 0; c < candidates.length; c++) {
      let prev = w === 0 ? 0 : -Infinity;
      let link = -1;
      if (w > 0) {
        for (let d = 0; d < candidates.length; d++) {
          const jump = Math.log2(candidates[c] / candidates[d]);
          const s = cost[(w - 1) * candidates.length + d] - opt.jumpPenalty * jump * jump * 16;
          if (s > prev) {
            prev = s;
            link = d;
          }
        }
      }
      cost[w * candidates.length + c] = prev + windowFit(w, candidates[c]);
      from[w * candidates.length + c] = link;
    }
  }
  const path = new Float64Array(windows);
  let c = 0;
  for (let d = 1; d < candidates.length; d++) if (cost[(windows - 1) * candidates.length + d] > cost[(windows - 1) * candidates.length + c]) c = d;
  for (let w = windows - 1; w >= 0; w--) {
    path[w] = candidates[c];
    c = from[w * candidates.length + c];
  }
  const out = new Float64Array(frames);
  for (let i = 0, w = 0; i < frames; i++) {
    while (w + 1 < windows && gram.centres[w + 1] <= i) w++;
    if (i < gram.centres[0] || w + 1 >= windows) out[i] = path[w];
    else {
      const f = (i - gram.centres[w]) / (gram.centres[w + 1] - gram.centres[w]);
      out[i] = path[w] * (1 - f) + path[w + 1] * f;
    }
  }
  return out;
}

// envelope -> its 99th percentile (dB of rise per frame): below spec min_onset_db nothing starts (a held chord)
function onsetLevel(env: Float64Array): number {
  const sorted = Float64Array.from(env).sort();
  return sorted[Math.min(sorted.length - 1, Math.floor(0.99 * sorted.length))] ?? 0;
}

// local tempogram, period per frame -> beat clarity: mean over windows of the autocorrelation at the local period
function clarity(gram: Tempogram, period: Float64Array): number {
  let acc = 0;
  for (let w = 0; w < gram.local.length; w++) acc += at(gram.local[w], period[Math.min(period.length - 1, Math.round(gram.centres[w]))]);
  return acc / Math.max(1, gram.local.length);
}

// novelty, beat period per frame -> how much more the whole song's novelty repeats at 1 .. repeat_bars bars than
// half a bar off them: mean over bars k of (best autocorrelation within +-repeat_tolerance of k bars) minus (the same
// at k - 1/2 bars), the bar 3 or 4 times the median period, the larger of the two; 0 when no bar fits in half the song
function barRepetition(x: Float64Array, period: Float64Array): number {
  const ac = songCorrelation(x);
  const beat = median(period);
  const tol = spec.repeat_tolerance;
  const near = (lag: number) => {
    let best = -Infinity;
    for (let l = Math.floor(lag * (1 - tol)); l <= Math.ceil(lag * (1 + tol)); l++) best = Math.max(best, ac(l));
    return best;
  };
  let best = 0;
  for (const meter of [3, 4]) {
    const bar = meter * beat;
    let sum = 0;
    let count = 0;
    for (let k = 1; k <= spec.repeat_bars && k * bar * (1 + tol) <= x.length / 2; k++) {
      sum += near(k * bar) - near((k - 0.5) * bar);
      count++;
    }
    if (count) best = Math.max(best, sum / count);
  }
  return best;
}

// signal -> lag (frames) -> its autocorrelation over the whole signal (mean removed, unbiased, 1 at lag 0)
function songCorrelation(x: Float64Array): (lag: number) => number {
  const n = x.length;
  let mean = 0;
  for (const v of x) mean += v;
  mean /= Math.max(1, n);
  const w = Float64Array.from(x, (v) => v - mean);
  let zero = 0;
  for (const v of w) zero += v * v;
  zero /= Math.max(1, n);
  return (lag) => {
    if (!(zero > 0) || lag < 0 || lag >= n) return 0;
    let acc = 0;
    for (let i = 0; i + lag < n; i++) acc += w[i] * w[i + lag];
    return acc / (n - lag) / zero;
  };
}

// values -> their median (upper middle)
function median(v: Float64Array): number {
  const s = Float64Array.from(v).sort();
  return s[s.length >> 1] ?? 0;
}

// envelope, period per frame, tightness -> beat frames (Ellis DP with a local period)
function beatFrames(env: Float64Array, period: Float64Array, tightness: number): number[] {
  const n = env.length;
  const local = localScore(env, period);
  if (!local) return [];
  const cumulative = new Float64Array(n);
  const backlink = new Int32Array(n).fill(-1);
  for (let i = 0; i < n; i++) {
    const p = period[i];
    let best = 0;
    let link = -1;
    for (let j = i - Math.round(2 * p); j <= i - Math.max(1, Math.round(p / 2)); j++) {
      if (j < 0) continue;
      const r = Math.log((i - j) / p);
      const s = cumulative[j] - tightness * r * r;
      if (s > best) {
        best = s;
        link = j;
      }
    }
    cumulative[i] = local[i] + best;
    backlink[i] = link;
  }
  return trimWeakBeats(backtrack(cumulative, backlink, period), local);
}

// envelope, period per frame -> envelope / its std, smoothed by a Gaussian of std period/32 (null when flat)
function localScore(env: Float64Array, period: Float64Array): Float64Array | null {
  const n = env.length;
  let mean = 0;
  for (const v of env) mean += v;
  mean /= n;
  let variance = 0;
  for (const v of env) variance += (v - mean) * (v - mean);
  const std = Math.sqrt(variance / Math.max(1, n - 1));
  if (!(std > 0)) return null;
  const out = new Float64Array(n);
  for (let i = 0; i < n; i++) {
    const sigma = Math.max(0.5, period[i] / 32);
    const half = Math.ceil(3 * sigma);
    let acc = 0;
    for (let k = -half; k <= half; k++) {
      const j = i - k;
      if (j >= 0 && j < n) acc += Math.exp(-0.5 * (k / sigma) ** 2) * env[j];
    }
    out[i] = acc / std;
  }
  return out;
}

// cumulative score, backlinks, period -> beat frames, backtracked from the best frame in the last period
function backtrack(cumulative: Float64Array, backlink: Int32Array, period: Float64Array): number[] {
  const n = cumulative.length;
  if (n === 0) return [];
  let last = n - 1;
  for (let i = Math.max(0, n - Math.round(period[n - 1])); i < n; i++) if (cumulative[i] > cumulative[last]) last = i;
  const beats: number[] = [];
  for (let i = last; i >= 0; i = backlink[i]) beats.push(i);
  return beats.reverse();
}

// beats, local score -> beats without the weak ones at either end (5-tap Hann smoothing, threshold half its RMS)
function trimWeakBeats(beats: number[], local: Float64Array): number[] {
  if (beats.length === 0) return beats;
  const taps = [0.25, 0.75, 1, 0.75, 0.25];
  const smooth = (i: number) => {
    let acc = 0;
    for (let k = 0; k < 5; k++) acc += taps[k] * (local[i + k - 2] ?? 0);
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

// envelope, beats -> the smaller over the larger of the mean envelope at the beats and half-way between them (max
// within +-1 frame): near 1 when the beats skip every other equally strong pulse
function offbeatStrength(env: Float64Array, beats: number[]): number {
  if (beats.length < 4) return 0;
  const near = (i: number) => Math.max(env[i - 1] ?? 0, env[i] ?? 0, env[i + 1] ?? 0);
  let on = 0;
  let off = 0;
  for (let k = 0; k + 1 < beats.length; k++) {
    on += near(beats[k]);
    off += near(Math.round((beats[k] + beats[k + 1]) / 2));
  }
  return Math.max(on, off) > 0 ? Math.min(on, off) / Math.max(on, off) : 0;
}

// beat frames, envelope, chroma -> meter and the index of the first downbeat: the meter is the period (3 or 4 beats)
// at which the onset accents repeat more; the downbeat the place in that bar where the accents (chroma change into
// the beat, where there is chroma) are highest. (On the 43 Tang songs the onset accents alone read the annotated
// meter on all 40 with a clear beat; adding the tempograms' 3-against-4 lean or the chroma change's misread 4.)
function meterAndDownbeat(beats: number[], env: Float64Array, chroma: ArrayLike<number> | null): { meter: 3 | 4; downbeat: number } {
  const corr = (x: Float64Array, lag: number) => {
    let acc = 0;
    for (let i = 0; i + lag < x.length; i++) acc += x[i] * x[i + lag];
    return acc / Math.max(1, x.length - lag);
  };
  const onset = beatAccents(beats, env, null);
  const meter: 3 | 4 = corr(onset, 3) - corr(onset, 4) > 0 ? 3 : 4;
  const accent = chroma ? beatAccents(beats, env, chroma) : onset;
  let downbeat = 0;
  let best = -Infinity;
  for (let phase = 0; phase < meter; phase++) {
    let acc = 0;
    let count = 0;
    for (let i = phase; i < accent.length; i += meter) {
      acc += accent[i];
      count++;
    }
    if (count && acc / count > best) {
      best = acc / count;
      downbeat = phase;
    }
  }
  return { meter, downbeat };
}

// beats, envelope, chroma -> per beat: standardised chroma change into the beat (harmony changes on the bar line);
// without chroma, the standardised onset at the beat
function beatAccents(beats: number[], env: Float64Array, chroma: ArrayLike<number> | null): Float64Array {
  if (!chroma) return standardise(Float64Array.from(beats, (b) => Math.max(env[b - 1] ?? 0, env[b] ?? 0, env[b + 1] ?? 0, env[b + 2] ?? 0)));
  const bands = 12;
  const frames = Math.floor(chroma.length / bands);
  const meanChroma = (lo: number, hi: number) => {
    const v = new Float64Array(bands);
    for (let t = Math.max(0, lo); t < Math.min(frames, hi); t++) for (let k = 0; k < bands; k++) v[k] += chroma[t * bands + k];
    return v;
  };
  const change = new Float64Array(beats.length);
  for (let i = 1; i + 1 < beats.length; i++) {
    const before = meanChroma(beats[i - 1], beats[i]);
    const after = meanChroma(beats[i], beats[i + 1]);
    let dot = 0;
    let na = 0;
    let nb = 0;
    for (let k = 0; k < bands; k++) {
      dot += before[k] * after[k];
      na += before[k] * before[k];
      nb += after[k] * after[k];
    }
    change[i] = na > 0 && nb > 0 ? 1 - dot / Math.sqrt(na * nb) : 0;
  }
  return standardise(change);
}

// values -> (v - mean) / std (zeros when constant)
function standardise(v: Float64Array): Float64Array {
  let mean = 0;
  for (const x of v) mean += x;
  mean /= Math.max(1, v.length);
  let sq = 0;
  for (const x of v) sq += (x - mean) ** 2;
  const std = Math.sqrt(sq / Math.max(1, v.length));
  return Float64Array.from(v, (x) => (std > 0 ? (x - mean) / std : 0));
}

// beat frames -> mean of the intervals within 10% of the median interval (sub-frame tempo)
function typicalInterval(beats: number[]): number {
  const gaps = beats.slice(1).map((b, i) => b - beats[i]);
  const s = [...gaps].sort((a, b) => a - b);
  const median = s[s.length >> 1];
  const near = gaps.filter((g) => Math.abs(g / median - 1) <= 0.1);
  return near.reduce((a, b) => a + b, 0) / near.length;
}
