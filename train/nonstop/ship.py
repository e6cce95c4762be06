"""How models/ stores what it ships, each constant once.  python -m nonstop.ship ../models (rewrites it in place)

1. The app variant danced in beat time (manifest "beat_time") never runs a frame-time predictor: its
   predictor_<variant>.onnx, its "variants" entry and its parity future are not shipped (drop_beat_time_predictor).

Run on a folder that is already so, it changes nothing.
"""

import argparse
import json
from pathlib import Path


def _read(models: Path) -> dict:
    return json.loads((models / "manifest.json").read_text())


def _write(models: Path, man: dict) -> None:
    (models / "manifest.json").write_text(json.dumps(man, indent=1) + "\n")


def drop_beat_time_predictor(models, log=print) -> list[str]:
    """models dir -> the files removed: where the manifest has "beat_time", the app variant's frame-time predictor,
    its "variants" entry and parity/future_<variant>.bin with its index entry (the chooser dances that variant)."""
    models = Path(models)
    man = _read(models)
    v = man.get("app_variant", "full")
    if not man.get("beat_time") or v not in man["variants"]:
        return []
    gone = [man["variants"].pop(v)["predictor"]]
    index_path = models / "parity" / "index.json"
    if index_path.exists():
        index = json.loads(index_path.read_text())
        entry = index["arrays"].pop(f"future_{v}", None)
        if entry:
            gone.append(f"parity/{entry['file']}")
            index_path.write_text(json.dumps(index, indent=1))
    for f in gone:
        (models / f).unlink(missing_ok=True)
    _write(models, man)
    log(f"{models}: variant {v} dances in beat time; removed {', '.join(gone)}")
    return gone


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", help="the models folder to rewrite in place (e.g. ../models)")
    a = ap.parse_args()
    models = Path(a.models)
    before = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    drop_beat_time_predictor(models)
    after = sum(p.stat().st_size for p in models.rglob("*") if p.is_file())
    print(f"{models}: {before / 1e6:.2f} MB -> {after / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
