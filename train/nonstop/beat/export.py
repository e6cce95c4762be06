"""Export the beat-time dance into models/: its banks (export_banks) and its chooser and units (export_beat).

export_banks: a training run's stages 1-2 -> models/beat/rb.onnx, tb.onnx, banks/<genre>.bin, named in the
manifest's "beat_time" (the beat-time dance's own banks, trained on the split's training list).
export_beat: a chooser run -> models/chooser.onnx, units.bin and the rest of the manifest's "beat_time"
(ship.manifest.beat_time_entry); then the app variant's frame-time predictor is dropped and the chooser's weights
stored as float16 (ship.store).
"""

import time
from pathlib import Path

import numpy as np
import torch

from nonstop.beat.dance import genre_bpm
from nonstop.beat.network import run_chooser
from nonstop.beat.units import METER, pack
from nonstop.data import windows
from nonstop.model.networks import Config, RefineBank, TransitBank
from nonstop.ship import manifest as manifest_file
from nonstop.ship.export import check_finite, example_inputs, export_graph
from nonstop.ship.store import drop_beat_time_predictor, weights_to_half, write_units
from nonstop.spec import DIM, MUSIC, MUSIC_DIM, PAST
from nonstop.train.checkpoint import load_checkpoint

KEPT = ("rb", "tb", "banks", "banks_data_hash")  # what export_beat keeps of the manifest's "beat_time": export_banks'


def export_beat(run: Path, models: Path, temperature: float = 1.0, version: str | None = None) -> dict:
    """a chooser run -> the shipped beat-time files in `models` and the manifest's "beat_time" entry:
    chooser.onnx (motion [B,120,219], music [B,240,MUSIC_DIM], prior [B,prior_tokens,prior_d] -> logits [B,U]),
    units.bin (every unit's frames in the order of the table, stored as beat_time.units_dtype says: ship.write_units)
    and the table in the manifest (one row per unit: tag, genre, beats, bar, period, offset and frames into
    units.bin). `temperature`: the loop's draw temperature (ChooserConfig.temperature)."""
    lib = torch.load(run / "library.pt", weights_only=False)
    library, weights = lib["library"], lib["weights"]
    man = manifest_file.read(models)
    ch = run_chooser(run, library, pulse=weights.get("pulse", 0.0))
    P, Dp = man["dims"]["prior_tokens"], man["dims"]["prior_d"]
    ex = {
        "motion": torch.zeros(2, PAST, DIM),
        "music": torch.zeros(2, MUSIC, MUSIC_DIM),
        "prior": torch.zeros(2, P, Dp),
    }
    export_graph(ch, ["motion", "music", "prior"], "logits", ex, models / "chooser.onnx")
    frames, table = pack(library)
    units_dtype = write_units(models / "units.bin", frames)
    bpm = {g: round(genre_bpm(library, g), 3) for g in [*sorted({u.genre for u in library}), "all"]}
    rows = [[u[k] for k in manifest_file.TABLE_COLUMNS] for u in table]
    man["beat_time"] = {
        **{k: v for k, v in man.get("beat_time", {}).items() if k in KEPT},
        **manifest_file.beat_time_entry(
            rows,
            units_dtype,
            temperature,
            float(weights.get("echo", 0.0)),
            bpm,
            {g: METER[g] for g in bpm if g in METER},
            weights=weights,
        ),
    }
    if version:
        man["version"] = version
    man["created"] = time.strftime("%Y-%m-%dT%H:%M:%S")
    manifest_file.write(models, man)
    drop_beat_time_predictor(models)  # the app variant now dances in beat time: its frame-time predictor is dead
    weights_to_half(models)  # the chooser's weights as float16, its arithmetic float32
    return manifest_file.read(models)["beat_time"]


def export_banks(run: Path, models: Path, sub: str = "beat") -> dict:
    """a training run's stage 1-2 (runs/<x>/ckpt.pt: the banks, RefineBank, TransitBank) -> models/<sub>/rb.onnx,
    tb.onnx and banks/<genre>.bin, named in the manifest's "beat_time" (the beat-time dance's own banks, trained on
    the split's training list; the other variants keep theirs)."""
    ck = load_checkpoint(Path(run) / "ckpt.pt")
    for need in ("s1_vq", "s1_tb", "s2"):
        if need not in ck["done"]:
            raise ValueError(f"{run}: stage {need} is not done ({ck['done']})")
    c = Config.from_dict(ck["cfg"].get("model", {}))
    rb, tb = RefineBank(c), TransitBank(c)
    rb.load_state_dict(ck["rb"])
    tb.load_state_dict(ck["tb"])
    rb.eval()
    tb.eval()
    out = Path(models) / sub
    (out / "banks").mkdir(parents=True, exist_ok=True)
    ex = example_inputs(c)
    export_graph(rb, ["motion", "bank"], "refined", ex, out / "rb.onnx")
    export_graph(tb, ["past", "keys", "values"], "prior", ex, out / "tb.onnx")
    banks = {}
    for g, name in enumerate(list(ck["genres"]) + ["all"]):
        blob = np.concatenate([ck[k][g].detach().cpu().float().numpy() for k in ("banks", "keys", "values")])
        check_finite(f"{sub}/banks/{name}.bin", blob)
        blob.astype("<f4").tofile(out / "banks" / f"{name}.bin")
        banks[name] = f"{sub}/banks/{name}.bin"
    man = manifest_file.read(models)
    bt = man.setdefault("beat_time", {})
    bt.update(
        {
            "rb": f"{sub}/rb.onnx",
            "tb": f"{sub}/tb.onnx",
            "banks": banks,
            "banks_data_hash": windows.data_hash(ck["data_dir"]),
        }
    )
    manifest_file.write(models, man)
    return {"rb": bt["rb"], "tb": bt["tb"], "banks": sorted(banks)}
