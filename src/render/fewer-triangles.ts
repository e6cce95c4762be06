// A mesh drawn with fewer triangles, for WebGL that runs in software, where each triangle's setup costs the CPU (the
// shipped avatar has 26,756). The simplifier (meshoptimizer) only picks a new index list over the same vertices, so
// skin weights, normals and UVs stay as they are, and each material group is thinned on its own.
//
//   await fewerTriangles(mesh.geometry, restPositions, 0.3);   // -> the triangles kept
import { BufferAttribute, type BufferGeometry } from 'three';

const MAX_ERROR = 0.002; // at most this share of the mesh's size away from the full surface (3.6 mm on a 1.8-m body)

/** geometry, its vertices' positions to judge the surface by (x, y, z per vertex: the rest pose), share of triangles
 * to keep -> the index replaced by the simplified one; resolves to the triangles drawn (the geometry is left alone
 * when it has no index or share >= 1). */
export async function fewerTriangles(g: BufferGeometry, positions: Float32Array, share: number): Promise<number> {
  const index = g.index;
  if (!index || share >= 1) return (index?.count ?? positions.length / 3) / 3;
  const { MeshoptSimplifier } = await import('meshoptimizer/simplifier');
  await MeshoptSimplifier.ready;
  const all = Uint32Array.from(index.array);
  const groups = g.groups.length ? g.groups : [{ start: 0, count: all.length, materialIndex: 0 }];
  const parts: Uint32Array[] = [];
  const kept: typeof g.groups = [];
  let at = 0;
  for (const group of groups) {
    const own = all.subarray(group.start, group.start + group.count);
    const target = Math.max(3, Math.floor((own.length * share) / 3) * 3);
    const [thin] = MeshoptSimplifier.simplify(own, positions, 3, target, MAX_ERROR, ['LockBorder']);
    parts.push(thin);
    kept.push({ start: at, count: thin.length, materialIndex: group.materialIndex });
    at += thin.length;
  }
  const out = positions.length / 3 > 65535 ? new Uint32Array(at) : new Uint16Array(at);
  at = 0;
  for (const part of parts) {
    out.set(part, at);
    at += part.length;
  }
  g.setIndex(new BufferAttribute(out, 1));
  if (g.groups.length) {
    g.clearGroups();
    for (const k of kept) g.addGroup(k.start, k.count, k.materialIndex);
  }
  return out.length / 3;
}
