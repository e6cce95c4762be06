"""Training on 2 gloo processes on CPU (torchrun --standalone --nproc_per_node 2 -m nonstop.train.train): both ranks hold
the same weights after every step, each step's loss and the final weights equal those of one process trained on the
two ranks' batches together, and a run resumes mid-stage with another number of processes."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from nonstop.train import train as T

TRAIN = Path(__file__).resolve().parents[1]


def config() -> dict:
    cfg = T.load_config(TRAIN / "configs" / "tiny.json")
    cfg["steps"] = {"ae": 3, "vq": 3, "s2": 3, "s3": 3}
    cfg["fixture"]["frames"] = 300
    # every step logged (so checked across ranks); no dead-code reset (its new codes come from rank 0's batch only)
    cfg.update(log_every=1, probe_every=0, reset_every=1000)
    return cfg


def torchrun(cfg: dict, out: Path, n: int) -> str:
    out.parent.mkdir(parents=True, exist_ok=True)
    (out.parent / "cfg.json").write_text(json.dumps(cfg))
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", str(n)]
    cmd += ["-m", "nonstop.train.train", "--config", str(out.parent / "cfg.json"), "--out", str(out), "--no-export"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run(cmd, cwd=TRAIN, env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-4000:]
    return (out / "log.txt").read_text()


def rows(run: Path) -> dict:
    return {(r["stage"], r["step"]): r for r in map(json.loads, (run / "losses.jsonl").read_text().splitlines())}


def weights(run: Path) -> dict[str, torch.Tensor]:
    ck = torch.load(run / "ckpt.pt", weights_only=False)
    out = {f"rb.{k}": v for k, v in ck["rb"].items()} | {f"tb.{k}": v for k, v in ck["tb"].items()}
    out |= {f"{p}.{k}": v for p, sd in ck["preds"].items() for k, v in sd.items()}
    return out | {k: ck[k] for k in ("banks", "keys", "values")}


def pretend_killed(run: Path, stage: str, step: int) -> None:
    ck = torch.load(run / "ckpt.pt", weights_only=False)
    ck["done"] = ck["done"][: ck["done"].index(stage)]
    ck["cur"] = {"stage": stage, "step": step, "opt": None, "rng": None}
    torch.save(ck, run / "ckpt.pt")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """-> (2-rank run, 1 process on both ranks' batches) run dirs."""
    tmp = tmp_path_factory.mktemp("ddp")
    torchrun(config(), tmp / "ddp" / "run", 2)
    T.train(config(), tmp / "one" / "run", draw_ranks=(0, 1))
    return tmp / "ddp" / "run", tmp / "one" / "run"


def test_two_ranks_step_as_one_process_on_both_batches(runs, tmp_path):
    ddp, one = rows(runs[0]), rows(runs[1])
    stages = {s for s, _ in ddp}
    assert {"s1_ae", "s1_vq", "s2", "s3_baseline", "s3_rb", "s3_full", "s3_tb"} <= stages
    assert ddp.keys() == one.keys() and len(ddp) >= 21
    for key, r in ddp.items():
        if "loss" not in r:
            continue
        assert r["ranks_apart"] == 0.0, f"{key}: the ranks' weights differ by {r['ranks_apart']}"
        assert r["loss"] == pytest.approx(one[key]["loss"], rel=1e-5), key
    a, b = weights(runs[0]), weights(runs[1])
    assert a.keys() == b.keys()
    for k in a:
        assert torch.allclose(a[k].float(), b[k].float(), atol=1e-4), k
    # the control: one process on rank 0's batch alone steps differently, so the comparison above can fail
    cfg = config()
    cfg["steps"] = {"ae": 2, "vq": 1, "s2": 1, "s3": 1}
    alone = rows(T.train(cfg, tmp_path / "alone").out)
    assert abs(alone[("s1_ae", 0)]["loss"] / ddp[("s1_ae", 0)]["loss"] - 1) > 1e-3
    assert abs(alone[("s1_ae", 1)]["loss"] / ddp[("s1_ae", 1)]["loss"] - 1) > 1e-3


def test_a_run_resumes_mid_stage_with_another_number_of_ranks(runs, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(runs[1], run)  # trained by one process
    pretend_killed(run, "s2", 2)
    log = torchrun(config(), run, 2)
    resumed = log[log.rindex("resumed from") :]
    assert "s2: steps 2..3 on 2 ranks" in resumed and "s1_vq: steps" not in resumed
    assert "s3_tb: done" in resumed
    after = [r for (s, i), r in rows(run).items() if "ranks_apart" in r]
    assert len(after) >= 13 and all(r["ranks_apart"] == 0.0 for r in after)
    pretend_killed(run, "s3_tb", 1)  # now trained by 2 ranks: one process takes it on
    T.train(config(), run)
    log = (run / "log.txt").read_text()
    resumed = log[log.rindex("resumed from") :]
    assert "s3_tb: steps 1..3\n" in resumed and "s3_tb: done" in resumed and "s3_full: steps" not in resumed
