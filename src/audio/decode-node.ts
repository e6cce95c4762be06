/**
 * Node decoding: any audio file -> mono float32 at 44100 Hz, matching what the page's decodeAudioData gives.
 *
 *   const audio = await decodeAudioFile('song.mp3');   // DecodedAudio (pcm.ts); throws AudioDecodeError
 *
 * audio-decode (pure JS/wasm) reads wav/mp3/ogg/flac; whatever it cannot read, or reads at another sample rate,
 * goes through ffmpeg (decoded and resampled to 44100 Hz float WAV on a pipe). Channels are averaged here.
 */
import { spawnSync } from 'node:child_process';
import { readFileSync, statSync } from 'node:fs';
import decode from 'audio-decode';
import { AudioDecodeError, DECODE_RATE, type DecodedAudio, toDecodedAudio } from './pcm.ts';
import { decodeWav } from './wav.ts';

/** path -> decoded audio; throws AudioDecodeError naming the file for missing, empty, corrupt or non-audio files */
export async function decodeAudioFile(path: string): Promise<DecodedAudio> {
  const bytes = readBytes(path);
  const first = await tryAudioDecode(bytes);
  if (first.ok && first.sampleRate === DECODE_RATE) return toDecodedAudio(first.channels, DECODE_RATE, path);
  const second = ffmpegDecode(path);
  if (second.ok) return toDecodedAudio(second.channels, DECODE_RATE, path);
  throw new AudioDecodeError(path, `cannot decode as audio (audio-decode: ${first.ok ? `${first.sampleRate} Hz` : first.error}; ffmpeg: ${second.error})`);
}

type Attempt = { ok: true; channels: Float32Array[]; sampleRate: number } | { ok: false; error: string };

// path -> its bytes; throws for a missing or empty file
function readBytes(path: string): Uint8Array {
  let size: number;
  try {
    size = statSync(path).size;
  } catch {
    throw new AudioDecodeError(path, 'file not found');
  }
  if (size === 0) throw new AudioDecodeError(path, 'file is empty (0 bytes)');
  return new Uint8Array(readFileSync(path));
}

// bytes -> audio-decode's channels, or its error (no samples counts as an error)
async function tryAudioDecode(bytes: Uint8Array): Promise<Attempt> {
  try {
    const { channelData, sampleRate } = await decode(bytes);
    if (!channelData?.length || channelData[0].length === 0) return { ok: false, error: 'no samples' };
    return { ok: true, channels: channelData, sampleRate };
  } catch (e) {
    return { ok: false, error: e instanceof Error ? e.message : String(e) };
  }
}

// path -> ffmpeg's decode at 44100 Hz, all channels kept (float WAV on stdout)
function ffmpegDecode(path: string): Attempt {
  const args = ['-v', 'error', '-nostdin', '-i', path, '-vn', '-f', 'wav', '-acodec', 'pcm_f32le', '-ar', String(DECODE_RATE), '-'];
  const run = spawnSync('ffmpeg', args, { maxBuffer: 4 * 1024 ** 3 });
  if (run.error) return { ok: false, error: `could not run ffmpeg (${run.error.message})` };
  if (run.status !== 0) return { ok: false, error: run.stderr.toString().trim().split('\n').pop() || `exit ${run.status}` };
  try {
    const { channels } = decodeWav(new Uint8Array(run.stdout), path);
    if (!channels.length || channels[0].length === 0) return { ok: false, error: 'no samples' };
    return { ok: true, channels, sampleRate: DECODE_RATE };
  } catch (e) {
    return { ok: false, error: e instanceof Error ? e.message : String(e) };
  }
}
