// A flat, unlit, fogged floor drawn without rasterising it, for WebGL in software (where every floor pixel costs CPU
// time): seen from a camera without roll, the floor's view depth, and so its fog and its colour, is the same along each
// screen row, so the floor is a stack of scissored clears, one per run of rows of one colour, under the sky's clear.
// The picture matches the floor as a MeshBasicMaterial plane with three's linear fog, at most 1 level off per channel;
// the floor has no extent (it reaches the horizon) and writes no depth (what lies below it is not hidden).
//   drawFloorRows(renderer, camera, look) -> the canvas cleared to sky and floor; then render with autoClear off
import { Color, type Fog, type PerspectiveCamera, Vector3, type WebGLRenderer } from 'three';

/** The floor's look: its colour (linear, as a MeshBasicMaterial's), the sky behind and the fog between. */
export interface FloorLook {
  floor: Color;
  sky: Color;
  fog: Fog;
}

/** One run of rows in drawing-buffer pixels (y from the bottom) and its colour as 0..1 sRGB. */
export interface Band {
  y: number;
  height: number;
  rgb: [number, number, number];
}

const eye = new Vector3(),
  ray = new Vector3(),
  near = new Color(),
  far = new Color(),
  mixed = new Color();

/** (camera, drawing-buffer height, look) -> the floor's bands, bottom up; rows that see no floor are left out. */
export function floorBands(camera: PerspectiveCamera, height: number, look: FloorLook): Band[] {
  camera.updateMatrixWorld();
  eye.setFromMatrixPosition(camera.matrixWorld);
  const tanHalf = Math.tan((camera.fov * Math.PI) / 360) / camera.zoom;
  const bands: Band[] = [];
  if (!(eye.y > 0)) return bands;
  // three mixes the fog in after the sRGB encoding, as here
  near.copy(look.floor).convertLinearToSRGB();
  far.copy(look.sky).convertLinearToSRGB();
  for (let row = 0; row < height; row++) {
    // the ray through the row's centre (screen x 0: the depth does not change along a row), in world space
    const ndc = ((row + 0.5) / height) * 2 - 1;
    ray.set(0, ndc * tanHalf, -1).transformDirection(camera.matrixWorld);
    if (!(ray.y < -1e-9)) continue; // at or above the horizon
    // view depth of the floor point: the ray has view z -1 per unit before normalising, so depth = distance * |ray_view.z|
    const along = -eye.y / ray.y; // world distance along the normalised ray
    const depth = along / Math.hypot(ndc * tanHalf, 1);
    const f = smoothstep(look.fog.near, look.fog.far, depth);
    mixed.copy(near).lerp(far, f);
    const rgb: [number, number, number] = [q(mixed.r), q(mixed.g), q(mixed.b)];
    const last = bands[bands.length - 1];
    if (last && last.y + last.height === row && last.rgb.every((c, i) => c === rgb[i])) last.height++;
    else bands.push({ y: row, height: 1, rgb });
  }
  return bands;
}

/** (renderer, camera, look) -> the whole canvas cleared to the sky (colour and depth), the floor's bands over it. */
export function drawFloorRows(renderer: WebGLRenderer, camera: PerspectiveCamera, look: FloorLook): void {
  const gl = renderer.getContext();
  const w = gl.drawingBufferWidth,
    h = gl.drawingBufferHeight;
  renderer.setRenderTarget(null);
  mixed.copy(look.sky).convertLinearToSRGB();
  gl.disable(gl.SCISSOR_TEST);
  gl.colorMask(true, true, true, true);
  gl.depthMask(true);
  gl.clearColor(q(mixed.r), q(mixed.g), q(mixed.b), 1);
  gl.clearDepth(1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  gl.enable(gl.SCISSOR_TEST);
  for (const b of floorBands(camera, h, look)) {
    gl.scissor(0, b.y, w, b.height);
    gl.clearColor(b.rgb[0], b.rgb[1], b.rgb[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
  }
  gl.disable(gl.SCISSOR_TEST);
  renderer.resetState(); // three's cached GL state no longer holds
}

// (edge0, edge1, x) -> GLSL smoothstep, as three's fog uses it
function smoothstep(a: number, b: number, x: number): number {
  const t = Math.min(1, Math.max(0, (x - a) / (b - a)));
  return t * t * (3 - 2 * t);
}

// 0..1 -> the nearest of 256 levels, as a 0..1 float (clears of one colour merge into one band)
const q = (v: number) => Math.round(Math.min(1, Math.max(0, v)) * 255) / 255;
