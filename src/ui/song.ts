// A dropped song file -> a playable AudioBuffer plus mono 44.1 kHz samples for the model (decoded in the page).
import { DECODE_RATE, type DecodedAudio, toDecodedAudio } from '../audio/pcm.ts';

/** File extensions the picker offers (anything the browser decodes also works). */
export const SONG_TYPES = ['.mp3', '.wav', '.ogg', '.flac', '.m4a', '.aac', '.opus', '.webm'];

export interface Song {
  name: string;
  buffer: AudioBuffer;
  audio: DecodedAudio;
}

/** The page's one AudioContext at the model's rate (created on the first user gesture, so playback is allowed). */
let context: AudioContext | null = null;
export function audioContext(): AudioContext {
  if (!context) context = new AudioContext({ sampleRate: DECODE_RATE, latencyHint: 'playback' });
  if (context.state === 'suspended') void context.resume();
  return context;
}

/** Decodes `file`; throws an Error naming the file for empty, unreadable, non-audio or corrupt input. */
export async function decodeSong(file: File): Promise<Song> {
  if (file.size === 0) throw new Error(`${file.name}: the file is empty`);
  let bytes: ArrayBuffer;
  try {
    bytes = await file.arrayBuffer();
  } catch {
    throw new Error(`${file.name}: the file could not be read`);
  }
  let buffer: AudioBuffer;
  try {
    buffer = await audioContext().decodeAudioData(bytes);
  } catch {
    throw new Error(`${file.name}: this is not audio the browser can decode (corrupt, or not a song: try mp3, wav, ogg, flac or m4a)`);
  }
  const channels = Array.from({ length: buffer.numberOfChannels }, (_, c) => buffer.getChannelData(c));
  const audio = toDecodedAudio(channels, buffer.sampleRate, file.name);
  if (audio.silent) throw new Error(`${file.name}: the song is silent (peak ${audio.peak.toExponential(1)}); there is nothing to dance to`);
  return { name: file.name, buffer, audio };
}
