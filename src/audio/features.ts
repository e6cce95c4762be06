/**
 * The 35 music features per 60 fps frame (layout from spec/features.json), one implementation for Node and the page.
 *
 *   const { frames, data } = computeFeatures(samples, 44100, (done) => bar.value = done);
 *   // data: Float32Array(frames * 35), frame i centred at i / 60 s of the song
 *
 * Frame i takes `window` samples (2048 at 44.1 kHz) centred on round(i * rate / 60), zero padded at the ends,
 * Hann windowed as Meyda does. MFCC (20) and chroma (12) are Meyda's: its own filter banks and formulas
 * (log(mel power + 1), DCT-II scaled 2; chroma normalised to its max), evaluated on a fast FFT instead of calling
 * Meyda.extract per frame (that takes ~9 s for 3 minutes); tests/audio/features.test.ts checks they equal
 * Meyda.extract. Onset envelope: log-mel spectral flux (onset.ts). Onset peaks: one-hot (onset.ts). Beats: one-hot at
 * the frames of the song's grid (grid.ts: tempo, meter, downbeat, beats that follow the tempo), returned as `grid`.
 * Deterministic: the same samples give the same bits.
 */
import Meyda from 'meyda';
import spec from '../../spec/features.json';
import { createAmplitudeSpectrum } from './fft.ts';
import { type BeatGrid, gridFromFeatures } from './grid.ts';
import { createMelBank, onsetEnvelope, onsetPeaks } from './onset.ts';

/** A song's features and its beat grid, tracked once (here, or by featuresFrom) and passed along to generate(). */
export interface Features {
  frames: number;
  data: Float32Array; // frames x dim, row-major, raw (normalisation is inside the graphs)
  grid: BeatGrid; // tempo, meter, downbeat and beat times (s); the beat column is its beats
}

export const FPS: number = spec.fps;
export const FEATURE_DIM: number = spec.dim;

/** name -> [start, size] in a feature row, from spec/features.json */
export const FEATURE_LAYOUT: Record<string, { start: number; size: number }> = Object.fromEntries(
  spec.layout.map((l) => [l.name, { start: l.start, size: l.size }]),
);

/** mono samples at `sampleRate` -> features; throws on empty or non-finite input. onProgress gets 0..1. */
export function computeFeatures(samples: Float32Array, sampleRate: number, onProgress?: (done: number) => void): Features {
  checkInput(samples, sampleRate);
  const frames = frameCount(samples.length, sampleRate);
  const size = windowSize(sampleRate);
  const spectrum = createAmplitudeSpectrum(size);
  const banks = meydaBanks(size, sampleRate);
  const mel = createMelBank(size, sampleRate);
  const melPower = new Float64Array(frames * mel.bands);
  const data = new Float32Array(frames * FEATURE_DIM);
  const frame = new Float64Array(size);
  const hann = meydaHann(size);
  const [mfcc, chroma] = [slot('mfcc'), slot('chroma')];
  for (let i = 0; i < frames; i++) {
    fillFrame(samples, Math.round((i * sampleRate) / FPS) - size / 2, hann, frame);
    const mag = spectrum(frame);
    const row = i * FEATURE_DIM;
    banks.mfcc(mag, data, row + mfcc.start, mfcc.size);
    banks.chroma(mag, data, row + chroma.start, chroma.size);
    mel.apply(mag, melPower, i * mel.bands);
    if (onProgress && i % 512 === 0) onProgress((0.9 * i) / frames);
  }
  const env = onsetEnvelope(melPower, frames, mel.bands);
  writeColumn(data, slot('onset_envelope').start, env);
  writeOneHot(data, slot('onset_peak').start, onsetPeaks(env, FPS));
  const grid = gridFromFeatures(data, frames); // from the stored float32 columns, as any reader of the features
  writeOneHot(
    data,
    slot('beat').start,
    Array.from(grid.beats, (t) => Math.round(t * FPS)),
  );
  onProgress?.(1);
  return { frames, data, grid };
}

/** features read back (a .npy cache, a slice of a song's) -> with their grid, tracked from them as computeFeatures does */
export function featuresFrom(data: Float32Array, frames: number): Features {
  return { frames, data, grid: gridFromFeatures(data, frames) };
}

/** number of frames whose centre falls inside the song: centres round(i * rate / fps) < n */
export function frameCount(n: number, sampleRate: number): number {
  return Math.floor(((n - 1) * FPS) / sampleRate) + 1;
}

/** FFT size: 2048 at 44.1 kHz, the power of two nearest the same duration at other rates */
export function windowSize(sampleRate: number): number {
  return 2 ** Math.round(Math.log2((2048 * sampleRate) / 44100));
}

// layout name -> its slot (throws when spec/features.json lacks it)
function slot(name: string): { start: number; size: number } {
  const s = FEATURE_LAYOUT[name];
  if (!s) throw new Error(`spec/features.json has no feature "${name}"`);
  return s;
}

// samples, rate -> throws a clear error for input that cannot give features
function checkInput(samples: Float32Array, sampleRate: number): void {
  if (!(samples instanceof Float32Array)) throw new Error('computeFeatures: samples must be a Float32Array');
  if (!(sampleRate >= 8000 && sampleRate <= 192000)) throw new Error(`computeFeatures: bad sample rate ${sampleRate}`);
  if (samples.length === 0) throw new Error('computeFeatures: no samples (empty audio)');
  for (let i = 0; i < samples.length; i++) {
    if (!Number.isFinite(samples[i])) throw new Error(`computeFeatures: sample ${i} is not finite (${samples[i]})`);
  }
}

// samples, first index, window -> windowed frame (zero outside the song)
function fillFrame(samples: Float32Array, first: number, hann: Float64Array, out: Float64Array): void {
  for (let k = 0; k < out.length; k++) {
    const j = first + k;
    out[k] = j >= 0 && j < samples.length ? samples[j] * hann[k] : 0;
  }
}

// size -> Meyda's "hanning" window (symmetric: 0.5 - 0.5 cos(2 pi k / (N - 1)))
function meydaHann(size: number): Float64Array {
  return Float64Array.from({ length: size }, (_, k) => 0.5 - 0.5 * Math.cos((2 * Math.PI * k) / (size - 1)));
}

interface MeydaInternals {
  melFilterBank?: number[][];
  chromaFilterBank?: number[][];
  barkScale?: Float32Array;
  melBands: number;
}

/**
 * fft size, rate -> Meyda's MFCC and chroma as functions of the magnitude spectrum, using the filter banks Meyda
 * itself builds for this size and rate (read after one Meyda.extract call; Meyda's bank cache is cleared first
 * because it does not notice a change of size or rate).
 */
export function meydaBanks(size: number, sampleRate: number) {
  const m = Meyda as unknown as typeof Meyda & MeydaInternals;
  m.bufferSize = size;
  m.sampleRate = sampleRate;
  m.numberOfMFCCCoefficients = slot('mfcc').size;
  m.chromaBands = slot('chroma').size;
  m.windowingFunction = 'hanning';
  m.melFilterBank = undefined;
  m.chromaFilterBank = undefined;
  m.barkScale = undefined;
  Meyda.extract(['mfcc', 'chroma'], new Float32Array(size));
  const mel = sparseRows(m.melFilterBank!, size / 2);
  const chromaRows = m.chromaFilterBank!.map((r) => significantEntries(r.slice(0, size / 2)));
  const dct = dctTable(mel.length, slot('mfcc').size);
  const logMel = new Float64Array(mel.length);
  const chroma = new Float64Array(chromaRows.length);
  return {
    /** |X| -> MFCC: 2 * DCT-II of log(mel power + 1), first `count` written at out[at..] */
    mfcc(mag: Float64Array, out: Float32Array, at: number, count: number): void {
      for (let b = 0; b < mel.length; b++) {
        const { start, w } = mel[b];
        let acc = 0;
        for (let k = 0; k < w.length; k++) acc += w[k] * mag[start + k] * mag[start + k];
        logMel[b] = Math.log(acc + 1);
      }
      for (let c = 0; c < count; c++) {
        let acc = 0;
        for (let b = 0; b < mel.length; b++) acc += logMel[b] * dct[c * mel.length + b];
        out[at + c] = 2 * acc;
      }
    },
    /** |X| -> chroma (Meyda's bank, significant entries), divided by its maximum (all zeros stay zeros), written at out[at..] */
    chroma(mag: Float64Array, out: Float32Array, at: number, count: number): void {
      let max = 0;
      for (let c = 0; c < count; c++) {
        const { index, w } = chromaRows[c];
        let acc = 0;
        for (let k = 0; k < w.length; k++) acc += w[k] * mag[index[k]];
        chroma[c] = acc;
        if (acc > max) max = acc;
      }
      for (let c = 0; c < count; c++) out[at + c] = max ? chroma[c] / max : chroma[c];
    },
  };
}

// dense filter rows -> the non-zero stretch of each, over bins < bins
function sparseRows(rows: number[][], bins: number): { start: number; w: Float64Array }[] {
  return rows.map((row) => {
    let start = 0;
    while (start < bins && row[start] === 0) start++;
    let end = bins;
    while (end > start && row[end - 1] === 0) end--;
    return { start, w: Float64Array.from(row.slice(start, end)) };
  });
}

// dense row -> its entries above 1e-10 of the row's maximum (Meyda's chroma weights are Gaussians in pitch
// class: 90% of them are below that and change the normalised chroma by < 1e-9)
function significantEntries(row: number[]): { index: Uint32Array; w: Float64Array } {
  const max = Math.max(...row);
  const keep = row.map((v, k) => (v > 1e-10 * max ? k : -1)).filter((k) => k >= 0);
  return { index: Uint32Array.from(keep), w: Float64Array.from(keep, (k) => row[k]) };
}

// inputs n, outputs c -> cos(pi / n * (k + 0.5) * j) for j < c, k < n (row j)
function dctTable(n: number, c: number): Float64Array {
  const t = new Float64Array(n * c);
  for (let j = 0; j < c; j++) for (let k = 0; k < n; k++) t[j * n + k] = Math.cos((Math.PI / n) * (k + 0.5) * j);
  return t;
}

// column values -> written into every row at `col`
function writeColumn(data: Float32Array, col: number, values: Float64Array): void {
  for (let i = 0; i < values.length; i++) data[i * FEATURE_DIM + col] = values[i];
}

// frame indices -> 1 at those rows of column `col`
function writeOneHot(data: Float32Array, col: number, frames: number[]): void {
  const rows = data.length / FEATURE_DIM;
  for (const f of frames) if (f >= 0 && f < rows) data[f * FEATURE_DIM + col] = 1;
}
