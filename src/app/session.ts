// The dance session: the manifest's genres in the picker and its thresholds in the live meter, the comparisons of the
// A/B in theirs (src/app/comparisons.ts), workers warmed for the picked genre, and on Dance: Nonstop generating
// through src/model/client.ts, then the comparison (see dance() for when), each run (src/app/track-run.ts) filling its
// frame buffer and feeding the meter, the progress bar following Nonstop, playback starting once Nonstop's first steps are there.
// createSession(elements, status, playback, onDanced) -> Session.

import type { Features } from '../audio/features.ts';
import type { BeatGrid } from '../audio/grid.ts';
import type { ModelSet } from '../model/assets.ts';
import { loadManifest, prepare } from '../model/client.ts';
import { framesForSong, type GenreChoice, resolveGenre, songGrid } from '../model/generate.ts';
import { AUTO, danceGenres } from '../model/genres.ts';
import type { Manifest, Variant } from '../model/manifest.ts';
import { FPS, type MotionClip } from '../motion/motion.ts';
import { createMeter, type Meter, TRACKS, type Track } from '../ui/meter.ts';
import { audioContext, type Song } from '../ui/song.ts';
import { COMPARISONS, type ComparisonId, DEFAULT_COMPARISON, isComparison } from './comparisons.ts';
import type { DanceView } from './dance-view.ts';
import type { PageElements } from './dom.ts';
import type { Playback } from './playback.ts';
import type { TakenSong } from './song.ts';
import type { Status } from './status.ts';
import { type Job, launchRun, type RunContext } from './track-run.ts';

export interface Session extends DanceView {
  /** the song Dance dances (null while there is none) */
  readonly song: Song | null;
  readonly danceAt: number | null;
  /** when Nonstop's first frames arrived */
  readonly firstFramesAt: number | null;
  /** what Nonstop's dance follows (beat time), from its last run */
  readonly grid: Pick<BeatGrid, 'bpm' | 'meter' | 'clearBeat'> | null;
  /** the genre Nonstop's last run danced (Auto's pick and why) */
  readonly genre: GenreChoice | null;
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

/** The session's state: what its steps read and change, and what each run reads of it (RunContext). */
interface State extends RunContext {
  els: Elements;
  manifest: Manifest | null;
  meter: Meter | null;
  offered: TakenSong | null;
  runs: Partial<Record<Track, Job>>;
  frames: number;
  shown: Track;
  comparison: ComparisonId;
  warm: Record<Track, boolean>;
  danceAt: number | null;
  startCompare: () => void; // the current dance's comparison run, once it may start (see dance())
}

/** The session behind `els`; `onDanced(done)` hears when a dance starts (false) and when Nonstop's is whole (true). */
export function createSession(els: Elements, status: Status, playback: Playback, onDanced: (done: boolean) => void): Session {
  const st: State = {
    els,
    status,
    playback,
    onDanced,
    manifest: null,
    meter: null,
    offered: null,
    runs: {},
    frames: 0,
    shown: 'nonstop',
    comparison: DEFAULT_COMPARISON,
    warm: { nonstop: false, compare: false },
    grid: null,
    genre: null,
    danceAt: null,
    firstFramesAt: null,
    autoPlayed: false,
    startCompare: () => {},
    // Nonstop's first moving frame has been on the stage (or a Nonstop dance is whole): until then no file of the
    // comparison is fetched, so Nonstop's first moving frame waits for its own files alone
    compareMayLoad: false,
    warmUp: () => warmUp(st),
    showGenre: (g) => showGenre(els.genre, g),
    fail: (err) => fail(st, err),
  };
  els.dance.addEventListener('click', () => dance(st));
  els.genre.addEventListener('change', () => warmUp(st));
  els.compare.addEventListener('change', () => {
    if (isComparison(els.compare.value)) compareWith(st, els.compare.value);
  });
  els.showNonstop.addEventListener('click', () => show(st, 'nonstop'));
  els.showCompare.addEventListener('click', () => show(st, 'compare'));
  listComparisons(st);
  return sessionOf(st);
}

// state -> whether the comparison's files may load now (once Nonstop has moved on the stage, it stays so)
const mayLoadCompare = (st: State) => (st.compareMayLoad ||= st.playback.firstMovingFrameAt !== null);

// (state, track) -> the model set and variant it runs: Nonstop runs models/ app_variant (the banks that keep the
// dance alive), the other track the chosen comparison
function modelOf(st: State, track: Track): { set: ModelSet; variant: Variant } {
  return track === 'nonstop' ? { set: 'models', variant: st.manifest?.appVariant ?? 'full' } : COMPARISONS[st.comparison];
}

// state -> Dance usable when there is a song and the models
function refreshDance(st: State): void {
  st.els.dance.disabled = !st.offered || !st.manifest;
}

// (state, error) -> the page stopped with its message
function fail(st: State, err: unknown): void {
  st.status.fail(err);
  refreshDance(st);
}

// state -> every run cancelled, playback stopped
function stop(st: State): void {
  for (const t of TRACKS) st.runs[t]?.cancel();
  st.runs = {};
  st.playback.stop();
}

// state -> Nonstop's, then the comparison's worker loading this genre's models in the background, so a Dance
// starts at once (not while a dance is generating: the runs call it again when they end); the comparison's only
// once Nonstop has moved on the stage
function warmUp(st: State): void {
  if (!st.manifest || running(st)) return;
  const { els, warm } = st;
  const genre = els.genre.value || AUTO,
    compared = st.comparison;
  const ready = (t: Track) => () => {
    if (els.genre.value === genre && (t === 'nonstop' || st.comparison === compared)) warm[t] = true;
  };
  const load = (t: Track) => async () => {
    const m = modelOf(st, t);
    const g = t === 'nonstop' ? await autoPick(st, genre) : genre;
    if (running(st)) return; // a Dance came first and took the worker: it loads what it needs itself
    await prepare(g, m.set, m.variant);
    ready(t)();
  };
  warm.nonstop = warm.compare = false;
  const nonstop = load('nonstop')();
  (mayLoadCompare(st) ? nonstop.then(load('compare')) : nonstop).catch(() => {}); // a failure shows on Dance
}

// state -> whether a run is generating
function running(st: State): boolean {
  return TRACKS.some((t) => {
    const r = st.runs[t];
    return r && !r.done && !r.error;
  });
}

// state, genre picked -> the genre to warm: Auto's pick once the song's features are there (what the dance will
// resolve it to, so its pack is fetched before Dance), else as picked
async function autoPick(st: State, genre: string): Promise<string> {
  if (genre !== AUTO || !st.offered || !st.manifest) return genre;
  const f = await st.offered.features;
  return resolveGenre(st.manifest, AUTO, f, songGrid(f, st.manifest.fps)).genre;
}

// state -> Nonstop generating, then the comparison; playback starts once Nonstop's first steps are there
function dance(st: State): void {
  if (!st.offered || !st.manifest) return;
  const { song, features: songFeatures } = st.offered;
  audioContext(); // resume inside the click, so audio may start later
  stop(st);
  st.status.clear();
  st.danceAt = performance.now();
  st.warm.nonstop = st.warm.compare = false; // the runs take the prepared workers
  st.firstFramesAt = null;
  st.autoPlayed = false;
  st.playback.rewind();
  st.frames = framesForSong(song.audio.samples.length, song.audio.sampleRate, st.manifest.fps);
  st.meter?.reset(song.audio.duration);
  st.onDanced(false);
  const genre = st.els.genre.value || AUTO;
  st.status.phase = 'features';
  st.status.progress('Listening to the music…', 0.03);
  // The comparison starts when Nonstop has danced the whole song, so that Nonstop has the CPU to itself beside the
  // stage (on two cores both at once drew the stage at a third of the frame rate), or at once when it is shown, but
  // never before Nonstop's first moving frame has been on the stage: its files wait for that frame
  let features: Features | null = null;
  const nonstop = launch(st, song, 'nonstop', genre, songFeatures, () => st.startCompare());
  st.runs.nonstop = nonstop;
  st.startCompare = () => {
    if (st.runs.compare || !features || st.runs.nonstop !== nonstop) return;
    if (nonstop.done || (st.shown === 'compare' && mayLoadCompare(st))) st.runs.compare = launch(st, song, 'compare', genre, features);
  };
  songFeatures.then(
    (f) => {
      features = f;
      st.startCompare();
    },
    () => {},
  );
}

// (state, song, track, genre, features) -> a worker run of that track's models filling its frame buffer
function launch(st: State, song: Song, track: Track, genre: string, features: Features | Promise<Features>, onStep?: () => void): Job {
  const { set, variant } = modelOf(st, track),
    label = track === 'nonstop' ? 'Nonstop' : COMPARISONS[st.comparison].label;
  return launchRun(st, song, { track, genre, set, variant, label }, features, onStep);
}

// (state, track) -> shown on the stage and marked in the A/B switch (the comparison's run starts if it may: see dance())
function show(st: State, track: Track): void {
  const { els } = st;
  st.shown = track;
  if (track === 'compare') st.startCompare();
  els.showNonstop.classList.toggle('on', track === 'nonstop');
  els.showCompare.classList.toggle('on', track === 'compare');
  els.showNonstop.setAttribute('aria-checked', String(track === 'nonstop'));
  els.showCompare.setAttribute('aria-checked', String(track === 'compare'));
}

// (state, comparison) -> picked in the A/B's list and named on the page; the current dance's comparison run and its
// meter track dropped and started afresh (when it may), its worker warming
function compareWith(st: State, id: ComparisonId): void {
  const { els } = st;
  st.comparison = id;
  els.compare.value = id;
  for (const el of els.compareNames) el.textContent = COMPARISONS[id].label;
  st.runs.compare?.cancel();
  delete st.runs.compare;
  st.meter?.forget('compare');
  st.warm.compare = false;
  st.startCompare();
  warmUp(st);
}

// state -> the comparisons listed in the A/B's picker, the default picked
function listComparisons(st: State): void {
  for (const [id, c] of Object.entries(COMPARISONS)) {
    const o = document.createElement('option');
    o.value = id;
    o.textContent = c.label;
    st.els.compare.append(o);
  }
  compareWith(st, st.comparison);
}

// picker, the genre a run dances -> Auto's option names Auto's last pick, and its title says why
function showGenre(picker: HTMLSelectElement, g: GenreChoice): void {
  const auto = picker.querySelector<HTMLOptionElement>(`option[value="${AUTO}"]`);
  if (!auto || g.asked !== AUTO) return;
  auto.textContent = `Auto (${g.genre})`;
  auto.title = `Auto picked ${g.genre}: ${g.why}`;
}

// state -> the manifest loaded: genres in the picker, the meter, workers warming; a clear message when models are missing
async function setUp(st: State): Promise<void> {
  let manifest: Manifest;
  try {
    manifest = st.manifest = await loadManifest();
  } catch (e) {
    fail(st, new Error(`The dance models could not be loaded: ${(e as Error).message}`));
    return;
  }
  // exactly the genres that have units (Auto, the first option, is in the page already)
  for (const g of danceGenres(manifest)) {
    const o = document.createElement('option');
    o.value = g;
    o.textContent = g;
    st.els.genre.append(o);
  }
  st.meter = createMeter(st.els.meter, manifest.freezing);
  warmUp(st);
}

// state -> the Session over it
function sessionOf(st: State): Session {
  return {
    get fps() {
      return st.manifest?.fps ?? FPS;
    },
    get frames() {
      return st.frames;
    },
    get duration() {
      return st.offered?.song.audio.duration ?? 0;
    },
    get shown() {
      return st.shown;
    },
    get meter() {
      return st.meter;
    },
    run: (track) => st.runs[track],
    get song() {
      return st.offered?.song ?? null;
    },
    get danceAt() {
      return st.danceAt;
    },
    get firstFramesAt() {
      return st.firstFramesAt;
    },
    get grid() {
      return st.grid;
    },
    get genre() {
      return st.genre;
    },
    get warm() {
      return st.warm;
    },
    get comparison() {
      return st.comparison;
    },
    setUp: () => setUp(st),
    offer(taken) {
      if (!taken) stop(st);
      st.offered = taken;
      if (taken) warmUp(st);
      refreshDance(st);
    },
    show: (track) => show(st, track),
    compareWith: (id) => compareWith(st, id),
    clip() {
      const run = st.runs[st.shown];
      if (!run?.done) throw new Error('The dance is not finished yet.');
      return { frames: st.frames, fps: FPS, data: run.data };
    },
    stem: () => `${(st.offered?.song.name ?? 'song').replace(/\.[^.]+$/, '')}-${st.shown === 'nonstop' ? 'nonstop' : st.comparison}`,
  };
}
