/**
 * Magnitude spectrum of a real frame, for one fixed power-of-two size.
 *
 *   const spectrum = createAmplitudeSpectrum(2048);
 *   const mag = spectrum(frame);   // Float64Array(1024): |X[k]| for k = 0 .. N/2-1 (Meyda's amplitudeSpectrum)
 *
 * Real FFT of size N done as a complex FFT of size N/2 on (even, odd) pairs, with tables made once. Meyda's own
 * FFT (fftjs) makes ~3 s of a 3-minute song by itself; this one is ~20x faster and agrees with it to float precision.
 */

/** N (power of two >= 4) -> function frame(N) -> magnitudes of bins 0 .. N/2-1 (the returned array is reused). */
export function createAmplitudeSpectrum(size: number): (frame: ArrayLike<number>) => Float64Array {
  if (!Number.isInteger(size) || size < 4 || (size & (size - 1)) !== 0) {
    throw new Error(`fft: size must be a power of two >= 4, got ${size}`);
  }
  const half = size / 2;
  const bitrev = bitReversal(half);
  const [cosH, sinH] = twiddles(half); // for the N/2 complex FFT
  const [cosN, sinN] = twiddles(size); // for the even/odd split
  const re = new Float64Array(half);
  const im = new Float64Array(half);
  const out = new Float64Array(half);
  return (frame) => {
    if (frame.length !== size) throw new Error(`fft: frame has ${frame.length} samples, expected ${size}`);
    for (let m = 0; m < half; m++) {
      const r = bitrev[m];
      re[r] = frame[2 * m];
      im[r] = frame[2 * m + 1];
    }
    complexFftInPlace(re, im, cosH, sinH);
    splitRealSpectrum(re, im, cosN, sinN, out);
    return out;
  };
}

// n (power of two) -> permutation table: index -> bit-reversed index
function bitReversal(n: number): Uint32Array {
  const bits = Math.log2(n);
  const table = new Uint32Array(n);
  for (let i = 0; i < n; i++) {
    let r = 0;
    for (let b = 0; b < bits; b++) r |= ((i >> b) & 1) << (bits - 1 - b);
    table[i] = r;
  }
  return table;
}

// n -> [cos(2 pi k / n), sin(2 pi k / n)] for k < n/2
function twiddles(n: number): [Float64Array, Float64Array] {
  const c = new Float64Array(n / 2);
  const s = new Float64Array(n / 2);
  for (let k = 0; k < n / 2; k++) {
    c[k] = Math.cos((2 * Math.PI * k) / n);
    s[k] = Math.sin((2 * Math.PI * k) / n);
  }
  return [c, s];
}

// bit-reversed (re, im) -> forward DFT (exp(-i...)) in place, iterative radix-2
function complexFftInPlace(re: Float64Array, im: Float64Array, cos: Float64Array, sin: Float64Array): void {
  const n = re.length;
  for (let len = 2; len <= n; len <<= 1) {
    const halfLen = len >> 1;
    const step = n / len;
    for (let j = 0; j < halfLen; j++) {
      const wr = cos[j * step];
      const wi = -sin[j * step];
      for (let a = j; a < n; a += len) {
        const b = a + halfLen;
        const tr = re[b] * wr - im[b] * wi;
        const ti = re[b] * wi + im[b] * wr;
        re[b] = re[a] - tr;
        im[b] = im[a] - ti;
        re[a] += tr;
        im[a] += ti;
      }
    }
  }
}

// FFT of packed (even + i odd) samples -> |X[k]| of the real size-2M signal, k < M
function splitRealSpectrum(re: Float64Array, im: Float64Array, cosN: Float64Array, sinN: Float64Array, out: Float64Array): void {
  const m = re.length;
  for (let k = 0; k < m; k++) {
    const j = k === 0 ? 0 : m - k;
    // E = (Z[k] + conj Z[m-k]) / 2, O = (Z[k] - conj Z[m-k]) / 2i
    const er = 0.5 * (re[k] + re[j]);
    const ei = 0.5 * (im[k] - im[j]);
    const or = 0.5 * (im[k] + im[j]);
    const oi = -0.5 * (re[k] - re[j]);
    // X = E + exp(-2 pi i k / 2m) O
    const wr = cosN[k];
    const wi = -sinN[k];
    const xr = er + wr * or - wi * oi;
    const xi = ei + wr * oi + wi * or;
    out[k] = Math.sqrt(xr * xr + xi * xi);
  }
}
