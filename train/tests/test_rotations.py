import numpy as np
import torch

from nonstop import rotations as r

RNG = np.random.default_rng(0)


def rand_aa(n):
    ax = RNG.normal(size=(n, 3))
    ax /= np.linalg.norm(ax, axis=-1, keepdims=True)
    return ax * RNG.uniform(0, np.pi * 0.999, size=(n, 1))


def test_identity_everywhere():
    I = r.axis_angle_to_matrix(np.zeros(3))
    assert np.allclose(I, np.eye(3))
    assert np.allclose(r.matrix_to_quat(np.eye(3)), [1, 0, 0, 0])
    assert np.allclose(r.matrix_to_axis_angle(np.eye(3)), 0)
    assert np.allclose(r.matrix_to_6d(np.eye(3)), [1, 0, 0, 0, 1, 0])
    assert np.allclose(r.sixd_to_matrix(np.array([1.0, 0, 0, 0, 1, 0])), np.eye(3))


def test_90_degrees_about_each_axis():
    # +90 about z takes x to y; about x takes y to z; about y takes z to x (right-handed, column vectors)
    Rz = r.axis_angle_to_matrix(np.array([0, 0, np.pi / 2]))
    Rx = r.axis_angle_to_matrix(np.array([np.pi / 2, 0, 0]))
    Ry = r.axis_angle_to_matrix(np.array([0, np.pi / 2, 0]))
    assert np.allclose(Rz @ [1, 0, 0], [0, 1, 0])
    assert np.allclose(Rx @ [0, 1, 0], [0, 0, 1])
    assert np.allclose(Ry @ [0, 0, 1], [1, 0, 0])
    s = np.sqrt(0.5)
    assert np.allclose(r.matrix_to_quat(Rz), [s, 0, 0, s])
    assert np.allclose(r.quat_to_matrix(np.array([s, s, 0, 0])), Rx)
    assert np.allclose(r.geodesic_angle(Rx), np.pi / 2)
    assert np.allclose(r.geodesic_angle(Rx, Rx @ Ry), np.pi / 2)


def test_round_trips_batched():
    aa = rand_aa(500).reshape(5, 100, 3)
    R = r.axis_angle_to_matrix(aa)
    assert R.shape == (5, 100, 3, 3)
    assert np.abs(r.matrix_to_axis_angle(R) - aa).max() < 1e-9
    q = r.matrix_to_quat(R)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1)
    assert np.abs(r.quat_to_matrix(q) - R).max() < 1e-12
    assert np.abs(r.axis_angle_to_quat(aa) - q).max() < 1e-9
    assert np.abs(r.quat_to_axis_angle(q) - aa).max() < 1e-9
    assert np.abs(r.sixd_to_matrix(r.matrix_to_6d(R)) - R).max() < 1e-12


def test_near_pi_and_tiny_angles():
    for axis in (np.array([1.0, 0, 0]), np.array([0, 1.0, 1.0]) / np.sqrt(2), np.array([1.0, -2, 3]) / np.sqrt(14)):
        for angle in (np.pi, np.pi - 1e-7, 1e-9, 1e-5):
            R = r.axis_angle_to_matrix(axis * angle)
            back = r.axis_angle_to_matrix(r.matrix_to_axis_angle(R))
            assert np.abs(back - R).max() < 1e-7, (axis, angle)


def test_orthonormalize_noisy_matrix():
    R = r.axis_angle_to_matrix(rand_aa(200))
    noisy = R + RNG.normal(scale=0.05, size=R.shape)
    O = r.orthonormalize(noisy)
    assert r.is_rotation(O, 1e-10).all()
    assert np.abs(O - R).max() < 0.2  # close to where it started
    # nearest rotation: no random rotation near R is closer to the noisy matrix in Frobenius norm
    d_best = np.linalg.norm(O - noisy, axis=(-1, -2))
    pert = r.axis_angle_to_matrix(rand_aa(200) * 0.01) @ O
    assert (np.linalg.norm(pert - noisy, axis=(-1, -2)) >= d_best - 1e-12).all()
    # a reflection becomes a proper rotation
    assert np.linalg.det(r.orthonormalize(np.diag([1.0, 1.0, -1.0]))) > 0
    Ot = r.orthonormalize(torch.tensor(noisy))
    assert torch.allclose(Ot, torch.tensor(O), atol=1e-10)


def test_torch_versions_match_numpy():
    R = r.axis_angle_to_matrix(rand_aa(64))
    d6 = r.matrix_to_6d(torch.tensor(R))
    assert torch.allclose(d6, torch.tensor(r.matrix_to_6d(R)))
    noisy6 = d6 + 0.1 * torch.randn_like(d6)
    assert np.allclose(r.sixd_to_matrix(noisy6).numpy(), r.sixd_to_matrix(noisy6.numpy()), atol=1e-12)
    aa = torch.tensor(rand_aa(64))
    assert torch.allclose(r.axis_angle_to_matrix_torch(aa), torch.tensor(r.axis_angle_to_matrix(aa.numpy())))
    assert torch.allclose(r.geodesic_angle(torch.tensor(R)), torch.tensor(r.geodesic_angle(R)))


def test_sixd_gram_schmidt_convention():
    # columns, not rows: a matrix whose first two columns are e_y, -e_x is +90 deg about z
    R = r.sixd_to_matrix(np.array([0.0, 2.0, 0.0, -1.0, 0.3, 0.0]))
    assert np.allclose(R, r.axis_angle_to_matrix(np.array([0, 0, np.pi / 2])))


def test_slerp_and_resampling():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = r.axis_angle_to_quat(np.array([0, 0, np.pi / 2]))
    mid = r.slerp_quat(q0, q1, np.array(0.5))
    assert np.allclose(r.quat_to_axis_angle(mid), [0, 0, np.pi / 4])
    # 25 fps rotation about z at constant speed, resampled to 60 fps: angle(t) stays linear
    t25 = np.arange(26) / 25
    R = r.axis_angle_to_matrix(np.stack([0 * t25, 0 * t25, t25], -1))[:, None]
    R60 = r.resample_rotations(R, 25, 60)
    assert R60.shape == (61, 1, 3, 3)
    ang = r.matrix_to_axis_angle(R60)[:, 0, 2]
    assert np.allclose(ang, np.arange(61) / 60, atol=1e-9)
    x = np.arange(26.0)[:, None]
    assert np.allclose(r.resample_linear(x, 25, 60)[:, 0], np.arange(61) * 25 / 60)
