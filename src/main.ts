// Nonstop page: drop a song -> decode here -> features + generation in a worker (Nonstop and Baseline) -> the avatar
// dances in sync with the audio, the freezing meter runs live -> download BVH / GLB. Test hook: window.__nonstop.
import { Vector3 } from 'three';
import { toBvh } from './export/bvh.ts';
import { loadManifest, type Phase, prepare, songFeatures, startGeneration } from './model/client.ts';
import { type Features, framesForSong, MAX_SECONDS, MIN_SECONDS } from './model/generate.ts';
import type { Manifest, Variant } from './model/manifest.ts';
import { JITTER } from './motion/jitter.ts';
import { DIM } from './motion/motion.ts';
import { restFrame } from './motion/rest.ts';
import { type Dancer, loadAvatar } from './render/avatar.ts';
import { createStage, type Stage } from './render/stage.ts';
import { createStickFigure } from './render/stick.ts';
import { createMeter, type Meter, TRACKS, type Track } from './ui/meter.ts';
import { createPlayer, type Player } from './ui/player.ts';
import { type Filming, wireVideoButton } from './ui/share.ts';
import { audioContext, decodeSong, SONG_TYPES, type Song } from './ui/song.ts';
import { createTimeline } from './ui/timeline.ts';

const FPS = 60;
// track -> the variant it runs: Nonstop runs the manifest's app_variant (the banks that keep the dance alive)
const variantOf = (track: Track): Variant => (track === 'nonstop' ? (manifest?.appVariant ?? 'full') : 'baseline');
const AHEAD = FPS; // frames generated past the playhead before playback resumes

// id -> element (throws if the page lacks it)
const $ = <T extends HTMLElement>(id: string) => {
  const el = document.getElementById(id);
  if (!el) throw new Error(`page: #${id} is missing`);
  return el as T;
};

const ui = {
  stage: $<HTMLCanvasElement>('stage'),
  stageNote: $('stage-note'),
  play: $<HTMLButtonElement>('play'),
  seek: $<HTMLInputElement>('seek'),
  marks: $<HTMLCanvasElement>('marks'),
  clock: $('clock'),
  message: $('message'),
  drop: $('drop'),
  file: $<HTMLInputElement>('file'),
  dropTitle: $('drop-title'),
  dropSub: $('drop-sub'),
  limits: $('limits'),
  genre: $<HTMLSelectElement>('genre'),
  dance: $<HTMLButtonElement>('dance'),
  bar: $('bar'),
  phase: $('phase'),
  showNonstop: $<HTMLButtonElement>('show-nonstop'),
  showBaseline: $<HTMLButtonElement>('show-baseline'),
  rateNonstop: $('rate-nonstop'),
  rateBaseline: $('rate-baseline'),
  meter: $<HTMLCanvasElement>('meter'),
  jitterNonstop: $('jitter-nonstop'),
  jitterBaseline: $('jitter-baseline'),
  dlBvh: $<HTMLButtonElement>('dl-bvh'),
  dlGlb: $<HTMLButtonElement>('dl-glb'),
  avatarFile: $<HTMLInputElement>('avatar-file'),
  dlMine: $<HTMLButtonElement>('dl-mine'),
  dlVideo: $<HTMLButtonElement>('dl-video'),
  videoCancel: $<HTMLButtonElement>('video-cancel'),
  videoStatus: $('video-status'),
};

interface Run {
  data: Float32Array;
  generated: number;
  done: boolean;
  error: string | null;
  cancel: () => void;
}

/** What the page is doing; mirrored in window.__nonstop for tests and `npm run bench`. */
const state = {
  phase: 'idle' as 'idle' | 'loading' | 'decoding' | Phase | 'ready' | 'error',
  error: null as string | null,
  song: null as Song | null,
  early: null as { features: Promise<Features>; cancel(): void } | null, // the song's features, computed on drop
  frames: 0,
  runs: {} as Partial<Record<Track, Run>>,
  shown: 'nonstop' as Track,
  waiting: false, // playback paused because generation is behind
  droppedAt: null as number | null,
  songReadyAt: null as number | null, // decoded and checked: Dance enabled
  danceAt: null as number | null,
  warm: { nonstop: false, baseline: false } as Record<Track, boolean>, // prepared workers waiting for a Dance
  firstFramesAt: null as number | null,
  autoPlayed: false,
  firstMovingFrameAt: null as number | null,
  lastShownFrame: -1,
  grid: null as { bpm: number; meter: number; steady: boolean } | null, // what Nonstop's dance follows (beat time)
};

let manifest: Manifest | null = null;
let stage: Stage | null = null;
let dancer: Dancer | null = null;
let avatarBytes: ArrayBuffer | null = null; // the shipped avatar (SMPL skeleton): what Download GLB writes
let ownAvatar: { bytes: ArrayBuffer; name: string } | null = null; // the user's avatar file, for GLB of my avatar
let meter: Meter | null = null;
let player: Player | null = null;
const rest = restFrame(); // the pose before a dance: identity rotations, feet on the floor
let shownRun: Run | null = null; // the run whose frame the dancer shows
let filming = false; // a video is being rendered on the stage: the playback loop leaves the stage alone

// text, kind -> the message box shown (or hidden for null)
function say(text: string | null, kind: 'error' | 'info' = 'error'): void {
  ui.message.hidden = !text;
  ui.message.textContent = text ?? '';
  ui.message.classList.toggle('info', kind === 'info');
}

// error -> page message, state.phase 'error'
function fail(err: unknown): void {
  const text = err instanceof Error ? err.message : String(err);
  state.phase = 'error';
  state.error = text;
  say(text);
  ui.phase.textContent = 'Stopped.';
  ui.dance.disabled = !state.song || !manifest;
  console.error('[nonstop]', text);
}

// seconds -> m:ss
const mmss = (s: number) => `${Math.floor(s / 60)}:${String(Math.floor(s % 60)).padStart(2, '0')}`;

// phase, fraction -> progress bar and label
function progress(label: string, fraction: number): void {
  ui.bar.style.width = `${Math.round(Math.min(1, Math.max(0, fraction)) * 100)}%`;
  ui.phase.textContent = label;
}

// --- set-up -----------------------------------------------------------------------------------------------------

// (nothing) -> the stage with the avatar (or the stick figure) in its rest pose; a clear note when WebGL is missing
async function setUpStage(): Promise<void> {
  try {
    stage = createStage(ui.stage);
  } catch (e) {
    ui.stageNote.hidden = false;
    ui.stageNote.textContent = (e as Error).message;
    return;
  }
  try {
    const res = await fetch(`${import.meta.env.BASE_URL}avatar.glb`);
    if (!res.ok) throw new Error(`avatar.glb: HTTP ${res.status}`);
    avatarBytes = await res.arrayBuffer();
    setDancer(await loadAvatar(avatarBytes.slice(0), 'avatar.glb'));
  } catch (e) {
    avatarBytes = null;
    setDancer(createStickFigure());
    say(`The avatar could not be loaded (${(e as Error).message}); showing a stick figure.`, 'info');
  }
}

// dancer -> shown on the stage at the current frame
function setDancer(d: Dancer): void {
  dancer = d;
  stage?.setDancer(d);
  d.pose(rest, 0);
  shownRun = null;
  stage?.invalidate();
}

// (nothing) -> manifest genres in the picker, thresholds into the meter; a clear message when models are missing
async function setUpModels(): Promise<void> {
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
    ui.genre.append(o);
  }
  meter = createMeter(ui.meter, manifest.freezing);
  warmUp();
}

// (nothing) -> Nonstop's, then Baseline's worker loading this genre's models in the background, so a Dance starts
// at once (not while a dance is generating: the runs call it again when they end)
function warmUp(): void {
  if (
    !manifest ||
    TRACKS.some((t) => {
      const r = state.runs[t];
      return r && !r.done && !r.error;
    })
  )
    return;
  const genre = ui.genre.value || 'all';
  const ready = (t: Track) => () => {
    if (ui.genre.value === genre) state.warm[t] = true;
  };
  state.warm.nonstop = state.warm.baseline = false;
  prepare(genre, variantOf('nonstop'))
    .then(ready('nonstop'))
    .then(() => prepare(genre, 'baseline'))
    .then(ready('baseline'))
    .catch(() => {}); // a failure shows on Dance
}

// --- song in ----------------------------------------------------------------------------------------------------

// file -> decoded song ready to dance, or a message
async function takeSong(file: File): Promise<void> {
  state.droppedAt = performance.now();
  stopAll();
  state.early?.cancel();
  state.early = null;
  state.song = null;
  state.error = null;
  say(null);
  ui.dance.disabled = true;
  ui.dropTitle.textContent = file.name;
  ui.dropSub.textContent = 'decoding…';
  ui.drop.classList.add('loaded');
  state.phase = 'decoding';
  progress('Decoding the song…', 0.02);
  try {
    const song = await decodeSong(file);
    const d = song.audio.duration;
    if (d < MIN_SECONDS) throw new Error(`${file.name}: the song is ${d.toFixed(2)} s long; Nonstop needs at least ${MIN_SECONDS} s`);
    if (d > MAX_SECONDS) throw new Error(`${file.name}: the song is ${(d / 60).toFixed(1)} min long; the limit is ${MAX_SECONDS / 60} min`);
    state.song = song;
    // features start now, while the user picks a style and presses Dance
    state.early = songFeatures(song.audio.samples, song.audio.sampleRate, song.name);
    warmUp();
    ui.dropSub.textContent = `${mmss(d)} · ${song.audio.channels === 1 ? 'mono' : `${song.audio.channels} channels`}`;
    state.phase = 'idle';
    progress('Ready: press Dance.', 0);
    ui.dance.disabled = !manifest;
    player = createPlayer(audioContext(), song.buffer);
    player.onended = () => {
      ui.play.textContent = '▶';
    };
    ui.clock.textContent = `0:00 / ${mmss(d)}`;
    state.songReadyAt = performance.now();
  } catch (e) {
    ui.dropSub.textContent = 'could not use this file';
    fail(e);
  }
}

// --- generation -------------------------------------------------------------------------------------------------

// starts the current dance's Baseline run unless it has started (set by dance(); choosing Baseline calls it)
let startBaseline: () => void = () => {};

// (nothing) -> Nonstop generating, then Baseline; playback starts once Nonstop's first steps are there
function dance(): void {
  const song = state.song;
  if (!song || !manifest) return;
  audioContext(); // resume inside the click, so audio may start later
  stopAll();
  say(null);
  state.error = null;
  state.danceAt = performance.now();
  state.warm.nonstop = state.warm.baseline = false; // the runs take the prepared workers
  state.firstFramesAt = state.firstMovingFrameAt = null;
  state.autoPlayed = false;
  state.lastShownFrame = -1;
  state.frames = framesForSong(song.audio.samples.length, song.audio.sampleRate, FPS);
  meter?.reset(song.audio.duration);
  player?.seek(0);
  ui.dlBvh.disabled = ui.dlGlb.disabled = ui.dlMine.disabled = ui.dlVideo.disabled = true;
  const genre = ui.genre.value || 'all';
  state.phase = 'features';
  progress('Listening to the music…', 0.03);
  // Baseline starts when Nonstop has danced the whole song, so that Nonstop has the CPU to itself beside the stage
  // (on two cores both at once drew the stage at a third of the frame rate), or at once when Baseline is chosen
  let features: Features | null = null;
  let baselineStarted = false;
  const early = state.early?.features;
  const begin = () => {
    if (baselineStarted || !features || state.runs.nonstop !== nonstop.run) return;
    baselineStarted = true;
    state.runs.baseline = launch('baseline', genre, features).run;
  };
  const nonstop = launch('nonstop', genre, early, () => {
    if (nonstop.run.done) begin();
  });
  state.runs.nonstop = nonstop.run;
  startBaseline = begin;
  (early ?? nonstop.featuresReady).then(
    (f) => {
      features = f;
      if (state.shown === 'baseline' || nonstop.run.done) begin();
    },
    () => {},
  );
}

// track -> a worker run filling its frame buffer (onStep after each chunk); resolves its features for the other variant
function launch(track: Track, genre: string, features: Features | Promise<Features> | undefined, onStep: () => void = () => {}) {
  const song = state.song!;
  const run: Run = { data: new Float32Array(state.frames * DIM), generated: 0, done: false, error: null, cancel: () => {} };
  let gotFeatures: (f: { data: Float32Array; frames: number } | null) => void = () => {};
  const featuresReady = new Promise<{ data: Float32Array; frames: number } | null>((r) => (gotFeatures = r));
  const job = startGeneration(
    { samples: song.audio.samples, sampleRate: song.audio.sampleRate, genre, variant: variantOf(track), name: song.name, features },
    {
      onProgress(phase, done, total) {
        if (track !== 'nonstop') return;
        if (phase === 'features') {
          state.phase = 'features';
          progress('Listening to the music…', 0.03 + 0.27 * (total ? done / total : 0));
        }
        if (phase === 'models') {
          state.phase = 'models';
          progress('Loading the dance models…', 0.32);
        }
        if (phase === 'generate') {
          state.phase = 'generate';
          progress(`Dancing ahead: ${Math.round((100 * done) / Math.max(1, total))}%`, 0.35 + 0.65 * (total ? done / total : 0));
        }
      },
      onFeatures(data, frames) {
        gotFeatures({ data, frames });
      },
      onGrid(g) {
        if (track !== 'nonstop') return;
        state.grid = g;
        if (!g.steady) say('No clear beat in this song: Nonstop dances to a steady 120 BPM instead.', 'info');
      },
      onFrames(start, data) {
        const n = Math.min(data.length / DIM, state.frames - start);
        if (n <= 0) return;
        run.data.set(data.subarray(0, n * DIM), start * DIM);
        run.generated = Math.max(run.generated, start + n);
        meter?.add(track, run.data, 0, run.generated);
        if (track === 'nonstop' && state.firstFramesAt === null) state.firstFramesAt = performance.now();
        // start playing once the first generated step (past the seed) is there
        if (track === 'nonstop' && !state.autoPlayed && run.generated > (manifest?.past ?? 0)) {
          state.autoPlayed = true;
          if (player && !player.playing) {
            player.play();
            ui.play.textContent = '❚❚';
          }
        }
        ui.play.disabled = ui.seek.disabled = false;
        onStep();
      },
      onDone() {
        run.done = true;
        run.generated = state.frames;
        gotFeatures(null);
        if (track === 'nonstop') {
          state.phase = 'ready';
          progress('Done: the whole song is danced.', 1);
          ui.dlBvh.disabled = ui.dlGlb.disabled = ui.dlMine.disabled = ui.dlVideo.disabled = false;
          if (!state.autoPlayed && player && !player.playing) {
            state.autoPlayed = true;
            player.play();
            ui.play.textContent = '❚❚';
          }
        }
        onStep();
        warmUp();
      },
      onError(err) {
        run.error = err.message;
        gotFeatures(null);
        if (track === 'nonstop' || state.shown === track) fail(err);
        else say(`Baseline: ${err.message}`, 'info');
        warmUp();
      },
    },
  );
  run.cancel = job.cancel;
  return { run, featuresReady };
}

// (nothing) -> every run cancelled, playback stopped
function stopAll(): void {
  for (const t of TRACKS) state.runs[t]?.cancel();
  state.runs = {};
  player?.pause();
  state.waiting = false;
}

// --- playback loop ----------------------------------------------------------------------------------------------

const UI_EVERY_MS = 100; // clock, seek bar, meter and rates redraw at most 10 times a second (and only on change)
let uiAt = -Infinity;
let uiKey = '';
const cost = { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: 0 }; // main-thread cost (test/bench hook)

// rAF time -> the dancer posed at the playhead, the panel redrawn (throttled), the stage drawn if anything changed
function tick(now: number): void {
  requestAnimationFrame(tick);
  if (filming) return;
  const c0 = performance.now();
  showFrame();
  const c1 = performance.now();
  if (now - uiAt >= UI_EVERY_MS) {
    uiAt = now;
    drawPanel();
  }
  const c2 = performance.now();
  stage?.render();
  cost.frames++;
  cost.poseMs += c1 - c0;
  cost.uiMs += c2 - c1;
  cost.stageMs += performance.now() - c2;
}

// (nothing) -> the frame under the playhead on the dancer (posed only when it changed); playback held while behind
function showFrame(): void {
  const run = state.runs[state.shown];
  if (!run || run.generated === 0 || !dancer) return;
  const t = player?.time() ?? 0;
  const frame = Math.min(Math.floor(t * FPS), state.frames - 1);
  hold(run, frame);
  const show = Math.min(frame, run.generated - 1);
  if (show !== state.lastShownFrame || run !== shownRun) {
    dancer.pose(run.data, show);
    stage?.invalidate();
    shownRun = run;
  }
  if (show !== state.lastShownFrame && player?.playing && state.lastShownFrame >= 0 && state.firstMovingFrameAt === null) {
    state.firstMovingFrameAt = performance.now();
  }
  state.lastShownFrame = show;
}

// element, text -> textContent set only when it differs (no needless relayout)
function setText(el: HTMLElement, text: string): void {
  if (el.textContent !== text) el.textContent = text;
}

// (nothing) -> clock, seek bar, meter plot and rates redrawn when what they show changed
function drawPanel(): void {
  const run = state.runs[state.shown];
  const t = player?.time() ?? 0;
  const duration = state.song?.audio.duration ?? 0;
  const nw = meter ? `${meter.windows('nonstop').length},${meter.windows('baseline').length}` : '';
  const key = `${Math.round(t * 10)}|${duration}|${run?.generated ?? -1}|${state.shown}|${!!state.runs.baseline}|${nw}|${state.frames}`;
  if (key === uiKey) return;
  uiKey = key;
  cost.panelDraws++;
  setText(ui.clock, `${mmss(t)} / ${mmss(duration)}`);
  timeline.setTime(t, duration || 1);
  if (run) timeline.draw(run.generated / Math.max(1, state.frames), meter?.windows(state.shown) ?? [], state.frames);
  if (!meter) return;
  meter.draw(t, state.shown, !!state.runs.baseline);
  for (const tr of TRACKS) {
    const el = tr === 'nonstop' ? ui.rateNonstop : ui.rateBaseline;
    setText(el, meter.windows(tr).length ? `${(meter.rate(tr) * 100).toFixed(1)}%` : '–');
    // jitter over the last seconds up to the playhead; red above the ground truth's band
    const jel = tr === 'nonstop' ? ui.jitterNonstop : ui.jitterBaseline,
      j = meter.jitter(tr, t);
    setText(jel, j === null ? '–' : j.toFixed(2));
    jel.classList.toggle('rough', j !== null && j > JITTER.truthBand[1]);
  }
}

// run, wanted frame -> pause while the frame is not generated yet, resume once AHEAD frames are ready
function hold(run: Run, frame: number): void {
  if (!player) return;
  if (player.playing && frame >= run.generated && !run.done) {
    player.pause();
    state.waiting = true;
    ui.phase.textContent = 'Waiting for the dance to catch up…';
  } else if (state.waiting && (run.done || run.generated > frame + AHEAD || run.error)) {
    state.waiting = false;
    if (!run.error) player.play();
  }
}

// --- controls ---------------------------------------------------------------------------------------------------

const timeline = createTimeline(ui.seek, ui.marks, (s) => player?.seek(s));

function togglePlay(): void {
  if (!player || filming) return; // while a video is filmed the stage belongs to it
  audioContext();
  if (player.playing || state.waiting) {
    player.pause();
    state.waiting = false;
    ui.play.textContent = '▶';
  } else {
    player.play();
    ui.play.textContent = '❚❚';
  }
}

function show(track: Track): void {
  state.shown = track;
  if (track === 'baseline') startBaseline();
  ui.showNonstop.classList.toggle('on', track === 'nonstop');
  ui.showBaseline.classList.toggle('on', track === 'baseline');
  ui.showNonstop.setAttribute('aria-checked', String(track === 'nonstop'));
  ui.showBaseline.setAttribute('aria-checked', String(track === 'baseline'));
}

// blob, name -> a download of it
function save(blob: Blob, name: string): void {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10_000);
}

// shown track -> its whole clip (or throws when not finished)
function shownClip() {
  const run = state.runs[state.shown];
  if (!run?.done) throw new Error('The dance is not finished yet.');
  return { frames: state.frames, fps: 60 as const, data: run.data };
}

const stem = () => `${(state.song?.name ?? 'song').replace(/\.[^.]+$/, '')}-${state.shown}`;

async function downloadBvh(): Promise<void> {
  try {
    save(new Blob([toBvh(shownClip(), { source: stem() })], { type: 'text/plain' }), `${stem()}.bvh`);
  } catch (e) {
    say((e as Error).message);
  }
}

async function downloadGlb(): Promise<void> {
  ui.dlGlb.disabled = true;
  try {
    const { avatarScene, toGlb } = await import('./export/glb.ts'); // the exporter loads on first use
    const scene = avatarBytes ? await avatarScene(avatarBytes.slice(0)) : undefined;
    save(new Blob([await toGlb(shownClip(), scene, stem())], { type: 'model/gltf-binary' }), `${stem()}.glb`);
  } catch (e) {
    say((e as Error).message);
  }
  ui.dlGlb.disabled = false;
}

// shown dance + the user's avatar file -> a download of that avatar (loaded afresh) dancing it
async function downloadMine(): Promise<void> {
  if (!ownAvatar) return;
  ui.dlMine.disabled = true;
  try {
    const { toAvatarGlb } = await import('./export/glb.ts');
    const avatar = await loadAvatar(ownAvatar.bytes.slice(0), ownAvatar.name);
    const name = `${stem()}-${ownAvatar.name.replace(/\.[^.]+$/, '')}`;
    save(new Blob([await toAvatarGlb(shownClip(), avatar, name)], { type: 'model/gltf-binary' }), `${name}.glb`);
  } catch (e) {
    say((e as Error).message);
  }
  ui.dlMine.disabled = false;
}

// shown track -> its finished dance filmed on the stage at the page's camera, with the song (playback paused)
function filmShown(): Filming {
  const clip = shownClip();
  const song = state.song,
    st = stage,
    d = dancer;
  if (!song || !st || !d) throw new Error('There is no dance on the stage to film (WebGL is not available).');
  player?.pause();
  state.waiting = false;
  ui.play.textContent = '▶';
  filming = true;
  const buffer = song.buffer;
  return {
    audio: { channels: Array.from({ length: buffer.numberOfChannels }, (_, c) => buffer.getChannelData(c)), sampleRate: buffer.sampleRate },
    duration: buffer.duration,
    name: stem(),
    render(t) {
      d.pose(clip.data, Math.min(Math.floor(t * clip.fps + 1e-6), clip.frames - 1));
      st.invalidate();
      st.render();
      return ui.stage;
    },
    end() {
      filming = false;
      state.lastShownFrame = -1;
      shownRun = null; // the playback loop poses the playhead's frame again
      st.invalidate();
      const run = state.runs.nonstop;
      ui.dlVideo.disabled = !run?.done;
    },
  };
}

const AVATAR_FILE = /\.(glb|gltf|vrm|fbx)$/i; // dropped files read as an avatar, not a song

async function takeAvatar(file: File): Promise<void> {
  try {
    const bytes = await file.arrayBuffer();
    if (bytes.byteLength === 0) throw new Error(`${file.name}: the file is empty`);
    const d = await loadAvatar(bytes.slice(0), file.name);
    ownAvatar = { bytes, name: file.name };
    ui.dlMine.hidden = false;
    ui.dlMine.disabled = ui.dlGlb.disabled; // ready when the dance is
    setDancer(d);
    say(`${file.name}: your avatar is dancing.`, 'info');
  } catch (e) {
    say((e as Error).message);
  }
}

function wire(): void {
  ui.limits.textContent = `${MIN_SECONDS} s to ${MAX_SECONDS / 60} min`;
  ui.file.accept = [...SONG_TYPES, 'audio/*'].join(',');
  ui.file.addEventListener('change', () => {
    const f = ui.file.files?.[0];
    if (f) void takeSong(f);
    ui.file.value = '';
  });
  for (const ev of ['dragenter', 'dragover'] as const) {
    window.addEventListener(ev, (e) => {
      e.preventDefault();
      ui.drop.classList.add('over');
    });
  }
  window.addEventListener('dragleave', (e) => {
    if (e.target === ui.drop || !e.relatedTarget) ui.drop.classList.remove('over');
  });
  window.addEventListener('drop', (e) => {
    e.preventDefault();
    ui.drop.classList.remove('over');
    const f = e.dataTransfer?.files?.[0];
    if (!f) {
      say('Nothing to use in what was dropped: drop an audio file.');
      return;
    }
    if (AVATAR_FILE.test(f.name)) void takeAvatar(f);
    else void takeSong(f);
  });
  ui.dance.addEventListener('click', dance);
  ui.genre.addEventListener('change', warmUp);
  ui.play.addEventListener('click', togglePlay);
  ui.showNonstop.addEventListener('click', () => show('nonstop'));
  ui.showBaseline.addEventListener('click', () => show('baseline'));
  ui.dlBvh.addEventListener('click', () => void downloadBvh());
  ui.dlGlb.addEventListener('click', () => void downloadGlb());
  ui.dlMine.addEventListener('click', () => void downloadMine());
  wireVideoButton({ button: ui.dlVideo, cancel: ui.videoCancel, status: ui.videoStatus }, filmShown, say, save);
  ui.avatarFile.addEventListener('change', () => {
    const f = ui.avatarFile.files?.[0];
    if (f) void takeAvatar(f);
    ui.avatarFile.value = '';
  });
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space' && e.target === document.body) {
      e.preventDefault();
      togglePlay();
    }
  });
}

// --- test / bench hook ------------------------------------------------------------------------------------------

/** object, names of state's fields -> the object with those fields as read-only properties that read state live. */
function liveState<T extends object, K extends keyof typeof state>(o: T, keys: readonly K[]): T & { readonly [P in K]: (typeof state)[P] } {
  for (const k of keys) Object.defineProperty(o, k, { get: () => state[k], enumerable: true });
  return o as T & { readonly [P in K]: (typeof state)[P] };
}
const pelvis = new Vector3();
const hook = liveState(
  {
    get generated() {
      return { nonstop: state.runs.nonstop?.generated ?? 0, baseline: state.runs.baseline?.generated ?? 0 };
    },
    get done() {
      return { nonstop: !!state.runs.nonstop?.done, baseline: !!state.runs.baseline?.done };
    },
    get time() {
      return player?.time() ?? 0;
    },
    get playing() {
      return !!player?.playing;
    },
    get shownFrame() {
      return state.lastShownFrame;
    },
    get freezing() {
      return meter
        ? {
            nonstop: meter.rate('nonstop'),
            baseline: meter.rate('baseline'),
            windows: { nonstop: meter.windows('nonstop').length, baseline: meter.windows('baseline').length },
          }
        : null;
    },
    /** main-thread cost since the last read: frames, panel redraws, ms in posing / panel / stage.render, seconds */
    get frameCost() {
      const now = performance.now(),
        r = { ...cost, seconds: (now - cost.since) / 1000 };
      Object.assign(cost, { frames: 0, panelDraws: 0, poseMs: 0, uiMs: 0, stageMs: 0, since: now });
      return r;
    },
    get quality() {
      return stage?.quality ?? null;
    },
    get warm() {
      return { ...state.warm };
    },
    get dancer() {
      return dancer?.kind ?? null;
    },
    get webgl() {
      return !!stage;
    },
    get pelvis() {
      return dancer ? dancer.pelvis(pelvis).toArray() : null;
    },
    showDancer(v: boolean) {
      stage?.showDancer(v);
      stage?.render();
    },
    play() {
      if (player && !player.playing) togglePlay();
    },
    pause() {
      if (player?.playing) togglePlay();
    },
    seek(s: number) {
      player?.seek(s);
    },
    show,
  },
  ['phase', 'error', 'frames', 'waiting', 'shown', 'danceAt', 'firstFramesAt', 'firstMovingFrameAt', 'droppedAt', 'songReadyAt', 'grid'] as const,
);
declare global {
  interface Window {
    __nonstop: typeof hook;
  }
}
window.__nonstop = hook;

wire();
requestAnimationFrame(tick);
state.phase = 'loading';
Promise.all([setUpStage(), setUpModels()]).then(() => {
  if (state.phase === 'loading') state.phase = 'idle';
});
