"""One source of defaults: TrainConfig's defaults are the shipped run's config, and every shipped config states only
what differs from them (or from the config it inherits), with no key that no code reads."""

import json
import re
from dataclasses import asdict, fields
from pathlib import Path

import pytest

from nonstop.model.networks import Config
from nonstop.train.train import TrainConfig, load_config

TRAIN = Path(__file__).resolve().parents[1]
CONFIGS = TRAIN / "configs"
SHIPPED = ("ship", "ship_side", "banks", "tiny")

# configs/ship.json as it resolved before the defaults became its values (its 24 model keys, then every training
# key), plus the five that were literals in train.py (warmup .. commit_weight, at the values they had there)
SHIP = {
    "data": "../data",
    "fixture": {},
    "seed": 0,
    "threads": 1,
    "model": {
        "d": 96,
        "heads": 4,
        "ff": 192,
        "motion_layers": 1,
        "audio_layers": 1,
        "cross_layers": 2,
        "motion_stride": 4,
        "music_stride": 8,
        "rb_layers": 1,
        "rb_dec_layers": 2,
        "z": 64,
        "n": 8,
        "bank": 256,
        "prior": 4,
        "seam": 8.0,
        "proj": "cosine",
        "proj_scale": 10.0,
        "noise": 1,
        "modes": 256,
        "temperature": 2.0,
        "blend": 8.0,
        "velocity_price": False,
        "trans_blend": 16.0,
        "trans_price": 1.0,
    },
    "batch": {"rb": 32, "pred": 16},
    "steps": {"ae": 1200, "vq": 500, "s2": 1600, "s3": {"full": 1000, "tb": 500}},
    "lr": 0.001,
    "lr_s2": 0.0005,
    "warmup": 50,
    "lr_floor": 0.1,
    "weight_decay": 0.01,
    "grad_clip": 1.0,
    "ap_samples": 1000,
    "commit_weight": 0.2,
    "noise_sigma": 0.1,
    "p_all": 0.5,
    "p_all_pred": 0.3,
    "mirror": True,
    "tempo": 0.1,
    "log_every": 50,
    "reset_every": 100,
    "ckpt_seconds": 90,
    "held_every": 400,
    "vel_weight": 2.0,
    "acc_weight": 1.0,
    "trans_weight": 8.0,
    "last_weight": 3.0,
    "raw_weight": 0.5,
    "past_drop": 0.2,
    "rollout": [[0, 1], [400, 2]],
    "probe_every": 500,
    "best_of": 1,
    "pick_weight": 0.1,
    "variants": ["full", "tb"],
    "banks_from": "",
    "full_trains_read": True,
    "app_variant": "full",
}
# configs/tiny.json's model as it resolved before (spec/vectors/generate is built from it: nonstop.ship.vectors)
TINY_MODEL = {
    **SHIP["model"],
    **{"d": 32, "heads": 2, "ff": 64, "cross_layers": 1, "motion_stride": 2, "music_stride": 4, "z": 16, "n": 4},
    **{"bank": 16, "prior": 2, "modes": 4, "temperature": 1.0},
}


def resolved(name: str) -> dict:
    return asdict(TrainConfig.from_dict(load_config(CONFIGS / f"{name}.json")))


def test_the_defaults_are_the_shipped_config():
    assert asdict(TrainConfig()) == SHIP
    assert resolved("ship") == SHIP


def test_the_other_shipped_configs_resolve_as_before():
    # the side run: ship's config, its own predictors with ship's banks (held_every was 500 there: unread, as the
    # side run trains no RB stage)
    side = {"steps": {**SHIP["steps"], "s3": {"baseline": 1000, "rb": 500}}, "variants": ["baseline", "rb"]}
    assert resolved("ship_side") == {**SHIP, **side, "banks_from": "runs/ship"}
    # the banks alone (steps.s3 was {} there: unread without variants)
    assert resolved("banks") == {**SHIP, "variants": []}
    assert resolved("tiny")["model"] == TINY_MODEL


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_config_states_only_what_differs(name):
    raw = json.loads((CONFIGS / f"{name}.json").read_text())
    parent = raw.pop("inherits", None)
    base = resolved(Path(parent).stem) if parent else asdict(TrainConfig())
    restated = []
    for k, v in raw.items():
        if isinstance(v, dict) and isinstance(base.get(k), dict):
            restated += [f"{k}.{kk}" for kk, vv in v.items() if kk in base[k] and base[k][kk] == vv]
        elif base.get(k) == v:
            restated.append(k)
    what = f"{parent}'s value" if parent else "the default"
    assert not restated, f"configs/{name}.json restates {what} of {restated}"


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_config_names_only_keys_the_code_reads(name):
    raw = load_config(CONFIGS / f"{name}.json")
    assert set(raw) <= {f.name for f in fields(TrainConfig)}, sorted(set(raw) - {f.name for f in fields(TrainConfig)})
    assert set(raw.get("model", {})) <= set(Config.__dataclass_fields__)
    assert set(raw.get("batch", {})) <= {"rb", "pred"} and set(raw.get("steps", {})) <= {"ae", "vq", "s2", "s3"}
    TrainConfig.from_dict(raw)  # and it loads


def test_every_training_key_is_read_by_code():
    code = "\n".join(p.read_text() for p in (TRAIN / "nonstop").rglob("*.py"))
    unread = [
        f.name
        for f in fields(TrainConfig)
        if not re.search(rf"\b(cfg|self)\.{f.name}\b|\[\"{f.name}\"\]|get\(\"{f.name}\"", code)
    ]
    assert not unread, f"TrainConfig fields no code reads: {unread}"


def test_every_config_in_configs_loads():
    for path in sorted(CONFIGS.glob("*.json")):
        TrainConfig.from_dict(load_config(path))


def test_a_config_inherits_key_by_key(tmp_path):
    (tmp_path / "base.json").write_text(json.dumps({"lr": 0.002, "steps": {"ae": 7, "s3": {"full": 3}}}))
    (tmp_path / "a.json").write_text(json.dumps({"inherits": "base.json", "steps": {"vq": 9}, "seed": 4}))
    cfg = TrainConfig.from_dict(load_config(tmp_path / "a.json"))
    assert cfg.lr == 0.002 and cfg.seed == 4 and cfg.steps == {"ae": 7, "vq": 9, "s2": 1600, "s3": {"full": 3}}
    assert cfg.model == SHIP["model"]
    assert TrainConfig.from_dict({"model": {"d": 32}}).model == {**SHIP["model"], "d": 32}
    (tmp_path / "b.json").write_text(json.dumps({"inherits": "c.json"}))
    (tmp_path / "c.json").write_text(json.dumps({"inherits": "b.json"}))
    with pytest.raises(ValueError, match="inherits itself"):
        load_config(tmp_path / "b.json")
    with pytest.raises(ValueError, match="inherits"):  # a config dict names no parent: load_config reads that key
        TrainConfig.from_dict({"inherits": "ship.json"})
    with pytest.raises(ValueError, match="variant 'baseline' has no steps"):
        TrainConfig.from_dict({"variants": ["baseline"]}).s3_steps("baseline")
