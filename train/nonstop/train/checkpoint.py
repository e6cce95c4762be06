"""A trained run as every command reads it: the four variants, which banks each runs with, and ckpt.pt.

The TypeScript twin of the variant table is the manifest's "variants" (export.py writes it from this one).
"""

import torch

VARIANTS = ("full", "baseline", "rb", "tb")  # full first: it trains the TB read decoder that tb reuses frozen


def uses_rb(variant: str) -> bool:
    """variant -> whether its loop refines each step through RefineBank."""
    return variant in ("rb", "full")


def uses_tb(variant: str) -> bool:
    """variant -> whether its predictor takes TransitBank's prior."""
    return variant in ("tb", "full")


def step_modules(variant, rb, tb, bank, keys, values) -> dict:
    """variant + modules and one bank's codes, keys, values -> the model.generation_step keyword arguments it runs with
    (None for what it does not use)."""
    r, t = uses_rb(variant), uses_tb(variant)
    return {
        "rb": rb if r else None,
        "bank": bank if r else None,
        "tb": tb if t else None,
        "keys": keys if t else None,
        "values": values if t else None,
    }


def load_checkpoint(path, device="cpu") -> dict:
    """ckpt.pt -> dict; a clear error when it is missing or corrupt."""
    try:
        ck = torch.load(path, map_location=device, weights_only=False)
    except Exception as e:
        raise ValueError(f"{path}: corrupt or unreadable checkpoint ({e})") from e
    need = {"cfg", "genres", "stats", "done", "rb", "tb", "preds", "banks", "keys", "values"}
    if not isinstance(ck, dict) or not need <= set(ck):
        raise ValueError(
            f"{path}: not a Nonstop checkpoint (missing {sorted(need - set(ck) if isinstance(ck, dict) else need)})"
        )
    ck["rb"].pop("D.interp", None)  # checkpoints before models 0.7.0 saved the decoder's interpolation; it is code now
    return ck
