/**
 * Decoded audio as every decoder in src/audio returns it: mono float samples at 44100 Hz.
 *
 *   const audio = toDecodedAudio(channels, 44100, 'song.mp3');   // averages channels, checks the samples
 *   if (audio.silent) ...                                         // callers decide what silence means
 */

export const DECODE_RATE = 44100;

/** Peak level (linear) at or below which a whole file counts as silent: -80 dBFS. */
export const SILENCE_PEAK = 1e-4;

export interface DecodedAudio {
  samples: Float32Array; // mono, channels averaged
  sampleRate: number; // always DECODE_RATE
  channels: number; // channels in the file
  duration: number; // seconds
  peak: number; // max |sample|
  silent: boolean; // peak <= SILENCE_PEAK
}

/** Error for a file that cannot be decoded; the message names the file and the problem. */
export class AudioDecodeError extends Error {
  constructor(
    readonly file: string,
    problem: string,
  ) {
    super(`${file}: ${problem}`);
    this.name = 'AudioDecodeError';
  }
}

/** decoded channels -> DecodedAudio; throws AudioDecodeError for no channels, no samples or non-finite samples */
export function toDecodedAudio(channels: Float32Array[], sampleRate: number, file: string): DecodedAudio {
  if (sampleRate !== DECODE_RATE) throw new AudioDecodeError(file, `decoded at ${sampleRate} Hz, expected ${DECODE_RATE}`);
  if (channels.length === 0) throw new AudioDecodeError(file, 'decoded to no audio channels');
  const n = channels[0].length;
  if (n === 0) throw new AudioDecodeError(file, 'decoded to 0 samples (empty or not audio)');
  const samples = averageChannels(channels);
  let peak = 0;
  for (let i = 0; i < n; i++) {
    const v = samples[i];
    if (!Number.isFinite(v)) throw new AudioDecodeError(file, `non-finite sample at ${i}`);
    const a = Math.abs(v);
    if (a > peak) peak = a;
  }
  return { samples, sampleRate, channels: channels.length, duration: n / sampleRate, peak, silent: peak <= SILENCE_PEAK };
}

// channels (equal length) -> their sample-wise mean
function averageChannels(channels: Float32Array[]): Float32Array {
  if (channels.length === 1) return channels[0];
  const n = Math.min(...channels.map((c) => c.length));
  const out = new Float32Array(n);
  for (let i = 0; i < n; i++) {
    let acc = 0;
    for (const c of channels) acc += c[i];
    out[i] = acc / channels.length;
  }
  return out;
}
