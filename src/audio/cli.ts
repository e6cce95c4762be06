/**
 * Feature cache: audio files -> data/features/<stem>.npy, float32 (T, 35) (spec/features.json), and beside it
 * <stem>.grid.json: the song's grid (grid.ts) as {bpm, meter, beats (s, 4 decimals), downbeat, clear_beat, strength}
 * "clear_beat" is the grid's clearBeat (true: the song has a clear beat).
 *
 *   npm run features -- --shared ../shared/data --out data/features   # every <shared>/tang2018/*.mp3
 *   npm run features -- --music DIR --out data/features               # every audio file in DIR
 *   npm run features -- song.mp3 --out x.npy                          # one file (--out a folder also works)
 *   add --force to recompute caches that are newer than their audio (they are skipped otherwise)
 *
 * Exit status 1 when any file failed (undecodable, silent); the others are still written.
 */
import { existsSync, mkdirSync, readdirSync, renameSync, statSync, writeFileSync } from 'node:fs';
import { basename, extname, join } from 'node:path';
import { decodeAudioFile } from './decode-node.ts';
import { computeFeatures, FEATURE_DIM } from './features.ts';
import type { BeatGrid } from './grid.ts';
import { encodeNpy } from './npy.ts';

const AUDIO_EXTENSIONS = new Set(['.wav', '.mp3', '.ogg', '.oga', '.flac', '.m4a', '.aac', '.opus', '.webm', '.aiff', '.aif']);

interface Job {
  audio: string;
  npy: string;
}

// argv -> jobs and options; throws a usage error
function parseArgs(argv: string[]): { jobs: Job[]; force: boolean } {
  let shared = '';
  let music = '';
  let out = '';
  let force = false;
  const files: string[] = [];
  for (let i = 0; i < argv.length; i++) {
    const a = argv[i];
    if (a === '--shared') shared = argv[++i] ?? '';
    else if (a === '--music') music = argv[++i] ?? '';
    else if (a === '--out') out = argv[++i] ?? '';
    else if (a === '--force') force = true;
    else if (a.startsWith('--')) throw new Error(`unknown option ${a}`);
    else files.push(a);
  }
  if (!out) throw new Error('missing --out (a folder, or a .npy path for one file)');
  const jobs: Job[] = [];
  if (shared) jobs.push(...folderJobs(join(shared, 'tang2018'), out, (f) => f.endsWith('.mp3')));
  if (music) jobs.push(...folderJobs(music, out, (f) => AUDIO_EXTENSIONS.has(extname(f).toLowerCase())));
  if (files.length === 1 && out.endsWith('.npy')) jobs.push({ audio: files[0], npy: out });
  else for (const f of files) jobs.push({ audio: f, npy: join(out, `${stem(f)}.npy`) });
  if (jobs.length === 0) throw new Error('nothing to do: give --shared DIR, --music DIR or audio files');
  return { jobs, force };
}

// folder, out folder, filter -> one job per matching file, sorted by name
function folderJobs(dir: string, out: string, keep: (name: string) => boolean): Job[] {
  if (!existsSync(dir)) throw new Error(`${dir}: folder not found`);
  const names = readdirSync(dir).filter(keep).sort();
  if (names.length === 0) throw new Error(`${dir}: no audio files`);
  return names.map((n) => ({ audio: join(dir, n), npy: join(out, `${stem(n)}.npy`) }));
}

function stem(path: string): string {
  return basename(path, extname(path));
}

// job -> true when its cache and grid exist and are newer than the audio
function upToDate(job: Job): boolean {
  const fresh = (p: string) => existsSync(p) && statSync(p).mtimeMs > statSync(job.audio).mtimeMs;
  return existsSync(job.audio) && fresh(job.npy) && fresh(gridPath(job.npy));
}

// job -> writes the .npy (via a temp file, so a crash leaves no half file); returns a one-line summary
async function run(job: Job): Promise<string> {
  const t0 = performance.now();
  const audio = await decodeAudioFile(job.audio);
  if (audio.silent) throw new Error(`${job.audio}: silent (peak ${audio.peak.toExponential(1)}), no features written`);
  const t1 = performance.now();
  const f = computeFeatures(audio.samples, audio.sampleRate);
  const t2 = performance.now();
  mkdirSync(join(job.npy, '..'), { recursive: true });
  const tmp = `${job.npy}.tmp`;
  writeFileSync(tmp, encodeNpy(f.data, [f.frames, FEATURE_DIM]));
  renameSync(tmp, job.npy);
  writeFileSync(gridPath(job.npy), gridJson(f.grid));
  const s = (ms: number) => (ms / 1000).toFixed(2);
  return `${job.npy}: ${f.frames} frames (${audio.duration.toFixed(1)} s), ${describeGrid(f.grid)}, decode ${s(t1 - t0)} s, features ${s(t2 - t1)} s`;
}

// x.npy -> x.grid.json
function gridPath(npy: string): string {
  return `${npy.replace(/\.npy$/, '')}.grid.json`;
}

// grid -> its JSON file text (beats in s, 4 decimals; clearBeat written as "clear_beat")
function gridJson(g: BeatGrid): string {
  const beats = Array.from(g.beats, (t) => Math.round(t * 1e4) / 1e4);
  return `${JSON.stringify({ bpm: Math.round(g.bpm * 100) / 100, meter: g.meter, beats, downbeat: g.downbeat, clear_beat: g.clearBeat, strength: Math.round(g.strength * 1e4) / 1e4 })}\n`;
}

// grid -> "87.3 BPM, 3/4" or the no-clear-beat message
function describeGrid(g: BeatGrid): string {
  if (!g.clearBeat) return `no clear beat: steady ${g.bpm} BPM grid (strength ${g.strength.toFixed(3)})`;
  return `${g.bpm.toFixed(1)} BPM, ${g.meter}/4, first downbeat ${g.beats[g.downbeat].toFixed(2)} s`;
}

async function main(): Promise<number> {
  let parsed: ReturnType<typeof parseArgs>;
  try {
    parsed = parseArgs(process.argv.slice(2));
  } catch (e) {
    console.error(`features: ${(e as Error).message}`);
    return 2;
  }
  let failed = 0;
  for (const job of parsed.jobs) {
    if (!parsed.force && upToDate(job)) {
      console.log(`${job.npy}: up to date, skipped`);
      continue;
    }
    try {
      console.log(await run(job));
    } catch (e) {
      failed++;
      console.error(`error: ${(e as Error).message}`);
    }
  }
  if (failed) console.error(`${failed} of ${parsed.jobs.length} files failed`);
  return failed ? 1 : 0;
}

process.exitCode = await main();
