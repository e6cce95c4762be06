// Fewer triangles for software WebGL (src/render/fewer-triangles.ts) on the shipped avatar: 30% of the triangles are
// kept, over the same vertices (the index alone changes), every index names one of the body's vertices,
// and the thinned body keeps its outline: the box of the vertices it still draws matches the full body's within 1 cm.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { Box3, type BufferGeometry, type SkinnedMesh, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import { loadAvatar } from '../../src/render/avatar.ts';
import { fewerTriangles } from '../../src/render/fewer-triangles.ts';

const GLB = resolve(__dirname, '../../public/avatar.glb');

// geometry -> the box of the vertices its index draws
function drawnBox(g: BufferGeometry): Box3 {
  const box = new Box3(),
    v = new Vector3(),
    p = g.getAttribute('position');
  for (let i = 0; i < g.index!.count; i++) box.expandByPoint(v.fromBufferAttribute(p, g.index!.getX(i)));
  return box;
}

describe('fewerTriangles', () => {
  it('keeps 30% of the avatar body, over the same vertices, with its outline', async () => {
    const dancer = await loadAvatar(readFileSync(GLB).buffer.slice(0) as ArrayBuffer, 'avatar.glb');
    let body: SkinnedMesh | null = null;
    dancer.object.traverse((o) => {
      if ((o as SkinnedMesh).isSkinnedMesh) body = o as SkinnedMesh;
    });
    const g = (body as unknown as SkinnedMesh).geometry.clone();
    const before = g.index!.count / 3,
      vertices = g.getAttribute('position').count,
      full = drawnBox(g);
    const p = g.getAttribute('position'),
      rest = new Float32Array(3 * p.count);
    for (let i = 0; i < p.count; i++) rest.set([p.getX(i), p.getY(i), p.getZ(i)], 3 * i);
    const kept = await fewerTriangles(g, rest, 0.3);
    expect(kept).toBe(g.index!.count / 3);
    expect(kept).toBeGreaterThan(0.25 * before);
    expect(kept).toBeLessThanOrEqual(0.3 * before + 1);
    expect(g.getAttribute('position').count).toBe(vertices);
    for (let i = 0; i < g.index!.count; i++) expect(g.index!.getX(i)).toBeLessThan(vertices);
    const thin = drawnBox(g);
    expect(thin.min.distanceTo(full.min)).toBeLessThan(0.01); // the avatar is in metres
    expect(thin.max.distanceTo(full.max)).toBeLessThan(0.01);
    expect(await fewerTriangles(g, rest, 1)).toBe(kept); // share 1 leaves it alone
  });
});
