import os
from pathlib import Path

import numpy as np
import pytest

from nonstop.data.datasets import tang2018 as tg
from nonstop.data.datasets.ik import marker_positions, unwrap_twist
from nonstop.data.datasets.ik_report import metrics, source_joint_speed
from nonstop.data.motion_io import validate
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix, geodesic_angle
from nonstop.skeleton import JOINT_INDEX as J
from nonstop.skeleton import OFFSETS

SHARED = Path(os.environ.get("NONSTOP_SHARED_DATA", Path(__file__).resolve().parents[2] / ".." / "shared" / "data"))
TANG = SHARED / "tang2018"


def render_points(R, trans, off, head_half=0.055):
    """Known rotations on a skeleton -> the 23-point Tang layout (joint points, head points, heels, hand extras)."""
    pos, G = fk(R, trans, off, return_global=True)
    P = np.zeros((len(R), 23, 3))
    for s, n in tg.JOINT_POINTS.items():
        P[:, s] = pos[:, J[n]]
    for s, side in tg.HEAD_POINTS.items():
        P[:, s] = pos[:, J["head"]] + G[:, J["head"]] @ np.array([side * head_half, 0, 0])
    extra = {19: [0, -0.05, -0.06], 10: [0, -0.05, -0.06], 21: [0.02, 0.0, 0.04], 22: [-0.02, 0.0, 0.04]}
    for s, loc in extra.items():
        j = J[tg.EXTRA_POINTS[s]]
        P[:, s] = pos[:, j] + G[:, j] @ np.array(loc)
    return P


def synthetic_dance(T=100, seed=0):
    """Smooth known rotations (every moving joint, up to ~0.5 rad) on a dancer-sized skeleton."""
    rng = np.random.default_rng(seed)
    t = np.arange(T)[:, None, None] / tg.SRC_FPS
    amp = rng.uniform(0.1, 0.5, size=(1, 24, 3))
    freq = rng.uniform(0.3, 1.2, size=(1, 24, 3))
    phase = rng.uniform(0, 2 * np.pi, size=(1, 24, 3))
    aa = amp * np.sin(2 * np.pi * freq * t + phase)
    for n in tg.FIXED:
        aa[:, J[n]] = 0
    for n in ("spine1", "spine2", "spine3"):
        aa[:, J[n]] = 0.3 * aa[:, J["spine1"]]
    aa[:, J["left_knee"], 0] = np.abs(aa[:, J["left_knee"], 0]) * 2  # knees bend forward
    aa[:, J["right_knee"], 0] = np.abs(aa[:, J["right_knee"], 0]) * 2
    aa[:, J["left_collar"]] *= 0.1
    aa[:, J["right_collar"]] *= 0.1
    R = axis_angle_to_matrix(aa)
    trans = np.stack([0.3 * t[:, 0, 0], 0.02 * np.sin(t[:, 0, 0] * 6), 0 * t[:, 0, 0]], -1)
    return R, trans, OFFSETS * 1.05


def test_ik_recovers_synthetic_points_under_1cm():
    R, trans, off = synthetic_dance(T=40)
    P = render_points(R, trans, off)
    fit = tg.fit_points(P, iters=40)
    mk = marker_positions(fit.R, fit.trans, fit.markers, fit.offsets)
    err = np.linalg.norm(mk - fit.targets, axis=-1)
    assert err[:, : len(tg.JOINT_POINTS)].mean() < 0.01, err.mean(0)
    assert err.mean() < 0.01
    # the skeleton estimate finds the limb lengths it was rendered with
    assert np.allclose(fit.offsets[J["left_knee"]], off[J["left_knee"]], atol=1e-6)


def straighten_and_twist(T=75):
    """Right arm: the elbow straightens from 100 deg, the shoulder twists 90 deg about the straight arm, the elbow folds
    to 170 deg, then the shoulder twists another 150 deg with the elbow folded (the forearm circles the point where
    a minimal swing from the rest direction flips); the wrist twists 60 deg. 25 fps."""
    s = np.linspace(0, 1, T)
    aa = np.zeros((T, 24, 3))
    aa[:, J["right_elbow"], 1] = np.radians(np.interp(s, [0, 0.25, 0.4, 0.6, 1], [100, 5, 5, 170, 170]))
    aa[:, J["right_shoulder"], 0] = -np.radians(np.interp(s, [0, 0.25, 0.4, 0.7, 0.78, 1], [0, 0, 90, 90, 240, 240]))
    aa[:, J["right_shoulder"], 2] = np.radians(-30) * np.sin(2 * np.pi * s)
    aa[:, J["right_wrist"], 0] = np.radians(60) * s
    aa[:, J["left_elbow"], 1] = -np.radians(40)
    aa[:, J["left_knee"], 0], aa[:, J["right_knee"], 0] = 0.3, 0.2
    return axis_angle_to_matrix(aa), np.stack([0.2 * s, 0 * s, 0 * s], -1), OFFSETS * 1.05


def test_arm_that_straightens_and_twists_never_flips():
    R, trans, off = straighten_and_twist()
    P = render_points(R, trans, off)
    fit = tg.fit_points(P)
    err = np.linalg.norm(marker_positions(fit.R, fit.trans, fit.markers, fit.offsets) - fit.targets, axis=-1)
    assert err.mean() < 0.01
    m = tg.to_motion(tg.TangFile("DANCE_X_1", "C", P, np.zeros((len(P), 3)), 0), fit, "train", "")
    step = np.degrees(geodesic_angle(m.rotmat[:-1].astype(np.float64), m.rotmat[1:].astype(np.float64))).max(0)
    truth = np.degrees(geodesic_angle(R[:-1], R[1:])).max() * tg.SRC_FPS / tg.FPS  # 10.5 deg per 60 fps frame
    # without the twist unwrap the elbow turned 58 deg in one 60 fps frame here
    assert step.max() < 25.0 and truth < 12, (step.round(1), truth)


def test_unwrap_twist_removes_an_unseen_flip_and_keeps_fk():
    R, trans, off = straighten_and_twist()
    el, wr = J["right_elbow"], J["right_wrist"]
    u = off[wr] / np.linalg.norm(off[wr])
    flip = axis_angle_to_matrix(u[None] * np.where(np.arange(len(R)) >= 30, 2.2, 0.0)[:, None])  # 126 deg at frame 30
    Rf = R.copy()
    Rf[:, el], Rf[:, wr] = R[:, el] @ flip, np.swapaxes(flip, -1, -2) @ R[:, wr]
    assert np.abs(fk(Rf, trans, off) - fk(R, trans, off)).max() < 1e-12  # the markers cannot see it
    Ru = unwrap_twist(Rf, off, el, wr)
    assert np.abs(fk(Ru, trans, off) - fk(R, trans, off)).max() < 1e-12
    step = lambda X, j: np.degrees(geodesic_angle(X[:-1, j], X[1:, j])).max()
    assert step(Rf, el) > 100 and step(Ru, el) < step(R, el) + 5 and step(Ru, wr) < step(R, wr) + 5


def test_interpolated_source_frames_are_found_and_slerped():
    R, trans, off = synthetic_dance(T=40)
    P = render_points(R, trans, off)
    P[11:16] = P[10] + (P[16] - P[10]) * (np.arange(1, 6) / 6)[:, None, None]  # the source's linear gap filling
    gap = tg.interpolated_frames(P)
    assert np.nonzero(gap)[0].tolist() == [11, 12, 13, 14, 15]
    Rg, tg_ = tg.fill_gaps(R, trans, gap)
    assert np.allclose(Rg[:11], R[:11]) and np.allclose(Rg[16:], R[16:])
    half = np.degrees(geodesic_angle(R[10], Rg[13]) - geodesic_angle(Rg[13], R[16]))
    assert np.abs(half).max() < 1e-6  # frame 13 is half-way (3/6) between frames 10 and 16
    assert np.allclose(tg_[13], 0.5 * (trans[10] + trans[16]))


def test_a_fast_foot_does_not_excuse_an_elbow():
    R, trans, off = synthetic_dance(T=20)
    P = render_points(R, trans, off)
    P[10:, 20] = P[10:, 18] + (P[10:, 18] - P[10:, 20])  # the left toe point flips to behind the ankle
    sp = source_joint_speed(P)
    assert sp[9, J["left_ankle"]] > 60 and sp[9, J["left_knee"]] > 60
    assert sp[9, J["right_elbow"]] < 30 and sp[9, J["right_ankle"]] < 30


def test_floor_from_feet_keeps_feet_above_zero():
    R, _, _ = synthetic_dance(T=100)
    xz = np.zeros((100, 2))
    y = tg.floor_height(R, xz)
    t = np.stack([xz[:, 0], y, xz[:, 1]], -1)
    feet = fk(R, t)[:, list(tg.FOOT_JOINTS), 1].min(-1)
    assert feet.min() > -1e-9 and np.median(feet) < 0.05


def test_bad_file_is_named(tmp_path):
    p = tmp_path / "DANCE_X_1.npz"
    np.savez(
        p, positions=np.zeros((10, 21, 3), np.float32), center=np.zeros((10, 3)), start_position=0, fps=25, genre="W"
    )
    with pytest.raises(ValueError, match="DANCE_X_1.npz.*positions"):
        tg.read_tang(p)


@pytest.mark.skipif(not TANG.exists(), reason=f"Tang 2018 data not found at {TANG} (set NONSTOP_SHARED_DATA)")
@pytest.mark.parametrize("name", ["DANCE_C_8", "DANCE_W_24"])
def test_real_file_meets_the_bars(name):
    tf = tg.read_tang(TANG / f"{name}.npz")
    n = 125  # 5 s keeps CI fast; the full files are covered by ik_report
    tf = tg.TangFile(tf.name, tf.genre, tf.points[:n], tf.center[:n], tf.start_position)
    fit = tg.fit_points(tf.points)
    m = tg.to_motion(tf, fit, tg.split_of(TANG, name, False), str(TANG / f"{name}.mp3"))
    validate(m, name)
    r = metrics(m, fit, tf)
    assert r["mean_err_cm"] <= 4.0
    assert r["over_30_unexcused"] == 0
    assert r["feet_min_cm"] >= -2.0
    assert m.split == "test" and m.genre in ("cha-cha", "waltz")
    assert m.audio_offset == tf.start_position / 25
    assert len(m.rotmat) == int((n - 1) * 60 / 25) + 1
    # the head stays above the pelvis and the pelvis at standing height on the standard skeleton
    pos = fk(m.rotmat, m.trans)
    assert (pos[:, J["head"], 1] > pos[:, 0, 1] + 0.3).all()
    assert 0.7 < np.median(pos[:, 0, 1]) < 1.1
