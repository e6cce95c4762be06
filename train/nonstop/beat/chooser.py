"""The beat-time chooser's command line: train it, tune its weights, export it (tools/train-beat.sh runs each).

    cd train && ../.venv/bin/python -m nonstop.beat.chooser --banks runs/banks   # the dance's banks, RB, TB
    ../.venv/bin/python -m nonstop.beat.chooser                # train the chooser into runs/beat (beat.train_chooser)
    ../.venv/bin/python -m nonstop.beat.chooser --tune-pulse   # its bar-pulse weight (beat.tune)
    ../.venv/bin/python -m nonstop.beat.chooser --tune-echo    # its bar-echo weight (beat.tune)
    ../.venv/bin/python -m nonstop.beat.chooser --export --version 0.8.3   # into models/, and BEAT_TIME.md

Every hyper-parameter's default is the shipped value (beat.config.ChooserConfig: 600 steps, the tuning grids); the
flags below override the config's fields of the same name. The units and the boundary examples: beat.examples; the
network: beat.network; the export: beat.export; models/BEAT_TIME.md: beat.report.
"""

import argparse
import json
from pathlib import Path

from nonstop.beat.config import ChooserConfig
from nonstop.beat.export import export_banks, export_beat
from nonstop.beat.report import write_report
from nonstop.beat.train_chooser import train
from nonstop.beat.tune import tune_echo, tune_pulse


def parse(argv=None) -> tuple[ChooserConfig, argparse.Namespace]:
    """command line -> (the config, its defaults overridden by the flags; the chosen job's flags)."""
    d = ChooserConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=d.data)
    ap.add_argument("--shared", default=d.shared)
    ap.add_argument("--models", default=d.models)
    ap.add_argument("--out", default=d.out)
    ap.add_argument("--steps", type=int, default=d.steps)
    ap.add_argument("--batch", type=int, default=d.batch)
    ap.add_argument("--lr", type=float, default=d.lr)
    ap.add_argument("--threads", type=int, default=d.threads)
    ap.add_argument("--log-every", type=int, default=d.log_every)
    ap.add_argument("--no-val", dest="val", action="store_false")
    ap.add_argument("--smooth", type=float, default=d.smooth, help="label smoothing of the choice's cross-entropy")
    ap.add_argument(
        "--share", type=float, default=d.share, help="the music's share of the choice to reach (validation)"
    )
    ap.add_argument("--export", action="store_true", help="export the run in --out into --models (no training)")
    ap.add_argument("--version", default=d.version, help="with --export: the manifest's version")
    ap.add_argument("--machine", default=d.machine)
    ap.add_argument("--banks", help="export a training run's banks, RB and TB (its stages 1-2) into --models/beat")
    ap.add_argument("--tune-pulse", action="store_true", help="choose the run's bar-pulse weight on validation songs")
    ap.add_argument("--tune-echo", action="store_true", help="choose the run's bar-echo weight on validation songs")
    a = ap.parse_args(argv)
    flags = ("data", "shared", "models", "out", "steps", "batch", "lr", "threads", "log_every", "val", "smooth")
    cfg = ChooserConfig(**{k: getattr(a, k) for k in (*flags, "share", "version", "machine")})
    return cfg, a


def main(argv=None):
    cfg, a = parse(argv)
    if a.tune_pulse:
        print(json.dumps(tune_pulse(cfg)))
    elif a.tune_echo:
        print(json.dumps(tune_echo(cfg)))
    elif a.banks:
        print(json.dumps(export_banks(Path(a.banks), Path(cfg.models))))
    elif a.export:
        print(json.dumps(export_beat(Path(cfg.out), Path(cfg.models), cfg.temperature, cfg.version)))
        print(write_report(Path(cfg.out), Path(cfg.models), cfg.machine, cfg.log_rules))
    else:
        train(cfg)


if __name__ == "__main__":
    main()
