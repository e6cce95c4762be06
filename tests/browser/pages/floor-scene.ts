// Page side of floor.browser.test.ts (served by the vite dev server): one canvas drawn twice from the same camera, once
// with the floor as a fogged MeshBasicMaterial plane (three's own way) and once as drawFloorRows' clears, each read back.
import { Color, Fog, Mesh, MeshBasicMaterial, PerspectiveCamera, PlaneGeometry, Scene, SRGBColorSpace, WebGLRenderer } from 'three';
import { drawFloorRows } from '../../../src/render/floor-rows.ts';

export interface View {
  position: [number, number, number];
  target: [number, number, number];
  fov: number;
}

/** (canvas size, views) -> per view the largest per-channel difference between the two pictures, the worst pixel
 * and the share of pixels that show floor (differ from the sky) */
export function compare(width: number, height: number, views: View[]): { maxDiff: number; floorShare: number; worst: string }[] {
  const canvas = document.createElement('canvas');
  canvas.width = width;
  canvas.height = height;
  const renderer = new WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.outputColorSpace = SRGBColorSpace;
  const look = { floor: new Color(0xd5dbe4).multiplyScalar(0.9), sky: new Color(0xe8ecf2), fog: new Fog(0xe8ecf2, 9, 22) };
  const scene = new Scene();
  scene.background = look.sky;
  scene.fog = look.fog;
  const plane = new Mesh(new PlaneGeometry(400, 400), new MeshBasicMaterial({ color: look.floor }));
  plane.rotation.x = -Math.PI / 2;
  scene.add(plane);
  const camera = new PerspectiveCamera(40, width / height, 0.05, 60);
  const read = () => {
    const gl = renderer.getContext(),
      px = new Uint8Array(width * height * 4);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, px);
    return px;
  };
  return views.map((v) => {
    camera.fov = v.fov;
    camera.updateProjectionMatrix();
    camera.position.set(...v.position);
    camera.lookAt(...v.target);
    renderer.autoClear = true;
    scene.background = look.sky;
    plane.visible = true;
    renderer.render(scene, camera);
    const reference = read();
    renderer.autoClear = false;
    scene.background = null; // a colour background makes three clear even with autoClear off
    plane.visible = false;
    drawFloorRows(renderer, camera, look);
    renderer.render(scene, camera); // nothing left to draw but the clears: the stage draws its grid and dancer here
    const rows = read();
    let maxDiff = 0,
      floor = 0,
      worst = '';
    const skyRgb = new Color().copy(look.sky).convertLinearToSRGB();
    for (let i = 0; i < reference.length; i += 4) {
      for (let c = 0; c < 3; c++) {
        const d = Math.abs(reference[i + c] - rows[i + c]);
        if (d > maxDiff)
          worst = `row ${Math.floor(i / 4 / width)} x ${(i / 4) % width}: ${reference.slice(i, i + 3).join(',')} vs ${rows.slice(i, i + 3).join(',')}`;
        maxDiff = Math.max(maxDiff, d);
      }
      if (Math.abs(reference[i] - Math.round(skyRgb.r * 255)) + Math.abs(reference[i + 2] - Math.round(skyRgb.b * 255)) > 2) floor++;
    }
    return { maxDiff, floorShare: floor / (width * height), worst };
  });
}
