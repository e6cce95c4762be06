// The production build served and opened in headless Debian chromium, for the tools that look at the page as a user
// does (npm run film, npm run genre-frames): vite build into a temporary folder, vite preview on a free port, a fresh
// chromium profile. openBuiltPage(prefix) -> { url, ctx, close() }.

import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { type BrowserContext, chromium } from 'playwright-core';
import { build, preview } from 'vite';
import { CHROMIUM_FLAGS } from '../tests/browser/chromium.ts';
import { freePort } from './net.ts';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');

export interface BuiltPage {
  url: string;
  ctx: BrowserContext;
  close(): Promise<void>;
}

/** temporary folder prefix -> the built page's URL and a browser to open it in; close() stops both */
export async function openBuiltPage(prefix: string): Promise<BuiltPage> {
  const work = mkdtempSync(join(tmpdir(), prefix));
  const dist = join(work, 'dist'),
    configFile = join(REPO, 'vite.config.ts');
  await build({ configFile, root: REPO, logLevel: 'warn', build: { outDir: dist, emptyOutDir: true } });
  const port = await freePort();
  const server = await preview({ configFile, root: REPO, logLevel: 'warn', build: { outDir: dist }, preview: { port, strictPort: true, host: '127.0.0.1' } });
  const ctx = await chromium.launchPersistentContext(mkdtempSync(join(work, 'profile-')), {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_FLAGS,
  });
  return {
    url: `http://127.0.0.1:${port}/`,
    ctx,
    close: async () => {
      await ctx.close();
      await new Promise<void>((done) => server.httpServer.close(() => done()));
    },
  };
}
