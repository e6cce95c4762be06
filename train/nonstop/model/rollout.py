"""The generation loop in PyTorch, the twin of the app's (src/model/generate.ts; spec/README.md): one
model.networks.generation_step after another, each fed the frames before it.

    rollout(pred, past, music, steps, noise=noise, **modules)          # batched tensors, as training rolls out
    generate_dance(pred, seed, feat, feat_mean, frames, take=k, **mods)  # one dance from numpy, as the app makes it

The reports (eval.run_report), the shared vector (ship.vectors --generate) and the probes (research/) dance through
generate_dance; training's probes and rollout losses through rollout.
"""

import numpy as np
import torch

from nonstop.model.networks import generation_step
from nonstop.noise import take_noise
from nonstop.spec import FUTURE, MUSIC, PAST


def rollout(pred, past, music, steps, noise=None, **modules):
    """past (B,120,219) world frames, music (B,240+(steps-1)FUTURE,MUSIC_DIM) (+ noise (B,steps,c.noise)) ->
    (B,steps*FUTURE,219): `steps` generation steps, each fed the frames before it (its own output after the first step)."""
    frames, outs = past, []
    for r in range(steps):
        nz = None if noise is None else noise[:, r]
        new = generation_step(pred, frames[:, -PAST:], music[:, r * FUTURE : r * FUTURE + MUSIC], noise=nz, **modules)
        outs.append(new)
        frames = torch.cat([frames, new], dim=1)
    return torch.cat(outs, dim=1)


def generate_dance(pred, seed, feat, feat_mean, frames, take: int = 0, **modules) -> np.ndarray:
    """seed (120,219) world frames, song music input (Tf,MUSIC_DIM: features ++ beat phase, nonstop.phase) ->
    (frames,219): rollout one step at a time, the music
    window padded with the feature mean past the song's end (as the app does). A predictor with a noise input
    (pred.c.noise > 0) is fed take `take`'s normals (nonstop.noise, the twin of src/model/noise.ts), one row per step,
    so the dance is the app's dance of the same take."""
    steps = -(-(frames - PAST) // FUTURE)
    need = steps * FUTURE + MUSIC
    pad = np.tile(feat_mean, (max(0, need - len(feat)), 1))
    music = torch.as_tensor(np.concatenate([feat[:need], pad]).astype(np.float32)[None])
    noise = torch.as_tensor(take_noise(take, steps, pred.c.noise)[None]) if pred.c.noise else None
    with torch.no_grad():
        out = rollout(pred, torch.as_tensor(seed[None].astype(np.float32)), music, steps, noise=noise, **modules)
    return np.concatenate([seed, out[0].numpy()])[:frames]
