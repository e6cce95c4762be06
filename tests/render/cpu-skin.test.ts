// Skinning on the CPU (src/render/cpu-skin.ts), which the stage uses where WebGL runs in software: after any pose, the
// twin's every vertex stands where three's own skinning (SkinnedMesh.getVertexPosition) puts it, and its normals are
// the skin matrices' turn of the rest normals; the skinned mesh is hidden and the twin drawn with its material.
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { Matrix4, type Mesh, type SkinnedMesh, Vector3 } from 'three';
import { describe, expect, it } from 'vitest';
import { loadAvatar } from '../../src/render/avatar.ts';
import { frameWith, glb, humanoid, MIXAMO } from './rig-fixtures.ts';

const GLB = resolve(__dirname, '../../public/avatar.glb');

// dancer object -> its hidden skinned meshes and their twins, in the same order
function pairs(root: Mesh['parent']): [SkinnedMesh, Mesh][] {
  const skinned: SkinnedMesh[] = [],
    twins: Mesh[] = [];
  root!.traverse((o) => {
    if ((o as SkinnedMesh).isSkinnedMesh) skinned.push(o as SkinnedMesh);
    else if ((o as Mesh).isMesh && o.name.endsWith('(skinned on the CPU)')) twins.push(o as Mesh);
  });
  return skinned.map((s, i) => [s, twins[i]]);
}

// skinned mesh, vertex -> its normal turned by the weighted skin matrices, as three's vertex shader does
function skinnedNormal(s: SkinnedMesh, v: number): Vector3 {
  const n = new Vector3().fromBufferAttribute(s.geometry.getAttribute('normal'), v);
  const skinIndex = s.geometry.getAttribute('skinIndex'),
    skinWeight = s.geometry.getAttribute('skinWeight');
  const sum = new Matrix4().set(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0);
  for (let k = 0; k < 4; k++) {
    const w = skinWeight.getComponent(v, k);
    if (!w) continue;
    const bone = new Matrix4().fromArray(s.skeleton.boneMatrices!, skinIndex.getComponent(v, k) * 16);
    const m = s.bindMatrixInverse.clone().multiply(bone).multiply(s.bindMatrix);
    for (let e = 0; e < 16; e++) sum.elements[e] += w * m.elements[e];
  }
  return n.transformDirection(sum); // normalised: the test compares directions
}

describe('skinning on the CPU', () => {
  for (const [name, bytes] of [
    ['public/avatar.glb', () => readFileSync(GLB).buffer.slice(0) as ArrayBuffer],
    ['a Mixamo GLB in an A-pose, in centimetres', () => glb(humanoid({ pose: 'A', units: 100, name: (k) => `mixamorig:${MIXAMO[k]}` }), {}, 100)],
  ] as const) {
    it(`puts every vertex of ${name} where three's skinning does, pose after pose`, async () => {
      const dancer = await loadAvatar(bytes(), name);
      dancer.skinOnCpu!();
      const found = pairs(dancer.object);
      expect(found.length).toBeGreaterThan(0);
      const frames = [frameWith(), frameWith([16, [0.2, 0.4, 0.9], 70], [5, [1, 0.1, 0], 80]), frameWith([1, [1, 0, 0], -50], [19, [0, 1, 0], 90])];
      const data = new Float32Array(frames.length * 219);
      frames.forEach((f, i) => data.set(f, i * 219));
      for (let f = 0; f < frames.length; f++) {
        dancer.pose(data, f);
        for (const [s, twin] of found) {
          expect(s.visible).toBe(false);
          expect(twin.visible && twin.material === s.material).toBe(true);
          const pos = twin.geometry.getAttribute('position');
          const hasNormals = !!s.geometry.getAttribute('normal');
          let worst = 0,
            worstNormal = 0,
            moved = 0;
          const want = new Vector3(),
            got = new Vector3(),
            rest = new Vector3();
          for (let v = 0; v < pos.count; v++) {
            s.getVertexPosition(v, want);
            got.fromBufferAttribute(pos, v);
            worst = Math.max(worst, got.distanceTo(want));
            moved = Math.max(moved, rest.fromBufferAttribute(s.geometry.getAttribute('position'), v).distanceTo(want));
            if (hasNormals) {
              const n = got.fromBufferAttribute(twin.geometry.getAttribute('normal'), v).normalize();
              worstNormal = Math.max(worstNormal, n.distanceTo(skinnedNormal(s, v).normalize()));
            }
          }
          expect(worst).toBeLessThan(1e-4 * Math.max(1, moved));
          expect(worstNormal).toBeLessThan(1e-4);
          if (f > 0) expect(moved).toBeGreaterThan(0.05); // the pose did move the body
        }
      }
    });
  }
});
