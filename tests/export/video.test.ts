// src/export/video.ts outside a browser (Node has neither WebCodecs nor MediaRecorder): the checks that come before
// any encoding give clear errors, and an aborted signal stops it before the first frame. The encoding itself is
// covered in headless chromium by tests/browser/video.browser.test.ts.
import { describe, expect, it } from 'vitest';
import { type RenderAt, renderVideo } from '../../src/export/video.ts';

const song = { channels: [new Float32Array(44100), new Float32Array(44100)], sampleRate: 44100 };
const canvas = { width: 641, height: 360 } as unknown as OffscreenCanvas; // only the size is read before encoding

describe('renderVideo (no WebCodecs, no MediaRecorder)', () => {
  it('says the browser cannot make videos, and names what is missing', async () => {
    const render: RenderAt = () => canvas;
    await expect(renderVideo(render, song, 1)).rejects.toThrow(/cannot make videos: it has neither WebCodecs \(VideoEncoder, AudioEncoder\) nor MediaRecorder/);
  });

  it('rejects a duration or frame rate that gives no frames, and a song without samples', async () => {
    const render: RenderAt = () => canvas;
    await expect(renderVideo(render, song, 0)).rejects.toThrow(/duration 0 s at 30 fps gives no frames/);
    await expect(renderVideo(render, song, 1, { fps: 0 })).rejects.toThrow(/gives no frames/);
    await expect(renderVideo(render, { channels: [], sampleRate: 44100 }, 1)).rejects.toThrow(/no audio samples/);
  });

  it("stops with the signal's AbortError before drawing anything when already aborted", async () => {
    let drawn = 0;
    const render: RenderAt = () => {
      drawn++;
      return canvas;
    };
    const abort = new AbortController();
    abort.abort();
    await expect(renderVideo(render, song, 1, { signal: abort.signal })).rejects.toMatchObject({ name: 'AbortError' });
    expect(drawn).toBe(0);
  });
});
