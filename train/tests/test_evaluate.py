"""The evaluation driver's pieces on small fixtures, plus one tiny real CLI call when the models and CLI exist."""

import hashlib
import json
import os
import wave
from pathlib import Path

import numpy as np
import pytest

from nonstop.eval import app_cli as C
from nonstop.eval import freezing as metrics
from nonstop.eval import quality
from nonstop.eval import report as R
from nonstop.eval import score as S
from nonstop.rotations import axis_angle_to_matrix
from nonstop.skeleton import JOINT_NAMES, OFFSETS

REPO = Path(__file__).resolve().parents[2]


def clip(T, rng, still_from=None):
    """(T,219) model-space frames: every joint swinging on sines, root drifting; optionally still from a frame on."""
    t = np.arange(T)[:, None, None] / 60.0
    if still_from is not None:
        t = np.minimum(t, still_from / 60.0)
    rot = axis_angle_to_matrix(
        0.3 * np.sin(2 * np.pi * rng.uniform(0.5, 2, (1, 24, 3)) * t + rng.uniform(0, 6, (1, 24, 3)))
    )
    tt = t[:, 0, 0]
    trans = np.stack([0.2 * np.sin(tt), 0.9 + 0.01 * np.sin(9 * tt), 0.2 * np.cos(0.7 * tt)], -1)
    return np.concatenate([rot.reshape(T, 216), trans], 1)


# ---------------------------------------------------------------- segmenting


def test_segments_are_non_overlapping_20s_after_a_2s_seed():
    assert S.segment_starts(120 + 2 * 1200 + 50) == [120, 1320]
    assert S.segment_starts(1320) == [120]
    assert S.segment_starts(1319) == []


def test_seed_frames_are_the_120_before_the_segment_with_xz_from_zero():
    m = clip(1500, np.random.default_rng(0)).astype(np.float32)
    s = S.seed_frames(m, 400)
    assert s.shape == (120, 219) and s.dtype == np.float32
    assert np.array_equal(s[:, :216], m[280:400, :216])
    assert s[0, 216] == 0 and s[0, 218] == 0 and s[5, 217] == m[285, 217]
    assert np.allclose(s[:, 216] + m[280, 216], m[280:400, 216], atol=1e-6)


# ---------------------------------------------------------------- reading the CLI's BVH


def euler_zxy_bvh(path, rot_deg, pos_cm):
    """A BVH in src/export/bvh.ts's layout: SMPL joints depth-first, ZXY degrees, cm, pelvis position in the root."""
    parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21]
    kids = {j: [c for c in range(24) if parents[c] == j] for j in range(24)}
    lines, order = ["HIERARCHY"], []

    def visit(j, d):
        pad = "\t" * d
        order.append(j)
        off = [0, 0, 0] if j == 0 else OFFSETS[j] * 100
        lines.extend(
            [
                f"{pad}{'ROOT' if j == 0 else 'JOINT'} {JOINT_NAMES[j]}",
                pad + "{",
                f"{pad}\tOFFSET {off[0]:.6f} {off[1]:.6f} {off[2]:.6f}",
                f"{pad}\tCHANNELS {'6 Xposition Yposition Zposition ' if j == 0 else '3 '}"
                "Zrotation Xrotation Yrotation",
            ]
        )
        for c in kids[j]:
            visit(c, d + 1)
        if not kids[j]:
            lines.extend([f"{pad}\tEnd Site", pad + "\t{", f"{pad}\t\tOFFSET 0.000000 8.000000 0.000000", pad + "\t}"])
        lines.append(pad + "}")

    visit(0, 0)
    lines += ["MOTION", f"Frames: {len(pos_cm)}", "Frame Time: 0.0166667"]
    for f in range(len(pos_cm)):
        vals = list(pos_cm[f]) + [a for j in order for a in rot_deg[f, j]]
        lines.append(" ".join(f"{v:.6f}" for v in vals))
    Path(path).write_text("\n".join(lines) + "\n")


def test_read_bvh_recovers_rotations_and_translation(tmp_path):
    rng = np.random.default_rng(1)
    T = 5
    ang = rng.uniform(-80, 80, (T, 24, 3))  # (z, x, y) degrees per joint
    pelvis = rng.uniform(-100, 100, (T, 3))
    euler_zxy_bvh(tmp_path / "a.bvh", ang, pelvis)
    x = C.read_bvh(tmp_path / "a.bvh")
    assert x.shape == (T, 219)
    z, xr, y = (np.radians(ang[..., i]) for i in range(3))
    axis = {"X": [1.0, 0, 0], "Y": [0, 1.0, 0], "Z": [0, 0, 1.0]}
    rot = lambda a, v: axis_angle_to_matrix(np.asarray(axis[a]) * v[..., None])  # rotation by v about axis a
    Rz, Rx, Ry = rot("Z", z), rot("X", xr), rot("Y", y)
    assert np.allclose(x[:, :216].reshape(T, 24, 3, 3), Rz @ Rx @ Ry, atol=1e-7)
    assert np.allclose(x[:, 216:], pelvis / 100 - OFFSETS[0], atol=1e-7)
    rx = rot("X", np.array(0.3))
    assert np.allclose(rx @ np.array([0, 1.0, 0]), [0, np.cos(0.3), np.sin(0.3)])  # right-handed, column vectors


def test_read_bvh_names_the_file_on_bad_input(tmp_path):
    euler_zxy_bvh(tmp_path / "b.bvh", np.zeros((2, 24, 3)), np.zeros((2, 3)))
    text = (tmp_path / "b.bvh").read_text().splitlines()
    text[-1] = text[-1].replace("0.000000", "nan", 1)
    (tmp_path / "b.bvh").write_text("\n".join(text))
    with pytest.raises(ValueError, match="b.bvh: non-finite numbers in MOTION"):
        C.read_bvh(tmp_path / "b.bvh")
    (tmp_path / "c.bvh").write_text("HIERARCHY\nROOT hips\n{\n}\n")
    with pytest.raises(ValueError, match="c.bvh: no MOTION"):
        C.read_bvh(tmp_path / "c.bvh")


def test_a_statue_sliding_on_the_floor_is_not_frozen_but_its_pose_is_still():
    T = 600
    statue = np.tile(np.eye(3).reshape(1, 9).repeat(24, 0).reshape(1, 216), (T, 1))
    slide = np.stack([0.01 * np.arange(T), np.full(T, 0.9), np.zeros(T)], 1)  # 0.6 m/s along x
    x = np.concatenate([statue, slide], 1)
    th = {"pose_threshold": 0.005, "trans_threshold": 0.005}
    assert S.freeze_rate([x], th) == 0.0 and S.still_pose_rate([x], th) == 1.0
    x[:, 216:] = slide[:1]  # the same statue in one place: frozen, and still
    assert S.freeze_rate([x], th) == 1.0 and S.still_pose_rate([x], th) == 1.0
    rng = np.random.default_rng(4)
    assert S.still_pose_rate([clip(T, rng)], th) == 0.0 and S.still_pose_rate([], th) is None


# ---------------------------------------------------------------- table assembly and the JSON schema


def test_rows_tables_and_json_follow_the_schema(tmp_path):
    rng = np.random.default_rng(2)
    beats = np.arange(20, 1200, 30)
    recs = [S.record(clip(1200, rng), beats, f"m{i}") for i in range(6)]
    ref_k, ref_g = np.stack([r["kinetic"] for r in recs]), np.stack([r["geometric"] for r in recs])
    th = {"pose_threshold": 0.001, "trans_threshold": 0.0005}
    gt = S.score_row("gt", recs, ref_k, ref_g, S.freeze_rate([clip(600, rng)], th))
    assert gt["fid_k"] == pytest.approx(0, abs=1e-6) and gt["freeze"] == 0.0
    assert gt["beat_align"] is not None and 0 <= gt["beat_align_shifted"] <= 1
    lone = S.score_row("full", recs[:1], ref_k, ref_g, None)  # one motion: no FID, no Dist, but BeatAlign
    assert lone["fid_k"] is None and lone["dist_g"] is None and lone["beat_align"] is not None
    base = dict(gt, name="baseline", beat_align=0.0)
    entries = [
        S.protocol_entry("paper", 6, [gt, base, lone]),
        S.protocol_entry("song", 1, [gt], freeze_per_minute={"full": [0.0, 0.5]}),
    ]
    R.write_json(entries, tmp_path / "eval.json")
    back = json.loads((tmp_path / "eval.json").read_text())
    assert [e["protocol"] for e in back] == ["paper", "song"] and back[0]["count"] == 6
    for e in back:
        for r in e["rows"]:
            assert set(r) == {"name", *S.ROW_KEYS}
            assert all(v is None or isinstance(v, (int, float)) for k, v in r.items() if k != "name")
    with pytest.raises(ValueError, match="lacks"):
        S.protocol_entry("paper", 1, [{"name": "x", "fid_k": 1.0}])
    with pytest.raises(ValueError):
        R.write_json([{"rows": [{"fid_k": float("nan")}]}], tmp_path / "bad.json")
    md = R.table(back[0]["rows"])
    assert md.splitlines()[0].startswith("| name | fid_k |") and "| full |" in md and "n/a" in md
    lines = R.aims(entries)
    assert any("BeatAlign" in ln and "**met**" in ln for ln in lines)  # full's BeatAlign >= baseline's 0
    assert any("FID_k" in ln and "n/a" in ln for ln in lines)  # full has no FID with one motion
    assert any("last minute" in ln and "**not met**" in ln for ln in lines)  # 0.5 in the last minute vs 0.0


def test_freezing_per_minute_follows_the_song(tmp_path):
    rng = np.random.default_rng(3)
    m = clip(60 * 150, rng, still_from=60 * 60)  # 2.5 min, still from minute 1 on
    dp, dt = metrics.window_deltas(*S.split_motion(clip(600, rng)))
    th = {"pose_threshold": 0.2 * dp.min(), "trans_threshold": 0.2 * dt.min()}
    pm = S.freeze_per_minute([m, clip(60 * 60, rng)], th)
    assert len(pm) == 3
    assert pm[0] == 0.0 and pm[1] == 1.0 and pm[2] == 1.0
    assert S.freeze_rate([m], th) == pytest.approx(90 / 150)  # windows 60..149 of 150


def test_freezing_per_minute_leaves_out_windows_after_the_music_ends():
    rng = np.random.default_rng(5)
    m = clip(60 * 150, rng, still_from=60 * 125)  # 2.5 min, still from 125 s on
    dp, dt = metrics.window_deltas(*S.split_motion(clip(600, rng)))
    th = {"pose_threshold": 0.2 * dp.min(), "trans_threshold": 0.2 * dt.min()}
    assert S.freeze_per_minute([m], th)[2] == pytest.approx(25 / 30)  # 125..150 s still: frozen as the song plays
    beats = np.arange(30, 60 * 124, 30)  # the music's beats end at 123.5 s, so it has ended by 124 s
    end = S.sounding_end(beats, len(m))
    assert end == beats[-1] + 30
    pm = S.freeze_per_minute([m], th, [end])
    assert pm[:2] == [0.0, 0.0] and pm[2] == 0.0  # the minute holds only 120..124 s, all moving
    assert S.sounding_end([10], 500) == 500 and S.sounding_end(beats, 1000) == 1000  # one beat; or past the end


def test_plot_writes_a_png(tmp_path):
    rng = np.random.default_rng(4)
    th = {"pose_threshold": 0.002, "trans_threshold": 0.001}
    R.plot_freezing({"baseline": clip(900, rng, still_from=300), "full": clip(900, rng)}, th, tmp_path / "f.png", "t")
    assert (tmp_path / "f.png").read_bytes()[:4] == b"\x89PNG"


# ---------------------------------------------------------------- one real CLI call


def synth_wav(path, seconds=6.0, sr=22050):
    """Clicks on a 120-bpm grid over a hum: something with beats to dance to."""
    t = np.arange(int(seconds * sr)) / sr
    y = 0.2 * np.sin(2 * np.pi * 220 * t) + 0.7 * (np.mod(t, 0.5) < 0.01) * np.sin(2 * np.pi * 1800 * t)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1), w.setsampwidth(2), w.setframerate(sr)
        w.writeframes((np.clip(y, -1, 1) * 32767).astype("<i2").tobytes())


def test_real_cli_call_reads_back_what_the_app_generated(tmp_path):
    models = Path(os.environ.get("NONSTOP_MODELS_DIR", REPO / "models"))
    if not (models / "manifest.json").exists():
        pytest.skip(f"no models at {models} (set NONSTOP_MODELS_DIR or export the models)")
    if not (REPO / "src" / "model" / "cli.ts").exists():
        pytest.skip("no src/model/cli.ts yet")
    synth_wav(tmp_path / "beat.wav")
    x, summary = C.generate(tmp_path / "beat.wav", "full", tmp_path, models=models, return_summary=True)
    assert x.shape == (360, 219) and np.isfinite(x).all()
    dp, dt = metrics.window_deltas(*S.split_motion(x))
    assert np.allclose(dp, [w["delta_pose"] for w in summary["windows"]], rtol=1e-4, atol=1e-7)
    assert np.allclose(dt, [w["delta_trans"] for w in summary["windows"]], rtol=1e-4, atol=1e-7)
    rec = S.record(x, quality.music_beats(np.zeros((360, 35))), "beat.wav")
    assert rec["kinetic"].shape == (72,) and np.isfinite(rec["kinetic"]).all()


# ---------------------------------------------------------------- the music-timing section


def beat_clip(beats, T, axes_seed=0, still=False):
    """(T,219): every joint turns about its own axis and back, with the turning speed 0 at every beat frame and a
    stronger first beat of every bar of three; root fixed at 0.9 m. still: the rest pose throughout."""
    b = np.asarray(beats, np.float64)
    t = np.arange(T, dtype=np.float64)
    j = np.clip(np.searchsorted(b, t, side="right") - 1, 0, len(b) - 2)
    ph = np.clip((t - b[j]) / (b[j + 1] - b[j]), 0, 1)
    speed = np.where(j % 3 == 0, 1.6, 1.0) * (1 - np.cos(2 * np.pi * ph)) * np.where((j // 3) % 2 == 0, 1, -1)
    angle = 0.0 * t if still else np.cumsum(speed) / 60.0 * 0.5
    ax = np.random.default_rng(axes_seed).normal(0, 1, (24, 3))
    ax /= np.linalg.norm(ax, axis=1, keepdims=True)
    rot = axis_angle_to_matrix(angle[:, None, None] * ax[None])
    trans = np.tile([0.0, 0.9, 0.0], (T, 1))
    return np.concatenate([rot.reshape(T, 216), trans], 1)


def test_timing_rows_and_bars_pass_a_dance_in_beat_time_and_fail_a_random_one(tmp_path):
    T = 60 * 40
    beat = lambda p: np.arange(30, T + 300, p * 60)  # beat frames every p seconds
    songs = {"a": beat(0.7), "b": beat(0.62)}
    gt = [S.timing_song(n, beat_clip(b, T, 1), b, span=T) for n, b in songs.items()]
    good, bad = [], []
    rng = np.random.default_rng(5)
    for i, (n, b) in enumerate(songs.items()):
        slow, fast = (beat_clip(b * 1.0 / f, T, 2) for f in (0.85, 1.15))  # the song slower / faster: wider beats
        x = beat_clip(b, T, 3)
        good.append(S.timing_song(n, x, b, gt=gt[i], slow=slow, fast=fast, take=beat_clip(b, T, 4), span=T))
        r = clip(T, rng)  # sines at their own rates: no beat, no tempo
        bad.append(S.timing_song(n, r, b, gt=gt[i], slow=clip(T, rng), fast=clip(T, rng), take=clip(T, rng), span=T))
    assert good[0]["period_s"] == pytest.approx(2.1, abs=0.05) and abs(good[0]["period_error_pct"]) < 3
    assert abs(good[0]["tempo_error_pct"]) < 3 and good[0]["take_agreement"] > 0.5
    rows = [S.timing_row("gt", gt), S.timing_row("full", good, 0.4), S.timing_row("rb", bad, None)]
    assert [set(r) for r in rows] == [{"name", *S.TIMING_KEYS}] * 3
    assert rows[1]["music_share"] == 0.4 and rows[0]["tempo_ratio"] is None  # gt: no tempo versions
    ok = S.timing_targets(rows, {"full": good})
    assert len(ok) == 5 and all(t["pass"] is True for t in ok), ok
    miss = S.timing_targets([dict(rows[2], name="full")], {"full": bad})
    assert sum(t["pass"] is False for t in miss) >= 3, miss  # a random dance fails tempo, takes and beat locking
    assert S.timing_targets([], {})[0]["pass"] is None
    entry = {"rows": rows, "songs": {"gt": gt, "full": good}, "targets": ok, "tempo": [0.85, 1.15], "take": 7}
    entry |= {"seconds": 40.0, "share_source": {"pasts": 3, "full": "predictor_full.onnx:softmax_4", "rb": "no hook"}}
    md = "\n".join(R.timing_lines(entry))
    assert "## In time with the music" in md and "| full |" in md and "- [x] PASS tempo ratio" in md
    assert "rb: n/a (no hook)" in md and "| a |" in md
    R.write_json([S.protocol_entry("song", 2, [], timing=entry)], tmp_path / "eval.json")
    back = json.loads((tmp_path / "eval.json").read_text())[0]["timing"]
    assert back["rows"][1]["name"] == "full" and back["targets"][0]["pass"] is True


def test_fid_bar_uses_the_training_truth_when_the_reference_is_the_held_out_truth():
    row = lambda n, f: {"name": n, **{k: None for k in S.ROW_KEYS}, "fid_k": f}
    entry = {"rows": [row("gt", 0.0), row("gt_train", 20.0), row("baseline", 200.0), row("full", 50.0)]}
    fid = next(t for t in S.bar_targets(entry) if t["target"].startswith("FID_k <= 3"))
    assert fid["target"] == "FID_k <= 3 x gt_train" and fid["bound"] == 60.0 and fid["pass"] is True
    entry["rows"] = [r for r in entry["rows"] if r["name"] != "gt_train"]
    fid = next(t for t in S.bar_targets(entry) if t["target"].startswith("FID_k <= 3"))
    assert fid["target"] == "FID_k <= 3 x gt" and fid["pass"] is False  # against itself the truth's FID is 0


def test_generator_passes_the_take_and_keys_the_cache_by_it(tmp_path):
    cmd = C.cli_command(None, "full", tmp_path / "o.bvh", features=tmp_path / "f.npy", frames=600, take=7)
    assert cmd[cmd.index("--take") + 1] == "7" and cmd[cmd.index("--frames") + 1] == "600"
    assert "--take" not in C.cli_command(tmp_path / "s.wav", "full", tmp_path / "o.bvh")
    gen = C.Generator(tmp_path, tmp_path / "cache", log=lambda s: None)
    (tmp_path / "cache").mkdir()
    np.save(tmp_path / "cache" / "s__full__tempo_take7__song.npy", np.ones((3, 219), np.float32))
    assert gen("s.mp3", "full", tag="tempo", take=7).shape == (3, 219) and gen.calls == 0  # read from the cache
    np.save(tmp_path / "f.npy", np.zeros((5, 35), np.float32))
    key = f"s__full__tempo_f{hashlib.sha1((tmp_path / 'f.npy').read_bytes()).hexdigest()[:10]}__song"
    np.save(tmp_path / "cache" / f"{key}.npy", np.full((2, 219), 2, np.float32))
    # features in the key: recomputed features are not read from an older cache
    assert gen("s.mp3", "full", tag="tempo", features=tmp_path / "f.npy")[0, 0] == 2 and gen.calls == 0


def tiny_chooser(path, output_probs=False):
    """An ONNX graph motion (B,4) -> future: softmax(motion @ W) drawn by CumSum < noise; optionally with a probs
    output."""
    import onnx
    from onnx import TensorProto, helper

    W = helper.make_tensor("W", TensorProto.FLOAT, [4, 3], np.arange(12, dtype=np.float32).tolist())
    nodes = [
        helper.make_node("MatMul", ["motion", "W"], ["z"]),
        helper.make_node("Softmax", ["z"], ["p_mid"], axis=-1),
        helper.make_node("Softmax", ["motion"], ["other"], axis=-1),  # a softmax that draws nothing
        helper.make_node("CumSum", ["p_mid", "ax"], ["c"]),
        helper.make_node("Less", ["c", "noise"], ["future"]),
    ]
    if output_probs:
        nodes.append(helper.make_node("Identity", ["p_mid"], ["probs"]))
    outs = [helper.make_tensor_value_info("future", TensorProto.BOOL, None)]
    outs += [helper.make_tensor_value_info("probs", TensorProto.FLOAT, None)] if output_probs else []
    g = helper.make_graph(
        nodes,
        "tiny",
        [
            helper.make_tensor_value_info(n, TensorProto.FLOAT, s)
            for n, s in (("motion", ["B", 4]), ("noise", ["B", 1]))
        ],
        outs,
        [W, helper.make_tensor("ax", TensorProto.INT64, [], [1])],
    )
    onnx.save(helper.make_model(g), path)
    return onnx.load(path).graph


def test_choice_tensor_finds_the_drawn_softmax_or_a_probs_output(tmp_path):
    assert C.choice_tensor(tiny_chooser(tmp_path / "a.onnx")) == ("p_mid", "probs")
    assert C.choice_tensor(tiny_chooser(tmp_path / "b.onnx", output_probs=True)) == ("probs", "probs")
    g = tiny_chooser(tmp_path / "c.onnx")
    del g.node[3:]  # no draw: nothing to read
    assert C.choice_tensor(g) is None


def test_the_shipped_graphs_choice_is_the_distribution_the_step_draws_from():
    import onnxruntime as ort
    from scipy.stats import norm

    models = Path(os.environ.get("NONSTOP_MODELS_DIR", REPO / "models"))
    if not (models / "manifest.json").exists():
        pytest.skip(f"no models at {models}")
    manifest = json.loads((models / "manifest.json").read_text())
    if not manifest.get("noise"):
        pytest.skip("these models have no noise input to draw with")
    probe = C.ChoiceProbe(models, manifest, "baseline")
    seed = np.fromfile(models / manifest["genres"]["all"]["seed"], "<f4").reshape(1, 120, 219)
    music = np.random.default_rng(0).normal(0, 1, (1, 240, manifest["dims"]["music_input"])).astype(np.float32)
    p = probe(seed, music, "all")[0]
    options = manifest["config"]["model"]["modes"]  # the predictor's anchor futures
    assert p.shape == (options,) and p.sum() == pytest.approx(1, abs=1e-5) and (p >= 0).all()
    # noise values inside one anchor's slice of the CDF give one future; the next anchor's slice gives another
    c = np.concatenate([[0], np.cumsum(p)])
    a = int(np.argmax(p[:-1]))
    z = lambda u: np.array([[norm.ppf(u)]], np.float32)
    sess = ort.InferenceSession(str(models / manifest["variants"]["baseline"]["predictor"]))
    fut = lambda u: sess.run(["future"], {"motion": seed, "music": music, "noise": z(u)})[0]
    inside = [c[a] + f * p[a] for f in (0.2, 0.8)]
    assert np.array_equal(fut(inside[0]), fut(inside[1]))
    assert not np.allclose(fut(inside[0]), fut(c[a + 1] + 0.5 * p[a + 1]))


def test_music_shares_call_the_model_hook_at_fixed_ground_truth_pasts():
    from types import SimpleNamespace

    from nonstop.eval import evaluate as E

    rng = np.random.default_rng(6)
    manifest = {"feature_norm": {"mean": [0.5] * 43}, "genres": {"waltz": {}}}
    song = lambda n, T, o: SimpleNamespace(
        name=n, genre="waltz", motion=clip(T, rng), feat=rng.normal(0, 1, (T + o + 50, 43)).astype(np.float32), offset=o
    )
    songs = [song("a", 1500, 30), song("b", 900, 0)]
    genres, past, same, other = E.choice_inputs(songs, manifest)
    assert len(genres) == 3 + 2 and past.shape == (5, 120, 219) and same.shape == (5, 240, 43)  # every 10 s
    assert np.allclose(past[:, 0, [216, 218]], 0)  # recentred on the past's first frame
    assert np.array_equal(same[0], songs[0].feat[30 : 30 + 240])  # the song's own music from the past's start
    assert np.array_equal(other[0], songs[1].feat[30 : 30 + 240])  # the next song's music at the same song time

    def listens(past, music, genre):  # a chooser of 2 options whose choice follows the music's first feature
        p1 = 1 / (1 + np.exp(-4 * music[:, :, 0].mean(1)))
        return np.stack([p1, 1 - p1], -1)

    hook = lambda models, manifest, v: (listens, None) if v == "full" else (None, f"{v}: no choice output")
    gen = SimpleNamespace(models=None)
    arms = lambda *vs, m=manifest: [E.Arm(v, v, gen, m) for v in vs]
    shares, source = E.music_shares(songs, arms("full", "rb"), hook)
    assert shares["full"] > 0 and shares["rb"] is None and source["rb"] == "rb: no choice output"
    assert source["pasts"] == 5
    deaf = lambda models, manifest, v: (lambda p, m, g: np.full((len(p), 4), 0.25), None)
    assert E.music_shares(songs, arms("full"), deaf)[0]["full"] == 0.0
    # a regressing predictor (the paper's FACT: modes 0) has no choice to read, whatever the hook says
    fact = {**manifest, "config": {"model": {"modes": 0}}, "variants": {"baseline": {"predictor": "p.onnx"}}}
    shares, source = E.music_shares(songs, [E.Arm("fact", "baseline", gen, fact)], hook)
    assert shares["fact"] is None and "regresses" in source["fact"]


def test_an_arm_has_takes_when_its_predictor_draws_or_it_dances_in_beat_time():
    from types import SimpleNamespace

    from nonstop.eval import evaluate as E

    g = SimpleNamespace(models=None)
    beat = {"noise": 0, "beat_time": {"chooser": "c.onnx"}, "app_variant": "full"}
    assert E.Arm("full", "full", g, beat).takes and not E.Arm("baseline", "baseline", g, beat).takes
    assert E.Arm("rb", "rb", g, {"noise": 1}).takes and not E.Arm("fact", "baseline", g, {"noise": 0}).takes


def test_the_default_hook_reads_no_beat_time_chooser_with_frame_time_music():
    probe, why = C.choice_hook(
        REPO / "models", {"beat_time": {"chooser": "chooser.onnx"}, "app_variant": "full"}, "full"
    )
    assert probe is None and "chooser.onnx" in why and "own hook" in why
    probe, why = C.choice_hook(REPO / "models", {"variants": {}}, "full")  # no such variant: n/a with a reason
    assert probe is None and why


def test_split_note_names_what_was_trained_on_which_list():
    from nonstop.eval.evaluate import split_note

    assert split_note({"data_hash": "a" * 64}, "a" * 64) == ""
    other = split_note({"data_hash": "b" * 64}, "a" * 64)
    assert "another training list" in other and "bbbbbbbbbbbb" in other
    beat = split_note(
        {"data_hash": "b" * 64, "app_variant": "full", "beat_time": {"banks_data_hash": "a" * 64}}, "a" * 64
    )
    assert beat.startswith("**full (beat time) was trained on this data's training list") and "baseline, rb, tb" in beat
