"""Model-space frames (spec/README.md "Model-space motion"): (..., T, 219) = 216 rotation entries + 3 translation.

recentre is the Python side's one recentring, for numpy windows (data, the beat-time loop, the evaluation) and torch
batches (model: the generation step, TransitBank's query, traced into tb.onnx); src/model/generate.ts recentre is the
TypeScript one. numpy only at import: torch is imported where a tensor comes in.
"""

import numpy as np

from nonstop.spec import ROT


def recentre(x, ref=None):
    """(..., T, 219) frames, numpy or torch -> the same with translation x, z made relative to ref (..., 1, 219)'s
    (default: the first frame's); recentre(y, -ref) undoes it. y is left as it is."""
    if isinstance(x, np.ndarray):
        off = np.zeros_like(x[..., :1, :])
    else:
        import torch  # numpy only at import (see above): torch only when a tensor comes in

        off = torch.zeros_like(x[..., :1, :])
    if ref is None:
        ref = x[..., :1, :]
    off[..., ROT] = ref[..., ROT]
    off[..., ROT + 2] = ref[..., ROT + 2]
    return x - off
