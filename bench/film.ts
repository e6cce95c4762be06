// Film a song in the page and score the film against the song's beats: does the dancer on screen step on the beat?
//
//   npm run film -- song.mp3 [--seconds 30] [--start 0] [--out film/]
//   npm run film -- song.mp3 --video film/song-nonstop.webm [...]   # score a film already made (steps 1, 3-5)
//
// 1. cut:   [start, start + seconds) of the song -> <out>/song.wav (ffmpeg)
// 2. film:  the production build (vite build + preview), headless Debian chromium: drop the song, Dance, pause,
//           Download video -> <out>/song-nonstop.webm, exactly what a user downloads
// 3. beats: the song's grid as the page reads it (decode-node, computeFeatures: its grid)
// 4. score: the film's motion energy (mean absolute change of 320 x 180 grey pixels from one video frame to the next)
//           through quality.py's beat locking (nonstop.eval.film_score): its local minima over +-1/6 s from 3 s on (the
//           dancer's still moments), their phase locking to the song's beats, to the same beats at 1.15x spacing (the
//           control), and the level random phases exceed 1% of the time
// 5. look:  <out>/beats.png: the frames at 12 consecutive beats from 10 s on (the middle third, where the camera
//           keeps the dancer), in one strip
// Writes <out>/film.json and prints it. Needs /usr/bin/chromium, ffmpeg and .venv (tools/setup.sh installs them).

import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { decodeAudioFile } from '../src/audio/decode-node.ts';
import { computeFeatures } from '../src/audio/features.ts';
import { openBuiltPage } from './built-page.ts';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const FILM_FPS = 30; // the page's video frame rate
const W = 320,
  H = 180; // the grey frames the motion energy is read from

interface Args {
  song: string;
  video: string; // a film to score instead of filming one
  seconds: number;
  start: number;
  out: string;
}

// argv -> options; throws a usage error
function parseArgs(argv: string[]): Args {
  const a: Args = { song: '', video: '', seconds: 30, start: 0, out: 'film' };
  for (let i = 0; i < argv.length; i++) {
    const x = argv[i];
    if (x === '--seconds') a.seconds = Number(argv[++i]);
    else if (x === '--start') a.start = Number(argv[++i]);
    else if (x === '--out') a.out = argv[++i] ?? '';
    else if (x === '--video') a.video = argv[++i] ?? '';
    else if (x.startsWith('--')) throw new Error(`unknown option ${x}`);
    else a.song = x;
  }
  if (!a.song || !a.out || !(a.seconds >= 8) || !(a.start >= 0))
    throw new Error('usage: npm run film -- SONG [--seconds S >= 8] [--start S] [--out DIR] [--video FILM]');
  return a;
}

/** 1. song, start, seconds, out -> <out>/song.wav, that stretch of the song (44.1 kHz stereo PCM) */
function cut(song: string, start: number, seconds: number, out: string): string {
  const wav = join(out, 'song.wav');
  execFileSync('ffmpeg', ['-v', 'error', '-y', '-ss', String(start), '-t', String(seconds), '-i', song, '-ar', '44100', '-ac', '2', wav]);
  return wav;
}

/** 2. wav, out -> the page's Download video of its dance, saved in out; and the page's status line */
async function film(wav: string, out: string): Promise<{ video: string; status: string }> {
  const built = await openBuiltPage('nonstop-film-');
  try {
    const page = await built.ctx.newPage();
    page.on('pageerror', (e) => console.error('pageerror:', e.message));
    await page.goto(built.url);
    const until = (fn: () => unknown, ms: number) => page.waitForFunction(fn, undefined, { polling: 100, timeout: ms });
    await until(() => window.__nonstop && window.__nonstop.phase !== 'loading', 60_000);
    await page.setInputFiles('#file', wav);
    await until(() => !(document.getElementById('dance') as HTMLButtonElement).disabled || window.__nonstop.error, 60_000);
    await page.click('#dance');
    await until(() => window.__nonstop.phase === 'ready' || window.__nonstop.error, 600_000);
    const error = await page.evaluate(() => window.__nonstop.error);
    if (error) throw new Error(`the page failed: ${error}`);
    await page.evaluate(() => window.__nonstop.pause());
    const [download] = await Promise.all([page.waitForEvent('download', { timeout: 1_200_000 }), page.click('#dl-video')]);
    const video = join(out, download.suggestedFilename());
    await download.saveAs(video);
    const status = (await page.locator('#phase, #video-status').allTextContents()).join(' | ');
    return { video, status };
  } finally {
    await built.close();
  }
}

/** 3. wav -> the song's beat times (s) and the grid's tempo and meter, as the page reads them */
async function songBeats(wav: string): Promise<{ beats: Float64Array; bpm: number; meter: number; clearBeat: boolean }> {
  const a = await decodeAudioFile(wav);
  const g = computeFeatures(a.samples, a.sampleRate).grid;
  return { beats: g.beats, bpm: g.bpm, meter: g.meter, clearBeat: g.clearBeat };
}

/** 4a. video -> motion energy per video frame (index i: the change from frame i-1 to i; entry 0 is 0) */
function motionEnergy(video: string): Float64Array {
  const raw = execFileSync('ffmpeg', ['-v', 'error', '-i', video, '-an', '-vf', `fps=${FILM_FPS},scale=${W}:${H}`, '-pix_fmt', 'gray', '-f', 'rawvideo', '-'], {
    maxBuffer: 1 << 30,
  });
  const n = Math.floor(raw.length / (W * H));
  const e = new Float64Array(n);
  for (let i = 1; i < n; i++) {
    let s = 0;
    for (let p = 0; p < W * H; p++) s += Math.abs(raw[i * W * H + p] - raw[(i - 1) * W * H + p]);
    e[i] = s / (W * H);
  }
  return e;
}

/** 4b. motion energy, beat times (s) -> quality.py's beat locking of its still moments from 3 s on (its local minima
 * over +-1/6 s; nonstop.eval.film_score): {plv, plv_control, plv_chance, beats, lock_ratio} */
function locking(
  e: Float64Array,
  beats: ArrayLike<number>,
  out: string,
): { plv: number; plv_control: number; plv_chance: number; beats: number; lock_ratio: number } {
  const path = join(out, 'energy.json');
  writeFileSync(path, JSON.stringify({ fps: FILM_FPS, energy: Array.from(e.subarray(1)), beats: Array.from(beats), from_s: 3 }));
  const python = join(REPO, '.venv/bin/python');
  if (!existsSync(python)) throw new Error('no .venv/bin/python (the Python environment): run bash tools/setup.sh');
  return JSON.parse(execFileSync(python, ['-m', 'nonstop.eval.film_score', path], { cwd: join(REPO, 'train'), encoding: 'utf8' }));
}

/** 5. video, beat times, out -> <out>/beats.png: the middle third of the frames at 12 consecutive beats from 10 s on */
function beatStrip(video: string, beats: ArrayLike<number>, out: string): string {
  const at = Array.from(beats)
    .filter((b) => b >= 10)
    .slice(0, 12);
  const png = join(out, 'beats.png');
  const dir = mkdtempSync(join(tmpdir(), 'nonstop-strip-'));
  at.forEach((t, i) =>
    execFileSync('ffmpeg', [
      '-v',
      'error',
      '-y',
      '-ss',
      t.toFixed(3),
      '-i',
      video,
      '-frames:v',
      '1',
      '-vf',
      'crop=iw/3:ih*0.8:iw/3:ih*0.1,scale=200:-2',
      join(dir, `b${String(i).padStart(2, '0')}.png`),
    ]),
  );
  execFileSync('ffmpeg', ['-v', 'error', '-y', '-i', join(dir, 'b%02d.png'), '-vf', `tile=${at.length}x1`, '-frames:v', '1', png]);
  return png;
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  mkdirSync(args.out, { recursive: true });
  const wav = cut(args.song, args.start, args.seconds, args.out);
  const t0 = Date.now();
  const { video, status } = args.video ? { video: args.video, status: 'scored an existing film' } : await film(wav, args.out);
  const filmS = (Date.now() - t0) / 1000;
  const grid = await songBeats(wav);
  const b = grid.beats;
  const lock = locking(motionEnergy(video), b, args.out);
  const result = {
    song: basename(args.song),
    start_s: args.start,
    seconds: args.seconds,
    video: basename(video),
    page_status: status,
    grid: { bpm: Math.round(grid.bpm * 10) / 10, meter: grid.meter, clear_beat: grid.clearBeat, beats: b.length },
    still_moments: lock.beats,
    plv: round(lock.plv),
    plv_control: round(lock.plv_control),
    plv_chance: round(lock.plv_chance),
    lock_ratio: round(lock.lock_ratio),
    strip: basename(beatStrip(video, b, args.out)),
    film_s: Math.round(filmS),
    date: new Date().toISOString(),
  };
  writeFileSync(join(args.out, 'film.json'), `${JSON.stringify(result, null, 1)}\n`);
  console.log(JSON.stringify(result, null, 1));
}

const round = (x: number) => Math.round(x * 1000) / 1000;

main().catch((e) => {
  console.error(`film: ${e instanceof Error ? e.message : e}`);
  process.exit(1);
});
