/**
 * Onset envelope and onset peaks at the feature frame rate.
 *
 *   const bank = createMelBank(2048, 44100);            // once per (fft size, rate)
 *   bank.apply(magnitudes, melOut)                       // per frame: |X| -> mel power
 *   const env = onsetEnvelope(melPower, frames, bank.bands)  // log-mel spectral flux, half-wave rectified
 *   const peaks = onsetPeaks(env, 60)                    // frame indices of onset peaks
 */

export interface MelBank {
  bands: number;
  /** magnitudes (bins 0 .. N/2-1) -> mel-band power written into out[0 .. bands) */
  apply(magnitudes: Float64Array, out: Float64Array, offset: number): void;
}

/** Triangular HTK-mel bands (64, 0 Hz .. Nyquist) on the power spectrum, stored sparsely. */
export function createMelBank(fftSize: number, sampleRate: number, bands = 64): MelBank {
  const bins = fftSize / 2;
  const toMel = (f: number) => 1127 * Math.log(1 + f / 700);
  const toHz = (m: number) => 700 * (Math.exp(m / 1127) - 1);
  const top = toMel(sampleRate / 2);
  const edges = Array.from({ length: bands + 2 }, (_, i) => toHz((top * i) / (bands + 1)));
  const starts: number[] = [];
  const weights: Float64Array[] = [];
  for (let b = 0; b < bands; b++) {
    const [lo, mid, hi] = [edges[b], edges[b + 1], edges[b + 2]];
    const first = Math.max(0, Math.floor((lo * fftSize) / sampleRate));
    const last = Math.min(bins - 1, Math.ceil((hi * fftSize) / sampleRate));
    const w = new Float64Array(last - first + 1);
    for (let k = first; k <= last; k++) {
      const f = (k * sampleRate) / fftSize;
      w[k - first] = Math.max(0, Math.min((f - lo) / (mid - lo), (hi - f) / (hi - mid)));
    }
    starts.push(first);
    weights.push(w);
  }
  return {
    bands,
    apply(mag, out, offset) {
      for (let b = 0; b < bands; b++) {
        const w = weights[b];
        const s = starts[b];
        let acc = 0;
        for (let k = 0; k < w.length; k++) acc += w[k] * mag[s + k] * mag[s + k];
        out[offset + b] = acc;
      }
    },
  };
}

/**
 * mel power (frames x bands, row-major) -> onset strength per frame: mean over bands of the rise in dB from the
 * previous frame (negative rises count 0). dB is relative to the loudest cell, floored 80 dB below it.
 * The log rise leads the sound by about half a window, so the envelope is delayed by `delay` frames (the spectral
 * frame that first sees an onset is centred half a window before it).
 */
export function onsetEnvelope(melPower: Float64Array, frames: number, bands: number, delay = 1): Float64Array {
  const db = toDecibels(melPower);
  const env = new Float64Array(frames);
  for (let t = 1; t < frames; t++) {
    let acc = 0;
    for (let b = 0; b < bands; b++) {
      const rise = db[t * bands + b] - db[(t - 1) * bands + b];
      if (rise > 0) acc += rise;
    }
    const target = t + delay;
    if (target < frames) env[target] = acc / bands;
  }
  return env;
}

// power -> dB re the maximum, floored at max - 80 dB (all-zero input gives all zeros)
function toDecibels(power: Float64Array): Float64Array {
  let max = 0;
  for (let i = 0; i < power.length; i++) if (power[i] > max) max = power[i];
  const out = new Float64Array(power.length);
  if (max <= 0) return out;
  const floor = 10 * Math.log10(max) - 80;
  for (let i = 0; i < power.length; i++) {
    const v = power[i] > 1e-30 ? 10 * Math.log10(power[i]) : floor;
    out[i] = Math.max(v, floor);
  }
  return out;
}

export interface PeakOptions {
  preMax: number; // seconds before n that n must be the maximum of
  postMax: number; // seconds after n that n must be the maximum of (at least one frame)
  delta: number; // how far above the +-100 ms mean, on the envelope scaled to [0, 1]
}

/** librosa.onset.onset_detect's windows, with delta 0.15 instead of 0.07 (0.07 fires on steady noise) */
export const defaultPeakOptions: PeakOptions = { preMax: 0.03, postMax: 0, delta: 0.15 };

/**
 * envelope -> frame indices of onset peaks. On the envelope scaled to [0, 1], frame n is a peak when it is the
 * maximum of [n - preMax, n + postMax], it exceeds the mean of +-100 ms by delta, and it is 30 ms after the last peak.
 */
export function onsetPeaks(env: Float64Array, fps: number, o: PeakOptions = defaultPeakOptions): number[] {
  const x = scaleToUnit(env);
  const preMax = Math.max(1, Math.round(o.preMax * fps));
  const postMax = Math.max(1, Math.round(o.postMax * fps));
  const avg = Math.max(1, Math.round(0.1 * fps));
  const wait = Math.max(1, Math.round(0.03 * fps));
  const delta = o.delta;
  const peaks: number[] = [];
  let last = -Infinity;
  for (let n = 0; n < x.length; n++) {
    if (n - last <= wait) continue;
    let isMax = true;
    for (let k = Math.max(0, n - preMax); k < n; k++) if (x[k] > x[n]) isMax = false;
    for (let k = n + 1; k <= n + postMax && k < x.length; k++) if (x[k] > x[n]) isMax = false;
    if (!isMax) continue;
    let sum = 0;
    const lo = Math.max(0, n - avg);
    const hi = Math.min(x.length - 1, n + avg);
    for (let k = lo; k <= hi; k++) sum += x[k];
    if (x[n] >= sum / (hi - lo + 1) + delta) {
      peaks.push(n);
      last = n;
    }
  }
  return peaks;
}

// x -> (x - min) / (max - min), zeros when flat
function scaleToUnit(x: Float64Array): Float64Array {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of x) {
    if (v < lo) lo = v;
    if (v > hi) hi = v;
  }
  const out = new Float64Array(x.length);
  if (!(hi > lo)) return out;
  for (let i = 0; i < x.length; i++) out[i] = (x[i] - lo) / (hi - lo);
  return out;
}
