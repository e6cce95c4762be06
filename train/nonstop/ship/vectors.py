"""Shared test vectors, written by Python and checked by both languages' tests.

- spec/vectors/fk.json: random poses with every rotation form and FK joints (tests/motion/fk.test.ts).
- spec/vectors/generate.json + spec/vectors/generate/: the generation loop pinned across languages. A small fixed model
  (train/configs/tiny.json's sizes, a noise input) exported like a real run (ONNX graphs, banks, seed, manifest) plus its
  weights; a seed, music and a take; and every variant's frames from the PyTorch loop (model.rollout.generate_dance;
  generate.json's description, an output kept byte-identical, still names it by its old home run_report).
  train/tests/test_vector_generate.py replays them in PyTorch, tests/model/generate-vector.test.ts through the app's
  generate() on the ONNX graphs.

Run from train/:
    ../.venv/bin/python -m nonstop.ship.vectors                            # fk.json
    ../.venv/bin/python -m nonstop.ship.vectors --generate ../spec/vectors  # generate.json + generate/
    ../.venv/bin/python -m nonstop.ship.vectors --phase                     # phase.json
"""

import argparse
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from nonstop.beat import network as chooser_network
from nonstop.beat.dance import FrameGrid, beat_music, plan_dance, refine
from nonstop.beat.network import make_chooser
from nonstop.beat.units import cut_units, pack
from nonstop.data.windows import recentre
from nonstop.fk import fk
from nonstop.model.networks import Config, Predictor, RefineBank, TransitBank, ground
from nonstop.model.rollout import generate_dance
from nonstop.noise import take_noise
from nonstop.phase import beat_phase, music_input
from nonstop.rotations import axis_angle_to_matrix, axis_angle_to_quat, matrix_to_6d
from nonstop.ship import manifest as manifest_file
from nonstop.ship.export import VERSION, example_inputs, export_graph, graph_module, graphs
from nonstop.ship.store import read_units, share_anchors, write_units
from nonstop.skeleton import NUM_JOINTS, SPEC_DIR
from nonstop.spec import BEAT_COLUMN, DIM, FEAT, FPS, FREEZING_WINDOW, FUTURE, MUSIC, MUSIC_DIM, PAST, PHASE_CYCLES, ROT
from nonstop.train.checkpoint import VARIANTS, step_modules, uses_tb
from nonstop.train.train import TrainConfig, load_config

SEED, COUNT = 20221, 50
DIGITS = 12  # significant digits: far below the 1e-5 the TS test checks, a third smaller than full repr


def make_vectors(count: int = COUNT, seed: int = SEED) -> dict:
    """Random poses (angles up to ~pi, 1 in 8 with a zero joint) -> dict ready for JSON."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=(count, NUM_JOINTS, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    angle = rng.uniform(0, np.pi * 0.999, size=(count, NUM_JOINTS, 1))
    angle[rng.uniform(size=angle.shape) < 0.125] = 0.0
    aa = _round(axis * angle)
    trans = _round(rng.uniform(-2, 2, size=(count, 3)))
    R = axis_angle_to_matrix(aa)
    joints = fk(R, trans)
    poses = [
        {
            "axis_angle": _list(aa[i]),
            "quat": _list(axis_angle_to_quat(aa[i])),
            "rotmat": _list(R[i].reshape(NUM_JOINTS, 9)),
            "sixd": _list(matrix_to_6d(R[i])),
            "trans": _list(trans[i]),
            "joints": _list(joints[i]),
        }
        for i in range(count)
    ]
    return {
        "description": "FK test vectors (train/nonstop/ship/vectors.py, seed %d). float64, 12 significant digits. quat (w,x,y,z); "
        "rotmat row-major; sixd = first two columns; joints = FK world positions (spec/README.md)." % seed,
        "seed": seed,
        "poses": poses,
    }


def _round(a: np.ndarray) -> np.ndarray:
    # array -> same array rounded to DIGITS significant digits (so the inputs written are the inputs used)
    return np.vectorize(lambda x: float(f"{x:.{DIGITS}g}"))(a)


def _list(a: np.ndarray) -> list:
    # array -> nested lists of floats rounded to DIGITS significant digits
    return _round(np.asarray(a, dtype=np.float64)).tolist()


def write_fk() -> None:
    out = SPEC_DIR / "vectors" / "fk.json"
    out.parent.mkdir(exist_ok=True)
    with open(out, "w") as f:
        json.dump(make_vectors(), f, separators=(",", ":"))
    print(f"wrote {out} ({out.stat().st_size} bytes)")


# ---------------------------------------------------------------------------------------------------------------
# the generation-loop vector

GEN_SEED = 20250  # torch.manual_seed of the fixed model, numpy seed of its stats, codes, seed motion and music
GEN_TAKE = 3  # the take whose noise the predictors are fed
GEN_STEPS = 4  # generation steps after the seed: frames 120 + 4 * 20
GEN_MUSIC_FRAMES = 300  # feature frames: exactly what the 4 steps read ([t-120, t+120) for t = 120..180)
HEAD_STD = 0.1  # predictor heads: small random weights (a zero head only continues the past's velocity)
MODE_STD = 1.0  # mode heads: weights large enough that the variants, blending into one anchor table, choose apart
IN_DECIMALS = 5  # seed and music are written with this many decimals; both languages read them as float32
OUT_DECIMALS = 6  # generated frames: rounding error 5e-7, far below the 1e-4 the tests allow
TOLERANCE = 1e-4


def generate_config():
    """-> the vector model's Config: train/configs/tiny.json "model" (4 hypotheses drawn with a 1-wide noise input),
    n 4, seam 8."""
    tiny = TrainConfig.from_dict(load_config(Path(__file__).resolve().parents[2] / "configs" / "tiny.json")).model
    return Config.from_dict({**tiny, "n": 4, "seam": 8.0})


def _exact16(module) -> None:
    # every parameter rounded to float16 precision (kept float32): weights.npz stores them as float16, exactly
    with torch.no_grad():
        for t in module.parameters():
            t.copy_(t.half().float())


def _r16(a) -> np.ndarray:
    # array -> float64 of its float16 rounding (stats buffers: exact in float16 too)
    return np.asarray(a, dtype=np.float64).astype(np.float16).astype(np.float64)


def smooth_dance(rng, n: int, sway_hz: float, walk: float) -> np.ndarray:
    """rng, frames, the root's sideways sway (Hz) and walk (m/s) -> (n,219) smooth random joint rotations (a sine per
    axis about a random pose) and root translation (sway in x, 1.1 m up, a steady walk in z)."""
    t = np.arange(n)[:, None] / FPS
    amp, freq, phase = (
        rng.uniform(0.05, 0.4, (1, NUM_JOINTS, 3)),
        rng.uniform(0.3, 1.5, (1, NUM_JOINTS, 3)),
        rng.uniform(0, 6.3, (1, NUM_JOINTS, 3)),
    )
    aa = rng.normal(0, 0.15, (1, NUM_JOINTS, 3)) + amp * np.sin(2 * np.pi * freq * t[..., None] + phase)
    trans = np.concatenate([0.3 * np.sin(2 * np.pi * sway_hz * t), 1.1 + 0 * t, walk * t], axis=1)
    return np.concatenate([axis_angle_to_matrix(aa).reshape(n, -1), trans], axis=1)


def generate_inputs(seed: int = GEN_SEED):
    """-> (seed motion (120,219) float32: a smooth grounded dance, trans x,z from 0; features (300,35) float32), both
    exactly what their IN_DECIMALS-decimal JSON text reads back as."""
    rng = np.random.default_rng(seed)
    x = recentre(smooth_dance(rng, PAST, 0.4, 0.25))
    x = ground(torch.as_tensor(x, dtype=torch.float32)).numpy().astype(np.float64)
    motion = _f32(x, IN_DECIMALS)
    i = np.arange(GEN_MUSIC_FRAMES)[:, None]
    f = rng.normal(0, 1, (1, FEAT)) + rng.uniform(0.3, 1.5, (1, FEAT)) * np.sin(
        i / rng.uniform(5, 60, (1, FEAT)) + rng.uniform(0, 6.3, (1, FEAT))
    )
    f[:, BEAT_COLUMN] = i[:, 0] % 30 == 0  # a 2 Hz beat
    return motion, _f32(f, IN_DECIMALS)


def _f32(a, decimals):
    # float64 array -> float32 of its `decimals`-decimal rounding: json.dump writes each float64 so that it reads back
    # exactly (shortest repr), and both languages round that float64 to float32
    return np.round(np.asarray(a, dtype=np.float64), decimals).astype(np.float32)


def build_generate_model(c=None, seed: int = GEN_SEED, motion=None, features=None):
    """-> (Config, rb, tb, {variant: predictor}, bank, keys, values, stats): the fixed vector model, deterministic
    (torch.manual_seed); stats buffers from the vector's seed motion and music; predictor heads small and random;
    random all-genre codes; every parameter, stats buffer and code exactly float16-representable."""
    c = c or generate_config()
    if motion is None:
        motion, features = generate_inputs(seed)
    torch.manual_seed(seed)
    rb, tb = RefineBank(c), TransitBank(c)
    preds = {v: Predictor(c, uses_tb(v)) for v in VARIANTS}
    with torch.no_grad():
        if c.modes:  # poses near the rest pose, apart (drawing the wrong one shows); one table for every predictor,
            # as the shipped ones share theirs (data.match_anchors; ship.share_anchors stores it once)
            eye = torch.eye(3).flatten().repeat(NUM_JOINTS)
            anchors = torch.cat(
                [eye + 0.1 * torch.randn(c.modes, FUTURE, ROT), 0.01 * torch.randn(c.modes, FUTURE, 3).cumsum(1)], -1
            )
            starts = torch.cat([eye + 0.1 * torch.randn(c.modes, ROT), 0.005 * torch.randn(c.modes, ROT)], -1)
        for p in preds.values():
            if c.modes:
                p.anchors.copy_(anchors.half().float())
                p.starts.copy_(starts.half().float())
                torch.nn.init.normal_(p.mode_head.weight, std=MODE_STD)
            else:
                torch.nn.init.normal_(p.head.weight, std=HEAD_STD)
                torch.nn.init.normal_(p.head.bias, std=HEAD_STD)
        bank, keys, values = (torch.randn(c.bank, c.z).half().float() for _ in range(3))
    local = motion.astype(np.float64)
    vel = np.diff(local, axis=0)
    music = music_input(features).astype(np.float64)
    fmean = music.mean(0)
    fmean[FEAT:] = 0.0  # the beat-phase channels' padding is 0 (spec/features.json)
    stats = {
        "motion_mean": _r16(local.mean(0)),
        "motion_std": _r16(np.maximum(local.std(0), 0.05)),
        "vel_std": _r16(np.maximum(vel.std(0), 2e-3)),
        "feat_mean": _r16(fmean),
        "feat_std": _r16(np.maximum(music.std(0), 0.1)),
    }
    for m in (rb.E, rb.D, tb.E):
        m.stats.set(stats["motion_mean"], stats["motion_std"])
    for p in preds.values():
        p.mstats.set(stats["motion_mean"], stats["motion_std"])
        p.fstats.set(stats["feat_mean"], stats["feat_std"])
        p.vstats.set(np.zeros(len(stats["vel_std"])), stats["vel_std"])
    for m in (rb, tb, *preds.values()):
        _exact16(m)
        m.eval()
    return c, rb, tb, preds, bank, keys, values, stats


def _modules(rb, tb, preds) -> dict:
    return {"rb": rb, "tb": tb, **{f"predictor_{v}": p for v, p in preds.items()}}


def save_weights(path, rb, tb, preds) -> None:
    """modules -> .npz of their state dicts ("<module>/<key>"), float16 where that is exact, else float32."""
    arrays = {}
    for name, m in _modules(rb, tb, preds).items():
        for k, t in m.state_dict().items():
            a = t.detach().cpu().numpy().astype(np.float32)
            h = a.astype(np.float16)
            arrays[f"{name}/{k}"] = h if np.array_equal(h.astype(np.float32), a) else a
    np.savez_compressed(path, **arrays)


def load_generate_model(folder):
    """spec/vectors/generate/ -> (manifest, Config, rb, tb, {variant: predictor}, bank, keys, values): the modules
    rebuilt from weights.npz (strict state dicts), the codes from banks/all.bin."""
    folder = Path(folder)
    man = manifest_file.read(folder)
    c = Config.from_dict(man["config"]["model"])
    rb, tb = RefineBank(c), TransitBank(c)
    preds = {v: Predictor(c, uses_tb(v)) for v in VARIANTS}
    w = np.load(folder / "weights.npz")
    for name, m in _modules(rb, tb, preds).items():
        sd = {k[len(name) + 1 :]: torch.as_tensor(w[k].astype(np.float32)) for k in w.files if k.split("/")[0] == name}
        m.load_state_dict(sd, strict=True)
        m.eval()
    blob = np.fromfile(folder / man["genres"]["all"]["banks"], "<f4").reshape(3, c.bank, c.z)
    bank, keys, values = (torch.as_tensor(b.copy()) for b in blob)
    return man, c, rb, tb, preds, bank, keys, values


def generate_variants(
    rb, tb, preds, bank, keys, values, motion, features, feat_mean, take=GEN_TAKE, steps=GEN_STEPS
) -> dict:
    """-> {variant: (120 + steps*20, 219) float32}: the PyTorch loop (model.rollout.generate_dance) on the vector's
    inputs (features (T,35): their music input, features ++ beat phase, is what the predictors read)."""
    return {
        v: generate_dance(
            p,
            motion,
            music_input(features),
            feat_mean,
            PAST + steps * FUTURE,
            take=take,
            **step_modules(v, rb, tb, bank, keys, values),
        )
        for v, p in preds.items()
    }


def _strip_metadata(path) -> None:
    # ONNX file -> the same graph without the exporter's per-node metadata (FX node text, stack info: ~30% of a tiny file)
    import onnx  # heavy: onnx only for the ONNX vectors (--generate, --beat), not fk.json or phase.json

    m = onnx.load(str(path))
    for node in m.graph.node:
        del node.metadata_props[:]
    onnx.save(m, str(path))


def write_generate(vectors_dir, log=print) -> dict:
    """-> writes <vectors_dir>/generate/ (a models/-like folder) and <vectors_dir>/generate.json; returns the JSON."""
    vectors_dir = Path(vectors_dir)
    out = vectors_dir / "generate"
    (out / "banks").mkdir(parents=True, exist_ok=True)
    (out / "seeds").mkdir(parents=True, exist_ok=True)
    motion, features = generate_inputs()
    c, rb, tb, preds, bank, keys, values, st = build_generate_model(motion=motion, features=features)
    ex = example_inputs(c)
    for name, (inputs, output) in graphs(c).items():
        export_graph(graph_module(name, rb, tb, preds), inputs, output, ex, out / name)
        _strip_metadata(out / name)
    np.concatenate([bank.numpy(), keys.numpy(), values.numpy()]).astype("<f4").tofile(out / "banks" / "all.bin")
    motion.astype("<f4").tofile(out / "seeds" / "all.bin")
    save_weights(out / "weights.npz", rb, tb, preds)
    manifest = {
        "version": VERSION + "-vector",
        "app_variant": "full",
        "description": "the fixed model of spec/vectors/generate.json (train/nonstop/ship/vectors.py): tiny sizes, "
        "untrained (deterministic random weights), for the cross-language generation-loop test",
        **manifest_file.model_entries(c),
        "genres": {"all": {"banks": "banks/all.bin", "seed": "seeds/all.bin"}},
        "feature_norm": {"mean": st["feat_mean"].tolist(), "std": st["feat_std"].tolist()},
        "motion_norm": {"mean": st["motion_mean"].tolist(), "std": st["motion_std"].tolist()},
        "freezing": {
            "pose_threshold": 0.005,
            "trans_threshold": 0.001,
            "window": FREEZING_WINDOW,
            "ground_truth_rate": None,
        },
        "weights": "weights.npz",
        "config": {"model": c.to_dict(), "seed": GEN_SEED, "head_std": HEAD_STD, "mode_std": MODE_STD},
    }
    manifest_file.write(out, manifest, newline=False)
    shared = share_anchors(out, log=log)  # the predictors read their one anchor table from generate/anchors.bin
    if shared:
        manifest["anchors"] = shared
    frames = generate_variants(rb, tb, preds, bank, keys, values, motion, features, st["feat_mean"])
    for v, f in frames.items():
        if not np.isfinite(f).all():
            raise ValueError(f"vector: variant {v} generated a non-finite value")
        if not np.array_equal(f[:PAST], motion):
            raise ValueError(f"vector: variant {v} does not start with the seed")
    noise = take_noise(GEN_TAKE, GEN_STEPS, c.noise)
    vec = {
        "description": "The generation loop pinned across languages (train/nonstop/ship/vectors.py --generate): the model in "
        "generate/ (ONNX graphs for the app, weights.npz for PyTorch), genre 'all', the seed (world "
        "frames, = generate/seeds/all.bin), music features, the take, and per variant the frames "
        f"[{PAST}, {PAST + GEN_STEPS * FUTURE}) generated by the PyTorch loop (model.rollout.generate_dance -> "
        f"rollout). Inputs are float32 of the numbers written; frames rounded to {OUT_DECIMALS} "
        f"decimals; both languages must match them to {TOLERANCE}.",
        "models": "generate",
        "genre": "all",
        "take": GEN_TAKE,
        "frames": PAST + GEN_STEPS * FUTURE,
        "tolerance": TOLERANCE,
        "noise": [[float(x) for x in row] for row in noise],  # the take's noise per step (float32 values, exact)
        "seed": np.round(motion.astype(np.float64), IN_DECIMALS).tolist(),
        "features": np.round(features.astype(np.float64), IN_DECIMALS).tolist(),
        "generated": {v: np.round(f[PAST:].astype(np.float64), OUT_DECIMALS).tolist() for v, f in frames.items()},
    }
    path = vectors_dir / "generate.json"
    path.write_text(json.dumps(vec, separators=(",", ":")))
    sizes = {
        p.relative_to(vectors_dir).as_posix(): p.stat().st_size for p in [path, *sorted(out.rglob("*"))] if p.is_file()
    }
    log(
        f"wrote {path} and {out}/: "
        + ", ".join(f"{k} {v / 1e3:.0f} kB" for k, v in sizes.items())
        + f"; {sum(sizes.values()) / 1e6:.2f} MB in all"
    )
    return vec


def make_phase_vectors() -> dict:
    """-> beat columns with every case of the beat grid (regular, uneven, a beat on frame 0, one beat, none) and their
    beat phase (phase.beat_phase), for spec/vectors/phase.json."""
    cases = {
        "regular": (200, list(range(13, 200, 30))),
        "uneven": (180, [20, 41, 75, 100, 131, 170]),
        "first_frame": (90, [0, 25, 50, 75]),
        "one_beat": (60, [30]),
        "none": (40, []),
    }
    out = []
    for name, (T, beats) in cases.items():
        f = np.zeros((T, FEAT), np.float32)
        f[beats, BEAT_COLUMN] = 1.0
        out.append(
            {"name": name, "frames": T, "beats": beats, "phase": [float(f"{x:.7g}") for x in beat_phase(f).reshape(-1)]}
        )
    return {
        "description": "Beat phase vectors (train/nonstop/ship/vectors.py --phase; spec/features.json beat_phase): per "
        "case the frames, the beat frames (beat column 1) and the beat phase channels, row-major "
        "(frames x 2 * len(cycles)), float32 to 7 significant digits.",
        "cycles": list(PHASE_CYCLES),
        "cases": out,
    }


# ---------------------------------------------------------------------------------------------------------------
# the beat-time plan (spec/vectors/beat.json + beat/chooser.onnx): beat.dance.plan_dance against src/model/beat-time.ts

BEAT_FRAMES = 200  # plan frames after the seed in the vector
BEAT_ECHO = 3.0  # the vector's bar-echo weight: large beside the untrained chooser's logits, so the echo decides draws


def beat_inputs(seed: int = GEN_SEED + 7):
    """-> (a synthetic annotated dance (900,219) and its annotation, 4 bars of 3 at 1.5 s, features (600,35), grid
    beats (frames) with a tempo change, seed motion (120,219)), each exactly what its JSON text reads back as."""
    rng = np.random.default_rng(seed)
    x = smooth_dance(rng, 900, 0.3, 0.2)
    x = _f32(ground(torch.as_tensor(x, dtype=torch.float32)).numpy().astype(np.float64), IN_DECIMALS)
    ann = {
        "tags": ["A", "B", "C", "D", "E", "F"],
        "beats": [3, 3, 3, 6, 3, 3],
        "start_s": 0.0,
        "period_s": 0.5,
        "genre": "waltz",
        "meter": 3,
    }
    i = np.arange(600)[:, None]
    f = rng.normal(0, 1, (1, FEAT)) + rng.uniform(0.3, 1.5, (1, FEAT)) * np.sin(
        i / rng.uniform(5, 60, (1, FEAT)) + rng.uniform(0, 6.3, (1, FEAT))
    )
    beats = [100.0]
    while beats[-1] < 560:  # 24 frames a beat, speeding up to 18
        beats.append(beats[-1] + max(18.0, 24.0 - 0.03 * (beats[-1] - 100)))
    # the onset envelope: a pulse on every beat, louder on the bar's first (so the music repeats its bar, and the bar
    # echo counts), over the rest of the envelope
    pulse = sum((1.0 + (k % 3 == 1)) * np.exp(-0.5 * ((i[:, 0] - b) / 3.0) ** 2) for k, b in enumerate(beats))
    f[:, 0] = 0.2 * np.abs(f[:, 0]) + pulse
    feat = _f32(f, IN_DECIMALS)
    seed_motion = _f32(
        ground(torch.as_tensor(x[300 : 300 + PAST], dtype=torch.float32)).numpy().astype(np.float64), IN_DECIMALS
    )
    return x, ann, feat, np.round(np.array(beats), 4), seed_motion


def _dec(a) -> list:
    # float32 array written with IN_DECIMALS decimals (exactly what it holds: its values were rounded so)
    return np.round(np.asarray(a, dtype=np.float64), IN_DECIMALS).tolist()


def _sig(a, digits: int = 7) -> list:
    # array -> nested lists rounded to `digits` significant digits (an expected output, checked to 1e-4)
    return np.vectorize(lambda x: float(f"{x:.{digits}g}"))(np.asarray(a, dtype=np.float64)).tolist()


BEAT_DIGITS = 6


def beat_units(out: Path, motion, ann: dict) -> tuple[list, list[dict], str]:
    """the annotated dance and its annotation -> (the vector's units, their table, the units.bin dtype): the dance's
    units plus two of them again as tango (so the genre mask is pinned too), packed, stored in out/units.bin as the
    shipped units are (ship.write_units) and read back, so the plan dances what both languages read."""
    units = cut_units(motion, ann, "vector")
    # a second genre, so the genre mask is pinned too
    units += [replace(u, tag=u.tag + "t", genre="tango") for u in units[:2]]
    frames_all, table = pack(units)
    frames_all = np.round(frames_all.astype(np.float64), IN_DECIMALS).astype(np.float32)
    # stored as the shipped units are (ship.write_units); the plan below dances what both languages read back
    units_dtype = write_units(out / "units.bin", frames_all)
    frames_all = read_units(out / "units.bin", units_dtype)
    units = [
        replace(u, period=float(r["period"]), frames=frames_all[r["offset"] : r["offset"] + r["frames"]])
        for u, r in zip(units, table, strict=True)
    ]
    return units, table, units_dtype


def beat_chooser(units, d: int, prior: int):
    """units, the generate vector's prior width and tokens -> an untrained chooser over them (torch.manual_seed
    GEN_SEED; chooser_network.CHOOSER's sizes made small; weights N(0, 0.3)), in eval mode."""
    torch.manual_seed(GEN_SEED)
    stats = {
        "motion": (np.zeros(DIM, np.float32), np.full(DIM, 0.5, np.float32)),
        "vel": np.full(DIM, 0.05, np.float32),
        "music": (np.zeros(MUSIC_DIM, np.float32), np.ones(MUSIC_DIM, np.float32)),
    }
    small = {**chooser_network.CHOOSER, "d": d, "ff": 2 * d, "heads": 2, "prior": prior}
    saved, chooser_network.CHOOSER = chooser_network.CHOOSER, small
    try:
        ch = make_chooser(units, stats, rhythm=1.5, energy=0.5)
    finally:
        chooser_network.CHOOSER = saved
    for p_ in ch.parameters():
        p_.data.normal_(0, 0.3)
    ch.eval()
    return ch


def export_chooser(ch, path: Path) -> tuple[int, int]:
    """chooser -> its ONNX graph at path (motion, music, prior -> logits; no per-node metadata); returns the prior's
    (tokens, width)."""
    P, Dp = ch.pred.c.prior, ch.pred.c.d
    ex = {
        "motion": torch.zeros(2, PAST, DIM),
        "music": torch.zeros(2, MUSIC, MUSIC_DIM),
        "prior": torch.zeros(2, P, Dp),
    }
    export_graph(ch, ["motion", "music", "prior"], "logits", ex, path)
    _strip_metadata(path)
    return P, Dp


def onnx_loop(chooser: Path, g_dir: Path, gen: dict):
    """the chooser graph, the generate vector's folder and manifest -> (choose(past, music) -> logits with tb.onnx's
    prior on the all-genre bank, refine(window) -> rb.onnx's refined window, the all-genre seed (120,219)), all
    through onnxruntime as the app runs them."""
    import onnxruntime as ort  # heavy: onnxruntime only for the beat vector

    sess = ort.InferenceSession(str(chooser))
    tb = ort.InferenceSession(str(g_dir / gen["tb"]))
    rb = ort.InferenceSession(str(g_dir / gen["rb"]))
    shape = (3, gen["bank"]["codes"], gen["bank"]["latent_width"])
    B, Kb, Vb = np.fromfile(g_dir / gen["genres"]["all"]["banks"], "<f4").reshape(shape)
    seed_motion = np.fromfile(g_dir / gen["genres"]["all"]["seed"], "<f4").reshape(PAST, DIM)

    def choose(past, music):
        prior = tb.run(["prior"], {"past": past[None], "keys": Kb, "values": Vb})[0]
        return sess.run(["logits"], {"motion": past[None], "music": music[None], "prior": prior})[0][0]

    return choose, lambda w: rb.run(["refined"], {"motion": w[None], "bank": B})[0][0], seed_motion


def units_bpm(units) -> dict:
    # units -> {waltz, tango, all: beats per minute of the median unit period (frames a beat)}
    return {
        "waltz": 3600.0 / float(np.median([u.period for u in units if u.genre == "waltz"])),
        "tango": 3600.0 / float(np.median([u.period for u in units if u.genre == "tango"])),
        "all": 3600.0 / float(np.median([u.period for u in units])),
    }


def write_beat(vectors_dir, log=print) -> dict:
    """-> writes <vectors_dir>/beat/ (chooser.onnx, units.bin and a manifest with "beat_time"; RefineBank,
    TransitBank, banks and seed are the generate vector's, <vectors_dir>/generate/) and <vectors_dir>/beat.json
    (the grid, features, take, the plan beat.dance.plan_dance makes with that chooser and TransitBank's prior, and
    the clip beat.dance.refine makes of it with that RefineBank); returns the JSON."""
    vectors_dir = Path(vectors_dir)
    out = vectors_dir / "beat"
    out.mkdir(parents=True, exist_ok=True)
    motion, ann, feat, beats, _ = beat_inputs()
    units, table, units_dtype = beat_units(out, motion, ann)
    gen = manifest_file.read(vectors_dir / "generate")
    ch = beat_chooser(units, gen["dims"]["prior_d"], gen["dims"]["prior_tokens"])
    P, Dp = export_chooser(ch, out / "chooser.onnx")
    choose, refine_window, seed_motion = onnx_loop(out / "chooser.onnx", vectors_dir / "generate", gen)
    take, frames = 3, PAST + BEAT_FRAMES
    noise = take_noise(take, 64, 1)[:, 0]
    grid = FrameGrid(beats, 3, 1)
    plan, drawn, probs = plan_dance(
        choose, units, feat, grid, seed_motion, frames, "all", noise, temperature=0.7, echo=BEAT_ECHO
    )
    clip = refine(plan, frames, refine_window, seams=[f for _, _, f in drawn])
    genre_bpm = units_bpm(units)
    manifest = {
        **gen,
        "version": gen["version"] + "-beat",
        "description": "the beat-time vector (train/nonstop/ship/vectors.py --beat): the generate vector's models with an "
        "untrained chooser over 7 units; rb, tb, banks and seed are read from ../generate/",
        # the app variant dances in beat time: no frame-time predictor for it, as in models/ (ship.py)
        "variants": {v: e for v, e in gen["variants"].items() if v != gen["app_variant"]},
        "beat_time": {
            "chooser": "chooser.onnx",
            "units": "units.bin",
            "units_dtype": units_dtype,
            "table": [
                [r["tag"], u.genre, r["beats"], r["bar"], r["period"], r["offset"], r["frames"]]
                for u, r in zip(units, table, strict=True)
            ],
            "table_columns": ["tag", "genre", "beats", "bar", "period", "offset", "frames"],
            "count": len(units),
            "temperature": 0.7,
            "echo": BEAT_ECHO,
            "genre_bpm": genre_bpm,
            "meter": {"waltz": 3, "tango": 4},
        },
    }
    manifest_file.write(out, manifest)

    vec = {
        "description": "the beat-time plan pinned across languages: beat.dance.plan_dance (Python, onnxruntime) and "
        "src/model/beat-time.ts Planner (onnxruntime-web) on the same chooser (beat/chooser.onnx, untrained, a "
        "prior from the generate vector's tb), units, grid (a tempo change from 24 to 18 frames a beat), features, "
        "the generate vector's seed, take 3; and the clip the loop makes of the plan (RB at the seams, the "
        "generate vector's rb) against generate() with the grid given",
        "units": [
            [r["tag"], u.genre, r["beats"], r["bar"], r["period"], r["offset"], r["frames"]]
            for u, r in zip(units, table, strict=True)
        ],
        "genre_bpm": genre_bpm,
        "meter": {"waltz": 3, "tango": 4},
        "temperature": 0.7,
        "prior_shape": [1, P, Dp],
        "features": _dec(feat),
        "beats": beats.tolist(),
        "meter_song": 3,
        "downbeat": 1,
        "seed": _dec(seed_motion),
        "take": take,
        "frames": frames,
        "genre": "all",
        "music_first": _sig(beat_music(feat, grid, 2)),
        "drawn": [[int(u), int(b)] for u, b, _ in drawn],
        "probs_first": [float(x) for x in probs[0]],
        "clip": _sig(clip[PAST:frames], BEAT_DIGITS),
    }
    (vectors_dir / "beat.json").write_text(json.dumps(vec, separators=(",", ":")))
    log(f"wrote {vectors_dir / 'beat.json'}: {len(drawn)} units drawn, {len(units)} in the library")
    return vec


def main() -> None:
    ap = argparse.ArgumentParser(description="write shared test vectors")
    ap.add_argument(
        "--generate",
        metavar="VECTORS_DIR",
        help="write the generation-loop vector (VECTORS_DIR/generate.json + VECTORS_DIR/generate/) instead of fk.json",
    )
    ap.add_argument("--phase", action="store_true", help="write spec/vectors/phase.json instead of fk.json")
    ap.add_argument("--beat", metavar="VECTORS_DIR", help="write the beat-time plan vector (VECTORS_DIR/beat.json)")
    a = ap.parse_args()
    torch.set_num_threads(1)
    if a.phase:
        path = SPEC_DIR / "vectors" / "phase.json"
        path.write_text(json.dumps(make_phase_vectors(), separators=(",", ":")))
        print(f"wrote {path}")
    elif a.generate:
        write_generate(a.generate)
    elif a.beat:
        write_beat(a.beat)
    else:
        write_fk()


if __name__ == "__main__":
    main()
