"""One-off: the CC0 MakeHuman body -> public/avatar.glb, skinned to the SMPL 24-joint skeleton of spec/skeleton.json.

    .venv/bin/python train/research/avatar_convert.py [--src ../shared/data/body/makehuman_cc0] [--out public/avatar.glb]

Steps: read the body part of base.obj (vertices 0-13379, decimetres y-up), merge the 53-bone game-engine weights onto
the 24 SMPL joints (max 4 influences), re-pose the mesh from MakeHuman's A-pose into SMPL's T-pose rest (each bone
moved so its head sits on the SMPL joint and it points along the SMPL bone), then write a GLB whose joint nodes carry
the SMPL rest offsets with identity rotations. So an SMPL local rotation R_j goes straight into joint j's quaternion.
"""

import argparse
import json
import os
import struct

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BODY_VERTS = 13380

# MakeHuman game-engine bone -> SMPL joint whose rotation moves it (the bone whose head sits on that joint).
BONE_TO_SMPL = {
    "Root": "pelvis",
    "pelvis": "pelvis",
    "spine_01": "spine1",
    "spine_02": "spine2",
    "spine_03": "spine3",
    "neck_01": "neck",
    "head": "head",
}
for s, side in (("l", "left"), ("r", "right")):
    BONE_TO_SMPL.update(
        {
            f"thigh_{s}": f"{side}_hip",
            f"calf_{s}": f"{side}_knee",
            f"foot_{s}": f"{side}_ankle",
            f"ball_{s}": f"{side}_foot",
            f"clavicle_{s}": f"{side}_collar",
            f"upperarm_{s}": f"{side}_shoulder",
            f"lowerarm_{s}": f"{side}_elbow",
            f"hand_{s}": f"{side}_wrist",
        }
    )
    for f in ("thumb", "index", "middle", "ring", "pinky"):
        for k in ("01", "02", "03"):
            BONE_TO_SMPL[f"{f}_{k}_{s}"] = f"{side}_hand"

# SMPL joint -> the MakeHuman bone whose head marks that joint's position.
SMPL_TO_HEAD = {
    "pelvis": None,
    "spine1": "spine_01",
    "spine2": "spine_02",
    "spine3": "spine_03",
    "neck": "neck_01",
    "head": "head",
}
for s, side in (("l", "left"), ("r", "right")):
    SMPL_TO_HEAD.update(
        {
            f"{side}_hip": f"thigh_{s}",
            f"{side}_knee": f"calf_{s}",
            f"{side}_ankle": f"foot_{s}",
            f"{side}_foot": f"ball_{s}",
            f"{side}_collar": f"clavicle_{s}",
            f"{side}_shoulder": f"upperarm_{s}",
            f"{side}_elbow": f"lowerarm_{s}",
            f"{side}_wrist": f"hand_{s}",
            f"{side}_hand": f"middle_01_{s}",
        }
    )


# obj path -> (V,3) metres SMPL frame, (F,3) triangles; only faces wholly inside the body vertex range
def read_body_obj(path):
    verts, tris = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                verts.append([float(x) for x in line.split()[1:4]])
            elif line.startswith("f "):
                idx = [int(t.split("/")[0]) - 1 for t in line.split()[1:]]
                if max(idx) < BODY_VERTS:
                    tris.extend([idx[0], idx[i], idx[i + 1]] for i in range(1, len(idx) - 1))
    v = np.asarray(verts[:BODY_VERTS], dtype=np.float64) * 0.1
    if not np.isfinite(v).all() or len(v) != BODY_VERTS:
        raise ValueError(f"{path}: expected {BODY_VERTS} finite body vertices, got {len(v)}")
    return v, np.asarray(tris, dtype=np.int64)


# rig json -> {bone: head position (metres, SMPL frame: x, z_rig, -y_rig)}
def read_rig_heads(path):
    rig = json.load(open(path))
    return {
        b: np.array(
            [d["head"]["default_position"][0], d["head"]["default_position"][2], -d["head"]["default_position"][1]]
        )
        for b, d in rig.items()
    }


# weights json, joint names -> (V,4) joint indices, (V,4) weights summing to 1 (top 4 of the merged SMPL weights)
def merge_weights(path, names):
    w = json.load(open(path))["weights"]
    dense = np.zeros((BODY_VERTS, len(names)))
    for bone, pairs in w.items():
        if bone not in BONE_TO_SMPL:
            raise ValueError(f"{path}: bone {bone!r} has no SMPL mapping")
        j = names.index(BONE_TO_SMPL[bone])
        for i, x in pairs:
            if i < BODY_VERTS:
                dense[i, j] += x
    idx = np.argsort(-dense, axis=1)[:, :4]
    wt = np.take_along_axis(dense, idx, axis=1)
    if (wt.sum(1) <= 0).any():
        raise ValueError(f"{path}: some body vertices have no weight")
    wt /= wt.sum(1, keepdims=True)
    return idx, wt


# unit vectors a, b -> 3x3 rotation taking a onto b by the shortest arc
def swing(a, b):
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    v, c = np.cross(a, b), float(np.dot(a, b))
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k / (1 + c)


# skeleton json -> (24,3) absolute SMPL rest joint positions
def smpl_rest(skel):
    off, par = np.array(skel["offsets"]), skel["parents"]
    pos = np.zeros_like(off)
    for j, p in enumerate(par):
        pos[j] = off[j] if p < 0 else pos[p] + off[j]
    return pos


# MakeHuman joints + SMPL rest -> per-joint 4x4 world transforms moving each MakeHuman segment onto its SMPL place
def fit_transforms(names, parents, mh_joint, smpl_pos):
    children = {j: [c for c, p in enumerate(parents) if p == j] for j in range(len(names))}
    rot = [np.eye(3)] * len(names)
    for j, name in enumerate(names):
        kids = children[j]
        if name == "spine3":
            kids = [names.index("neck")]
        if name == "pelvis":
            kids = [names.index("spine1")]
        if kids:
            c = kids[0]
            rot[j] = swing(mh_joint[c] - mh_joint[j], smpl_pos[c] - smpl_pos[j])
        elif parents[j] >= 0:
            rot[j] = rot[parents[j]]
    mats = []
    for j in range(len(names)):
        m = np.eye(4)
        m[:3, :3] = rot[j]
        m[:3, 3] = smpl_pos[j] - rot[j] @ mh_joint[j]
        mats.append(m)
    return np.stack(mats)


# (V,3) vertices, (V,4) joints/weights, (24,4,4) transforms -> (V,3) linear-blend-skinned vertices
def skin(v, idx, wt, mats):
    vh = np.concatenate([v, np.ones((len(v), 1))], 1)
    out = np.zeros_like(v)
    for k in range(4):
        out += wt[:, k : k + 1] * np.einsum("vij,vj->vi", mats[idx[:, k]], vh)[:, :3]
    return out


# (V,3), (F,3) -> (V,3) unit area-weighted vertex normals
def vertex_normals(v, f):
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)


# arrays + skeleton -> GLB bytes (one skinned mesh, 24 joint nodes, no animation)
def write_glb(path, pos, nrm, idx, wt, tris, names, offsets, parents):
    blobs, views, accessors = [], [], []

    def add(arr, comp, typ, target=None, minmax=False):
        data = arr.tobytes()
        off = sum(len(b) for b in blobs)
        blobs.append(data + b"\0" * (-len(data) % 4))
        view = {"buffer": 0, "byteOffset": off, "byteLength": len(data)}
        if target:
            view["target"] = target
        views.append(view)
        acc = {"bufferView": len(views) - 1, "componentType": comp, "count": len(arr), "type": typ}
        if minmax:
            acc["min"], acc["max"] = arr.min(0).tolist(), arr.max(0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    rest = smpl_rest({"offsets": offsets, "parents": parents})
    ibm = np.tile(np.eye(4), (len(names), 1, 1))
    ibm[:, :3, 3] = -rest
    a_pos = add(pos.astype(np.float32), 5126, "VEC3", 34962, True)
    a_nrm = add(nrm.astype(np.float32), 5126, "VEC3", 34962)
    a_j = add(idx.astype(np.uint8), 5121, "VEC4", 34962)
    a_w = add(wt.astype(np.float32), 5126, "VEC4", 34962)
    a_i = add(tris.reshape(-1).astype(np.uint16), 5123, "SCALAR", 34963)
    # glTF matrices are column-major
    a_ibm = add(np.ascontiguousarray(ibm.transpose(0, 2, 1)).astype(np.float32), 5126, "MAT4")
    nodes = [{"name": "avatar", "children": [1, 2]}, {"name": "body", "mesh": 0, "skin": 0}]
    base = len(nodes)
    for j, name in enumerate(names):
        node = {"name": name, "translation": [float(x) for x in offsets[j]]}
        kids = [base + c for c, p in enumerate(parents) if p == j]
        if kids:
            node["children"] = kids
        nodes.append(node)
    nodes[0]["children"] = [base, 1]
    gltf = {
        "asset": {
            "version": "2.0",
            "generator": "nonstop train/research/avatar_convert.py",
            "copyright": "CC0 1.0: MakeHuman/MPFB2 base mesh (see avatar-LICENSE.txt)",
        },
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": nodes,
        "meshes": [
            {
                "name": "body",
                "primitives": [
                    {
                        "attributes": {"POSITION": a_pos, "NORMAL": a_nrm, "JOINTS_0": a_j, "WEIGHTS_0": a_w},
                        "indices": a_i,
                        "material": 0,
                    }
                ],
            }
        ],
        "materials": [
            {
                "name": "mannequin",
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.86, 0.80, 0.74, 1.0],
                    "metallicFactor": 0.0,
                    "roughnessFactor": 0.62,
                },
            }
        ],
        "skins": [
            {
                "name": "smpl",
                "joints": list(range(base, base + len(names))),
                "skeleton": base,
                "inverseBindMatrices": a_ibm,
            }
        ],
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": sum(len(b) for b in blobs)}],
        "extras": {"skeleton": "smpl24", "soleY": float(pos[:, 1].min())},
    }
    js = json.dumps(gltf, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    binary = b"".join(blobs)
    total = 12 + 8 + len(js) + 8 + len(binary)
    with open(path, "wb") as f:
        f.write(struct.pack("<III", 0x46546C67, 2, total))
        f.write(struct.pack("<II", len(js), 0x4E4F534A) + js)
        f.write(struct.pack("<II", len(binary), 0x004E4942) + binary)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--src", default=os.path.join(os.path.dirname(ROOT), "shared/data/body/makehuman_cc0"))
    ap.add_argument("--out", default=os.path.join(ROOT, "public/avatar.glb"))
    args = ap.parse_args()
    skel = json.load(open(os.path.join(ROOT, "spec/skeleton.json")))
    names, parents = skel["joint_names"], skel["parents"]
    v, tris = read_body_obj(os.path.join(args.src, "base.obj"))
    heads = read_rig_heads(os.path.join(args.src, "rig.game_engine.json"))
    idx, wt = merge_weights(os.path.join(args.src, "weights.game_engine.json"), names)
    mh = np.stack(
        [heads[SMPL_TO_HEAD[n]] if SMPL_TO_HEAD[n] else (heads["thigh_l"] + heads["thigh_r"]) / 2 for n in names]
    )
    smpl = smpl_rest(skel)
    # uniform scale so MakeHuman's ankle-to-head span matches SMPL's, about the pelvis
    span = lambda p: (
        p[names.index("head"), 1] - (p[names.index("left_ankle"), 1] + p[names.index("right_ankle"), 1]) / 2
    )
    scale = span(smpl) / span(mh)
    v = (v - mh[0]) * scale + mh[0]
    mh = (mh - mh[0]) * scale + mh[0]
    posed = skin(v, idx, wt, fit_transforms(names, parents, mh, smpl))
    nrm = vertex_normals(posed, tris)
    # outward normals: the front-most vertex must face +z, else flip the winding
    if nrm[np.argmax(posed[:, 2]), 2] < 0:
        tris = tris[:, [0, 2, 1]]
        nrm = -nrm
    write_glb(args.out, posed, nrm, idx, wt, tris, names, skel["offsets"], parents)
    print(
        f"{args.out}: {len(posed)} vertices, {len(tris)} triangles, scale {scale:.4f}, "
        f"height {posed[:, 1].max() - posed[:, 1].min():.3f} m, sole y {posed[:, 1].min():.3f}, "
        f"{os.path.getsize(args.out) / 1e6:.2f} MB"
    )


if __name__ == "__main__":
    main()
