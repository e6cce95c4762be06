// Song intake: a song file dropped on the page or chosen -> decoded here (src/ui/song.ts) and checked (checkSong), its
// features started in a worker at once, handed to the session and to playback; an avatar file dropped goes to the
// downloads. beatMessage(grid) is what the page says of a song without a clear beat.
// createSongIntake(elements, status, takers) -> SongIntake.

import type { Features } from '../audio/features.ts';
import type { BeatGrid } from '../audio/grid.ts';
import { songFeatures } from '../model/client.ts';
import { checkSong, type GenreChoice, MAX_SECONDS, MIN_SECONDS } from '../model/generate.ts';
import { AUTO } from '../model/genres.ts';
import { decodeSong, SONG_TYPES, type Song } from '../ui/song.ts';
import type { PageElements } from './dom.ts';
import { mmss } from './panel.ts';
import type { Status } from './status.ts';

const AVATAR_FILE = /\.(glb|gltf|vrm|fbx)$/i; // dropped files read as an avatar, not a song

/** A decoded, checked song and its features (computing since the song was taken). */
export interface TakenSong {
  song: Song;
  features: Promise<Features>;
}

/** Where a taken file goes. */
export interface SongTakers {
  /** the song to dance (null from the moment a new file comes in) */
  dance(taken: TakenSong | null): void;
  /** the song to play */
  play(song: Song): void;
  /** an avatar file dropped on the page */
  avatar(file: File): void;
}

export interface SongIntake {
  /** when the last file was taken (performance.now()) */
  readonly droppedAt: number | null;
  /** when it was decoded and checked: Dance enabled */
  readonly songReadyAt: number | null;
}

/** Nonstop's beat time for a song -> the message the page shows for it (null when the song has a clear beat). */
export function beatMessage(grid: Pick<BeatGrid, 'clearBeat'>): string | null {
  return grid.clearBeat ? null : 'No clear beat in this song: Nonstop dances to a steady 120 BPM instead.';
}

/** What the page says of the genre danced: Auto's pick and why, and a beat level other than the song's own. */
export function genreMessage(g: Pick<GenreChoice, 'asked' | 'genre' | 'why' | 'level' | 'outside'>): string | null {
  const parts: string[] = [];
  if (g.asked === AUTO) parts.push(`Auto picked ${g.genre}: ${g.why}.`);
  if (g.level === 0.5) parts.push(`The song is fast for ${g.genre}: it is danced at half time, on every other beat.`);
  if (g.level === 2) parts.push(`The song is slow for ${g.genre}: it is danced at double time, on half beats.`);
  if (g.outside) parts.push(`No ${g.genre} unit fits this tempo: the nearest play faster or slower than they were danced.`);
  return parts.length ? parts.join(' ') : null;
}

type Elements = Pick<PageElements, 'drop' | 'file' | 'dropTitle' | 'dropSub' | 'limits'>;

/** Song intake on `els` and the whole window (drag and drop); decoded songs go to `to`. */
export function createSongIntake(els: Elements, status: Status, to: SongTakers): SongIntake {
  let early: { features: Promise<Features>; cancel(): void } | null = null; // the song's features, computed on drop
  let droppedAt: number | null = null;
  let songReadyAt: number | null = null;

  // file -> decoded song ready to dance, or a message
  async function takeSong(file: File): Promise<void> {
    droppedAt = performance.now();
    to.dance(null);
    early?.cancel();
    early = null;
    status.clear();
    els.dropTitle.textContent = file.name;
    els.dropSub.textContent = 'decoding…';
    els.drop.classList.add('loaded');
    status.phase = 'decoding';
    status.progress('Decoding the song…', 0.02);
    try {
      const song = await decodeSong(file);
      checkSong(song.audio.samples, song.audio.sampleRate, file.name);
      // features start now, while the user picks a style and presses Dance
      early = songFeatures(song.audio.samples, song.audio.sampleRate, song.name);
      to.dance({ song, features: early.features });
      const channels = song.audio.channels;
      els.dropSub.textContent = `${mmss(song.audio.duration)} · ${channels === 1 ? 'mono' : `${channels} channels`}`;
      status.phase = 'idle';
      status.progress('Ready: press Dance.', 0);
      to.play(song);
      songReadyAt = performance.now();
    } catch (e) {
      els.dropSub.textContent = 'could not use this file';
      status.fail(e);
    }
  }

  els.limits.textContent = `${MIN_SECONDS} s to ${MAX_SECONDS / 60} min`;
  els.file.accept = [...SONG_TYPES, 'audio/*'].join(',');
  els.file.addEventListener('change', () => {
    const f = els.file.files?.[0];
    if (f) void takeSong(f);
    els.file.value = '';
  });
  for (const ev of ['dragenter', 'dragover'] as const) {
    window.addEventListener(ev, (e) => {
      e.preventDefault();
      els.drop.classList.add('over');
    });
  }
  window.addEventListener('dragleave', (e) => {
    if (e.target === els.drop || !e.relatedTarget) els.drop.classList.remove('over');
  });
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    els.drop.classList.remove('over');
    const f = e.dataTransfer?.files?.[0];
    if (!f) {
      status.say('Nothing to use in what was dropped: drop an audio file.');
      return;
    }
    if (AVATAR_FILE.test(f.name)) to.avatar(f);
    else void takeSong(f);
  });

  return {
    get droppedAt() {
      return droppedAt;
    },
    get songReadyAt() {
      return songReadyAt;
    },
  };
}
