"""Known answers for the "what a viewer sees" measures (quality.py) and their place in the evaluation report."""

import json

import numpy as np
import pytest

from nonstop.eval import quality as Q
from nonstop.eval import report as R
from nonstop.eval import score as S
from nonstop.eval.contact_sheet import bone_segments, front_view, plot_contact_sheet, sheet_frames
from nonstop.fk import fk
from nonstop.skeleton import JOINT_INDEX, rest_joints
from nonstop.spec import FPS

FEET = [JOINT_INDEX[j] for j in Q.FEET]


def standing(T: int) -> np.ndarray:
    """(T,219) canonical frames: the rest pose, feet on the floor (lowest foot joint at y = 0), not moving."""
    lift = -min(rest_joints()[FEET, 1])
    m = np.zeros((T, 219))
    m[:, :216] = np.tile(np.eye(3).reshape(-1), 24)
    m[:, 217] = lift
    return m


def rest_positions(T: int) -> np.ndarray:
    """(T,24,3) FK joints of standing(T)."""
    m = standing(T)
    return fk(m[:, :216].reshape(T, 24, 3, 3), m[:, 216:])


def ou_pose(T: int, rng, tau_s: float = 0.15, sd: float = 0.1) -> np.ndarray:
    """(T,24,3) joints wandering as independent Ornstein-Uhlenbeck processes (time constant tau_s) around the rest
    pose, pelvis fixed: a dance that never repeats itself."""
    a = np.exp(-1 / (tau_s * FPS))
    x = np.zeros((T, 24, 3))
    noise = rng.normal(0, sd * np.sqrt(1 - a * a), (T, 24, 3))
    x[0] = rng.normal(0, sd, (24, 3))
    for t in range(1, T):
        x[t] = a * x[t - 1] + noise[t]
    x[:, 0] = 0.0
    return rest_joints()[None] + x


# ---------------------------------------------------------------- jitter


def test_straight_line_at_constant_speed_has_jitter_exactly_one():
    T = 300
    v = np.random.default_rng(0).normal(size=(24, 3))  # every joint its own direction, 1-3 cm per frame
    v *= (0.01 + 0.02 * np.random.default_rng(1).random((24, 1))) / np.linalg.norm(v, axis=1, keepdims=True)
    pos = rest_joints()[None] + np.arange(T)[:, None, None] * v[None]
    r = Q.jitter_ratios(pos)
    assert r.shape == ((T - 10) * 24,)
    assert np.allclose(r, 1.0) and Q.jitter(pos) == pytest.approx(1.0, abs=1e-9)


def test_vibration_on_a_sine_raises_jitter_far_above_one():
    T = 600
    t = np.arange(T) / FPS
    base = rest_joints()[None].repeat(T, 0)
    smooth = base.copy()
    smooth[..., 0] += 0.3 * np.sin(2 * np.pi * 0.5 * t)[:, None]
    shaky = smooth.copy()
    shaky[..., 1] += 0.01 * (-1.0) ** np.arange(T)[:, None]  # +-1 cm every frame: a 30-Hz buzz
    js, jv = Q.jitter(smooth), Q.jitter(shaky)
    assert 1.0 < js < 1.3  # a slow sine is nearly straight over 10 frames; its turning points add some
    assert jv > 3.0 and jv > 3 * js


def test_jitter_of_a_circle_is_the_chord_ratio():
    T, period = 600, 2.0
    th = 2 * np.pi / (period * FPS)  # angle per frame
    t = np.arange(T)
    pos = rest_joints()[None].repeat(T, 0)
    pos[..., 0] += 0.4 * np.cos(th * t)[:, None]
    pos[..., 2] += 0.4 * np.sin(th * t)[:, None]
    # one-frame chord 2R sin(th/2) over a tenth of the ten-frame chord 2R sin(5 th)
    assert Q.jitter(pos) == pytest.approx(10 * np.sin(th / 2) / np.sin(5 * th), rel=1e-9)


def test_jitter_skips_still_joints_and_says_none_for_a_statue():
    pos = rest_positions(200)
    assert Q.jitter(pos) is None and Q.jitter_ratios(pos).size == 0
    pos[:, 20, 0] += 0.01 * np.arange(200)  # only the left wrist moves, straight
    assert Q.jitter_ratios(pos).size == 190 and Q.jitter(pos) == pytest.approx(1.0)


# ---------------------------------------------------------------- speed


def test_speed_is_joint_speed_in_body_heights_per_second():
    h = Q.body_height()
    r = rest_joints()
    assert h == pytest.approx(r[JOINT_INDEX["head"], 1] - r[FEET, 1].min()) and 1.3 < h < 1.7
    T = 60 * 5 + 30
    pos = rest_joints()[None] + np.arange(T)[:, None, None] * np.array([0.75 / FPS, 0, 0])  # 0.75 m/s
    s = Q.window_speeds(pos)
    assert s.shape == (5,) and np.allclose(s, 0.75 / h)
    assert Q.speed(pos) == pytest.approx(0.75 / h)
    pos[120:180] = pos[119]  # one still second: the median ignores it, the window shows 0
    assert Q.window_speeds(pos)[2] == 0 and Q.speed(pos) == pytest.approx(0.75 / h)
    assert Q.speed(pos[:59]) is None


def test_limb_speed_ignores_sliding_and_sustain_sees_a_dance_dying_down():
    h = Q.body_height()
    T = 60 * 8
    slide = rest_joints()[None] + np.arange(T)[:, None, None] * np.array([1.0 / FPS, 0, 0])  # a statue at 1 m/s
    assert Q.speed(slide) == pytest.approx(1.0 / h) and Q.limb_speed(slide) == pytest.approx(0.0, abs=1e-9)
    wave = slide.copy()
    wave[:, 20, 1] += 0.1 * np.sin(2 * np.pi * np.arange(T) / FPS)  # the left wrist bobs 0.1 m at 1 Hz
    lw = Q.window_speeds(wave - wave[:, :1])
    assert np.allclose(lw, lw[0]) and lw[0] == pytest.approx(0.4 / 24 / h, rel=1e-2)  # 4 * 0.1 m/s over 24 joints
    assert Q.sustain(lw) == pytest.approx(1.0)
    fade = wave.copy()
    fade[:, 20, 1] = slide[:, 20, 1] + 0.1 * np.sin(2 * np.pi * np.arange(T) / FPS) * np.linspace(1, 0, T)
    assert Q.sustain(Q.window_speeds(fade - fade[:, :1])) < 0.3
    assert Q.sustain(lw[:3]) is None


# ---------------------------------------------------------------- loop score and period


def test_a_dance_that_repeats_every_3_s_has_loop_score_one():
    rng = np.random.default_rng(2)
    loop = ou_pose(180, rng)
    pos = np.concatenate([loop] * 10)  # 30 s, exactly periodic
    score, lag = Q.loop_score(pos)
    assert score == pytest.approx(1.0, abs=1e-6)
    assert lag == pytest.approx(3.0) or lag % 3.0 == pytest.approx(0.0)


def test_a_wandering_dance_has_a_low_loop_score():
    pos = ou_pose(60 * 40, np.random.default_rng(3))
    score, lag = Q.loop_score(pos)
    assert score < 0.15 and 2.0 <= lag <= 20.0


def test_loop_score_needs_two_seconds_of_lag_and_two_of_overlap():
    pos = ou_pose(60 * 8, np.random.default_rng(4))
    _, lag = Q.loop_score(pos)
    assert 2.0 <= lag <= 6.0  # 8 s leave lags up to 6 s
    assert Q.loop_score(pos[:239]) == (None, None)


def test_cosine_autocorrelation_matches_the_direct_sum():
    x = np.random.default_rng(5).normal(size=(50, 7))
    x[10] = 0.0  # a zero vector counts as cosine 0
    ac = Q.cosine_autocorrelation(x, 20)
    u = x / np.maximum(np.linalg.norm(x, axis=1, keepdims=True), 1e-12)
    direct = [np.mean((u[: 50 - L] * u[L:]).sum(1)) for L in range(21)]
    assert np.allclose(ac, direct) and ac[0] == pytest.approx(49 / 50)


def test_motion_period_finds_a_one_second_swing():
    T = 60 * 12
    t = np.arange(T) / FPS
    pos = rest_positions(T)
    pos[:, 20, 1] += 0.3 * np.sin(2 * np.pi * t)  # the left wrist swings up and down once a second
    period, strength = Q.motion_period(pos)
    assert period == pytest.approx(1.0, abs=1 / FPS) and strength > 0.9
    assert (
        Q.motion_period(ou_pose(600, np.random.default_rng(6)))[1] is None
        or Q.motion_period(ou_pose(600, np.random.default_rng(6)))[1] < 0.3
    )


# ---------------------------------------------------------------- music sensitivity


def test_music_sensitivity_is_zero_for_the_same_dance_and_one_for_unrelated_dances():
    rng = np.random.default_rng(7)
    a, b = ou_pose(60 * 40, rng), ou_pose(60 * 40, rng)
    assert Q.music_sensitivity(a, a.copy()) == 0.0
    assert Q.music_sensitivity(a, b) == pytest.approx(1.0, abs=0.08)
    moved = a + np.array([3.0, 0.0, -2.0])  # same pose elsewhere on the floor: root-relative, still the same
    assert Q.music_sensitivity(a, moved) == pytest.approx(0.0, abs=1e-9)
    near = a + rng.normal(0, 0.005, a.shape)
    assert Q.music_sensitivity(a, near) < 0.15


def test_music_sensitivity_compares_10_to_60_s_only():
    rng = np.random.default_rng(8)
    a = ou_pose(60 * 70, rng)
    b = a.copy()
    b[:600] = ou_pose(600, rng)  # different before 10 s
    b[3600:] = ou_pose(600, rng)  # and after 60 s
    assert Q.music_sensitivity(a, b) == pytest.approx(0.0, abs=1e-9)
    assert Q.music_sensitivity(a, b, start_s=0.0) > 0.1
    assert Q.music_sensitivity(a[:650], b[:650]) is None  # under 1 s past the 10-s mark


# ---------------------------------------------------------------- grounding and travel


def test_feet_on_the_floor_are_grounded_floating_and_sinking_are_not():
    pos = rest_positions(600)
    assert Q.window_floor(pos) == pytest.approx(np.zeros(10), abs=1e-12)
    assert Q.grounding(pos) == 1.0
    assert Q.grounding(pos + [0, 0.5, 0]) == 0.0  # floating half a metre
    assert Q.grounding(pos + [0, -0.05, 0]) == 0.0  # sunk 5 cm
    assert Q.grounding(pos + [0, 0.09, 0]) == 1.0 and Q.grounding(pos + [0, -0.025, 0]) == 1.0
    jump = pos.copy()
    jump[:300, :, 1] += 0.3  # in the air for 5 s of 10
    assert Q.grounding(jump) == 0.5
    jump[30] -= [0, 0.3, 0]  # one frame down per window is enough: the window's lowest point counts
    assert Q.grounding(jump) == 0.6


def test_travel_is_the_pelvis_path_per_minute():
    T = 60 * 30 + 1
    t = np.arange(T) / FPS
    pos = rest_positions(T)
    pos[:, :, 0] += t[:, None] * 1.0  # 1 m/s along x
    pos[:, :, 1] += 0.1 * np.sin(t)[:, None]  # bobbing up and down does not count
    assert Q.travel(pos) == pytest.approx(60.0)
    r = 2.0
    circle = rest_positions(T)
    w = 2 * np.pi / 30  # one lap in 30 s
    circle[..., 0] += r * np.cos(w * t)[:, None]
    circle[..., 2] += r * np.sin(w * t)[:, None]
    assert Q.travel(circle) == pytest.approx(2 * np.pi * r * 2, rel=1e-3)  # one lap per half minute


def test_viewer_measures_pool_over_motions():
    a = rest_positions(600) + [0.0, 0.5, 0.0]  # a statue floating half a metre up
    b = rest_positions(1201)
    b[..., 0] += (np.arange(1201) * 0.5 / FPS)[:, None]  # 0.5 m/s on the floor
    m = Q.viewer_measures([Q.viewer_parts(a), Q.viewer_parts(b)])
    assert m["jitter"] == pytest.approx(1.0)  # only b's straight-moving joints count
    assert m["speed"] == pytest.approx(0.5 / Q.body_height())  # 30 windows: 20 of b at 0.5 m/s, 10 still ones
    assert m["grounding"] == pytest.approx(20 / 30)
    assert m["travel"] == pytest.approx(1200 * 0.5 / FPS / ((599 + 1200) / FPS / 60))  # 10 m over 1799 steps
    assert (
        m["limb_speed"] == pytest.approx(0, abs=1e-9) and m["limb_sustain"] is None
    )  # nothing moves around its pelvis
    names = "jitter speed limb_speed limb_sustain loop_score loop_lag_s period_s period_strength grounding travel"
    assert set(m) == set(names.split())


# ---------------------------------------------------------------- in the evaluation


def canonical(pos_fn, T, rng):
    """(T,219) canonical frames that FK to a swaying rest pose walking along x at 0.5 m/s, feet on the floor."""
    m = standing(T)
    t = np.arange(T) / FPS
    from nonstop.rotations import axis_angle_to_matrix

    rot = axis_angle_to_matrix(
        0.3 * np.sin(2 * np.pi * rng.uniform(0.3, 1.5, (1, 24, 1)) * t[:, None, None]) * np.array([0.0, 0.0, 1.0])
    )
    rot[:, 0] = np.eye(3)
    m[:, :216] = rot.reshape(T, 216)
    m[:, 216] = pos_fn(t)
    return m


def test_view_rows_targets_and_markdown(tmp_path):
    rng = np.random.default_rng(9)
    gt = [canonical(lambda t: 0.5 * t, 1500, rng) for _ in range(3)]
    full = [canonical(lambda t: 0.5 * t, 1500, rng) for _ in range(3)]
    pairs = S.same_key_pairs(["waltz", "tango", "waltz"])
    assert pairs == [(0, 2)] and S.same_key_pairs(["a", "a", "a"]) == [(0, 1), (0, 2), (1, 2)]
    assert S.music_partners(["A", "A", "B", "C", "C"]) == [2, 2, 3, 0, 0] and S.music_partners(["A", "A"]) == [None] * 2
    gv = S.view_row("gt", [S.view_parts(m) for m in gt], *S.sensitivity_over_pairs([(gt[0], gt[2])]))
    fv = S.view_row("full", [S.view_parts(m) for m in full], *S.sensitivity_over_pairs([(full[0], full[0])]), gt=gv)
    assert set(gv) == {"name", *S.VIEW_KEYS} and set(fv) == set(gv)
    assert gv["speed_ratio"] == 1.0 and gv["music_pairs"] == 1 and gv["music_sensitivity"] > 0.3
    assert fv["music_sensitivity"] == 0.0  # the same dance twice
    assert gv["grounding"] == 1.0 and gv["travel"] == pytest.approx(30.0, rel=1e-6)
    row = {k: 1.0 for k in S.ROW_KEYS}
    rows = [
        dict(row, name="gt", freeze=0.10, fid_k=20.0),
        dict(row, name="baseline", fid_k=100.0),
        dict(row, name="full", freeze=0.14, fid_k=50.0),
    ]
    entry = S.protocol_entry("song", 3, rows, viewer=[gv, fv], freeze_per_minute={"full": [0.1, 0.2]})
    t = {x["target"]: x for x in S.bar_targets(entry)}
    assert t["jitter <= 1.3 x gt"]["pass"] and t["grounding >= 95%"]["pass"] and t["FID_k <= 3 x gt"]["pass"]
    assert t["music sensitivity >= 0.6"]["pass"] is False and t["freeze <= gt + 3 points"]["pass"] is False
    assert t["freeze in the last minute <= the first"]["pass"] is False and t["FID_k below baseline"]["pass"]
    assert t["speed 0.7-1.3 x gt"]["bound"] == [0.7, 1.3]
    entry["targets"] = S.bar_targets(entry)
    entry["repeat"] = {
        "song": "s",
        "variant": "full",
        "frames": 1500,
        "fresh_call": True,
        "music_sensitivity": 0.0,
        "max_abs_diff": 0.0,
    }
    R.write_json([entry], tmp_path / "eval.json")
    back = json.loads((tmp_path / "eval.json").read_text())[0]
    assert back["viewer"][1]["name"] == "full" and back["targets"][0]["target"] == "jitter <= 1.3 x gt"
    info = {
        "command": "x",
        "machine": "m",
        "date": "d",
        "seconds": 1.0,
        "models": "models",
        "version": "0",
        "thresholds": {"pose_threshold": 0.01, "trans_threshold": 0.01},
        "gt_freeze_train": 0.1,
        "gt_freeze_test": 0.1,
        "discussion": R.discussion([back], 3, 0, 0.0),
        "dance_figure": "fig_dance.png",
        "dance_caption": "c",
    }
    R.write_markdown([back], tmp_path / "EVAL.md", info)
    md = (tmp_path / "EVAL.md").read_text()
    assert "| name | jitter | jitter_ratio |" in md and "| full |" in md
    assert "- [x] PASS jitter <= 1.3 x gt" in md and "- [ ] FAIL music sensitivity >= 0.6: 0.000" in md
    assert '[song] full misses the bar "music sensitivity >= 0.6": 0.000.' in md
    assert "Same song twice: s" in md and "(fig_dance.png)" in md and "written by hand" not in md


def test_contact_sheet_draws_every_2_s_with_the_floor(tmp_path):
    assert sheet_frames(60 * 40) == list(range(0, 2160, 120)) and sheet_frames(300) == [0, 120, 240]
    pos = rest_positions(2) + [5.0, 0.0, 1.0]
    xy = front_view(pos[0])
    assert xy[0, 0] == 0.0 and xy[FEET, 1].min() == pytest.approx(0.0, abs=1e-12)  # x from the pelvis, y absolute
    segs = bone_segments(xy, dx=2.2)
    assert len(segs) == 23 and segs[0][1][0] == pytest.approx(2.2)
    rng = np.random.default_rng(10)
    m = {"gt": canonical(lambda t: 0.3 * t, 900, rng), "full": standing(700)}
    frames = plot_contact_sheet(m, tmp_path / "d.png", "t", seconds=12)
    assert frames == [0, 120, 240, 360, 480, 600] and (tmp_path / "d.png").read_bytes()[:4] == b"\x89PNG"


def test_the_papers_experiment_is_read_off_the_fact_rows():
    row = {k: 1.0 for k in S.ROW_KEYS}
    rows = [
        dict(row, name="gt", freeze=0.02, fid_k=0.0),
        dict(row, name="full", freeze=0.01, fid_k=300.0),
        dict(row, name="fact", freeze=0.80, fid_k=900.0),
        dict(row, name="fact_rb", freeze=0.90, fid_k=800.0),
        dict(row, name="fact_full", freeze=0.02, fid_k=600.0),
    ]
    view = [{"name": r["name"], "jitter": 1.1, "limb_speed_ratio": 0.5} for r in rows]
    entry = S.protocol_entry("song", 3, rows, viewer=view, freeze_per_minute={"fact": [0.7, 0.9]})
    md = "\n".join(R.fact_lines([entry]))
    assert "| FACT | 80.0% | +0% | 100.0% | 900.000 |" in md and "| full (Nonstop) | 1.0% | - |" in md
    assert "FACT+RB+TB freezes 2.0% against FACT's 80.0%: a cut of 78.0 points (-98%)" in md
    assert "FACT+RB freezes 90.0% against FACT's 80.0%: 10.0 points more (+12%)" in md
    assert "FACT 0.70 0.90" in md and "FACT+TB" not in md  # only the rows the run has
    aims = "\n".join(R.aims([entry]))
    assert "[song] FACT+RB+TB freezes >= 24% less than FACT, the paper's cut (fact_full vs fact): **met**" in aims
    assert R.fact_lines([S.protocol_entry("song", 3, rows[:2], viewer=view[:2])]) == []  # no FACT rows: no section
