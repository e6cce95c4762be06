"""Exported graphs: PyTorch vs onnxruntime (Python) <= 1e-4 on fixed inputs, any batch size; parity files; manifest."""

import json
from pathlib import Path

import numpy as np
import onnx
import onnxruntime as ort
import pytest
import torch
from test_train_tiny import tiny_cfg

from nonstop.ship import export as E
from nonstop.ship import manifest
from nonstop.spec import MUSIC_DIM
from nonstop.train import train as T

TRAIN = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("parity")
    T.train(tiny_cfg(s3=6), d / "run")
    E.export(d / "run", d / "models")
    return d


def test_onnx_matches_pytorch(exported):
    ck, c, rb, tb, preds = E.load_run(exported / "run")
    g = torch.Generator().manual_seed(5)
    for name, (inputs, output) in E.graphs(c).items():
        model = onnx.load(exported / "models" / name)
        assert model.opset_import[0].version >= 18
        assert [i.name for i in model.graph.input] == inputs and [o.name for o in model.graph.output] == [output]
        sess = ort.InferenceSession(str(exported / "models" / name), providers=["CPUExecutionProvider"])
        module = E.graph_module(name, rb, tb, preds)
        for B in (1, 3):  # dynamic batch, incl. 1 (the page) though exported with 2
            ex = {
                "motion": torch.randn(B, 120, 219, generator=g) * 0.3,
                "music": torch.randn(B, 240, MUSIC_DIM, generator=g),
                "prior": torch.randn(B, c.prior, c.d, generator=g),
                "bank": ck["banks"][-1],
                "keys": ck["keys"][-1],
                "values": ck["values"][-1],
                "noise": torch.randn(B, max(c.noise, 1), generator=g),
            }
            ex["past"] = ex["motion"]
            with torch.no_grad():
                want = module(*[ex[k] for k in inputs]).numpy()
            got = sess.run(None, {k: ex[k].numpy() for k in inputs})[0]
            assert got.shape == want.shape
            assert np.abs(got - want).max() <= 1e-4, (name, B, np.abs(got - want).max())


def test_parity_files_replay_in_onnxruntime(exported):
    m = exported / "models"
    idx = json.loads((m / "parity" / "index.json").read_text())["arrays"]
    arr = {k: np.fromfile(m / "parity" / v["file"], "<f4").reshape(v["shape"]) for k, v in idx.items()}
    man = manifest.read(m)
    shape = (3, man["bank"]["codes"], man["bank"]["latent_width"])
    bank, keys, values = np.fromfile(m / "banks" / "all.bin", "<f4").reshape(shape)
    feeds = {
        "motion": arr["motion"],
        "past": arr["motion"],
        "music": arr["music"],
        "prior": arr["prior"],
        "bank": bank,
        "keys": keys,
        "values": values,
        "noise": arr.get("noise"),
    }
    c = E.Config.from_dict(man["config"]["model"])
    assert man["noise"] == c.noise and ("noise" in arr) == bool(c.noise)
    for name, (inputs, output) in E.graphs(c).items():
        sess = ort.InferenceSession(str(m / name), providers=["CPUExecutionProvider"])
        got = sess.run(None, {k: feeds[k] for k in inputs})[0]
        key = output if output != "future" else f"future_{name[len('predictor_') : -5]}"
        assert np.abs(got - arr[key]).max() <= 1e-4, name
    # the predictors' one anchor table (the same in each: data.match_anchors) is stored once (ship.share_anchors)
    shared = man["anchors"]
    assert shared["graphs"] == sorted(f"predictor_{v}.onnx" for v in man["variants"])
    assert (m / shared["file"]).stat().st_size == sum(4 * np.prod(t["shape"]) for t in shared["tensors"])
    for g in shared["graphs"]:
        external = onnx.load(str(m / g), load_external_data=False).graph.initializer
        assert {t.name for t in external if t.data_location == onnx.TensorProto.EXTERNAL} == {
            "pred.anchors",
            "pred.starts",
        }


def test_corrupt_manifest_is_named(tmp_path):
    """ship.manifest.read: a file that does not parse, or lacks a key the readers need, is named with the field."""
    (tmp_path / "manifest.json").write_text("{not json")
    with pytest.raises(manifest.ManifestError, match="manifest.json: corrupt or unreadable manifest"):
        manifest.read(tmp_path)
    (tmp_path / "manifest.json").write_text("{}")
    with pytest.raises(ValueError, match="manifest lacks"):
        manifest.read(tmp_path / "manifest.json")
    whole = {k: {} for k in ("version", "genres", "variants", "feature_norm", "motion_norm", "freezing")}
    dims = {"motion": 219, "music": 35, "past": 120, "music_frames": 240, "future": 20}
    (tmp_path / "manifest.json").write_text(json.dumps({**whole, "dims": dims, "bank": {"codes": 16}}))
    with pytest.raises(ValueError, match=r"manifest lacks \['dims.prior_tokens', 'dims.prior_d'\]"):
        manifest.read(tmp_path)
    (tmp_path / "manifest.json").write_text(
        json.dumps({**whole, "dims": {**dims, "prior_tokens": 2, "prior_d": 32}, "bank": {"codes": 16}})
    )
    with pytest.raises(ValueError, match=r"manifest lacks \['bank.window', 'bank.latents', 'bank.latent_width'\]"):
        manifest.read(tmp_path)


def test_the_shipped_manifests_parse_and_their_bad_fields_are_named():
    """every manifest.json in the repository parses as src/model/manifest.ts parses it; a bad field is named."""
    root = TRAIN.parent
    for folder in ("models", "models/fact", "spec/vectors/generate", "spec/vectors/beat"):
        manifest.read(root / folder)
    good = manifest.read(root / "spec/vectors/beat")
    bad = json.loads(json.dumps(good))
    del bad["beat_time"]["temperature"]
    with pytest.raises(manifest.ManifestError, match='"beat_time.temperature" must be a finite number'):
        manifest.parse(bad, "beat")
    bad = {**json.loads(json.dumps(good)), "K": 20}
    with pytest.raises(manifest.ManifestError, match="one-letter keys of an older exporter"):
        manifest.parse(bad, "old")
    bad = json.loads(json.dumps(good))
    del bad["beat_time"]
    with pytest.raises(manifest.ManifestError, match='"variants.full" is missing'):
        manifest.parse(bad, "no beat time")
    bad = json.loads(json.dumps(good))
    bad["feature_norm"]["mean"] = bad["feature_norm"]["mean"][:-1]
    with pytest.raises(manifest.ManifestError, match='"feature_norm.mean" must be 43 numbers'):
        manifest.parse(bad, "short")


def test_every_manifest_writer_keeps_its_bytes(tmp_path):
    """ship.manifest.write: indent 1, a trailing newline unless asked for none (export's and the vectors' first
    write), byte for byte what the shipped files hold."""
    root = TRAIN.parent
    for folder, newline in (("models", True), ("models/fact", False), ("spec/vectors/beat", True)):
        path = root / folder / "manifest.json"
        manifest.write(tmp_path, json.loads(path.read_text()), newline=newline)
        assert (tmp_path / "manifest.json").read_bytes() == path.read_bytes(), folder


def test_half_weights_keep_float32_arithmetic_and_halve_the_file(tmp_path):
    """ship.half_graph: the large float32 initializers become float16 with a Cast back at the graph's start (small
    ones stay float32); onnxruntime runs it, the outputs move by the weights' rounding alone, the file halves."""
    from onnx import TensorProto, helper, numpy_helper

    from nonstop.ship.store import HALF_MIN, half_graph

    rng = np.random.default_rng(7)
    W = rng.normal(0, 1, (64, 256)).astype(np.float32)  # 16384 values: stored as float16
    b = rng.normal(0, 1, (256,)).astype(np.float32)  # 256 values: under HALF_MIN, stays float32
    assert b.size < HALF_MIN <= W.size
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["x", "W"], ["h"]), helper.make_node("Add", ["h", "b"], ["y"])],
        "g",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [4, 64])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [4, 256])],
        [numpy_helper.from_array(W, "W"), numpy_helper.from_array(b, "b")],
    )
    proto = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)])
    onnx.save(proto, str(tmp_path / "f32.onnx"))
    assert half_graph(proto) == 1
    onnx.checker.check_model(proto)
    onnx.save(proto, str(tmp_path / "f16.onnx"))
    kinds = {t.name: t.data_type for t in proto.graph.initializer}
    assert kinds == {"b": TensorProto.FLOAT, "W__f16": TensorProto.FLOAT16}
    x = rng.normal(0, 1, (4, 64)).astype(np.float32)
    run = lambda f: ort.InferenceSession(str(tmp_path / f)).run(["y"], {"x": x})[0]  # noqa: E731
    want = x @ W.astype(np.float16).astype(np.float32) + b  # float32 arithmetic on the rounded weights
    assert np.allclose(run("f16.onnx"), want, atol=1e-4) and not np.array_equal(run("f16.onnx"), run("f32.onnx"))
    assert (tmp_path / "f16.onnx").stat().st_size < 0.6 * (tmp_path / "f32.onnx").stat().st_size
