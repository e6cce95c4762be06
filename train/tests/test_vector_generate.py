"""spec/vectors/generate.json: the fixed model in spec/vectors/generate/, rebuilt from weights.npz, reproduces every
variant's stored frames through model.rollout (rollout, and generate_dance), fed the take's noise from
nonstop.noise; its ONNX graphs are the same model. tests/model/generate-vector.test.ts holds the app's generate() to
the same frames. Rewrite: cd train && ../.venv/bin/python -m nonstop.ship.vectors --generate ../spec/vectors"""

import json

import numpy as np
import pytest
import torch

from nonstop.model.rollout import generate_dance, rollout
from nonstop.noise import take_noise
from nonstop.phase import music_input
from nonstop.ship import vectors as V
from nonstop.skeleton import SPEC_DIR
from nonstop.spec import FUTURE, MUSIC, MUSIC_DIM, PAST
from nonstop.train.checkpoint import VARIANTS, step_modules

VEC = SPEC_DIR / "vectors" / "generate.json"
DIR = SPEC_DIR / "vectors" / "generate"


@pytest.fixture(scope="module")
def vec():
    torch.set_num_threads(1)
    v = json.loads(VEC.read_text())
    man, c, rb, tb, preds, bank, keys, values = V.load_generate_model(DIR)
    return {
        "json": v,
        "man": man,
        "c": c,
        "rb": rb,
        "tb": tb,
        "preds": preds,
        "bank": bank,
        "keys": keys,
        "values": values,
        "seed": np.asarray(v["seed"], dtype=np.float32),
        "features": np.asarray(v["features"], dtype=np.float32),
        "music": music_input(np.asarray(v["features"], dtype=np.float32)),
    }


def test_vector_shape_and_files(vec):
    v, c = vec["json"], vec["c"]
    assert vec["seed"].shape == (PAST, 219) and vec["features"].shape == (V.GEN_MUSIC_FRAMES, 35)
    assert c.noise == vec["man"]["noise"] == 1 and c.modes == 4 and c.d == 32 and c.n == 4 and c.seam == 8.0
    assert set(v["generated"]) == set(VARIANTS)
    for frames in v["generated"].values():
        assert np.asarray(frames).shape == (v["frames"] - PAST, 219) and v["frames"] - PAST >= 60
    # the seed file the app reads is the JSON's seed, the noise the take's
    assert np.array_equal(np.fromfile(DIR / "seeds" / "all.bin", "<f4").reshape(PAST, 219), vec["seed"])
    steps = (v["frames"] - PAST) // FUTURE
    assert np.array_equal(take_noise(v["take"], steps, c.noise), np.asarray(v["noise"], dtype=np.float32))


@pytest.mark.parametrize("variant", VARIANTS)
def test_rollout_reproduces_the_stored_frames(vec, variant):
    v, c = vec["json"], vec["c"]
    steps = (v["frames"] - PAST) // FUTURE
    mods = step_modules(variant, vec["rb"], vec["tb"], vec["bank"], vec["keys"], vec["values"])
    music = torch.as_tensor(vec["music"][None, : (steps - 1) * FUTURE + MUSIC])
    noise = torch.as_tensor(take_noise(v["take"], steps, c.noise)[None])
    with torch.no_grad():
        got = rollout(vec["preds"][variant], torch.as_tensor(vec["seed"][None]), music, steps, noise=noise, **mods)[0]
    want = np.asarray(v["generated"][variant])
    err = np.abs(got.numpy() - want).max()
    print(f"{variant}: rollout max |diff| {err:.2e}")
    assert err <= v["tolerance"], (variant, err)
    # the frames move: not the seed's last frame held, nor one variant's frames for another's
    assert np.abs(want - vec["seed"][-1]).max() > 0.05
    # generate_dance (the wrapper the reports use) is the same loop, seed first
    dance = generate_dance(
        vec["preds"][variant],
        vec["seed"],
        vec["music"],
        np.asarray(vec["man"]["feature_norm"]["mean"]),
        v["frames"],
        take=v["take"],
        **mods,
    )
    assert np.array_equal(dance[:PAST], vec["seed"])
    assert np.abs(dance[PAST:] - want).max() <= v["tolerance"]


def test_variants_and_takes_differ(vec):
    g = {k: np.asarray(x) for k, x in vec["json"]["generated"].items()}
    for a in VARIANTS:
        for b in VARIANTS:
            if a < b:
                assert np.abs(g[a] - g[b]).max() > 1e-2, (a, b)
    p = vec["preds"]["baseline"]
    other = generate_dance(
        p, vec["seed"], vec["music"], np.zeros(MUSIC_DIM), PAST + 2 * FUTURE, take=vec["json"]["take"] + 1
    )
    assert np.abs(other[PAST:] - g["baseline"][: 2 * FUTURE]).max() > 1e-3  # another take, another dance


def test_onnx_graphs_are_the_stored_modules(vec):
    """the ONNX files the TS test runs hold the same weights as weights.npz (onnxruntime vs PyTorch, batch 1)."""
    import onnxruntime as ort

    from nonstop.ship.export import graph_module, graphs

    c = vec["c"]
    g = torch.Generator().manual_seed(3)
    past = torch.as_tensor(vec["seed"][None])
    ex = {
        "motion": past,
        "past": past,
        "music": torch.as_tensor(vec["music"][None, :MUSIC]),
        "prior": torch.randn(1, c.prior, c.d, generator=g),
        "bank": vec["bank"],
        "keys": vec["keys"],
        "values": vec["values"],
        "noise": torch.randn(1, c.noise, generator=g),
    }
    for name, (inputs, _output) in graphs(c).items():
        sess = ort.InferenceSession(str(DIR / name), providers=["CPUExecutionProvider"])
        assert [i.name for i in sess.get_inputs()] == inputs
        with torch.no_grad():
            want = graph_module(name, vec["rb"], vec["tb"], vec["preds"])(*[ex[k] for k in inputs]).numpy()
        got = sess.run(None, {k: ex[k].numpy() for k in inputs})[0]
        assert np.abs(got - want).max() <= 1e-4, (name, np.abs(got - want).max())
