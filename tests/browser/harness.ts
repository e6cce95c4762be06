/**
 * Browser test harness: headless Debian chromium via playwright-core, and vite servers on free ports.
 *
 *   const server = await startVite('dev');        // or 'preview' (serves dist/: run `vite build` first)
 *   const browser = await launchChromium();       // fresh profile in a temp dir, the flags from toolchain.md
 *   const page = await blankPage(browser, server); // same origin as the server, without the app: module tests
 *   await importModules(page, { features: '/src/audio/features.ts' });
 *   await page.evaluate(() => (globalThis as any).modules.features.computeFeatures(...));
 *   // app tests: const page = await browser.newPage(); await page.goto(server.url + '/');
 *   ...
 *   await browser.close(); await server.stop();
 *
 * CHROMIUM_PATH overrides /usr/bin/chromium. Servers start detached and are killed as a process group by stop().
 */
import { type ChildProcess, spawn } from 'node:child_process';
import { existsSync, mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';
import { type BrowserContext, chromium, type Page } from 'playwright-core';
import { afterAll, beforeAll } from 'vitest';
import { freePort } from '../../bench/net.ts';
import { CHROMIUM_FLAGS } from './chromium.ts';

export const ROOT = resolve(import.meta.dirname, '../..');
export const CHROMIUM = process.env.CHROMIUM_PATH ?? '/usr/bin/chromium';

/** true when chromium is installed (tests skip with a message otherwise) */
export const hasChromium = existsSync(CHROMIUM);

/** extra flags -> a persistent context on a fresh temp profile (close it when done) */
export function launchChromium(extraFlags: string[] = []): Promise<BrowserContext> {
  const profile = mkdtempSync(join(tmpdir(), 'nonstop-chromium-'));
  return chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    args: [...CHROMIUM_FLAGS, ...extraFlags],
  });
}

/** context, server -> a new page on an empty HTML document at the server's origin (cross-origin isolated), so
 * page.evaluate can import('/src/...') from the dev server without running the app */
export async function blankPage(context: BrowserContext, server: Server): Promise<Page> {
  const page = await context.newPage();
  const url = `${server.url}/__harness_blank.html`;
  await page.route(url, (route) =>
    route.fulfill({
      contentType: 'text/html',
      headers: { 'Cross-Origin-Opener-Policy': 'same-origin', 'Cross-Origin-Embedder-Policy': 'require-corp' },
      body: '<!doctype html><meta charset="utf-8"><title>nonstop test</title>',
    }),
  );
  await page.goto(url);
  return page;
}

/**
 * page, { name: '/src/...' } -> each module imported in the page as globalThis.modules[name]. (An import() written
 * inside a page.evaluate callback would be rewritten by vitest's transform, so the imports go in as a string.)
 */
export async function importModules(page: Page, modules: Record<string, string>): Promise<void> {
  const body = Object.entries(modules)
    .map(([name, url]) => `m[${JSON.stringify(name)}] = await import(${JSON.stringify(url)});`)
    .join(' ');
  await page.evaluate(`(async () => { const m = (globalThis.modules ??= {}); ${body} })()`);
}

export interface Server {
  url: string; // http://127.0.0.1:PORT
  stop(): Promise<void>;
}

/** 'dev' (vite dev server on the repo, for import('/src/...')) or 'preview' (dist/) -> a server that answers */
export async function startVite(mode: 'dev' | 'preview'): Promise<Server> {
  if (mode === 'preview' && !existsSync(join(ROOT, 'dist/index.html'))) throw new Error('startVite: no dist/ build (run vite build first)');
  const port = await freePort();
  // --bypass-lock: each test's server is its own process on its own port, and one left behind by a crashed run must
  // not stop the next (vite otherwise refuses a second dev server for the same project)
  const args = [...(mode === 'dev' ? [] : ['preview']), '--bypass-lock'];
  const proc = spawn(join(ROOT, 'node_modules/.bin/vite'), [...args, '--port', String(port), '--strictPort', '--host', '127.0.0.1'], {
    cwd: ROOT,
    stdio: 'ignore',
    detached: true,
  });
  const url = `http://127.0.0.1:${port}`;
  const server = { url, stop: () => stopProcess(proc) };
  for (let i = 0; i < 300; i++) {
    if (proc.exitCode !== null) throw new Error(`vite ${mode} exited (${proc.exitCode}) before answering on ${url}`);
    try {
      if ((await fetch(`${url}/`)).ok) return server;
    } catch {
      // not up yet
    }
    await new Promise((r) => setTimeout(r, 100));
  }
  await server.stop();
  throw new Error(`vite ${mode} did not answer on ${url} within 30 s`);
}

// detached child -> its process group killed, resolved when it has exited
function stopProcess(proc: ChildProcess): Promise<void> {
  if (proc.exitCode !== null || proc.pid === undefined) return Promise.resolve();
  return new Promise((done) => {
    proc.once('exit', () => done());
    try {
      process.kill(-proc.pid!, 'SIGTERM');
    } catch {
      done();
    }
    setTimeout(() => {
      try {
        process.kill(-proc.pid!, 'SIGKILL');
      } catch {
        // already gone
      }
    }, 3000).unref();
  });
}

/** In a describe block: the production build served and a browser for its tests, started before them (after
 * `before`, if given) and stopped after them -> { server, ctx }, set once the tests run */
export function previewApp(before?: () => void): { server: Server; ctx: BrowserContext } {
  const app = {} as { server: Server; ctx: BrowserContext };
  beforeAll(async () => {
    before?.();
    app.server = await startVite('preview');
    app.ctx = await launchChromium();
  }, 60_000);
  afterAll(async () => {
    await app.ctx?.close();
    await app.server?.stop();
  });
  return app;
}
