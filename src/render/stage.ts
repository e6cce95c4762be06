// The three.js stage: floor, lights, soft shadow and an orbit camera that follows the dancer.
import {
  Color, DirectionalLight, Fog, GridHelper, HemisphereLight, Mesh, MeshStandardMaterial, PCFShadowMap,
  PerspectiveCamera, PlaneGeometry, Scene, SRGBColorSpace, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import type { Dancer } from './avatar.ts';

/** Background (sky) colour; the browser test compares screenshots against the floor-only stage. */
export const BACKGROUND = 0xe8ecf2;

export interface Stage {
  renderer: WebGLRenderer;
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

/** True when a WebGL2 context can be created in this browser. */
export function hasWebGL(): boolean {
  try {
    return !!document.createElement('canvas').getContext('webgl2');
  } catch {
    return false;
  }
}

// scene -> the floor disc, grid and lights added
function buildSet(scene: Scene): DirectionalLight {
  scene.background = new Color(BACKGROUND);
  scene.fog = new Fog(BACKGROUND, 9, 22);
  scene.add(new HemisphereLight(0xffffff, 0xb9c2cf, 1.6));
  const sun = new DirectionalLight(0xffffff, 2.2);
  sun.position.set(2.5, 5, 3.5);
  sun.castShadow = true;
  sun.shadow.mapSize.set(1024, 1024);
  Object.assign(sun.shadow.camera, { left: -2.5, right: 2.5, top: 2.5, bottom: -2.5, near: 0.5, far: 15 });
  sun.shadow.bias = -0.0005;
  scene.add(sun, sun.target);
  const floor = new Mesh(new PlaneGeometry(60, 60), new MeshStandardMaterial({ color: 0xd5dbe4, roughness: 0.95 }));
  floor.rotation.x = -Math.PI / 2;
  floor.receiveShadow = true;
  scene.add(floor);
  const grid = new GridHelper(60, 120, 0xb4bfcd, 0xc6cfda);
  grid.position.y = 0.001;
  scene.add(grid);
  return sun;
}

/** Creates the stage in `canvas`; throws a clear error when WebGL is not available. */
export function createStage(canvas: HTMLCanvasElement): Stage {
  if (!hasWebGL()) throw new Error('WebGL is not available in this browser, so the dancer cannot be drawn. Try another browser or enable hardware acceleration.');
  const renderer = new WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  renderer.outputColorSpace = SRGBColorSpace;
  renderer.shadowMap.enabled = true;
  renderer.shadowMap.type = PCFShadowMap;
  const scene = new Scene();
  const sun = buildSet(scene);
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
    const w = canvas.clientWidth || 640, h = canvas.clientHeight || 480;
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
    const dx = (p.x - focus.x) * 0.08, dz = (p.z - focus.z) * 0.08;
    if (Math.abs(dx) + Math.abs(dz) < 1e-5) return false;
    focus.x += dx; focus.z += dz;
    controls.target.x += dx; controls.target.z += dz;
    camera.position.x += dx; camera.position.z += dz;
    sun.position.set(focus.x + 2.5, 5, focus.z + 3.5);
    sun.target.position.set(focus.x, 0, focus.z);
    return true;
  };
  let stale = true;

  return {
    renderer,
    setDancer(d) {
      if (dancer) scene.remove(dancer.object);
      dancer = d;
      if (d) scene.add(d.object);
      stale = true;
    },
    showDancer(visible) {
      if (dancer) dancer.object.visible = visible;
      stale = true;
    },
    invalidate() {
      stale = true;
    },
    render() {
      const sized = resize(), followed = follow(), moved = controls.update();
      if (!(stale || sized || followed || moved)) return;
      stale = false;
      renderer.render(scene, camera);
    },
    dispose() {
      controls.dispose();
      renderer.dispose();
    },
  };
}
