/**
 * Encoded test fixtures made at test time (never committed): a synthetic WAV turned into mp3/ogg/flac/m4a by ffmpeg.
 *
 *   const dir = tempDir();  const files = encodeFixtures(dir, samplesL, samplesR);  // { wav, mp3, ogg, flac, m4a }
 */
import { spawnSync } from 'node:child_process';
import { mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { encodeWav } from '../../src/audio/wav.ts';

export const hasFfmpeg = spawnSync('ffmpeg', ['-version']).status === 0;

export function tempDir(prefix = 'nonstop-audio-'): string {
  return mkdtempSync(join(tmpdir(), prefix));
}

const CODECS: Record<string, string[]> = {
  mp3: ['-c:a', 'libmp3lame', '-b:a', '192k'],
  ogg: ['-c:a', 'libvorbis', '-q:a', '6'],
  flac: ['-c:a', 'flac'],
  m4a: ['-c:a', 'aac', '-b:a', '192k'],
};

/** folder, stereo channels at 44100 -> paths of the same audio as wav (16-bit) and each lossy/lossless format */
export function encodeFixtures(dir: string, channels: Float32Array[], name = 'clip'): Record<string, string> {
  const wav = join(dir, `${name}.wav`);
  writeFileSync(wav, encodeWav(channels, 44100, 'pcm16'));
  const out: Record<string, string> = { wav };
  for (const [ext, codec] of Object.entries(CODECS)) {
    const path = join(dir, `${name}.${ext}`);
    const r = spawnSync('ffmpeg', ['-v', 'error', '-nostdin', '-y', '-i', wav, ...codec, path]);
    if (r.status !== 0) throw new Error(`ffmpeg could not make ${path}: ${r.stderr}`);
    out[ext] = path;
  }
  return out;
}
