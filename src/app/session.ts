// The dance session: the manifest's genres in the picker and its thresholds in the live meter, the comparisons of the
// A/B in theirs (src/app/comparisons.ts), workers warmed for the picked genre, and on Dance: Nonstop generating
// through src/model/client.ts, then the comparison (see dance() for when), each run filling its frame buffer and
// feeding the meter, the progress bar following Nonstop, playback starting once Nonstop's first steps are there.
// createSession(elements, status, playback, onDanced) -> Session.
import type { ModelSet } from '../model/assets.ts';
import { loadManifest, prepare, startGeneration } from '../model/client.ts';
import { type Features, framesForSong, type GridInfo } from '../model/generate.ts';
import type { Manifest, Variant } from '../model/manifest.ts';
import { DIM, FPS, type MotionClip } from '../motion/motion.ts';
import { createMeter, type Meter, TRACKS, type Track } from '../ui/meter.ts';
import { audioContext, type Song } from '../ui/song.ts';
import { COMPARISONS, type ComparisonId, DEFAULT_COMPARISON, isComparison } from './comparisons.ts';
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
  /** what the A/B's other track dances */
  readonly comparison: ComparisonId;
  /** (nothing) -> the manifest loaded: genres in the picker, the meter, workers warming; a clear message when models are missing */
  setUp(): Promise<void>;
  /** a decoded song with its features (computing) -> what Dance dances, workers warming; null: no song, the runs stop */
  offer(taken: TakenSong | null): void;
  /** track -> shown on the stage (choosing the comparison may start its run: see dance()) */
  show(track: Track): void;
  /** comparison -> the A/B's other track dances it (the current dance's comparison afresh) */
  compareWith(id: ComparisonId): void;
  /** (nothing) -> the shown track's whole clip; throws when it is not finished */
  clip(): MotionClip;
  /** (nothing) -> a file name for the shown dance, without extension: <song>-nonstop or <song>-<comparison id> */
  stem(): string;
}

type Elements = Pick<PageElements, 'genre' | 'dance' | 'compare' | 'compareNames' | 'showNonstop' | 'showCompare' | 'meter'>;

/** The session behind `els`; `onDanced(done)` hears when a dance starts (false) and when Nonstop's is whole (true). */
export function createSession(els: Elements, status: Status, playback: Playback, onDanced: (done: boolean) => void): Session {
  let manifest: Manifest | null = null;
  let meter: Meter | null = null;
  let offered: TakenSong | null = null;
  let runs: Partial<Record<Track, Job>> = {};
  let frames = 0;
  let shown: Track = 'nonstop';
  let comparison: ComparisonId = DEFAULT_COMPARISON;
  const warm: Record<Track, boolean> = { nonstop: false, compare: false };
  let grid: GridInfo | null = null;
  let danceAt: number | null = null;
  let firstFramesAt: number | null = null;
  let autoPlayed = false;
  let startCompare: () => void = () => {}; // the current dance's comparison run, once it may start (see dance())
  // Nonstop's first moving frame has been on the stage (or a Nonstop dance is whole): until then no file of the
  // comparison is fetched, so Nonstop's first moving frame waits for its own files alone
  let compareMayLoad = false;
  const mayLoadCompare = () => (compareMayLoad ||= playback.firstMovingFrameAt !== null);

  // track -> the model set and variant it runs: Nonstop runs models/ app_variant (the banks that keep the dance
  // alive), the other track the chosen comparison
  const modelOf = (track: Track): { set: ModelSet; variant: Variant } =>
    track === 'nonstop' ? { set: 'models', variant: manifest?.appVariant ?? 'full' } : COMPARISONS[comparison];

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

  // (nothing) -> Nonstop's, then the comparison's worker loading this genre's models in the background, so a Dance
  // starts at once (not while a dance is generating: the runs call it again when they end); the comparison's only
  // once Nonstop has moved on the stage
  function warmUp(): void {
    if (
      !manifest ||
      TRACKS.some((t) => {
        const r = runs[t];
        return r && !r.done && !r.error;
      })
    )
      return;
    const genre = els.genre.value || 'all',
      compared = comparison;
    const ready = (t: Track) => () => {
      if (els.genre.value === genre && (t === 'nonstop' || comparison === compared)) warm[t] = true;
    };
    const load = (t: Track) => () => {
      const m = modelOf(t);
      return prepare(genre, m.set, m.variant).then(ready(t));
    };
    warm.nonstop = warm.compare = false;
    const nonstop = load('nonstop')();
    (mayLoadCompare() ? nonstop.then(load('compare')) : nonstop).catch(() => {}); // a failure shows on Dance
  }

  // (nothing) -> Nonstop generating, then the comparison; playback starts once Nonstop's first steps are there
  function dance(): void {
    if (!offered || !manifest) return;
    const { song, features: songFeatures } = offered;
    audioContext(); // resume inside the click, so audio may start later
    stop();
    status.clear();
    danceAt = performance.now();
    warm.nonstop = warm.compare = false; // the runs take the prepared workers
    firstFramesAt = null;
    autoPlayed = false;
    playback.rewind();
    frames = framesForSong(song.audio.samples.length, song.audio.sampleRate, manifest.fps);
    meter?.reset(song.audio.duration);
    onDanced(false);
    const genre = els.genre.value || 'all';
    status.phase = 'features';
    status.progress('Listening to the music…', 0.03);
    // The comparison starts when Nonstop has danced the whole song, so that Nonstop has the CPU to itself beside the
    // stage (on two cores both at once drew the stage at a third of the frame rate), or at once when it is shown, but
    // never before Nonstop's first moving frame has been on the stage: its files wait for that frame
    let features: Features | null = null;
    const nonstop = launch(song, 'nonstop', genre, songFeatures, () => startCompare());
    runs.nonstop = nonstop;
    startCompare = () => {
      if (runs.compare || !features || runs.nonstop !== nonstop) return;
      if (nonstop.done || (shown === 'compare' && mayLoadCompare())) runs.compare = launch(song, 'compare', genre, features);
    };
    songFeatures.then(
      (f) => {
        features = f;
        startCompare();
      },
      () => {},
    );
  }

  // song, track, genre, features -> a worker run filling its frame buffer (onStep after each chunk)
  function launch(song: Song, track: Track, genre: string, features: Features | Promise<Features>, onStep: () => void = () => {}): Job {
    const run: Job = { data: new Float32Array(frames * DIM), generated: 0, done: false, error: null, cancel: () => {} };
    const { set, variant } = modelOf(track),
      label = track === 'nonstop' ? 'Nonstop' : COMPARISONS[comparison].label;
    const job = startGeneration(
      { samples: song.audio.samples, sampleRate: song.audio.sampleRate, genre, set, variant, name: song.name, features },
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
            compareMayLoad = true;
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
          else status.say(`${label}: ${err.message}`, 'info');
          warmUp();
        },
      },
    );
    run.cancel = job.cancel;
    return run;
  }

  // track -> shown on the stage and marked in the A/B switch (the comparison's run starts if it may: see dance())
  function show(track: Track): void {
    shown = track;
    if (track === 'compare') startCompare();
    els.showNonstop.classList.toggle('on', track === 'nonstop');
    els.showCompare.classList.toggle('on', track === 'compare');
    els.showNonstop.setAttribute('aria-checked', String(track === 'nonstop'));
    els.showCompare.setAttribute('aria-checked', String(track === 'compare'));
  }

  // comparison -> picked in the A/B's list and named on the page; the current dance's comparison run and its meter
  // track dropped and started afresh (when it may), its worker warming
  function compareWith(id: ComparisonId): void {
    comparison = id;
    els.compare.value = id;
    for (const el of els.compareNames) el.textContent = COMPARISONS[id].label;
    runs.compare?.cancel();
    delete runs.compare;
    meter?.forget('compare');
    warm.compare = false;
    startCompare();
    warmUp();
  }

  // (nothing) -> the comparisons listed in the A/B's picker, the default picked
  function listComparisons(): void {
    for (const [id, c] of Object.entries(COMPARISONS)) {
      const o = document.createElement('option');
      o.value = id;
      o.textContent = c.label;
      els.compare.append(o);
    }
    compareWith(comparison);
  }

  els.dance.addEventListener('click', dance);
  els.genre.addEventListener('change', warmUp);
  els.compare.addEventListener('change', () => {
    if (isComparison(els.compare.value)) compareWith(els.compare.value);
  });
  els.showNonstop.addEventListener('click', () => show('nonstop'));
  els.showCompare.addEventListener('click', () => show('compare'));
  listComparisons();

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
    get comparison() {
      return comparison;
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
    compareWith,
    clip() {
      const run = runs[shown];
      if (!run?.done) throw new Error('The dance is not finished yet.');
      return { frames, fps: FPS, data: run.data };
    },
    stem: () => `${(offered?.song.name ?? 'song').replace(/\.[^.]+$/, '')}-${shown === 'nonstop' ? 'nonstop' : comparison}`,
  };
}
