"""Export a run: ONNX graphs + banks + seeds + manifest.  python -m nonstop.ship.export --run runs/X --out ../models

Graphs, banks and seeds follow spec/README.md "ONNX graphs". Dynamo exporter, opset 18, dynamic batch (example B=2).
"""

import argparse
import json
import logging
import time
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch
from torch.export import Dim

from nonstop.data import windows
from nonstop.eval import freezing as metrics
from nonstop.model.networks import Config, Predictor, RefineBank, TransitBank, ground
from nonstop.rotations import orthonormalize
from nonstop.ship import manifest as manifest_file
from nonstop.ship.manifest import OPSET
from nonstop.ship.store import share_anchors
from nonstop.skeleton import NUM_JOINTS
from nonstop.spec import DIM, MUSIC, MUSIC_DIM, PAST, ROT
from nonstop.train.checkpoint import VARIANTS, load_checkpoint, uses_tb

VERSION = "0.7.0"


def load_run(
    run_dirs: str | Path | Sequence[str | Path], device: str = "cpu"
) -> tuple[dict, Config, RefineBank, TransitBank, dict[str, Predictor]]:
    """run dir, or [the run with the banks, runs that trained some predictors beside it] -> (checkpoint dict,
    Config, rb, tb, {variant: predictor}) in eval mode. Each predictor comes from the last run that finished it."""
    run_dirs = [Path(r) for r in (run_dirs if isinstance(run_dirs, (list, tuple)) else [run_dirs])]
    cks = [load_checkpoint(r / "ckpt.pt", device) for r in run_dirs]
    ck = dict(cks[0])
    c = Config.from_dict(ck["cfg"].get("model", {}))
    rb, tb = RefineBank(c), TransitBank(c)
    rb.load_state_dict(ck["rb"])
    tb.load_state_dict(ck["tb"])
    preds, done = {}, [s for s in ck["done"]]
    for v in VARIANTS:
        src = next((k for k in reversed(cks) if f"s3_{v}" in k["done"]), cks[0])
        preds[v] = Predictor(c, uses_tb(v))
        preds[v].load_state_dict(src["preds"][v])
        if f"s3_{v}" in src["done"] and f"s3_{v}" not in done:
            done.append(f"s3_{v}")
    ck["done"] = done
    for m in [rb, tb, *preds.values()]:
        m.eval()
    return ck, c, rb, tb, preds


def example_inputs(c: Config, seed: int = 0) -> dict[str, torch.Tensor]:
    """fixed example inputs (batch 2) for every graph input name -> tensor."""
    g = torch.Generator().manual_seed(seed)
    motion = torch.randn(2, PAST, DIM, generator=g) * 0.3
    return {
        "motion": motion,
        "past": motion.clone(),
        "music": torch.randn(2, MUSIC, MUSIC_DIM, generator=g),
        "prior": torch.randn(2, c.prior, c.d, generator=g),
        "bank": torch.randn(c.bank, c.z, generator=g),
        "keys": torch.randn(c.bank, c.z, generator=g),
        "values": torch.randn(c.bank, c.z, generator=g),
        "noise": torch.randn(2, max(c.noise, 1), generator=g),
    }


def graphs(c: Config) -> dict[str, tuple[list[str], str]]:
    """Config -> {file: (input names, output name)} of every exported graph (spec/README.md "ONNX graphs")."""
    return {
        "rb.onnx": (["motion", "bank"], "refined"),
        "tb.onnx": (["past", "keys", "values"], "prior"),
        **{
            f"predictor_{v}.onnx": (
                ["motion", "music"] + (["prior"] if uses_tb(v) else []) + (["noise"] if c.noise else []),
                "future",
            )
            for v in VARIANTS
        },
    }


class WithNoise(torch.nn.Module):
    """predictor without a prior -> a module taking (motion, music, noise), for export. The arguments are named like
    the graph inputs: torch.export matches export_graph's dynamic_shapes dict to them (a *rest signature fails)."""

    def __init__(self, pred: Predictor):
        super().__init__()
        self.pred = pred
        self.train(pred.training)

    def forward(self, motion: torch.Tensor, music: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        return self.pred(motion, music, None, noise)


class WithPriorNoise(WithNoise):
    """predictor with a prior -> a module taking (motion, music, prior, noise), for export."""

    def forward(
        self, motion: torch.Tensor, music: torch.Tensor, prior: torch.Tensor, noise: torch.Tensor
    ) -> torch.Tensor:
        return self.pred(motion, music, prior, noise)


def graph_module(name: str, rb: RefineBank, tb: TransitBank, preds: dict[str, Predictor]) -> torch.nn.Module:
    if name in ("rb.onnx", "tb.onnx"):
        return rb if name == "rb.onnx" else tb
    p = preds[name[len("predictor_") : -len(".onnx")]]
    return ((WithPriorNoise if p.use_prior else WithNoise)(p)) if p.c.noise else p


def export_graph(
    module: torch.nn.Module, inputs: list[str], output: str, ex: dict[str, torch.Tensor], path: Path
) -> None:
    """module + input names -> ONNX file at path (dynamic batch on the batched inputs)."""
    logging.getLogger("torch.onnx").setLevel(logging.ERROR)
    warnings.filterwarnings("ignore", module="torch.onnx")
    B = Dim("B", min=1, max=1024)
    dyn = {k: ({0: B} if k in ("motion", "past", "music", "prior", "noise") else None) for k in inputs}
    onnx_prog = torch.onnx.export(
        module,
        tuple(ex[k] for k in inputs),
        input_names=inputs,
        output_names=[output],
        dynamic_shapes=dyn,
        dynamo=True,
        opset_version=OPSET,
        verbose=False,
    )
    onnx_prog.save(str(path))


def make_seed(rb: RefineBank, bank: torch.Tensor) -> tuple[np.ndarray, float]:
    """bank (N,Z) -> world-space seed (120,219) float32: the decoded code at the 90th percentile of motion energy."""
    with torch.no_grad():
        motion = rb.D(bank[:, None, :].expand(-1, rb.c.n, -1)).numpy()
    energy = np.abs(np.diff(motion, axis=1) / rb.D.stats.std.numpy()).mean(axis=(1, 2))
    pick = np.argsort(energy)[int(0.9 * (len(energy) - 1))]
    m = motion[pick].copy()
    m[:, :ROT] = orthonormalize(m[:, :ROT].reshape(PAST, -1, 3, 3)).reshape(PAST, ROT)
    m = windows.recentre(m)  # trans x, z from 0
    # the seed stands on the floor like every generated frame (spec/motion.json "ground")
    m = ground(torch.as_tensor(m, dtype=torch.float64)).numpy()
    return m.astype(np.float32), float(energy[pick])


def freezing_stats(data_dir: str | Path) -> dict[str, float]:
    """data dir -> {pose_threshold, trans_threshold, ground_truth_rate (train), test_rate} per spec."""
    seqs = windows.load_dataset(data_dir, min_frames=metrics.WINDOW)
    as_rt = lambda ss: [(s.motion[:, :ROT].reshape(-1, NUM_JOINTS, 3, 3), s.motion[:, ROT:]) for s in ss]
    train, test = as_rt([s for s in seqs if s.split == "train"]), as_rt([s for s in seqs if s.split == "test"])
    th = metrics.thresholds(train)
    return {
        **th,
        "window": metrics.WINDOW,
        "ground_truth_rate": metrics.freezing_rate(train, th["pose_threshold"], th["trans_threshold"]),
        "ground_truth_test_rate": metrics.freezing_rate(test, th["pose_threshold"], th["trans_threshold"])
        if test
        else None,
    }


def write_parity(
    out_dir: Path,
    rb: RefineBank,
    tb: TransitBank,
    preds: dict[str, Predictor],
    seed: np.ndarray,
    bank: torch.Tensor,
    keys: torch.Tensor,
    values: torch.Tensor,
    st: dict,
) -> None:
    """out_dir/parity/: fixed inputs (the 'all' seed, synthetic music) and PyTorch's outputs of every graph, float32 .bin
    + index.json {name: {file, shape}}; the TS parity test runs onnxruntime-web on the shipped graphs against them."""
    pdir = out_dir / "parity"
    pdir.mkdir(exist_ok=True)
    g = np.random.default_rng(1)
    motion = torch.as_tensor(seed[None])
    music = torch.as_tensor(
        (st["feat_mean"] + g.normal(0, 1, (1, MUSIC, MUSIC_DIM)) * st["feat_std"]).astype(np.float32)
    )
    noise = torch.as_tensor(g.normal(0, 1, (1, max(rb.c.noise, 1))).astype(np.float32))
    with torch.no_grad():
        arrays = {"motion": motion, "music": music, "prior": tb(motion, keys, values), "refined": rb(motion, bank)}
        if rb.c.noise:
            arrays["noise"] = noise
        for v, p in preds.items():
            arrays[f"future_{v}"] = p(
                motion, music, arrays["prior"] if p.use_prior else None, noise if p.c.noise else None
            )
    index = {}
    for k, t in arrays.items():
        a = t.numpy().astype("<f4")
        check_finite(f"parity/{k}.bin", a)
        a.tofile(pdir / f"{k}.bin")
        index[k] = {"file": f"{k}.bin", "shape": list(a.shape)}
    (pdir / "index.json").write_text(json.dumps({"bank": "banks/all.bin", "arrays": index}, indent=1))


def check_finite(name: str, arr: np.ndarray) -> None:
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: NaN or Inf in the exported values")


def export(
    run_dir: str | Path | Sequence[str | Path],
    out_dir: str | Path,
    log: Callable[[str], None] = print,
    version: str = VERSION,
) -> dict:
    """run dir -> out_dir/{*.onnx, banks/, seeds/, manifest.json}; the predictors' shared anchors in anchors.bin.
    `version`: the manifest's version (models/fact, the paper's FACT, is exported with the shipped models' one)."""
    t0 = time.time()
    out_dir = Path(out_dir)
    ck, c, rb, tb, preds = load_run(run_dir)
    run_dir = run_dir[0] if isinstance(run_dir, (list, tuple)) else run_dir
    (out_dir / "banks").mkdir(parents=True, exist_ok=True)
    (out_dir / "seeds").mkdir(parents=True, exist_ok=True)
    ex = example_inputs(c)
    for name, (inputs, output) in graphs(c).items():
        export_graph(graph_module(name, rb, tb, preds), inputs, output, ex, out_dir / name)
    names = list(ck["genres"]) + ["all"]
    genres = {}
    for g, name in enumerate(names):
        bank, keys, values = (ck[k][g].detach().cpu().float() for k in ("banks", "keys", "values"))
        blob = np.concatenate([bank.numpy(), keys.numpy(), values.numpy()]).astype("<f4")
        check_finite(f"banks/{name}.bin", blob)
        blob.tofile(out_dir / "banks" / f"{name}.bin")
        seed, energy = make_seed(rb, bank)
        check_finite(f"seeds/{name}.bin", seed)
        seed.astype("<f4").tofile(out_dir / "seeds" / f"{name}.bin")
        genres[name] = {"banks": f"banks/{name}.bin", "seed": f"seeds/{name}.bin", "seed_energy": energy}
        if name == "all":
            write_parity(
                out_dir, rb, tb, preds, seed, bank, keys, values, {k: np.asarray(v) for k, v in ck["stats"].items()}
            )
    data_dir = Path(ck["data_dir"])
    fixture = ck["cfg"]["data"] == "fixture"
    st = {k: np.asarray(v, dtype=np.float64) for k, v in ck["stats"].items()}
    manifest = manifest_file.models_manifest(
        version
        + ("-fixture-placeholder" if fixture else "")
        + ("" if all(f"s3_{v}" in ck["done"] for v in VARIANTS) else "-partial"),
        ck["cfg"].get("app_variant", "full"),
        time.strftime("%Y-%m-%dT%H:%M:%S"),
        c,
        genres,
        st,
        freezing=freezing_stats(data_dir),
        data_hash=windows.data_hash(data_dir),
        training={"done": ck["done"], "in_progress": ck["cur"] and {k: ck["cur"][k] for k in ("stage", "step")}},
        config=ck["cfg"],
    )
    for k in ("feature_norm", "motion_norm"):
        check_finite(f"manifest {k}", np.array(manifest[k]["mean"] + manifest[k]["std"]))
    manifest_file.write(out_dir, manifest, newline=False)  # share_anchors rewrites it with a trailing newline
    shared = share_anchors(out_dir, log=log)  # the predictors' one anchor table, in one file
    if shared:
        manifest["anchors"] = shared
    total = sum(p.stat().st_size for p in out_dir.rglob("*") if p.is_file())
    log(
        f"export {run_dir} -> {out_dir}: {len(graphs(c))} graphs, {len(names)} banks/seeds, {total / 1e6:.2f} MB, "
        f"{time.time() - t0:.0f} s"
    )
    return manifest


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument(
        "--run",
        required=True,
        action="append",
        help="run dir; give it again for a run that trained some predictors beside the first",
    )
    ap.add_argument("--out", required=True)
    ap.add_argument("--version", default=VERSION, help=f"the manifest's version (default {VERSION})")
    a = ap.parse_args()
    torch.set_num_threads(1)
    export([Path(r) for r in a.run], a.out, version=a.version)


if __name__ == "__main__":
    main()
