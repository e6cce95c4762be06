"""Every config's defaults are what ships: model.Config and TrainConfig against models/manifest.json's "config" (and
configs/ship.json, which states nothing), the beat-time chooser's ChooserConfig against models/BEAT_TIME.md (its
tables, written whole by the export) and the manifest's "beat_time"; tools/train-beat.sh passes no hyper-parameter."""

import json
import re
import shlex
from dataclasses import asdict, fields
from pathlib import Path

from nonstop.beat.chooser import parse
from nonstop.beat.config import ChooserConfig
from nonstop.beat.network import CHOOSER
from nonstop.model.networks import Config
from nonstop.train.train import TrainConfig, load_config

ROOT = Path(__file__).resolve().parents[2]
MANIFEST = json.loads((ROOT / "models" / "manifest.json").read_text())
BEAT_TIME = (ROOT / "models" / "BEAT_TIME.md").read_text()


def table(title_row: str) -> list[list[str]]:
    """BEAT_TIME.md -> the cells of the table whose header row starts with `title_row`."""
    lines = BEAT_TIME.splitlines()
    start = next(i for i, x in enumerate(lines) if x.startswith(title_row))
    rows = []
    for x in lines[start + 2 :]:
        if not x.startswith("|"):
            break
        rows.append([c.strip() for c in x.strip("|").split("|")])
    return rows


def test_model_config_defaults_are_the_shipped_model():
    assert asdict(Config()) == MANIFEST["config"]["model"]


def test_train_config_defaults_are_the_shipped_run():
    assert load_config(ROOT / "train" / "configs" / "ship.json") == {}  # the shipped run states nothing else
    d = asdict(TrainConfig())
    assert {k: v for k, v in d.items() if k in MANIFEST["config"]} == MANIFEST["config"]
    assert asdict(TrainConfig.from_dict({})) == d


def test_chooser_training_defaults_are_the_shipped_chooser():
    c = ChooserConfig()
    steps = [int(r[0]) for r in table("| step |")]
    assert c.steps == steps[-1] == 600
    assert steps == list(range(c.log_every, c.steps + 1, c.log_every))
    assert f"with rhythm {c.log_rules[0]:g}, energy {c.log_rules[1]:g}" in BEAT_TIME.replace("\n", " ")


def test_chooser_tuning_grids_are_the_shipped_tables():
    c = ChooserConfig()
    weights = [tuple(float(x) for x in r[:3]) for r in table("| temperature | rhythm | energy |")]
    assert weights == [(t, r, e) for t in c.temperatures for r in c.rhythms for e in c.energies]
    assert [float(r[0]) for r in table("| weight | strength ratio |")] == list(c.pulses)
    assert [float(r[0]) for r in table("| weight | bar autocorrelation |")] == list(c.echoes)
    assert f"each danced for its first {c.pulse_seconds:.0f} s" in BEAT_TIME
    assert f"for its first {c.echo_second_s:.0f} s as take 7" in BEAT_TIME
    # the shipped weights are the likeliest whose validation share reaches the target
    rows = [[float(x) for x in r] for r in table("| temperature | rhythm | energy |")]
    pick = min((r for r in rows if r[3] >= c.share), key=lambda r: r[4])
    w = MANIFEST["beat_time"]["weights"]
    assert pick[:3] == [w["temperature"], w["rhythm"], w["energy"]]


def test_chooser_export_defaults_are_the_shipped_beat_time():
    c, bt = ChooserConfig(), MANIFEST["beat_time"]
    assert bt["temperature"] == c.temperature
    assert f"(trained on {c.machine})" in BEAT_TIME
    assert (CHOOSER["d"], CHOOSER["prior"]) == (MANIFEST["dims"]["prior_d"], MANIFEST["dims"]["prior_tokens"])


def test_the_command_line_defaults_are_the_config():
    cfg, _ = parse([])
    assert cfg == ChooserConfig()


def test_train_beat_sh_passes_no_hyper_parameter():
    paths = {"--data", "--shared", "--models", "--out", "--banks", "--version", "--machine"}
    jobs = {"--tune-pulse", "--tune-echo", "--export"}
    script = (ROOT / "tools" / "train-beat.sh").read_text()
    hyper = {f"--{f.name.replace('_', '-')}" for f in fields(ChooserConfig)} - paths
    for line in script.splitlines():
        if "nonstop.beat.chooser" in line:
            flags = {w for w in shlex.split(line) if re.match(r"--[a-z]", w)}
            assert flags <= paths | jobs and not flags & hyper, line
