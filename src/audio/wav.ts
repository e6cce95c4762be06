/**
 * Minimal RIFF/WAVE encode and decode (PCM 16-bit and IEEE float 32-bit), for fixtures and for ffmpeg's output.
 *
 *   const bytes = encodeWav([left, right], 44100, 'float32');
 *   const { channels, sampleRate } = decodeWav(bytes, 'clip.wav');
 */

export type WavFormat = 'pcm16' | 'float32';

/** channels (equal length, [-1, 1]), rate, format -> WAV file bytes */
export function encodeWav(channels: Float32Array[], sampleRate: number, format: WavFormat = 'pcm16'): Uint8Array {
  const nch = channels.length;
  const n = channels[0]?.length ?? 0;
  const bytesPer = format === 'pcm16' ? 2 : 4;
  const dataBytes = n * nch * bytesPer;
  const out = new DataView(new ArrayBuffer(44 + dataBytes));
  const tag = (at: number, s: string) => [...s].forEach((c, i) => out.setUint8(at + i, c.charCodeAt(0)));
  tag(0, 'RIFF');
  out.setUint32(4, 36 + dataBytes, true);
  tag(8, 'WAVE');
  tag(12, 'fmt ');
  out.setUint32(16, 16, true);
  out.setUint16(20, format === 'pcm16' ? 1 : 3, true);
  out.setUint16(22, nch, true);
  out.setUint32(24, sampleRate, true);
  out.setUint32(28, sampleRate * nch * bytesPer, true);
  out.setUint16(32, nch * bytesPer, true);
  out.setUint16(34, bytesPer * 8, true);
  tag(36, 'data');
  out.setUint32(40, dataBytes, true);
  let at = 44;
  for (let i = 0; i < n; i++) {
    for (let c = 0; c < nch; c++) {
      const v = channels[c][i];
      if (format === 'pcm16') out.setInt16(at, Math.round(Math.max(-1, Math.min(1, v)) * 32767), true);
      else out.setFloat32(at, v, true);
      at += bytesPer;
    }
  }
  return new Uint8Array(out.buffer);
}

/** WAV bytes -> channels and rate; a data chunk longer than the file (streamed WAV) is cut to what is there */
export function decodeWav(bytes: Uint8Array, file = 'wav'): { channels: Float32Array[]; sampleRate: number } {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const text = (at: number) => String.fromCharCode(...bytes.subarray(at, at + 4));
  if (bytes.length < 12 || text(0) !== 'RIFF' || text(8) !== 'WAVE') throw new Error(`${file}: not a RIFF/WAVE file`);
  let fmt: { code: number; nch: number; rate: number; bits: number } | null = null;
  let at = 12;
  while (at + 8 <= bytes.length) {
    const id = text(at);
    const size = view.getUint32(at + 4, true);
    const body = at + 8;
    if (id === 'fmt ') {
      fmt = {
        code: view.getUint16(body, true),
        nch: view.getUint16(body + 2, true),
        rate: view.getUint32(body + 4, true),
        bits: view.getUint16(body + 14, true),
      };
      if (fmt.code === 0xfffe) fmt.code = view.getUint16(body + 24, true); // WAVE_FORMAT_EXTENSIBLE: sub-format
    } else if (id === 'data') {
      if (!fmt) throw new Error(`${file}: WAV data chunk before its fmt chunk`);
      return { channels: readSamples(view, body, Math.min(size, bytes.length - body), fmt, file), sampleRate: fmt.rate };
    }
    at = body + size + (size & 1);
  }
  throw new Error(`${file}: WAV has no data chunk`);
}

// view, data offset and length, format -> de-interleaved float channels
function readSamples(view: DataView, at: number, length: number, fmt: { code: number; nch: number; bits: number }, file: string): Float32Array[] {
  const bytesPer = fmt.bits / 8;
  const supported = (fmt.code === 1 && fmt.bits === 16) || (fmt.code === 3 && fmt.bits === 32);
  if (!supported || fmt.nch < 1) throw new Error(`${file}: unsupported WAV encoding (format ${fmt.code}, ${fmt.bits} bit, ${fmt.nch} channels)`);
  const n = Math.floor(length / (bytesPer * fmt.nch));
  const channels = Array.from({ length: fmt.nch }, () => new Float32Array(n));
  for (let i = 0; i < n; i++) {
    for (let c = 0; c < fmt.nch; c++) {
      const p = at + (i * fmt.nch + c) * bytesPer;
      channels[c][i] = fmt.code === 1 ? view.getInt16(p, true) / 32768 : view.getFloat32(p, true);
    }
  }
  return channels;
}
