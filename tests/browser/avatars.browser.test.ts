// Own avatars in the page (production build, headless chromium): a VRM 1.0, a VRM 0.x and a Mixamo FBX each replace
// the avatar on the stage and bring the "GLB of my avatar" button; a rig without arms bones, a broken VRM and an FBX
// without a skeleton each give a message naming the file and what is missing, and the page keeps its avatar. With the
// models present, a short dance is then downloaded on the user's VRM: a GLB whose animation moves the VRM's own bones.
import { existsSync, mkdtempSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import type { Page } from 'playwright-core';
import { describe, expect, it } from 'vitest';
import { encodeWav } from '../../src/audio/wav.ts';
import { fbx, glb, humanoid, MIXAMO, vrm0, vrm1 } from '../render/rig-fixtures.ts';
import { hasChromium, previewApp, ROOT } from './harness.ts';

const HAS_MODELS = existsSync(join(ROOT, 'models/manifest.json'));
const HAS_BUILD = existsSync(join(ROOT, 'dist/index.html')) && hasChromium;
const tmp = mkdtempSync(join(tmpdir(), 'nonstop-avatars-'));

if (!HAS_BUILD) console.warn('avatars.browser.test: skipped, needs /usr/bin/chromium and a dist/ build (`npm run test:browser` builds first)');
if (!HAS_MODELS) console.warn('avatars.browser.test: the dance download is skipped, models/manifest.json is missing');

// name, bytes -> the file written in the temp folder, its path
function file(name: string, bytes: ArrayBuffer): string {
  const path = join(tmp, name);
  writeFileSync(path, Buffer.from(bytes));
  return path;
}

// seconds -> a WAV of a 120 BPM kick with a chord
function song(seconds: number): Uint8Array {
  const sr = 22050,
    x = new Float32Array(seconds * sr);
  for (let i = 0; i < x.length; i++) {
    const t = i / sr,
      b = t % 0.5;
    x[i] =
      (b < 0.1 ? 0.6 * Math.sin(2 * Math.PI * 60 * b) * Math.exp(-b * 30) : 0) + 0.15 * (Math.sin(2 * Math.PI * 220 * t) + Math.sin(2 * Math.PI * 277.18 * t));
  }
  return encodeWav([x], sr, 'pcm16');
}

const messageOf = async (page: Page) => (await page.locator('#message').textContent()) ?? '';

describe.skipIf(!HAS_BUILD)('own avatars on the page', () => {
  const app = previewApp();

  // page, file path, file name -> the page's message once it names the file
  async function takeAvatar(page: Page, path: string, name: string): Promise<string> {
    await page.setInputFiles('#avatar-file', path);
    await page.waitForFunction((n) => (document.getElementById('message')!.textContent ?? '').startsWith(n), name, { polling: 100, timeout: 15_000 });
    return messageOf(page);
  }

  it('dances VRM 1.0, VRM 0.x and Mixamo FBX avatars and names what is missing in rigs it cannot map', async () => {
    const page = await app.ctx.newPage();
    const errors: string[] = [];
    page.on('pageerror', (e) => errors.push(e.message));
    await page.goto(`${app.server.url}/`);
    await page.waitForFunction(() => window.__nonstop && window.__nonstop.phase !== 'loading', null, { polling: 100, timeout: 30_000 });
    expect(await page.locator('#dl-mine').isVisible()).toBe(false);

    const broken = new Uint8Array(vrm1(humanoid())).slice(0, 900);
    expect(
      await takeAvatar(
        page,
        file('one-arm.glb', glb(humanoid({ name: (k) => `mixamorig:${MIXAMO[k]}`, omit: ['leftLowerArm', 'leftHand', 'leftMiddleProximal'] }))),
        'one-arm.glb',
      ),
    ).toMatch(/^one-arm\.glb: the skeleton has no LeftForeArm, LeftHand bones/);
    expect(await takeAvatar(page, file('broken.vrm', broken.buffer), 'broken.vrm')).toMatch(/^broken\.vrm: not a readable VRM/);
    expect(await takeAvatar(page, file('statue.fbx', fbx(humanoid({ name: (k) => `mixamorig:${MIXAMO[k]}` }), false)), 'statue.fbx')).toMatch(
      /^statue\.fbx: no skinned mesh/,
    );
    expect(await page.locator('#dl-mine').isVisible()).toBe(false);
    expect(await page.evaluate(() => window.__nonstop.dancer)).toBe('avatar'); // the shipped avatar stays

    const good: [string, ArrayBuffer][] = [
      ['mine-0.vrm', vrm0(humanoid({ pose: 'A', facing: -1, name: (k) => `J_Bip_${k}` }))],
      ['mixamo.fbx', fbx(humanoid({ pose: 'A', units: 100, name: (k) => `mixamorig:${MIXAMO[k]}` }), true, 100, 'binary')],
      ['mine.vrm', vrm1(humanoid({ pose: 'A', twisted: true, name: (k) => `J_${k}` }))],
    ];
    for (const [name, bytes] of good) {
      expect(await takeAvatar(page, file(name, bytes), name)).toBe(`${name}: your avatar is dancing.`);
      expect(await page.evaluate(() => window.__nonstop.dancer)).toBe('avatar');
    }
    expect(await page.locator('#dl-mine').isVisible()).toBe(true);
    expect(errors).toEqual([]);

    if (HAS_MODELS) {
      // a 4 s dance, downloaded on the VRM: its own (raw, skinned) bones carry the animation
      await page.setInputFiles('#file', file('beat.wav', song(4).buffer as ArrayBuffer));
      await page.waitForFunction(() => !(document.getElementById('dance') as HTMLButtonElement).disabled || window.__nonstop.error, null, {
        polling: 100,
        timeout: 30_000,
      });
      await page.click('#dance');
      await page.waitForFunction(() => window.__nonstop.done.nonstop || window.__nonstop.error, null, { polling: 200, timeout: 120_000 });
      expect(await page.evaluate(() => window.__nonstop.error)).toBeNull();
      const [dl] = await Promise.all([page.waitForEvent('download', { timeout: 60_000 }), page.click('#dl-mine')]);
      expect(dl.suggestedFilename()).toMatch(/-mine\.glb$/);
      const out = readFileSync((await dl.path())!);
      expect(out.readUInt32LE(0)).toBe(0x46546c67);
      const json = JSON.parse(out.subarray(20, 20 + out.readUInt32LE(12)).toString('utf8'));
      expect(json.animations).toHaveLength(1);
      const animated = new Set(json.animations[0].channels.map((c: { target: { node: number } }) => json.nodes[c.target.node].name));
      for (const bone of ['J_hips', 'J_leftUpperArm', 'J_rightLowerLeg']) expect(animated.has(bone), bone).toBe(true);
      expect(json.skins).toHaveLength(1);
      expect(errors).toEqual([]);
    }
    await page.close();
  }, 300_000);
});
