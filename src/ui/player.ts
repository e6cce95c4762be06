// Playback clock: plays an AudioBuffer through Web Audio; time() is the song position the avatar shows.
// If the audio output never starts (blocked or no device), a silent performance.now() clock stands in.

export interface Player {
  readonly duration: number;
  readonly playing: boolean;
  /** true while the audio output is not running and the silent clock is used */
  readonly silentClock: boolean;
  play(): void;
  pause(): void;
  seek(seconds: number): void;
  /** song position, seconds */
  time(): number;
  onended: (() => void) | null;
  dispose(): void;
}

/** A player for `buffer` on `ctx`. */
export function createPlayer(ctx: AudioContext, buffer: AudioBuffer): Player {
  let source: AudioBufferSourceNode | null = null;
  let offset = 0; // song position when playback (re)started
  let startedAt = 0; // clock reading at that moment
  let playing = false;
  let silent = false;
  const gain = ctx.createGain();
  gain.connect(ctx.destination);

  // (nothing) -> seconds on the active clock
  const clock = () => (silent ? performance.now() / 1000 : ctx.currentTime);

  // stop and drop the current source node
  const stopSource = () => {
    if (!source) return;
    source.onended = null;
    try {
      source.stop();
    } catch {
      /* never started */
    }
    source.disconnect();
    source = null;
  };

  const player: Player = {
    duration: buffer.duration,
    get playing() {
      return playing;
    },
    get silentClock() {
      return silent;
    },
    onended: null,
    play() {
      if (playing) return;
      if (offset >= buffer.duration - 1e-3) offset = 0;
      silent = ctx.state !== 'running';
      if (!silent) {
        source = ctx.createBufferSource();
        source.buffer = buffer;
        source.connect(gain);
        source.onended = () => {
          if (playing && player.time() >= buffer.duration - 0.05) finish();
        };
        source.start(0, offset);
      }
      startedAt = clock();
      playing = true;
    },
    pause() {
      if (!playing) return;
      offset = player.time();
      playing = false;
      stopSource();
    },
    seek(seconds) {
      const was = playing;
      player.pause();
      offset = Math.min(Math.max(0, seconds), buffer.duration);
      if (was) player.play();
    },
    time() {
      if (!playing) return offset;
      const t = offset + (clock() - startedAt);
      if (silent && t >= buffer.duration) {
        finish();
        return offset;
      }
      return Math.min(t, buffer.duration);
    },
    dispose() {
      playing = false;
      stopSource();
      gain.disconnect();
    },
  };

  // end of song -> paused at the end
  function finish() {
    playing = false;
    offset = buffer.duration;
    stopSource();
    player.onended?.();
  }
  return player;
}
