// What the playback loop reads of a dance (src/app/playback.ts shows it, src/app/session.ts is one): the shown track's
// run as it is generated, at the dance's frame rate, and the meter beside it.
import type { Meter, Track } from '../ui/meter.ts';

/** A dance being generated, as the loop reads it. */
export interface Run {
  data: Float32Array; // frames * 219, filled from frame 0 up to `generated`
  generated: number;
  done: boolean;
  error: string | null;
}

/** What the loop shows: the shown track's run at the dance's frame rate, and the meter beside it. */
export interface DanceView {
  readonly fps: number;
  readonly frames: number;
  /** the song's length, seconds (0 while there is none) */
  readonly duration: number;
  readonly shown: Track;
  readonly meter: Meter | null;
  run(track: Track): Run | undefined;
}
