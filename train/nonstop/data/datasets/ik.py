"""Marker inverse kinematics on the SMPL 24-joint tree with a per-file skeleton (batched torch LBFGS over all frames).

A marker rides on one joint: world = p_joint + G_joint @ local (local is in the rest frame, metres). The solve finds
local rotations R (T,24,3,3) and root translation (T,3) so that FK markers meet the targets, with a smoothness term
on consecutive rotations and a weak pull to identity for degrees of freedom the markers do not see. `unwrap_twist`
then moves the twist the markers cannot see (about a bone, between a joint and its child) so that it stays continuous.
"""

from dataclasses import dataclass

import numpy as np
import torch

from nonstop.fk import fk, fk_torch
from nonstop.rotations import axis_angle_to_matrix, matrix_to_6d, sixd_to_matrix
from nonstop.skeleton import NUM_JOINTS, PARENTS


@dataclass
class Markers:
    joint: np.ndarray  # (M,) int: SMPL joint each marker rides on
    local: np.ndarray  # (M, 3) offset in that joint's rest frame (metres)
    weight: np.ndarray  # (M,) data weight


@dataclass
class IKWeights:
    smooth: float = 2e-3  # on |R_t+1 - R_t|_F^2 per joint
    prior: float = 1e-4  # pull of every rotation to identity
    strong_prior: tuple = ()  # joints held near identity (unseen by any marker)
    strong: float = 1e-2
    equal_groups: tuple = ()  # groups of joints whose rotations should agree (e.g. spine1..3)
    equal: float = 1e-2
    iters: int = 150


def swing(v: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Minimal rotations taking directions v to d: (..., 3), (..., 3) -> (..., 3, 3)."""
    v = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    d = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    axis = np.cross(v, d)
    s = np.linalg.norm(axis, axis=-1, keepdims=True)
    c = np.clip((v * d).sum(-1, keepdims=True), -1, 1)
    # antiparallel: any perpendicular axis
    perp = np.cross(v, np.where(np.abs(v[..., :1]) < 0.9, [1.0, 0, 0], [0, 1.0, 0]))
    axis = np.where(s < 1e-9, perp, axis)
    axis = axis / np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-12)
    angle = np.arctan2(s, c)
    return axis_angle_to_matrix(axis * angle)


def frame_from_axes(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Right-handed frames whose columns are x (orthogonalised against y), y, z: (..., 3) twice -> (..., 3, 3)."""
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    x = x - (x * y).sum(-1, keepdims=True) * y
    x = x / np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, y, np.cross(x, y)], -1)


def aim_init(root_rot: np.ndarray, offsets: np.ndarray, aims: dict) -> np.ndarray:
    """Root rotation (T,3,3) and aims {joint: (child_joint, direction (T,3))} -> local rotations (T,24,3,3).

    Each aimed joint gets the minimal swing that points its child's bone along the direction; others stay identity.
    """
    T = len(root_rot)
    R = np.tile(np.eye(3), (T, NUM_JOINTS, 1, 1))
    G = np.zeros_like(R)
    R[:, 0], G[:, 0] = root_rot, root_rot
    for j in range(1, NUM_JOINTS):
        Gp = G[:, PARENTS[j]]
        if j in aims:
            child, d = aims[j]
            v = Gp @ offsets[child]
            Gj = swing(v, d) @ Gp
            R[:, j] = np.swapaxes(Gp, -1, -2) @ Gj
        G[:, j] = Gp @ R[:, j]
    return R


def solve(
    targets: np.ndarray,
    markers: Markers,
    offsets: np.ndarray,
    R0: np.ndarray,
    trans0: np.ndarray,
    w: IKWeights,
    fixed=(),
    frame_weight: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Targets (T,M,3) metres, start (R0, trans0) -> fitted (R (T,24,3,3), trans (T,3)); `fixed` joints keep R0.

    frame_weight (T,) scales each frame's data term (0 = no data: smoothness alone carries that frame)."""
    dt = torch.float64
    tgt = torch.as_tensor(targets, dtype=dt)
    fw = torch.ones(len(targets), dtype=dt) if frame_weight is None else torch.as_tensor(frame_weight, dtype=dt)
    off = torch.as_tensor(offsets, dtype=dt)
    mj = torch.as_tensor(markers.joint, dtype=torch.long)
    loc = torch.as_tensor(markers.local, dtype=dt)
    wt = torch.as_tensor(markers.weight, dtype=dt)
    wt = wt / wt.sum()
    free = [j for j in range(NUM_JOINTS) if j not in set(fixed)]
    R0t = torch.as_tensor(R0, dtype=dt)
    x6 = matrix_to_6d(R0t[:, free]).clone().requires_grad_(True)
    tr = torch.as_tensor(trans0, dtype=dt).clone().requires_grad_(True)
    eye = torch.eye(3, dtype=dt)
    strong = [free.index(j) for j in w.strong_prior if j in free]
    groups = [[free.index(j) for j in g if j in free] for g in w.equal_groups]
    T = len(tgt)

    def rotations():
        # 6D params -> full (T,24,3,3) with fixed joints from R0
        R = R0t.clone()
        R[:, free] = sixd_to_matrix(x6)
        return R

    def loss_fn():
        R = rotations()
        pos, G = fk_torch(R, tr, off, return_global=True)
        mk = pos[:, mj] + (G[:, mj] @ loc[..., None])[..., 0]
        data = (((mk - tgt) ** 2).sum(-1) * wt * fw[:, None]).sum() / T
        Rf = R[:, free]
        smooth = ((Rf[1:] - Rf[:-1]) ** 2).sum((-1, -2)).mean() if T > 1 else 0.0
        prior = ((Rf - eye) ** 2).sum((-1, -2)).mean()
        loss = data + w.smooth * smooth + w.prior * prior
        if strong:
            loss = loss + w.strong * ((Rf[:, strong] - eye) ** 2).sum((-1, -2)).mean()
        for g in groups:
            Rg = Rf[:, g]
            loss = loss + w.equal * ((Rg - Rg.mean(1, keepdim=True)) ** 2).sum((-1, -2)).mean()
        return loss

    opt = torch.optim.LBFGS(
        [x6, tr],
        lr=1,
        max_iter=w.iters,
        history_size=20,
        line_search_fn="strong_wolfe",
        tolerance_grad=1e-10,
        tolerance_change=1e-14,
    )

    def closure():
        opt.zero_grad()
        loss = loss_fn()
        loss.backward()
        return loss

    opt.step(closure)
    with torch.no_grad():
        return rotations().numpy(), tr.detach().numpy()


def marker_positions(R: np.ndarray, trans: np.ndarray, markers: Markers, offsets: np.ndarray) -> np.ndarray:
    """FK of markers: (T,24,3,3), (T,3) -> (T,M,3)."""
    pos, G = fk(R, trans, offsets, return_global=True)
    return pos[:, markers.joint] + (G[:, markers.joint] @ markers.local[..., None])[..., 0]


def _trace_with_twist(M: np.ndarray, u: np.ndarray, delta: np.ndarray) -> np.ndarray:
    # (T,3,3) matrices M, unit axis u (3,), angles (K,) -> (T,K) trace of M @ Rot(u, delta)
    uMu = np.einsum("i,tij,j->t", u, M, u)
    ux = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    tr_mux = np.einsum("tij,ji->t", M, ux)
    tr = M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2]
    return np.cos(delta)[None] * (tr - uMu)[:, None] + np.sin(delta)[None] * tr_mux[:, None] + uMu[:, None]


def _angle_sq(tr: np.ndarray) -> np.ndarray:
    # traces -> squared geodesic angles
    return np.arccos(np.clip((tr - 1) / 2, -1, 1)) ** 2


def unwrap_twist(
    R: np.ndarray, offsets: np.ndarray, joint: int, child: int, stay: float = 0.02, bins: int = 120
) -> np.ndarray:
    """Moves twist between a joint and its only child along the joint's bone axis, where the markers cannot see it,
    so the pair turns as little as possible from frame to frame. (T,24,3,3) -> (T,24,3,3), same FK positions.

    R_joint <- R_joint Rot(u, a_t), R_child <- Rot(u, -a_t) R_child, u = the child's rest offset direction; a_t is
    the exact minimiser over a grid of `bins` angles (dynamic programming) of
    sum_t stay * (1 - cos a_t) + angle(R'_joint,t-1, R'_joint,t)^2 + angle(R'_child,t-1, R'_child,t)^2.
    """
    u = offsets[child] / np.linalg.norm(offsets[child])
    grid = np.arange(bins) * (2 * np.pi / bins)
    Rj, Rc = R[:, joint], R[:, child]
    # pair cost depends only on delta = a_t - a_{t-1}: tr(Rj_{t-1}^T Rj_t Rot(delta)) and tr(Rc_t Rc_{t-1}^T Rot(-delta))
    pair = _angle_sq(_trace_with_twist(np.swapaxes(Rj[:-1], -1, -2) @ Rj[1:], u, grid)) + _angle_sq(
        _trace_with_twist(Rc[1:] @ np.swapaxes(Rc[:-1], -1, -2), u, -grid)
    )  # (T-1, bins)
    unary = stay * (1 - np.cos(grid))
    diff = (np.arange(bins)[None, :] - np.arange(bins)[:, None]) % bins  # [prev, cur] -> delta index
    cost = unary.copy()
    back = np.zeros((len(R), bins), np.int64)
    for t in range(1, len(R)):
        total = cost[:, None] + pair[t - 1][diff]
        back[t] = total.argmin(0)
        cost = total[back[t], np.arange(bins)] + unary
    a = np.zeros(len(R), np.int64)
    a[-1] = int(cost.argmin())
    for t in range(len(R) - 1, 0, -1):
        a[t - 1] = back[t, a[t]]
    T = axis_angle_to_matrix(u[None] * grid[a][:, None])  # (T,3,3)
    out = R.copy()
    out[:, joint] = Rj @ T
    out[:, child] = np.swapaxes(T, -1, -2) @ Rc
    return out
