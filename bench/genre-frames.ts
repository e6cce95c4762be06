// One frame of the page's dance per genre, for the README: the production build in headless Debian chromium, one
// song danced in each genre the picker offers, the stage captured at the same moment of each dance.
//
//   npm run genre-frames -- song.mp3 [--at 8] [--seconds 14] [--out docs/genres]
//
// 1. cut:   the first `seconds` of the song -> song.wav in a temporary folder (ffmpeg)
// 2. dance: for each genre of the picker (not Auto): pick it, Dance, wait for the whole dance, pause, seek to `at` s
// 3. frame: the middle of the stage -> <out>/<genre>.png, and <out>/frames.json (each genre's file, the tempo, the level)
// Needs /usr/bin/chromium and ffmpeg (tools/setup.sh installs them).

import { execFileSync } from 'node:child_process';
import { mkdirSync, mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, join } from 'node:path';
import type { Page } from 'playwright-core';
import { openBuiltPage } from './built-page.ts';

interface Args {
  song: string;
  at: number;
  seconds: number;
  out: string;
}

// argv -> options; throws a usage error
function parseArgs(argv: string[]): Args {
  const a: Args = { song: '', at: 8, seconds: 14, out: 'docs/genres' };
  for (let i = 0; i < argv.length; i++) {
    const x = argv[i];
    if (x === '--at') a.at = Number(argv[++i]);
    else if (x === '--seconds') a.seconds = Number(argv[++i]);
    else if (x === '--out') a.out = argv[++i] ?? '';
    else if (x.startsWith('--')) throw new Error(`unknown option ${x}`);
    else a.song = x;
  }
  if (!a.song || !(a.at > 2) || !(a.seconds > a.at) || !a.out)
    throw new Error('usage: npm run genre-frames -- SONG [--at S > 2] [--seconds S > at] [--out DIR]');
  return a;
}

/** page, genre, at -> the stage at `at` s of that genre's dance (PNG bytes) and what the page said of it */
async function frameOf(page: Page, genre: string, at: number): Promise<{ png: Buffer; danced: unknown }> {
  const until = (fn: () => unknown, ms: number) => page.waitForFunction(fn, undefined, { polling: 100, timeout: ms });
  await page.selectOption('#genre', genre);
  await until(() => !(document.getElementById('dance') as HTMLButtonElement).disabled || window.__nonstop.error, 60_000);
  await page.click('#dance');
  await until(() => window.__nonstop.phase === 'ready' || window.__nonstop.error, 300_000);
  const error = await page.evaluate(() => window.__nonstop.error);
  if (error) throw new Error(`${genre}: the page failed: ${error}`);
  await page.evaluate((s) => {
    window.__nonstop.pause();
    window.__nonstop.seek(s);
  }, at);
  await page.waitForTimeout(500); // a few drawn frames at the new time
  // the middle of the stage, where the camera keeps the dancer
  const box = (await page.locator('#stage').boundingBox())!;
  const png = await page.screenshot({ clip: { x: box.x + 0.25 * box.width, y: box.y + 0.04 * box.height, width: 0.5 * box.width, height: 0.82 * box.height } });
  return { png, danced: await page.evaluate(() => window.__nonstop.genre) };
}

async function main(a: Args): Promise<void> {
  mkdirSync(a.out, { recursive: true });
  const wav = join(mkdtempSync(join(tmpdir(), 'nonstop-frames-')), 'song.wav');
  execFileSync('ffmpeg', ['-v', 'error', '-y', '-t', String(a.seconds), '-i', a.song, '-ar', '44100', '-ac', '2', wav]);
  const built = await openBuiltPage('nonstop-frames-');
  const frames: Record<string, unknown> = {};
  try {
    const page = await built.ctx.newPage();
    page.on('pageerror', (e) => console.error('pageerror:', e.message));
    await page.setViewportSize({ width: 960, height: 720 });
    await page.goto(built.url);
    await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', undefined, { polling: 100, timeout: 60_000 });
    await page.setInputFiles('#file', wav);
    const genres = (await page.$$eval('#genre option', (os) => os.map((o) => (o as HTMLOptionElement).value))).filter((g) => g !== 'auto');
    for (const g of genres) {
      const { png, danced } = await frameOf(page, g, a.at);
      const file = `${g.replace(/ /g, '-')}.png`;
      writeFileSync(join(a.out, file), png);
      frames[g] = { file, danced };
      process.stderr.write(`${g}: ${file}\n`);
    }
  } finally {
    await built.close();
  }
  writeFileSync(join(a.out, 'frames.json'), `${JSON.stringify({ song: basename(a.song), at_s: a.at, seconds: a.seconds, frames }, null, 1)}\n`);
}

let args: Args;
try {
  args = parseArgs(process.argv.slice(2));
} catch (e) {
  process.stderr.write(`${(e as Error).message}\n`);
  process.exit(2);
}
main(args).catch((e) => {
  process.stderr.write(`error: ${e instanceof Error ? e.message : String(e)}\n`);
  process.exit(1);
});
