// Node decoding of real encoded files (made here with ffmpeg from a synthetic WAV) and of bad files.
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { describe, expect, it } from 'vitest';
import { decodeAudioFile } from '../../src/audio/decode-node.ts';
import { AudioDecodeError } from '../../src/audio/pcm.ts';
import { decodeWav, encodeWav } from '../../src/audio/wav.ts';
import { encodeFixtures, hasFfmpeg, tempDir } from './fixtures.ts';
import { chord, seededRandom } from './synth.ts';

// stereo test signal: different tones left and right, 2 s at 44100
function stereo(): Float32Array[] {
  return [chord([440], 2).map((v) => v * 0.5), chord([660], 2).map((v) => v * 0.5)];
}

// a, b -> correlation at the best lag within +-2500 samples (lossy codecs add delay)
function bestCorrelation(a: Float32Array, b: Float32Array): number {
  let best = -1;
  const n = Math.min(a.length, b.length) - 6000;
  for (let lag = -2500; lag <= 2500; lag += 1) {
    let ab = 0,
      aa = 0,
      bb = 0;
    for (let i = 3000; i < n; i += 17) {
      ab += a[i] * b[i + lag];
      aa += a[i] * a[i];
      bb += b[i + lag] * b[i + lag];
    }
    best = Math.max(best, ab / Math.sqrt(aa * bb));
  }
  return best;
}

describe.skipIf(!hasFfmpeg)('decodeAudioFile: formats', () => {
  const dir = tempDir();
  const channels = stereo();
  const mono = channels[0].map((v, i) => (v + channels[1][i]) / 2);
  const files = encodeFixtures(dir, channels);

  it('wav decodes exactly to the mean of its channels', async () => {
    const a = await decodeAudioFile(files.wav);
    expect(a.sampleRate).toBe(44100);
    expect(a.channels).toBe(2);
    expect(a.samples.length).toBe(88200);
    expect(a.silent).toBe(false);
    let worst = 0;
    for (let i = 0; i < mono.length; i++) worst = Math.max(worst, Math.abs(a.samples[i] - mono[i]));
    expect(worst).toBeLessThan(1 / 16384); // 16-bit quantisation
  });

  for (const ext of ['mp3', 'ogg', 'flac', 'm4a']) {
    it(`${ext} decodes to 44100 Hz mono that matches the source`, async () => {
      const a = await decodeAudioFile(files[ext]);
      expect(a.sampleRate).toBe(44100);
      expect(Math.abs(a.duration - 2)).toBeLessThan(0.1);
      expect(a.samples.every(Number.isFinite)).toBe(true);
      expect(bestCorrelation(mono, a.samples)).toBeGreaterThan(0.95);
    });
  }

  it('a 48 kHz file is resampled to 44100 Hz (duration kept)', async () => {
    const path = join(dir, 'rate48k.wav');
    writeFileSync(path, encodeWav([chord([440], 1.5, 48000)], 48000, 'float32'));
    const a = await decodeAudioFile(path);
    expect(a.sampleRate).toBe(44100);
    expect(Math.abs(a.samples.length - 1.5 * 44100)).toBeLessThan(50);
  });
});

describe('decodeAudioFile: bad input and silence', () => {
  const dir = tempDir();
  const expectError = async (path: string, problem: RegExp) => {
    const err = await decodeAudioFile(path).then(
      () => null,
      (e: unknown) => e,
    );
    expect(err).toBeInstanceOf(AudioDecodeError);
    expect((err as Error).message).toContain(path);
    expect((err as Error).message).toMatch(problem);
  };

  it('missing, empty, random bytes and text files throw errors naming the file', async () => {
    await expectError(join(dir, 'nope.mp3'), /not found/);
    writeFileSync(join(dir, 'empty.mp3'), new Uint8Array(0));
    await expectError(join(dir, 'empty.mp3'), /empty/);
    const rand = seededRandom(3);
    writeFileSync(
      join(dir, 'noise.mp3'),
      Uint8Array.from({ length: 5000 }, () => Math.floor(rand() * 256)),
    );
    await expectError(join(dir, 'noise.mp3'), /cannot decode|no samples|0 samples/);
    writeFileSync(join(dir, 'notes.wav'), 'this is not audio\n'.repeat(50));
    await expectError(join(dir, 'notes.wav'), /cannot decode|no samples|0 samples/);
  });

  it('silence decodes and is reported as silent', async () => {
    const path = join(dir, 'silence.wav');
    writeFileSync(path, encodeWav([new Float32Array(44100)], 44100));
    const a = await decodeAudioFile(path);
    expect(a.silent).toBe(true);
    expect(a.peak).toBe(0);
  });

  it('wav codec round trip (16-bit and float) and a streamed header', () => {
    const x = Float32Array.from({ length: 100 }, (_, i) => Math.sin(i / 5) * 0.9);
    const f = decodeWav(encodeWav([x], 22050, 'float32'));
    expect(f.sampleRate).toBe(22050);
    expect(Array.from(f.channels[0])).toEqual(Array.from(x));
    const p = decodeWav(encodeWav([x, x], 44100, 'pcm16')).channels[1];
    p.forEach((v, i) => expect(Math.abs(v - x[i])).toBeLessThan(1e-4));
    const streamed = encodeWav([x], 44100, 'float32');
    new DataView(streamed.buffer).setUint32(40, 0xffffffff, true); // ffmpeg on a pipe writes an unknown size
    expect(decodeWav(streamed).channels[0].length).toBe(100);
    expect(() => decodeWav(new TextEncoder().encode('RIFF....WAVEjunk'), 'x.wav')).toThrow(/x.wav: WAV has no data/);
  });
});
