// The dance session: the manifest's genres in the picker and its thresholds in the live meter, workers warmed for the
// picked genre, and on Dance: Nonstop generating through src/model/client.ts, then Baseline (at once when Baseline is
// chosen), each run filling its frame buffer and feeding the meter, the progress bar following Nonstop, playback
// starting once Nonstop's first steps are there. createSession(elements, status, playback, onDanced) -> Session.
import { loadManifest, prepare, startGeneration } from '../model/client.ts';
import { type Features, framesForSong, type GridInfo } from '../model/generate.ts';
import type { Manifest, Variant } from '../model/manifest.ts';
import { DIM, FPS, type MotionClip } from '../motion/motion.ts';
import { createMeter, type Meter, TRACKS, type Track } from '../ui/meter.ts';
import { audioContext, type Song } from '../ui/song.ts';
import type { PageElements } from './dom.ts';
import type { DanceView, Playback, Run } from './playback.ts';
import { beatMessage, type TakenSong } from './song.ts';
import type { Status } from './status.ts';

/** A run of one track: its frames as they arrive, and how to stop its workers. */
interface Job extends Run {
  cancel: () => void;
}

export interface Session extends DanceView {
  /** the song Dance dances (null while there is none) */
  readonly song: Song | null;
  readonly danceAt: number | null;
  /** when Nonstop's first frames arrived */
  readonly firstFramesAt: number | null;
  /** what Nonstop's dance follows (beat time), from its last run */
  readonly grid: GridInfo | null;
  /** prepared workers waiting for a Dance */
  readonly warm: Readonly<Record<Track, boolean>>;
  /** (nothing) -> the manifest loaded: genres in the picker, the meter, workers warming; a clear message when models are missing */
  setUp(): Promise<void>;
  /** a decoded song with its features (computing) -> what Dance dances, workers warming; null: no song, the runs stop */
  offer(taken: TakenSong | null): void;
  /** track -> shown on the stage (choosing Baseline starts its run) */
  show(track: Track): void;
  /** (nothing) -> the shown track's whole clip; throws when it is not finished */
  clip(): MotionClip;
  /** (nothing) -> a file name for the shown dance, without extension: <song>-<track> */
  stem(): string;
}

type Elements = Pick<PageElements, 'genre' | 'dance' | 'showNonstop' | 'showBaseline' | 'meter'>;

/** The session behind `els`; `onDanced(done)` hears when a dance starts (false) and when Nonstop's is whole (true). */
export function createSession(els: Elements, status: Status, playback: Playback, onDanced: (done: boolean) => void): Session {
  let manifest: Manifest | null = null;
  let meter: Meter | null = null;
  let offered: TakenSong | null = null;
  let runs: Partial<Record<Track, Job>> = {};
  let frames = 0;
  let shown: Track = 'nonstop';
  const warm: Record<Track, boolean> = { nonstop: false, baseline: false };
  let grid: GridInfo | null = null;
  let danceAt: number | null = null;
  let firstFramesAt: number | null = null;
  let autoPlayed = false;
  let startBaseline: () => void = () => {}; // the current dance's Baseline run, unless it has started

  // track -> the variant it runs: Nonstop runs the manifest's app_variant (the banks that keep the dance alive)
  const variantOf = (track: Track): Variant => (track === 'nonstop' ? (manifest?.appVariant ?? 'full') : 'baseline');

  // (nothing) -> Dance usable when there is a song and the models
  const refreshDance = () => {
    els.dance.disabled = !offered || !manifest;
  };

  // error -> the page stopped with its message
  const fail = (err: unknown) => {
    status.fail(err);
    refreshDance();
  };

  // (nothing) -> every run cancelled, playback stopped
  function stop(): void {
    for (const t of TRACKS) runs[t]?.cancel();
    runs = {};
    playback.stop();
  }

  // (nothing) -> Nonstop's, then Baseline's worker loading this genre's models in the background, so a Dance starts
  // at once (not while a dance is generating: the runs call it again when they end)
  function warmUp(): void {
    if (
      !manifest ||
      TRACKS.some((t) => {
        const r = runs[t];
        return r && !r.done && !r.error;
      })
    )
      return;
    const genre = els.genre.value || 'all';
    const ready = (t: Track) => () => {
      if (els.genre.value === genre) warm[t] = true;
    };
    warm.nonstop = warm.baseline = false;
    prepare(genre, variantOf('nonstop'))
      .then(ready('nonstop'))
      .then(() => prepare(genre, 'baseline'))
      .then(ready('baseline'))
      .catch(() => {}); // a failure shows on Dance
  }

  // (nothing) -> Nonstop generating, then Baseline; playback starts once Nonstop's first steps are there
  function dance(): void {
    if (!offered || !manifest) return;
    const { song, features: songFeatures } = offered;
    audioContext(); // resume inside the click, so audio may start later
    stop();
    status.clear();
    danceAt = performance.now();
    warm.nonstop = warm.baseline = false; // the runs take the prepared workers
    firstFramesAt = null;
    autoPlayed = false;
    playback.rewind();
    frames = framesForSong(song.audio.samples.length, song.audio.sampleRate, manifest.fps);
    meter?.reset(song.audio.duration);
    onDanced(false);
    const genre = els.genre.value || 'all';
    status.phase = 'features';
    status.progress('Listening to the music…', 0.03);
    // Baseline starts when Nonstop has danced the whole song, so that Nonstop has the CPU to itself beside the stage
    // (on two cores both at once drew the stage at a third of the frame rate), or at once when Baseline is chosen
    let features: Features | null = null;
    let baselineStarted = false;
    const begin = () => {
      if (baselineStarted || !features || runs.nonstop !== nonstop) return;
      baselineStarted = true;
      runs.baseline = launch(song, 'baseline', genre, features);
    };
    const nonstop = launch(song, 'nonstop', genre, songFeatures, () => {
      if (nonstop.done) begin();
    });
    runs.nonstop = nonstop;
    startBaseline = begin;
    songFeatures.then(
      (f) => {
        features = f;
        if (shown === 'baseline' || nonstop.done) begin();
      },
      () => {},
    );
  }

  // song, track, genre, features -> a worker run filling its frame buffer (onStep after each chunk)
  function launch(song: Song, track: Track, genre: string, features: Features | Promise<Features>, onStep: () => void = () => {}): Job {
    const run: Job = { data: new Float32Array(frames * DIM), generated: 0, done: false, error: null, cancel: () => {} };
    const job = startGeneration(
      { samples: song.audio.samples, sampleRate: song.audio.sampleRate, genre, variant: variantOf(track), name: song.name, features },
      {
        onProgress(phase, done, total) {
          if (track !== 'nonstop') return;
          if (phase === 'features') {
            status.phase = 'features';
            status.progress('Listening to the music…', 0.03 + 0.27 * (total ? done / total : 0));
          }
          if (phase === 'models') {
            status.phase = 'models';
            status.progress('Loading the dance models…', 0.32);
          }
          if (phase === 'generate') {
            status.phase = 'generate';
            status.progress(`Dancing ahead: ${Math.round((100 * done) / Math.max(1, total))}%`, 0.35 + 0.65 * (total ? done / total : 0));
          }
        },
        onGrid(g) {
          if (track !== 'nonstop') return;
          grid = g;
          const note = beatMessage(g);
          if (note) status.say(note, 'info');
        },
        onFrames(start, data) {
          const n = Math.min(data.length / DIM, frames - start);
          if (n <= 0) return;
          run.data.set(data.subarray(0, n * DIM), start * DIM);
          run.generated = Math.max(run.generated, start + n);
          meter?.add(track, run.data, 0, run.generated);
          if (track === 'nonstop' && firstFramesAt === null) firstFramesAt = performance.now();
          // start playing once the first generated step (past the seed) is there
          if (track === 'nonstop' && !autoPlayed && run.generated > (manifest?.past ?? 0)) {
            autoPlayed = true;
            playback.resume();
          }
          playback.enable();
          onStep();
        },
        onDone() {
          run.done = true;
          run.generated = frames;
          if (track === 'nonstop') {
            status.phase = 'ready';
            status.progress('Done: the whole song is danced.', 1);
            onDanced(true);
            if (!autoPlayed && playback.resume()) autoPlayed = true;
          }
          onStep();
          warmUp();
        },
        onError(err) {
          run.error = err.message;
          if (track === 'nonstop' || shown === track) fail(err);
          else status.say(`Baseline: ${err.message}`, 'info');
          warmUp();
        },
      },
    );
    run.cancel = job.cancel;
    return run;
  }

  // track -> shown on the stage and marked in the Nonstop/Baseline switch (Baseline's run starts if it has not)
  function show(track: Track): void {
    shown = track;
    if (track === 'baseline') startBaseline();
    els.showNonstop.classList.toggle('on', track === 'nonstop');
    els.showBaseline.classList.toggle('on', track === 'baseline');
    els.showNonstop.setAttribute('aria-checked', String(track === 'nonstop'));
    els.showBaseline.setAttribute('aria-checked', String(track === 'baseline'));
  }

  els.dance.addEventListener('click', dance);
  els.genre.addEventListener('change', warmUp);
  els.showNonstop.addEventListener('click', () => show('nonstop'));
  els.showBaseline.addEventListener('click', () => show('baseline'));

  return {
    get fps() {
      return manifest?.fps ?? FPS;
    },
    get frames() {
      return frames;
    },
    get duration() {
      return offered?.song.audio.duration ?? 0;
    },
    get shown() {
      return shown;
    },
    get meter() {
      return meter;
    },
    run: (track) => runs[track],
    get song() {
      return offered?.song ?? null;
    },
    get danceAt() {
      return danceAt;
    },
    get firstFramesAt() {
      return firstFramesAt;
    },
    get grid() {
      return grid;
    },
    get warm() {
      return warm;
    },
    async setUp() {
      try {
        manifest = await loadManifest();
      } catch (e) {
        fail(new Error(`The dance models could not be loaded: ${(e as Error).message}`));
        return;
      }
      for (const g of Object.keys(manifest.genres)
        .filter((g) => g !== 'all')
        .sort()) {
        const o = document.createElement('option');
        o.value = g;
        o.textContent = g;
        els.genre.append(o);
      }
      meter = createMeter(els.meter, manifest.freezing);
      warmUp();
    },
    offer(taken) {
      if (!taken) stop();
      offered = taken;
      if (taken) warmUp();
      refreshDance();
    },
    show,
    clip() {
      const run = runs[shown];
      if (!run?.done) throw new Error('The dance is not finished yet.');
      return { frames, fps: FPS, data: run.data };
    },
    stem: () => `${(offered?.song.name ?? 'song').replace(/\.[^.]+$/, '')}-${shown}`,
  };
}
