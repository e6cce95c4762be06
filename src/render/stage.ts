// The three.js stage: floor, lights, shadow and an orbit camera that follows the dancer.
// On a GPU: antialiasing, a 1024 PCF shadow map, pixel ratio up to 1.5. When WebGL runs in software (SwiftShader,
// llvmpipe: every pixel and the skinning run on the CPU), a cheaper set: no antialiasing, a blob shadow instead of a
// shadow pass, 0.75 pixel ratio (measured in headless SwiftShader: 327 -> 59 ms per frame at 842x490, see bench/), the
// avatar skinned in JavaScript (src/render/cpu-skin.ts) with 30% of its triangles (src/render/fewer-triangles.ts), and
// the floor drawn as clears, row by row (src/render/floor-rows.ts) instead of as a plane.
import {
  Color,
  DataTexture,
  DirectionalLight,
  Fog,
  GridHelper,
  HemisphereLight,
  Mesh,
  MeshBasicMaterial,
  MeshLambertMaterial,
  PCFShadowMap,
  PerspectiveCamera,
  PlaneGeometry,
  Scene,
  SRGBColorSpace,
  Vector3,
  WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import type { Dancer } from './avatar.ts';
import { drawFloorRows, type FloorLook } from './floor-rows.ts';

/** Background (sky) colour; the browser test compares screenshots against the floor-only stage. */
export const BACKGROUND = 0xe8ecf2;

export interface Stage {
  renderer: WebGLRenderer;
  quality: Quality;
  /** Replaces the shown dancer (or removes it with null). */
  setDancer(d: Dancer | null): void;
  /** Hides/shows the dancer without removing it (test hook). */
  showDancer(visible: boolean): void;
  /** Marks the picture stale (a new pose was set); render() draws only when something changed. */
  invalidate(): void;
  /** Moves the camera with the dancer and draws one frame if the pose, the camera or the size changed. */
  render(): void;
  dispose(): void;
}

/** How the stage draws: chosen once, from the WebGL renderer's name. */
export interface Quality {
  software: boolean; // WebGL runs on the CPU
  antialias: boolean;
  pixelRatio: number;
  shadow: 'map' | 'blob'; // a real shadow pass, or a soft disc under the pelvis
  cpuSkin: boolean; // the avatar skinned in JavaScript (src/render/cpu-skin.ts) instead of in the vertex shader
  triangles: number; // with cpuSkin, the share of the avatar's triangles drawn (src/render/fewer-triangles.ts)
  floor: 'mesh' | 'rows'; // a plane, or unlit clears row by row (src/render/floor-rows.ts; with the blob shadow only)
}

/** Renderer name, device pixel ratio -> the drawing settings (software renderers get the cheap set). */
export function qualityFor(rendererName: string, devicePixelRatio: number): Quality {
  const software = /swiftshader|llvmpipe|softpipe|software|basic render/i.test(rendererName);
  const dpr = devicePixelRatio > 0 ? devicePixelRatio : 1;
  return software
    ? { software, antialias: false, pixelRatio: Math.min(dpr, 1) * 0.75, shadow: 'blob', cpuSkin: true, triangles: 0.3, floor: 'rows' }
    : { software, antialias: true, pixelRatio: Math.min(dpr, 1.5), shadow: 'map', cpuSkin: false, triangles: 1, floor: 'mesh' };
}

/** The WebGL2 renderer's name ('' when it is hidden), or null when no WebGL2 context can be created. */
export function probeWebGL(): string | null {
  try {
    const gl = document.createElement('canvas').getContext('webgl2');
    if (!gl) return null;
    const info = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER) ?? '');
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return name;
  } catch {
    return null;
  }
}

/** True when a WebGL2 context can be created in this browser. */
export function hasWebGL(): boolean {
  return probeWebGL() !== null;
}

// size -> a soft round shadow texture (alpha falls off from the centre), no DOM needed
function blobTexture(size = 64): DataTexture {
  const px = new Uint8Array(size * size * 4);
  for (let y = 0; y < size; y++)
    for (let x = 0; x < size; x++) {
      const r = Math.hypot(x + 0.5 - size / 2, y + 0.5 - size / 2) / (size / 2);
      const o = (y * size + x) * 4;
      px.set([40, 48, 60, Math.round(255 * Math.max(0, 1 - r * r) ** 1.5)], o);
    }
  const t = new DataTexture(px, size, size);
  t.needsUpdate = true;
  return t;
}

// (nothing) -> a flat disc a little above the floor, to follow the dancer's pelvis
function buildBlob(): Mesh {
  const blob = new Mesh(new PlaneGeometry(1.1, 1.1), new MeshBasicMaterial({ map: blobTexture(), transparent: true, depthWrite: false, opacity: 0.55 }));
  blob.rotation.x = -Math.PI / 2;
  blob.position.y = 0.003;
  blob.renderOrder = 1;
  return blob;
}

const FLOOR = 0xd5dbe4;
const SKY_LIGHT = 1.6,
  SUN_LIGHT = 2.2,
  SUN_AT = new Vector3(2.5, 5, 3.5); // from the point the sun looks at

// (nothing) -> the colour the white sky light and sun give the floor's upward face (three's Lambert: albedo times
// irradiance over pi), for a floor drawn unlit where WebGL runs in software: a flat face lit from above has that one
// colour everywhere (the same to the pixel in headless SwiftShader), and lighting every pixel costs about 2 ms a frame
function litFloor(): Color {
  return new Color(FLOOR).multiplyScalar((SKY_LIGHT + SUN_LIGHT * SUN_AT.clone().normalize().y) / Math.PI);
}

// scene, drawing settings -> the grid, lights and the floor plane (unless the floor is drawn as rows) added; returns
// the sun and the floor's look for drawFloorRows (null with a floor plane)
function buildSet(scene: Scene, q: Pick<Quality, 'shadow' | 'floor'>): { sun: DirectionalLight; rows: FloorLook | null } {
  const shadow = q.shadow;
  const fog = new Fog(BACKGROUND, 9, 22);
  // under a blob shadow (software WebGL) the floor's flat face is unlit, as rows or as a plane
  const rows = q.floor === 'rows' && shadow === 'blob' ? { floor: litFloor(), sky: new Color(BACKGROUND), fog } : null;
  scene.background = rows ? null : new Color(BACKGROUND); // drawFloorRows clears to the sky itself
  scene.fog = fog;
  scene.add(new HemisphereLight(0xffffff, 0xb9c2cf, SKY_LIGHT));
  const sun = new DirectionalLight(0xffffff, SUN_LIGHT);
  sun.position.copy(SUN_AT);
  sun.castShadow = shadow === 'map';
  sun.shadow.mapSize.set(1024, 1024);
  Object.assign(sun.shadow.camera, { left: -2.5, right: 2.5, top: 2.5, bottom: -2.5, near: 0.5, far: 15 });
  sun.shadow.bias = -0.0005;
  scene.add(sun, sun.target);
  if (!rows) {
    // a floor that receives the shadow map is lit
    const material = shadow === 'map' ? new MeshLambertMaterial({ color: FLOOR }) : new MeshBasicMaterial({ color: litFloor() });
    const floor = new Mesh(new PlaneGeometry(60, 60), material);
    floor.rotation.x = -Math.PI / 2;
    floor.receiveShadow = shadow === 'map';
    scene.add(floor);
  }
  const grid = new GridHelper(60, 120, 0xb4bfcd, 0xc6cfda);
  grid.position.y = 0.001;
  scene.add(grid);
  return { sun, rows };
}

/** Creates the stage in `canvas`; throws a clear error when WebGL is not available. `quality` overrides the choice. */
export function createStage(canvas: HTMLCanvasElement, quality?: Quality): Stage {
  const name = probeWebGL();
  if (name === null)
    throw new Error('WebGL is not available in this browser, so the dancer cannot be drawn. Try another browser or enable hardware acceleration.');
  const q = quality ?? qualityFor(name, window.devicePixelRatio);
  const renderer = new WebGLRenderer({ canvas, antialias: q.antialias, preserveDrawingBuffer: true });
  renderer.setPixelRatio(q.pixelRatio);
  renderer.outputColorSpace = SRGBColorSpace;
  renderer.shadowMap.enabled = q.shadow === 'map';
  renderer.shadowMap.type = PCFShadowMap;
  const scene = new Scene();
  const { sun, rows } = buildSet(scene, q);
  renderer.autoClear = !rows; // drawFloorRows clears
  const blob = q.shadow === 'blob' ? buildBlob() : null;
  if (blob) scene.add(blob);
  const camera = new PerspectiveCamera(40, 1, 0.05, 60);
  camera.position.set(0.5, 1.4, 4.1);
  const controls = new OrbitControls(camera, canvas);
  controls.target.set(0, 0.95, 0);
  controls.enableDamping = true;
  controls.maxPolarAngle = Math.PI * 0.495;
  controls.minDistance = 1.2;
  controls.maxDistance = 14;
  let dancer: Dancer | null = null;
  const focus = new Vector3(0, 0.95, 0);
  const p = new Vector3();

  // canvas size -> renderer and camera aspect
  const resize = (): boolean => {
    const w = canvas.clientWidth || 640,
      h = canvas.clientHeight || 480;
    if (canvas.width === Math.round(w * renderer.getPixelRatio()) && canvas.height === Math.round(h * renderer.getPixelRatio())) return false;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    return true;
  };

  // dancer pelvis -> camera target and shadow box eased towards it (height kept steady)
  const follow = (): boolean => {
    if (!dancer) return false;
    dancer.pelvis(p);
    if (!Number.isFinite(p.x + p.z)) return false;
    const dx = (p.x - focus.x) * 0.08,
      dz = (p.z - focus.z) * 0.08;
    if (Math.abs(dx) + Math.abs(dz) < 5e-4) return false; // settled within ~6 mm: stop redrawing
    focus.x += dx;
    focus.z += dz;
    controls.target.x += dx;
    controls.target.z += dz;
    camera.position.x += dx;
    camera.position.z += dz;
    sun.position.set(focus.x + SUN_AT.x, SUN_AT.y, focus.z + SUN_AT.z);
    sun.target.position.set(focus.x, 0, focus.z);
    return true;
  };
  let stale = true;

  return {
    renderer,
    quality: q,
    setDancer(d) {
      if (dancer) scene.remove(dancer.object);
      dancer = d;
      if (d && q.cpuSkin) void d.skinOnCpu?.(q.triangles)?.then(() => (stale = true));
      if (d) scene.add(d.object);
      stale = true;
    },
    showDancer(visible) {
      if (dancer) dancer.object.visible = visible;
      if (blob) blob.visible = visible;
      stale = true;
    },
    invalidate() {
      stale = true;
    },
    render() {
      const sized = resize(),
        followed = follow(),
        moved = controls.update();
      if (!(stale || sized || followed || moved)) return;
      stale = false;
      if (blob && dancer) {
        dancer.pelvis(p);
        if (Number.isFinite(p.x + p.z)) blob.position.set(p.x, 0.003, p.z);
      }
      if (rows) drawFloorRows(renderer, camera, rows);
      renderer.render(scene, camera);
    },
    dispose() {
      controls.dispose();
      renderer.dispose();
    },
  };
}
