/**
 * Page decoding: a dropped file's bytes -> mono float32 at 44100 Hz via Web Audio.
 *
 *   const audio = await decodeAudioBytes(await file.arrayBuffer(), file.name);   // DecodedAudio (pcm.ts)
 *
 * decodeAudioData on an OfflineAudioContext at 44100 Hz resamples every file to that one rate; channels are
 * averaged. A file the browser cannot decode throws AudioDecodeError naming it.
 */
import { AudioDecodeError, DECODE_RATE, type DecodedAudio, toDecodedAudio } from './pcm.ts';

/** encoded bytes, file name (for errors) -> decoded audio */
export async function decodeAudioBytes(bytes: ArrayBuffer, name: string): Promise<DecodedAudio> {
  if (bytes.byteLength === 0) throw new AudioDecodeError(name, 'file is empty (0 bytes)');
  const context = new OfflineAudioContext({ numberOfChannels: 1, length: 1, sampleRate: DECODE_RATE });
  let buffer: AudioBuffer;
  try {
    buffer = await context.decodeAudioData(bytes.slice(0)); // decodeAudioData detaches its input: give it a copy
  } catch (e) {
    throw new AudioDecodeError(name, `cannot decode as audio (${e instanceof Error ? e.message : String(e)})`);
  }
  const channels = Array.from({ length: buffer.numberOfChannels }, (_, c) => buffer.getChannelData(c));
  return toDecodedAudio(channels, buffer.sampleRate, name);
}
