// Skinning on the CPU, for WebGL that runs in software (SwiftShader, llvmpipe): there every vertex's four bone-matrix
// reads run on the CPU inside the renderer, so the skinned mesh is hidden and a plain twin with the same material
// draws positions and normals skinned in JavaScript (about 2 ms a frame for the shipped 13,380-vertex body), with a
// share of its triangles (src/render/fewer-triangles.ts). `npm run bench` prints a drawn frame both ways.
//
//   const skin = skinOnCpu(sceneRoot, 0.3);   // after the bones are posed and the world matrices updated:
//   skin.update();
import { BufferAttribute, type BufferGeometry, type InterleavedBufferAttribute, Matrix4, Mesh, type Object3D, type SkinnedMesh } from 'three';
import { fewerTriangles } from './fewer-triangles.ts';

/** The twins of a scene's skinned meshes; update() re-skins them from the bones' current world matrices. */
export interface CpuSkin {
  /** how many skinned meshes are drawn by a twin (meshes with morph targets stay skinned on the GPU) */
  readonly meshes: number;
  /** resolves when the twins draw their final share of triangles */
  readonly thinned: Promise<void>;
  update(): void;
}

interface Twin {
  source: SkinnedMesh;
  geometry: BufferGeometry;
  position: BufferAttribute;
  normal: BufferAttribute | null;
  /** the rest positions and normals, 4 bone indices and weights per vertex, plain floats */
  rest: { position: Float32Array; normal: Float32Array | null; index: Float32Array; weight: Float32Array };
  /** per bone: bindMatrixInverse * boneMatrix * bindMatrix, column-major */
  joints: Float32Array;
}

/** scene, share of triangles the twins draw -> its skinned meshes (those without morph targets) hidden, each with a
 * plain twin beside it (thinned to that share once the simplifier has loaded: src/render/fewer-triangles.ts). */
export function skinOnCpu(root: Object3D, triangles = 1): CpuSkin {
  const sources: SkinnedMesh[] = [];
  root.traverse((o) => {
    const m = o as SkinnedMesh;
    if (m.isSkinnedMesh && !Object.keys(m.geometry.morphAttributes).length) sources.push(m);
  });
  const twins = sources.map(twinOf);
  // thinned once the simplifier has loaded; where it cannot, every triangle stays
  const thinned = Promise.all(twins.map((t) => (triangles < 1 ? fewerTriangles(t.geometry, t.rest.position, triangles).catch(() => 0) : 0))).then(() => {});
  return {
    meshes: twins.length,
    thinned,
    update() {
      for (const t of twins) skin(t);
    },
  };
}

// attribute (interleaved or not, normalised or not) -> its values as plain floats, itemSize per vertex
function floats(a: BufferAttribute | InterleavedBufferAttribute): Float32Array {
  const out = new Float32Array(a.count * a.itemSize);
  for (let i = 0; i < a.count; i++) for (let c = 0; c < a.itemSize; c++) out[i * a.itemSize + c] = a.getComponent(i, c);
  return out;
}

// skinned mesh -> a plain mesh under the same parent, same transform and material, with its own position and normal
// buffers (the skinned one is hidden: it still carries the bones' binding)
function twinOf(source: SkinnedMesh): Twin {
  const g = source.geometry.clone();
  const normalIn = g.getAttribute('normal');
  const rest = {
    position: floats(g.getAttribute('position')),
    normal: normalIn ? floats(normalIn) : null,
    index: floats(g.getAttribute('skinIndex')),
    weight: floats(g.getAttribute('skinWeight')),
  };
  g.deleteAttribute('skinIndex');
  g.deleteAttribute('skinWeight');
  const position = new BufferAttribute(rest.position.slice(), 3);
  const normal = rest.normal ? new BufferAttribute(rest.normal.slice(), 3) : null;
  g.setAttribute('position', position);
  if (normal) g.setAttribute('normal', normal);
  const twin = new Mesh(g, source.material);
  twin.name = `${source.name} (skinned on the CPU)`;
  twin.position.copy(source.position);
  twin.quaternion.copy(source.quaternion);
  twin.scale.copy(source.scale);
  twin.frustumCulled = false;
  twin.castShadow = source.castShadow;
  twin.renderOrder = source.renderOrder;
  source.parent!.add(twin);
  source.visible = false;
  return { source, geometry: g, position, normal, rest, joints: new Float32Array(16 * source.skeleton.bones.length) };
}

const bone = new Matrix4();

// twin -> its positions and normals from the bones' current world matrices: v' = sum_k w_k J_k v (three's skinning)
function skin(t: Twin): void {
  const s = t.source;
  s.skeleton.update(); // boneMatrices = bone world * bone inverse
  const joint = t.joints;
  for (let b = 0; b < s.skeleton.bones.length; b++) {
    bone.fromArray(s.skeleton.boneMatrices!, b * 16);
    bone.premultiply(s.bindMatrixInverse).multiply(s.bindMatrix);
    joint.set(bone.elements, b * 16);
  }
  const { position: p0, normal: n0, index, weight } = t.rest;
  const p = t.position.array as Float32Array,
    n = t.normal?.array as Float32Array | undefined;
  for (let v = 0, o = 0; o < p0.length; v += 4, o += 3) {
    let px = 0,
      py = 0,
      pz = 0,
      nx = 0,
      ny = 0,
      nz = 0;
    const x = p0[o],
      y = p0[o + 1],
      z = p0[o + 2];
    for (let k = 0; k < 4; k++) {
      const w = weight[v + k];
      if (w === 0) continue;
      const e = index[v + k] * 16;
      px += w * (joint[e] * x + joint[e + 4] * y + joint[e + 8] * z + joint[e + 12]);
      py += w * (joint[e + 1] * x + joint[e + 5] * y + joint[e + 9] * z + joint[e + 13]);
      pz += w * (joint[e + 2] * x + joint[e + 6] * y + joint[e + 10] * z + joint[e + 14]);
      if (n0) {
        const a = n0[o],
          b = n0[o + 1],
          c = n0[o + 2];
        nx += w * (joint[e] * a + joint[e + 4] * b + joint[e + 8] * c);
        ny += w * (joint[e + 1] * a + joint[e + 5] * b + joint[e + 9] * c);
        nz += w * (joint[e + 2] * a + joint[e + 6] * b + joint[e + 10] * c);
      }
    }
    p[o] = px;
    p[o + 1] = py;
    p[o + 2] = pz;
    if (n) {
      n[o] = nx;
      n[o + 1] = ny;
      n[o + 2] = nz;
    }
  }
  t.position.needsUpdate = true;
  if (t.normal) t.normal.needsUpdate = true;
}
