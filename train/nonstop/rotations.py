"""Rotation conversions (numpy, vectorised over leading dims) plus the few torch versions the model needs.

Conventions (spec/README.md): matrices act on column vectors; quaternions are (w, x, y, z); axis-angle is a rotation
vector; 6D = first two columns [R00,R10,R20, R01,R11,R21], back by Gram-Schmidt.
"""

import numpy as np
import torch

_EPS = 1e-12


def _skew(v: np.ndarray) -> np.ndarray:
    # (..., 3) -> (..., 3, 3) cross-product matrix
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], -1), np.stack([z, o, -x], -1), np.stack([-y, x, o], -1)], -2)


def axis_angle_to_matrix(aa: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 3, 3) by Rodrigues (Taylor series near 0)."""
    aa = np.asarray(aa, dtype=np.float64)
    theta = np.linalg.norm(aa, axis=-1)[..., None, None]
    skew = _skew(aa)
    small = theta < 1e-6
    t = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(t) / t)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(t)) / t**2)
    return np.eye(3) + a * skew + b * (skew @ skew)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (w,x,y,z), normalised first -> (..., 3, 3)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (..., 4) unit quaternions with w >= 0 (Shepperd's method, best-conditioned branch)."""
    R = np.asarray(R, dtype=np.float64)
    m00, m11, m22 = R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]
    # four candidate |4*q_i^2| and pick the largest per element
    cands = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    k = np.argmax(cands, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cands, k[..., None], -1)[..., 0], _EPS)) * 2  # 4*|q_k|
    r21, r12 = R[..., 2, 1], R[..., 1, 2]
    r02, r20 = R[..., 0, 2], R[..., 2, 0]
    r10, r01 = R[..., 1, 0], R[..., 0, 1]
    q0 = np.stack([s / 4, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s], -1)
    q1 = np.stack([(r21 - r12) / s, s / 4, (r01 + r10) / s, (r02 + r20) / s], -1)
    q2 = np.stack([(r02 - r20) / s, (r01 + r10) / s, s / 4, (r12 + r21) / s], -1)
    q3 = np.stack([(r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, s / 4], -1)
    q = np.choose(k[..., None], [q0, q1, q2, q3])
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return np.where(q[..., :1] < 0, -q, q)


def quat_to_axis_angle(q: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions -> (..., 3) rotation vectors with angle in [0, pi]."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(q[..., :1] < 0, -q, q)
    v = q[..., 1:]
    s = np.linalg.norm(v, axis=-1)
    angle = 2 * np.arctan2(s, q[..., 0])
    small = s < 1e-8
    scale = np.where(small, 2.0 / np.maximum(q[..., 0], _EPS), angle / np.where(small, 1.0, s))
    return v * scale[..., None]


def matrix_to_axis_angle(R: np.ndarray) -> np.ndarray:
    """(..., 3, 3) -> (..., 3) rotation vectors (via quaternion, stable at 0 and pi)."""
    return quat_to_axis_angle(matrix_to_quat(R))


def axis_angle_to_quat(aa: np.ndarray) -> np.ndarray:
    """(..., 3) rotation vectors -> (..., 4) unit quaternions (w >= 0 for angles <= pi)."""
    aa = np.asarray(aa, dtype=np.float64)
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    small = theta < 1e-8
    half_sinc = np.where(small, 0.5 - theta**2 / 48.0, np.sin(theta / 2) / np.where(small, 1.0, theta))
    return np.concatenate([np.cos(theta / 2), aa * half_sinc], -1)


def matrix_to_6d(R):
    """(..., 3, 3) -> (..., 6): first two columns, [R00,R10,R20, R01,R11,R21]. numpy or torch."""
    return _cat([R[..., :, 0], R[..., :, 1]], R)


def sixd_to_matrix(d6):
    """(..., 6) -> (..., 3, 3) by Gram-Schmidt on the two columns. numpy or torch."""
    if isinstance(d6, torch.Tensor):
        a, b = d6[..., 0:3], d6[..., 3:6]
        c0 = torch.nn.functional.normalize(a, dim=-1, eps=_EPS)
        c1 = torch.nn.functional.normalize(b - (c0 * b).sum(-1, keepdim=True) * c0, dim=-1, eps=_EPS)
        c2 = torch.cross(c0, c1, dim=-1)
        return torch.stack([c0, c1, c2], -1)
    d6 = np.asarray(d6, dtype=np.float64)
    a, b = d6[..., 0:3], d6[..., 3:6]
    c0 = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), _EPS)
    b = b - (c0 * b).sum(-1, keepdims=True) * c0
    c1 = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), _EPS)
    c2 = np.cross(c0, c1)
    return np.stack([c0, c1, c2], -1)


def orthonormalize(M):
    """(..., 3, 3) noisy matrices -> nearest rotation (SVD, det +1), in the input's float precision (other numpy input:
    float64). numpy or torch. The Python side's one SVD orthonormalisation; src/motion/rotations.ts orthonormalize gives
    the same nearest rotation."""
    if isinstance(M, torch.Tensor):
        U, _, Vh = torch.linalg.svd(M)
        d = torch.sign(torch.det(U @ Vh))
        d = torch.where(d == 0, torch.ones_like(d), d)
        flip = torch.ones(M.shape[:-1], dtype=M.dtype, device=M.device)
        flip = torch.cat([flip[..., :2], d[..., None]], -1)
        return U @ (flip[..., :, None] * Vh)
    M = np.asarray(M)
    if M.dtype not in (np.float32, np.float64):
        M = M.astype(np.float64)
    U, _, Vh = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vh))
    d = np.where(d == 0, np.ones_like(d), d)
    flip = np.ones(M.shape[:-1], M.dtype)
    flip[..., 2] = d
    return U @ (flip[..., :, None] * Vh)


def geodesic_angle(R1, R2=None):
    """Angle (radians) of R1^T R2, or of R1 alone when R2 is None. (..., 3, 3) -> (...). numpy or torch."""
    R = R1 if R2 is None else _swap(R1) @ R2
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    if isinstance(R, torch.Tensor):
        return torch.arccos(torch.clamp((tr - 1) / 2, -1.0, 1.0))
    return np.arccos(np.clip((tr - 1) / 2, -1.0, 1.0))


def is_rotation(R: np.ndarray, tol: float = 1e-3) -> np.ndarray:
    """(..., 3, 3) -> (...) bool: R^T R = I within tol and det > 0."""
    R = np.asarray(R, dtype=np.float64)
    err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-1, -2))
    return (err <= tol) & (np.linalg.det(R) > 0)


def continuous_quats(R: np.ndarray) -> np.ndarray:
    """(T, ..., 3, 3) -> (T, ..., 4) quaternions, each one's sign chosen so consecutive frames have dot >= 0 (so a
    blend of neighbours takes the short way)."""
    q = matrix_to_quat(R)
    flip = np.where((q[1:] * q[:-1]).sum(-1) < 0, -1.0, 1.0)
    q[1:] *= np.cumprod(flip, axis=0)[..., None]
    return q


def slerp_quat(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation of (..., 4) quaternions at weights t (...,) in [0, 1] (shortest path)."""
    q0 = q0 / np.linalg.norm(q0, axis=-1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=-1, keepdims=True)
    dot = (q0 * q1).sum(-1, keepdims=True)
    q1 = np.where(dot < 0, -q1, q1)
    dot = np.abs(dot).clip(max=1.0)
    t = np.asarray(t, dtype=np.float64)[..., None]
    omega = np.arccos(dot)
    so = np.sin(omega)
    lin = so < 1e-6
    w0 = np.where(lin, 1 - t, np.sin((1 - t) * omega) / np.where(lin, 1.0, so))
    w1 = np.where(lin, t, np.sin(t * omega) / np.where(lin, 1.0, so))
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def resample_rotations(R: np.ndarray, src_fps: float, dst_fps: float, n_out: int | None = None) -> np.ndarray:
    """(T, J, 3, 3) at src_fps -> (T', J, 3, 3) at dst_fps by slerp; frame i of the output is at time i/dst_fps."""
    q = matrix_to_quat(R)
    idx, w = _resample_index(len(R), src_fps, dst_fps, n_out)
    out = slerp_quat(q[idx], q[np.minimum(idx + 1, len(R) - 1)], np.broadcast_to(w[:, None], (len(idx), q.shape[1])))
    return quat_to_matrix(out)


def resample_linear(x: np.ndarray, src_fps: float, dst_fps: float, n_out: int | None = None) -> np.ndarray:
    """(T, ...) at src_fps -> (T', ...) at dst_fps by linear interpolation."""
    idx, w = _resample_index(len(x), src_fps, dst_fps, n_out)
    w = w.reshape((-1,) + (1,) * (x.ndim - 1))
    return (1 - w) * x[idx] + w * x[np.minimum(idx + 1, len(x) - 1)]


def _resample_index(n_in: int, src_fps: float, dst_fps: float, n_out: int | None):
    # source length and rates -> (lower source index, weight) per output frame, clamped to the last source frame
    if n_out is None:
        n_out = int(np.floor((n_in - 1) * dst_fps / src_fps + 1e-9)) + 1
    s = np.arange(n_out) * (src_fps / dst_fps)
    s = np.minimum(s, n_in - 1)
    idx = np.minimum(np.floor(s).astype(np.int64), max(n_in - 2, 0))
    w = s - idx
    if n_in == 1:
        idx, w = np.zeros(n_out, np.int64), np.zeros(n_out)
    return idx, w


def _cat(parts, like):
    # concatenate along the last axis in whichever library `like` belongs to
    if isinstance(like, torch.Tensor):
        return torch.cat(parts, -1)
    return np.concatenate(parts, -1)


def _swap(R):
    # transpose the last two axes (numpy or torch)
    return R.transpose(-1, -2) if isinstance(R, torch.Tensor) else np.swapaxes(R, -1, -2)


# --- torch versions used by IK ---


def axis_angle_to_matrix_torch(aa: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) Rodrigues in torch, differentiable at 0."""
    theta2 = (aa * aa).sum(-1, keepdim=True)[..., None]
    theta = torch.sqrt(theta2 + 1e-16)
    x, y, z = aa[..., 0], aa[..., 1], aa[..., 2]
    o = torch.zeros_like(x)
    skew = torch.stack([torch.stack([o, -z, y], -1), torch.stack([z, o, -x], -1), torch.stack([-y, x, o], -1)], -2)
    small = theta2 < 1e-8
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / (theta2 + 1e-16))
    eye = torch.eye(3, dtype=aa.dtype, device=aa.device)
    return eye + a * skew + b * (skew @ skew)
