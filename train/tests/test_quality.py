"""Dance-quality metrics on motions built to have known answers (no dataset needed)."""

import numpy as np
import pytest

from nonstop.eval import freezing as metrics
from nonstop.eval import quality
from nonstop.fk import fk
from nonstop.rotations import axis_angle_to_matrix
from nonstop.skeleton import JOINT_INDEX, rest_joints
from nonstop.spec import FPS


def dance(T, rng, amp=0.4, trans_speed=0.3, freq=(0.5, 2.0)):
    """A synthetic dance (rotmat (T,24,3,3), trans (T,3)): every joint swings on random sines; root wanders."""
    t = np.arange(T)[:, None, None] / FPS
    f = rng.uniform(*freq, (1, 24, 3))
    ph = rng.uniform(0, 2 * np.pi, (1, 24, 3))
    a = rng.uniform(0.3, 1.0, (1, 24, 3)) * amp
    rot = axis_angle_to_matrix(a * np.sin(2 * np.pi * f * t + ph))
    tt = t[:, 0, 0]
    fr, pr = rng.uniform(0.1, 0.4, 2), rng.uniform(0, 2 * np.pi, 2)
    trans = np.stack(
        [
            trans_speed / (2 * np.pi * fr[0]) * np.sin(2 * np.pi * fr[0] * tt + pr[0]),
            0.9 + 0.02 * np.sin(2 * np.pi * 2 * tt),
            trans_speed / (2 * np.pi * fr[1]) * np.sin(2 * np.pi * fr[1] * tt + pr[1]),
        ],
        -1,
    )
    return rot, trans


def features(motions):
    pos = [fk(r, t) for r, t in motions]
    return (
        np.stack([quality.kinetic_features(p) for p in pos]),
        np.stack([quality.geometric_features(p) for p in pos]),
    )


# ---------------------------------------------------------------- freezing and deltas


def test_motion_that_stops_after_2s_of_10_is_80_percent_frozen():
    rng = np.random.default_rng(0)
    rot, trans = dance(600, rng)
    rot[120:], trans[120:] = rot[119], trans[119]  # still from 2 s on
    # thresholds well below this dance's own per-window speeds and well above zero
    dp, dt = metrics.window_deltas(*dance(600, np.random.default_rng(1)))
    pose_th, trans_th = 0.25 * dp.min(), 0.25 * dt.min()
    rate = metrics.freezing_rate([(rot, trans)], pose_th, trans_th)
    assert rate == pytest.approx(0.8, abs=0.1)  # window 1 (frames 60..119) moves; window 2 holds the step at 120
    moving = metrics.freezing_rate([dance(600, np.random.default_rng(2))], pose_th, trans_th)
    assert moving == 0.0


def test_pure_translation_has_zero_delta_pose():
    T = 120
    rot = np.tile(axis_angle_to_matrix(np.random.default_rng(3).normal(0, 0.5, (24, 3))), (T, 1, 1, 1))
    trans = np.stack([0.01 * np.arange(T), np.full(T, 0.9), np.zeros(T)], -1)
    dp, dt = quality.delta_pose_trans(rot, trans)
    assert dp == pytest.approx(0.0, abs=1e-7)
    assert dt == pytest.approx(0.01, rel=1e-9)


def test_delta_pose_of_a_steady_spin_is_its_angular_step():
    T, step = 90, 0.02
    rot = np.tile(np.eye(3), (T, 24, 1, 1))
    rot[:, 5] = axis_angle_to_matrix(np.arange(T)[:, None] * np.array([[0.0, step, 0.0]]))
    dp, dt = quality.delta_pose_trans(rot, np.zeros((T, 3)))
    assert dp == pytest.approx(step / 24, rel=1e-6)  # one joint of 24 turns by `step` per frame
    assert dt == 0.0


# ---------------------------------------------------------------- kinetic and geometric features


def test_kinetic_features_are_in_si_units():
    T = 300
    pos = np.tile(rest_joints(), (T, 1, 1))
    t = np.arange(T) / FPS
    pos[:, :, 0] += 1.5 * t[:, None]  # 1.5 m/s sideways
    pos[:, JOINT_INDEX["left_wrist"], 1] += 0.5 * 9.81 * t**2  # one joint accelerating upwards at g
    k = quality.kinetic_features(pos).reshape(24, 3)
    assert np.allclose(k[:, 0], 1.5**2, rtol=1e-9)  # mean squared horizontal speed
    others = [j for j in range(24) if j != JOINT_INDEX["left_wrist"]]
    assert np.allclose(k[others, 1], 0.0, atol=1e-12) and np.allclose(k[others, 2], 0.0, atol=1e-6)
    assert k[JOINT_INDEX["left_wrist"], 2] == pytest.approx(9.81, rel=1e-6)  # mean |acceleration|
    v_mean_sq = np.mean((9.81 * t[1:]) ** 2)
    assert k[JOINT_INDEX["left_wrist"], 1] == pytest.approx(v_mean_sq, rel=0.01)


def test_geometric_features_see_fast_root_bent_knees_and_raised_hands():
    T = 60
    rest = np.tile(rest_joints(), (T, 1, 1))
    still = quality.geometric_features(rest)
    assert still.shape == (32,) and set(np.unique(still)) <= {0.0, 1.0}
    assert still[31] == 0.0 and still[19] == 0.0 and still[2] == 0.0  # root slow, right knee straight, hand low
    fast = rest.copy()
    fast[..., 0] += 3.0 * np.arange(T)[:, None] / FPS  # 3 m/s > 2.3 humerus lengths per second
    assert quality.geometric_features(fast)[31] == 1.0
    rot = np.tile(np.eye(3), (T, 24, 1, 1))
    rot[:, JOINT_INDEX["right_knee"]] = axis_angle_to_matrix(np.array([1.6, 0.0, 0.0]))  # knee bent ~90 degrees
    rot[:, JOINT_INDEX["right_shoulder"]] = axis_angle_to_matrix(np.array([0.0, 0.0, -1.5]))  # right arm up
    posed = quality.geometric_features(fk(rot, np.zeros((T, 3))))
    assert posed[19] == 1.0 and posed[20] == 0.0  # right knee bent, left not
    assert posed[2] == 1.0 and posed[3] == 0.0  # right hand above the neck, left not


# ---------------------------------------------------------------- FID and Dist


def test_fid_of_ground_truth_against_itself_is_zero_and_a_different_set_is_far():
    rng = np.random.default_rng(4)
    gt = [dance(600, rng) for _ in range(40)]
    gk, gg = features(gt)
    assert quality.fid(gk, gk) == pytest.approx(0.0, abs=1e-6)
    assert quality.fid(gg, gg) == pytest.approx(0.0, abs=1e-6)
    same = [dance(600, rng) for _ in range(40)]  # another draw of the same kind of dance
    sk, sg = features(same)
    stiff = [dance(600, rng, amp=0.08, trans_speed=0.05) for _ in range(40)]  # barely moving
    dk, dg = features(stiff)
    assert quality.fid(dk, gk) > 10 * quality.fid(sk, gk)
    assert quality.fid(dg, gg) > 3 * quality.fid(sg, gg)
    assert quality.diversity(sk, gk) > quality.diversity(dk, gk)


def test_frechet_distance_matches_gaussians_with_known_answer():
    rng = np.random.default_rng(5)
    a = rng.normal(0, 1, (20000, 3))
    b = rng.normal(0, 2, (20000, 3)) + np.array([1.0, 0, 0])
    # |mu|^2 + tr(I + 4I - 2*2I) = 1 + 3
    assert quality.frechet_distance(a, b) == pytest.approx(4.0, rel=0.05)


def test_diversity_is_the_mean_pairwise_distance():
    ref = np.array([[0.0, 0.0], [2.0, 2.0], [0.0, 2.0], [2.0, 0.0]])  # mean 1, std 1 per axis
    gen = np.array([[1.0, 1.0], [4.0, 5.0]])  # normalised: (0,0) and (3,4)
    assert quality.diversity(gen, ref) == pytest.approx(5.0)


# ---------------------------------------------------------------- BeatAlign


def bouncing_root(T, period, phase):
    """World joints whose summed speed dips to a minimum at frames phase + k*period (speed minima on those beats)."""
    t = np.arange(T)
    speed = 0.002 + 0.01 * np.abs(np.sin(np.pi * (t - phase) / period))  # metres per frame
    pos = np.tile(rest_joints(), (T, 1, 1))
    pos[..., 0] += np.cumsum(speed)[:, None]
    return pos


def test_beat_align_is_higher_on_the_beat_than_shifted_off_it():
    T, period = 1200, 40
    beats = np.arange(30, T - 30, period)
    found = quality.motion_beats(bouncing_root(T, period, 30))
    assert set(beats) <= set(found)
    on = quality.beat_align(found, beats)
    off = quality.beat_align(quality.motion_beats(bouncing_root(T, period, 30 + period // 2)), beats)
    assert on > 0.95 and off < 0.1
    rng = np.random.default_rng(0)
    shifted = quality.beat_align(found, quality.shift_beats(beats, T, rng))
    assert off < shifted < on


def test_music_beats_read_the_beat_channel():
    f = np.zeros((100, 35), np.float32)
    f[[10, 50, 90], 34] = 1.0
    f[20, 33] = 1.0  # an onset peak is not a beat
    assert quality.music_beats(f).tolist() == [10, 50, 90]
    assert quality.beat_align([], [10]) == 0.0 and quality.beat_align([10], []) is None


# ---------------------------------------------------------------- bad input


def test_bad_input_names_the_motion_and_the_problem():
    pos = np.zeros((10, 24, 3))
    pos[3, 2, 1] = np.nan
    with pytest.raises(ValueError, match="seg_7.*NaN"):
        quality.kinetic_features(pos, name="seg_7")
    with pytest.raises(ValueError, match="x.bvh.*\\(T, J, 3\\)"):
        quality.geometric_features(np.zeros((10, 72)), name="x.bvh")
    with pytest.raises(ValueError, match="at least 2 motions"):
        quality.fid(np.zeros((1, 72)), np.zeros((5, 72)))
