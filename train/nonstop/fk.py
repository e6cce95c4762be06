"""Forward kinematics on the SMPL skeleton, exactly as spec/README.md (numpy and torch).

G_0 = R_0, p_0 = trans + offset_0; for j > 0: G_j = G_parent R_j, p_j = p_parent + G_parent offset_j.
"""

import numpy as np
import torch

from nonstop.skeleton import OFFSETS, PARENTS


def fk(
    rotmat: np.ndarray, trans: np.ndarray, offsets: np.ndarray = OFFSETS, parents=PARENTS, return_global: bool = False
):
    """(..., J, 3, 3) local rotations, (..., 3) trans -> (..., J, 3) world joints [, (..., J, 3, 3) global rots]."""
    rotmat = np.asarray(rotmat, dtype=np.float64)
    trans = np.asarray(trans, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.float64)
    J = rotmat.shape[-3]
    G = [None] * J
    P = [None] * J
    for j in range(J):
        p = parents[j]
        if p < 0:
            G[j] = rotmat[..., j, :, :]
            P[j] = trans + offsets[j]
        else:
            G[j] = G[p] @ rotmat[..., j, :, :]
            P[j] = P[p] + (G[p] @ offsets[j][..., None])[..., 0]
    pos = np.stack(P, -2)
    return (pos, np.stack(G, -3)) if return_global else pos


def _levels(parents) -> list:
    # parents -> joint indices grouped by tree depth (each group depends only on earlier groups)
    depth = []
    for p in parents:
        depth.append(0 if p < 0 else depth[p] + 1)
    return [[j for j in range(len(parents)) if depth[j] == d] for d in range(max(depth) + 1)]


def fk_torch(rotmat: torch.Tensor, trans: torch.Tensor, offsets=None, parents=PARENTS, return_global: bool = False):
    """Torch FK: (..., J, 3, 3), (..., 3) -> (..., J, 3) [, (..., J, 3, 3)]. offsets: (J,3) or (..., J, 3) tensor.

    Same formula as fk(); joints at one tree depth are computed together (a few big matmuls instead of 24 small)."""
    if offsets is None:
        offsets = torch.as_tensor(OFFSETS, dtype=rotmat.dtype, device=rotmat.device)
    offsets = torch.as_tensor(offsets, dtype=rotmat.dtype, device=rotmat.device)
    J = rotmat.shape[-3]
    levels = _levels(list(parents)[:J])
    G = {}
    P = {}
    root = levels[0][0]
    G[root] = rotmat[..., root, :, :]
    P[root] = trans + offsets[..., root, :]
    for lev in levels[1:]:
        par = [int(parents[j]) for j in lev]
        Gp = torch.stack([G[p] for p in par], -3)
        Pp = torch.stack([P[p] for p in par], -2)
        Gl = Gp @ rotmat[..., lev, :, :]
        Pl = Pp + (Gp @ offsets[..., lev, :, None])[..., 0]
        for i, j in enumerate(lev):
            G[j] = Gl[..., i, :, :]
            P[j] = Pl[..., i, :]
    pos = torch.stack([P[j] for j in range(J)], -2)
    return (pos, torch.stack([G[j] for j in range(J)], -3)) if return_global else pos
