"""How models/ stores what it ships, each constant once.  python -m nonstop.ship.store ../models (rewrites it in place)

1. The app variant danced in beat time (manifest "beat_time") never runs a frame-time predictor: its
   predictor_<variant>.onnx, its "variants" entry and its parity future are not shipped (drop_beat_time_predictor).
2. units.bin holds the units' rotations as float16 (the loop orthonormalises every frame) and their root translations
   as float32 (a float16 step of up to 1 mm a frame shows as jitter), manifest beat_time.units_dtype (write_units,
   read_units; TypeScript twin src/model/seed.ts readUnits).
3. The frame-time predictors' anchor futures and their starts (model.Predictor's buffers, the same table in each:
   data.match_anchors) are one file, anchors.bin, that every predictor_<variant>.onnx reads as ONNX external data
   (manifest "anchors": the file, the graphs and each tensor's name, shape and offset; share_anchors). The graphs'
   inputs and arithmetic do not change; onnxruntime finds the file beside the graph (Python: by the graph's path,
   src/model/sessions.ts: as the session's externalData).
4. The beat-time chooser's weights are stored as float16 and cast to float32 where the graph starts, so its
   arithmetic stays float32 (weights_to_half; manifest beat_time.chooser_weights). Its logits move by rounding alone,
   and the units it picks on the held-out songs are the same (models/NOTES.md "What ships").

Run on a folder that is already so, it changes nothing.
"""

import argparse
import json
from pathlib import Path

import numpy as np

from nonstop.ship import manifest
from nonstop.spec import DIM, ROT

ANCHORS_FILE = "anchors.bin"
SHARED = ("pred.anchors", "pred.starts")  # initializer names of model.Predictor's anchors and starts buffers

# beat_time.units_dtype: the file is every frame's rotations [frames, 216], then every frame's translation [frames, 3]
UNITS_DTYPE = {"rotations": "float16", "translation": "float32"}
_NUMPY = {"float16": "<f2", "float32": "<f4"}


def drop_beat_time_predictor(models, log=print) -> list[str]:
    """models dir -> the files removed: where the manifest has "beat_time", the app variant's frame-time predictor,
    its "variants" entry and parity/future_<variant>.bin with its index entry (the chooser dances that variant)."""
    models = Path(models)
    man = manifest.read(models)
    # the app variant ("full" in the manifest, its written name) is the beat-time dance here, not the frame-time
    # predictor train.train.FRAME_FULL that shares the name: that predictor is what goes
    beat_app = manifest.app_variant(man)
    if not man.get("beat_time") or beat_app not in man["variants"]:
        return []
    gone = [man["variants"].pop(beat_app)["predictor"]]
    index_path = models / "parity" / "index.json"
    if index_path.exists():
        index = json.loads(index_path.read_text())
        entry = index["arrays"].pop(f"future_{beat_app}", None)
        if entry:
            gone.append(f"parity/{entry['file']}")
            index_path.write_text(json.dumps(index, indent=1))
    for f in gone:
        (models / f).unlink(missing_ok=True)
    manifest.write(models, man)
    log(f"{models}: variant {beat_app} dances in beat time; removed {', '.join(gone)}")
    return gone


def write_units(path, frames: np.ndarray, dtype: dict = UNITS_DTYPE) -> dict:
    """(frames, 219) -> path holding them as `dtype` (beat_time.units_dtype: rotations, then translation); -> dtype."""
    frames = np.asarray(frames).reshape(-1, DIM)
    with open(path, "wb") as f:
        f.write(frames[:, :ROT].astype(_NUMPY[dtype["rotations"]]).tobytes())
        f.write(frames[:, ROT:].astype(_NUMPY[dtype["translation"]]).tobytes())
    return dict(dtype)


def read_units(path, dtype: dict | None) -> np.ndarray:
    """units.bin + beat_time.units_dtype (None: float32 frames [frames, 219], models 0.8.1) -> (frames, 219) float32;
    a clear error naming the file when its size does not fit."""
    raw = Path(path).read_bytes()
    if dtype is None:
        if len(raw) % (4 * DIM):
            raise ValueError(f"{path}: {len(raw)} bytes is not a whole number of float32 frames of {DIM}")
        return np.frombuffer(raw, "<f4").reshape(-1, DIM).copy()
    rot, tr = (np.dtype(_NUMPY[dtype[k]]) for k in ("rotations", "translation"))
    per = ROT * rot.itemsize + (DIM - ROT) * tr.itemsize
    if len(raw) % per:
        raise ValueError(f"{path}: {len(raw)} bytes is not a whole number of frames of {per} bytes ({dtype})")
    n = len(raw) // per
    out = np.empty((n, DIM), np.float32)
    out[:, :ROT] = np.frombuffer(raw, rot, n * ROT).reshape(n, ROT)
    out[:, ROT:] = np.frombuffer(raw, tr, n * (DIM - ROT), offset=n * ROT * rot.itemsize).reshape(n, DIM - ROT)
    return out


def units_to_half(models, log=print) -> bool:
    """models dir -> True when it rewrote units.bin from float32 frames to UNITS_DTYPE (same table, same offsets)."""
    models = Path(models)
    man = manifest.read(models)
    bt = man.get("beat_time")
    if not bt or bt.get("units_dtype") == UNITS_DTYPE:
        return False
    path = models / bt["units"]
    frames = read_units(path, bt.get("units_dtype"))
    bt["units_dtype"] = write_units(path, frames)
    manifest.write(models, man)
    log(f"{path}: {len(frames)} frames as {UNITS_DTYPE}")
    return True


HALF_MIN = 1024  # initializers of at least this many float32 values are stored as float16 by weights_to_half


def half_graph(proto, min_size: int = HALF_MIN) -> int:
    """onnx ModelProto -> (in place) every float32 initializer of at least min_size values stored as float16, with a
    Cast back to float32 at the graph's start under its old name; returns how many it stored so."""
    import onnx  # onnx only where a graph is rewritten: eval.share reads units.bin through this module alone
    from onnx import helper, numpy_helper  # with onnx above

    g, casts, n = proto.graph, [], 0
    for init in list(g.initializer):
        if init.data_type != onnx.TensorProto.FLOAT or int(np.prod(init.dims)) < min_size:
            continue
        a = numpy_helper.to_array(init)
        half = numpy_helper.from_array(a.astype(np.float16), f"{init.name}__f16")
        casts.append(helper.make_node("Cast", [half.name], [init.name], to=onnx.TensorProto.FLOAT))
        g.initializer.remove(init)
        g.initializer.append(half)
        n += 1
    for node in reversed(casts):
        g.node.insert(0, node)
    return n


def weights_to_half(models, log=print) -> bool:
    """models dir -> True when it stored the beat-time chooser's weights as float16 (half_graph; manifest
    beat_time.chooser_weights "float16")."""
    import onnx  # onnx only where a graph is rewritten (half_graph)

    models = Path(models)
    man = manifest.read(models)
    bt = man.get("beat_time")
    if not bt or bt.get("chooser_weights") == "float16":
        return False
    path = models / bt["chooser"]
    proto = onnx.load(str(path))
    n = half_graph(proto)
    onnx.checker.check_model(proto)
    onnx.save(proto, str(path))
    bt["chooser_weights"] = "float16"
    manifest.write(models, man)
    log(f"{path}: {n} weights as float16 ({path.stat().st_size / 1e6:.2f} MB)")
    return True


def share_anchors(models, log=print) -> dict | None:
    """models dir -> the manifest's "anchors" entry after moving the SHARED initializers that every predictor named in
    "variants" holds with the same values into models/anchors.bin (float32, little-endian, one after another), each
    graph reading them from there; None where there is nothing to share (or it is shared already)."""
    import onnx  # onnx only where a graph is rewritten (share_anchors)
    from onnx import external_data_helper, numpy_helper  # with onnx above

    models = Path(models)
    man = manifest.read(models)
    if man.get("anchors"):
        return None
    graphs = sorted({e["predictor"] for e in man["variants"].values()})
    protos = {g: onnx.load(str(models / g)) for g in graphs}
    inits = {g: {t.name: t for t in p.graph.initializer} for g, p in protos.items()}
    values = {}
    for name in SHARED:
        arrays = [numpy_helper.to_array(inits[g][name]) for g in graphs if name in inits[g]]
        if graphs and len(arrays) == len(graphs) and all(a.dtype == np.float32 for a in arrays):
            if all(np.array_equal(a, arrays[0]) for a in arrays):
                values[name] = arrays[0]
    if not values:
        return None
    tensors, blob = [], bytearray()
    for name, a in values.items():
        tensors.append({"name": name, "shape": list(a.shape), "offset": len(blob)})
        blob += a.astype("<f4").tobytes()
    (models / ANCHORS_FILE).write_bytes(bytes(blob))
    for g, proto in protos.items():
        for t in tensors:
            init = inits[g][t["name"]]
            init.CopyFrom(numpy_helper.from_array(values[t["name"]], t["name"]))  # raw_data, as set_external_data needs
            n = len(init.raw_data)
            external_data_helper.set_external_data(init, ANCHORS_FILE, offset=t["offset"], length=n)
            init.ClearField("raw_data")  # the values now live in the file alone
        onnx.save(proto, str(models / g))
    entry = {"file": ANCHORS_FILE, "dtype": "float32", "graphs": graphs, "tensors": tensors}
    man["anchors"] = entry
    manifest.write(models, man)
    log(f"{models}: {', '.join(values)} ({len(blob) / 1e6:.2f} MB) once in {ANCHORS_FILE} for {', '.join(graphs)}")
    return entry


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", help="the models folder to rewrite in place (e.g. ../models)")
    a = ap.parse_args()
    models = Path(a.models)
    before = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    drop_beat_time_predictor(models)
    units_to_half(models)
    share_anchors(models)
    weights_to_half(models)
    after = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    print(f"{models}: {before / 1e6:.2f} MB -> {after / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
