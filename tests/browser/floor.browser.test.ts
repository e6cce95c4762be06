// The floor drawn as row clears (src/render/floor-rows.ts, the stage's floor on software WebGL) against the same
// floor as a fogged plane drawn by three, in headless chromium: at most 1 level apart per channel, from the page's
// view, from high above, from just above the floor, from far off (the fog's whole ramp in view) and looking down.
import type { BrowserContext, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { blankPage, hasChromium, importModules, launchChromium, type Server, startVite } from './harness.ts';

if (!hasChromium) console.warn('floor.browser.test: skipped, no chromium at CHROMIUM_PATH or /usr/bin/chromium');

const VIEWS = [
  { name: "the page's view", position: [0.5, 1.4, 4.1], target: [0, 0.95, 0], fov: 40 },
  { name: 'high above', position: [1, 9, 6], target: [0, 0.95, 0], fov: 40 },
  { name: 'just above the floor', position: [3, 0.12, 3], target: [0, 0.95, 0], fov: 40 },
  { name: 'far off, the fog ramp in view', position: [2, 2.5, 16], target: [0, 0.3, 0], fov: 30 },
  { name: 'straight down', position: [0.2, 5, 0.001], target: [0.2, 0, 0], fov: 60 },
] as const;

describe.skipIf(!hasChromium)('floor rows vs a floor plane (headless chromium)', () => {
  let server: Server;
  let browser: BrowserContext;
  let page: Page;

  beforeAll(async () => {
    server = await startVite('dev');
    browser = await launchChromium();
    page = await blankPage(browser, server);
    await importModules(page, { floor: '/tests/browser/pages/floor-scene.ts' });
  }, 60_000);

  afterAll(async () => {
    await browser?.close();
    await server?.stop();
  });

  it('the same picture to within 1 level per channel from every view', async () => {
    const results = await page.evaluate((views) => (globalThis as any).modules.floor.compare(631, 367, views), VIEWS);
    VIEWS.forEach((v, i) => {
      expect(results[i].maxDiff, `${v.name}: worst pixel ${results[i].worst}`).toBeLessThanOrEqual(1);
      expect(results[i].floorShare, `${v.name}: the floor is in the picture`).toBeGreaterThan(0.2);
    });
  });
});
