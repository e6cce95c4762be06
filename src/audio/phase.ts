/**
 * Beat phase: the channels appended to the 35 music features to make the predictor's music input
 * (spec/features.json "beat_phase"; the Python twin is train/nonstop/phase.py, both pinned by spec/vectors/phase.json).
 *
 *   const input = musicInput(features.data, frames, 35, beatCol, [1, 2, 3, 4]);  // frames x (35 + 8)
 *
 * Beats are the frames whose beat column is 1. Between two beats the phase runs linearly from 0 to 1; before the
 * first and after the last, the median beat interval continues the grid. For each cycle M the channels are
 * sin and cos of 2 pi ((beat index mod M) + phase) / M. Fewer than 2 beats: all zero.
 */

export interface BeatPositions {
  index: Int32Array; // beat index of each frame (negative before the first beat)
  phase: Float64Array; // position between that beat and the next, in [0, 1)
}

// beat column (frames) -> beat index and phase per frame, or null with fewer than 2 beats
export function beatPositions(beat: ArrayLike<number>): BeatPositions | null {
  const b: number[] = [];
  for (let t = 0; t < beat.length; t++) if (beat[t] > 0.5) b.push(t);
  if (b.length < 2) return null;
  const p = median(b.slice(1).map((x, i) => x - b[i]));
  const index = new Int32Array(beat.length),
    phase = new Float64Array(beat.length);
  let j = -1;
  for (let t = 0; t < beat.length; t++) {
    while (j + 1 < b.length && b[j + 1] <= t) j++;
    if (j >= 0 && j < b.length - 1) {
      index[t] = j;
      phase[t] = (t - b[j]) / (b[j + 1] - b[j]);
    } else {
      const u = j < 0 ? (t - b[0]) / p : (t - b[b.length - 1]) / p;
      const f = Math.floor(u);
      index[t] = (j < 0 ? 0 : b.length - 1) + f;
      phase[t] = u - f;
    }
  }
  return { index, phase };
}

/** features (frames x dim, row-major), beat column, cycles -> beat phase (frames x 2 * cycles.length) */
export function beatPhase(features: Float32Array, frames: number, dim: number, beatCol: number, cycles: readonly number[]): Float32Array {
  const C = 2 * cycles.length,
    out = new Float32Array(frames * C);
  const beat = new Float32Array(frames);
  for (let t = 0; t < frames; t++) beat[t] = features[t * dim + beatCol];
  const grid = beatPositions(beat);
  if (!grid) return out;
  for (let t = 0; t < frames; t++) {
    cycles.forEach((M, i) => {
      const c = (2 * Math.PI * ((((grid.index[t] % M) + M) % M) + grid.phase[t])) / M;
      out[t * C + 2 * i] = Math.sin(c);
      out[t * C + 2 * i + 1] = Math.cos(c);
    });
  }
  return out;
}

/** features (frames x dim) -> the predictor's music input: each row followed by its beat phase (frames x (dim + 2 * cycles)) */
export function musicInput(features: Float32Array, frames: number, dim: number, beatCol: number, cycles: readonly number[]): Float32Array {
  const C = 2 * cycles.length,
    W = dim + C;
  if (C === 0) return features;
  const phase = beatPhase(features, frames, dim, beatCol, cycles),
    out = new Float32Array(frames * W);
  for (let t = 0; t < frames; t++) {
    out.set(features.subarray(t * dim, (t + 1) * dim), t * W);
    out.set(phase.subarray(t * C, (t + 1) * C), t * W + dim);
  }
  return out;
}

/** numbers -> their median (mean of the middle two for an even count), as numpy's median */
export function median(x: ArrayLike<number>): number {
  const s = Array.from(x).sort((a, b) => a - b),
    h = s.length >> 1;
  return s.length % 2 ? s[h] : (s[h - 1] + s[h]) / 2;
}
