// The stage's drawing settings: WebGL in software (headless SwiftShader, Mesa llvmpipe) gets the cheap set, a GPU the
// full one, with the pixel ratio capped either way. (The browser test checks the page picks the software set in
// headless chromium.)
import { describe, expect, it } from 'vitest';
import { qualityFor } from '../../src/render/stage.ts';

describe('qualityFor', () => {
  it.each([
    'ANGLE (Google, Vulkan 1.3.0 (SwiftShader Device (Subzero) (0x0000C0DE)), SwiftShader driver)',
    'llvmpipe (LLVM 15.0.6, 256 bits)',
    'ANGLE (Microsoft, Microsoft Basic Render Driver Direct3D11 vs_5_0 ps_5_0)',
  ])('software renderer %s: no antialiasing, blob shadow, pixel ratio 0.75 at most, 30% of the avatar triangles, the floor as row clears', (name) => {
    for (const dpr of [1, 2, 3]) {
      expect(qualityFor(name, dpr)).toEqual({
        software: true,
        antialias: false,
        pixelRatio: 0.75,
        shadow: 'blob',
        cpuSkin: true,
        triangles: 0.3,
        floor: 'rows',
      });
    }
    expect(qualityFor(name, 0.5).pixelRatio).toBeCloseTo(0.375, 6);
  });

  it.each([
    'ANGLE (NVIDIA, NVIDIA GeForce RTX 3060 Direct3D11 vs_5_0 ps_5_0, D3D11)',
    'Apple M2',
    'Mesa Intel(R) UHD Graphics 620 (KBL GT2)',
    '', // hidden renderer name: assume a GPU
  ])('GPU %j: antialiasing, shadow map, pixel ratio capped at 1.5, every triangle, a floor plane', (name) => {
    expect(qualityFor(name, 1)).toEqual({ software: false, antialias: true, pixelRatio: 1, shadow: 'map', cpuSkin: false, triangles: 1, floor: 'mesh' });
    expect(qualityFor(name, 3).pixelRatio).toBe(1.5);
    expect(qualityFor(name, 0).pixelRatio).toBe(1); // a missing devicePixelRatio counts as 1
  });
});
