"""Model and data pieces: shapes, projections, residual head, augmentations, bad-input errors."""

import json

import numpy as np
import pytest
import torch

from nonstop.data import windows
from nonstop.model.networks import (
    Config,
    Predictor,
    RefineBank,
    TransitBank,
    code_halves,
    nearest_project,
    recentre,
    soft_project,
)
from nonstop.spec import MUSIC_DIM

# the strides, latents and draw these tests were written at (model.Config's defaults were these before they became
# the shipped models'); the modes' tests set modes and noise themselves
SMALL = {"motion_stride": 2, "music_stride": 4, "n": 4, "noise": 0, "modes": 0, "temperature": 1.0}
C = Config(d=32, heads=2, ff=64, z=16, bank=16, prior=2, seam=0, **SMALL)


def rand_motion(B=3, T=120):
    rot = windows._axis_angle_to_matrix(np.random.default_rng(0).normal(0, 0.4, (B, T, 24, 3)))
    trans = np.random.default_rng(1).normal(0, 0.3, (B, T, 3))
    return np.concatenate([rot.reshape(B, T, 216), trans], -1).astype(np.float32)


def test_graph_shapes_and_batch_independence():
    torch.manual_seed(0)
    x = torch.as_tensor(rand_motion())
    music = torch.randn(3, 240, MUSIC_DIM)
    bank, keys, values = torch.randn(16, 16), torch.randn(16, 16), torch.randn(16, 16)
    rb, tb = RefineBank(C).eval(), TransitBank(C).eval()
    full = Predictor(C, True).eval()
    torch.nn.init.normal_(full.head.weight, 0, 0.02)
    prior = tb(x, keys, values)
    assert prior.shape == (3, 2, 32)
    assert rb(x, bank).shape == (3, 120, 219)
    out = full(x, music, prior)
    assert out.shape == (3, 20, 219)
    # each batch row depends only on its own inputs
    one = full(x[1:2], music[1:2], prior[1:2])
    assert torch.allclose(out[1:2], one, atol=1e-5)
    # per-sample keys/values (training) equal shared ones (export)
    assert torch.allclose(tb(x, keys.expand(3, -1, -1), values.expand(3, -1, -1)), prior, atol=1e-6)


def test_fresh_predictor_keeps_the_last_velocity():
    # the head starts at zero: before training the predictor's rotations go on at the past's last velocity (mean of 4
    # frames); the root translation's velocity is read, never carried over (no drift builds up), so it stands
    p = Predictor(C, False).eval()
    t = torch.arange(120, dtype=torch.float32)[None, :, None]
    x = torch.as_tensor(rand_motion(2))[:, :1] + 0.001 * t * torch.linspace(-1, 1, 219)
    out = p(x, torch.randn(2, 240, MUSIC_DIM))
    k = torch.arange(1, 21, dtype=torch.float32)[None, :, None]
    assert torch.allclose(out[..., :216], (x[:, -1:] + 0.001 * k * torch.linspace(-1, 1, 219))[..., :216], atol=1e-5)
    assert torch.allclose(out[..., 216:], x[:, -1:, 216:].expand(-1, 20, -1), atol=1e-6)


def test_hypotheses_are_drawn_by_their_probabilities_with_the_noise():
    torch.manual_seed(0)
    c = Config(d=32, heads=2, ff=64, z=16, bank=16, prior=2, seam=0, **{**SMALL, "modes": 4, "noise": 1})
    p = Predictor(c, False).eval()
    with torch.no_grad():
        p.anchors.normal_(0, 0.5)  # training sets them to real futures (data.match_anchors)
    x, music = torch.as_tensor(rand_motion(2)), torch.randn(2, 240, MUSIC_DIM)
    x[..., [216, 218]] -= x[:, :1, [216, 218]]  # already recentred on its first frame, as generation_step feeds it
    with torch.no_grad():
        futs, logits = p.hypotheses(x, music)
        assert futs.shape == (2, 4, 20, 219) and logits.shape == (2, 4)
        assert (futs[:, 0] - futs[:, 1]).abs().max() > 1e-4  # the hypotheses are apart: their anchors are
        cdf = torch.cumsum(torch.softmax(logits, -1), -1)
        for u in (
            0.001,
            0.3,
            0.6,
            0.999,
        ):  # noise z draws the first hypothesis whose cumulative probability passes Phi(z)
            z = torch.full((2, 1), float(torch.special.ndtri(torch.tensor(u))))
            want = (cdf < u).sum(-1)
            got = p(x, music, noise=z)
            for b in range(2):
                assert torch.allclose(got[b], futs[b, want[b]], atol=1e-6)
    # training: the hypothesis closest to the truth wins and is fed on; its probability is learned (cross-entropy)
    from nonstop.model.networks import generation_step

    truth = futs[:, 2].detach()
    pick = lambda w: ((w[..., :216] - truth[:, None, :, :216]) ** 2).mean((2, 3)).argmin(1)
    out, raw, ce = generation_step(p, x, music, choose=pick)
    assert out.shape == (2, 20, 219) and torch.allclose(raw, futs[:, 2], atol=1e-5)
    assert torch.allclose(ce, torch.nn.functional.cross_entropy(logits, torch.tensor([2, 2])), atol=1e-5)
    with pytest.raises(ValueError, match="modes needs a noise input"):
        Config.from_dict({"modes": 4, "noise": 0})


def test_soft_projection_is_a_convex_mix_and_nearest_finds_the_code():
    bank = torch.randn(16, 16) * 3
    z = bank[[3, 7]][None]  # (1,2,Z): exactly two codes
    zq, idx = nearest_project(z, bank[None])
    assert idx.tolist() == [[3, 7]] and torch.equal(zq, z)
    zp, w = soft_project(torch.randn(4, 4, 16), bank)
    assert torch.allclose(w.sum(-1), torch.ones(4, 4), atol=1e-6) and (w >= 0).all()
    assert (zp.max(1).values <= bank.max(0).values + 1e-5).all()


def test_code_halves_shapes_and_recentre():
    rb = RefineBank(C).eval()
    with torch.no_grad():
        k, v = code_halves(rb, rb.E, torch.randn(16, 16))
    assert k.shape == v.shape == (16, 16) and not torch.allclose(k, v)
    x = torch.as_tensor(rand_motion(2))
    r = recentre(x, x[:, :1])
    assert torch.allclose(r[:, 0, [216, 218]], torch.zeros(2, 2)) and torch.equal(r[..., 217], x[..., 217])


def test_recentre_is_one_function_for_numpy_windows_and_torch_batches():
    x = rand_motion(2, 30)
    assert windows.recentre is recentre  # data's windows and the model's batches use frames.recentre
    r = recentre(x[0])  # a (T,219) window, on its first frame
    assert np.array_equal(r, recentre(torch.as_tensor(x))[0].numpy())
    assert np.array_equal(r[0, [216, 218]], [0, 0]) and np.array_equal(r[:, :216], x[0, :, :216])
    assert np.array_equal(r[:, 217], x[0, :, 217]) and np.array_equal(r[:, 216], x[0, :, 216] - x[0, 0, 216])
    assert np.allclose(recentre(r, -x[0, :1]), x[0], atol=1e-6)  # undone with the negated reference


def test_mirror_is_an_involution_and_keeps_rotations():
    x = rand_motion(1, 10)[0]
    m = windows.mirror(x)
    assert np.allclose(windows.mirror(m), x, atol=1e-6)
    R = m[:, :216].reshape(10, 24, 3, 3)
    assert np.allclose(R @ np.swapaxes(R, -1, -2), np.eye(3), atol=1e-5)
    assert np.allclose(np.linalg.det(R), 1, atol=1e-5)
    names = json.loads(windows.SKELETON.read_text())["joint_names"]
    l, r = names.index("left_wrist"), names.index("right_wrist")
    Rl = x[:, :216].reshape(10, 24, 3, 3)[:, l]
    M = np.diag([-1.0, 1, 1])
    assert np.allclose(R[:, r], M @ Rl @ M, atol=1e-6)
    assert np.allclose(m[:, 216], -x[:, 216])


def test_tempo_stretch_keeps_one_hots_one_hot():
    feat = np.zeros((300, 35), np.float32)
    feat[::25, 34] = 1
    feat[:, 0] = np.arange(300)
    pad = np.full(35, -1, np.float32)
    out = windows.music_window(feat, 10, 1.1, 240, pad)
    assert set(np.unique(out[:, 34])) <= {0.0, 1.0}
    assert out[:, 34].sum() == ((np.arange(0, 300, 25) >= 10) & (np.arange(0, 300, 25) <= 10 + 1.1 * 239 + 0.55)).sum()
    assert np.allclose(out[:5, 0], 10 + 1.1 * np.arange(5), atol=1e-4)
    tail = windows.music_window(feat, 200, 1.0, 240, pad)  # past the song's end: padded
    assert (tail[100:, 0] == -1).all() and tail[99, 0] == 299


def test_bad_data_gets_a_clear_error(tmp_path):
    d = windows.make_fixture(tmp_path / "d", genres=("waltz",), per_genre=2, frames=200)
    z = dict(np.load(d / "motion" / "fixture_waltz_0.npz"))
    z["trans"][5, 1] = np.nan
    np.savez(d / "motion" / "fixture_waltz_0.npz", **z)
    with pytest.raises(ValueError, match="fixture_waltz_0.npz: motion has NaN"):
        windows.load_dataset(d)
    (d / "motion" / "index.json").write_text("[]")
    with pytest.raises(ValueError, match="index.json: the motion list is empty"):
        windows.load_dataset(d)
    np.save(d / "features" / "bad.npy", np.zeros((10, 7), np.float32))
    with pytest.raises(ValueError, match=r"bad.npy: .*expected"):
        windows.load_feature_file(d / "features" / "bad.npy")


def test_affinity_centres_find_the_clusters_and_survive_duplicates():
    from nonstop.train.train import affinity_centres

    rng = np.random.default_rng(0)
    centres = rng.normal(0, 10, (6, 20))
    x = np.concatenate([c + rng.normal(0, 0.1, (30, 20)) for c in centres])
    x[1] = x[0]  # exact duplicates gave a NaN preference once
    got = affinity_centres(x, 6, rng)
    assert len(got) == 6 and len(set(np.asarray(got) // 30)) == 6  # one exemplar per cluster
    assert len(affinity_centres(x, 40, rng)) >= 30


def test_decoder_interpolates_latents_and_can_move():
    from nonstop.model.networks import interp_matrix

    w = interp_matrix(4)
    assert w.shape == (120, 4) and torch.allclose(w.sum(1), torch.ones(120))
    assert torch.allclose(w[[14, 44, 104]], torch.eye(4)[[0, 1, 3]], atol=0.02)  # frame 44.5 is latent 1's centre
    # linear in time everywhere, the ends included: a latent that moves at a constant rate keeps moving to frame 119
    ramp = torch.arange(4, dtype=torch.float32)
    assert torch.allclose(w @ ramp, (torch.arange(120) - 14.5) / 30, atol=1e-5)
    # one latent repeated 4 times still decodes to a moving window: every frame has its own query
    torch.manual_seed(0)
    rb = RefineBank(C).eval()
    with torch.no_grad():
        out = rb.D(torch.randn(1, 1, 16).expand(-1, 4, -1))
    assert out.shape == (1, 120, 219) and (out[0, 1:] - out[0, :-1]).abs().mean() > 1e-3


def test_recon_loss_has_one_right_answer_per_frame():
    from nonstop.train.train import dim_weights, recon_loss

    x = torch.as_tensor(rand_motion(2))
    std = torch.full((219,), 0.3)
    v = x[:, 1:] - x[:, :-1]
    vstd, astd = v.reshape(-1, 219).std(0), (v[:, 1:] - v[:, :-1]).reshape(-1, 219).std(0)
    wp, wm = dim_weights(8.0, 0.0), dim_weights(8.0, 8.0)
    assert wp[216] == 0 and wp[218] == 0 and wp[217] == 8 and wm[216] == 8 and wp[0] == 1
    loss = lambda a, **k: recon_loss(a, x, std, vstd, astd, wp, wm, **k)
    assert loss(x)[0] == 0
    still = x.mean(1, keepdim=True).expand_as(x)
    _, _, vel_s, acc_s = loss(still)
    assert vel_s > 0.9 and acc_s > 0.9  # a still output pays about the whole velocity and acceleration variance
    # moving in the wrong direction costs more than standing still: the motion played backwards
    _, _, vel_r, _ = loss(x.flip(1))
    assert vel_r > vel_s
    # vibration around the truth costs more than the still output on velocity and acceleration
    sign = torch.tensor([1.0, -1.0]).repeat(60)[None, :, None]
    _, _, vel_v, acc_v = loss(x + sign * 3 * vstd)
    assert vel_v > 4 * vel_s and acc_v > 4 * acc_s
    # the frames before the window count: a jump from them is a velocity error
    before = x[:, :2] - (x[:, 2:3] - x[:, 1:2])  # continues the motion backwards
    _, _, vel_b, _ = loss(x + 0.5, before=before)
    assert vel_b > 0
    # root x,z are judged by their motion only (a constant offset costs nothing), root y by its value
    shifted = x.clone()
    shifted[..., 216] += 3.0
    assert loss(shifted)[0] < 1e-10
    shifted[..., 217] += 0.1
    assert loss(shifted)[1] > 0


def test_strict_configs_name_the_unknown_key():
    from nonstop.train.train import TrainConfig

    with pytest.raises(ValueError, match="speed_weight"):
        TrainConfig.from_dict({"speed_weight": 1.0})
    with pytest.raises(ValueError, match="widht"):
        TrainConfig.from_dict({"model": {"widht": 3}})
    with pytest.raises(ValueError, match="s4"):
        TrainConfig.from_dict({"steps": {"s4": 3}})
    with pytest.raises(ValueError, match="cosin"):
        Config.from_dict({"proj": "cosin"})
    cfg = TrainConfig.from_dict({"rollout": [[0, 1], [10, 3]], "steps": {"s3": {"full": 7}}})
    assert cfg.rollout_steps(9) == 1 and cfg.rollout_steps(10) == 3 and cfg.s3_steps("full") == 7


def test_generation_step_orthonormalises_grounds_and_undoes_the_recentring():
    from nonstop.fk import fk_torch
    from nonstop.model.networks import generation_step
    from nonstop.spec import GROUND_BAND, GROUND_HEIGHT, GROUND_JOINTS

    torch.manual_seed(0)
    past = torch.as_tensor(rand_motion(2))
    music = torch.randn(2, 240, MUSIC_DIM)
    bank, keys, values = torch.randn(16, 16), torch.randn(16, 16), torch.randn(16, 16)
    pred, rb, tb = Predictor(C, True).eval(), RefineBank(C).eval(), TransitBank(C).eval()
    torch.nn.init.normal_(pred.head.weight, 0, 0.05)
    mods = {"rb": rb, "bank": bank, "tb": tb, "keys": keys, "values": values}
    with torch.no_grad():
        out = generation_step(pred, past, music, **mods)
        moved = past.clone()
        moved[..., 216] += 5.0
        moved[..., 218] -= 2.0
        out2 = generation_step(pred, moved, music, **mods)
    assert out.shape == (2, 20, 219)
    R = out[..., :216].reshape(-1, 3, 3)
    assert torch.allclose(R @ R.transpose(-1, -2), torch.eye(3).expand_as(R), atol=1e-5)
    low = fk_torch(R.reshape(2, 20, 24, 3, 3), out[..., 216:])[..., list(GROUND_JOINTS), 1].min(-1).values
    assert low.min() > GROUND_HEIGHT - 1e-5 and low.max() < GROUND_HEIGHT + GROUND_BAND + 1e-5
    shift = out2 - out
    assert torch.allclose(shift[..., 216], torch.tensor(5.0), atol=1e-4)
    assert torch.allclose(shift[..., 218], torch.tensor(-2.0), atol=1e-4)
    assert torch.allclose(shift[..., :216], torch.zeros(()), atol=1e-4)


def test_cosine_projection_is_soft_and_keeps_the_root_outside_the_bank():
    torch.manual_seed(0)
    bank = torch.randn(16, 16) * 5  # large raw codes: the dot product saturates, the cosine does not
    z = torch.randn(3, 4, 16)
    _, w_dot = soft_project(z, bank)
    _, w_cos = soft_project(z, bank, torch.tensor(3.0))
    assert w_dot.max(-1).values.mean() > 0.9 and w_cos.max(-1).values.mean() < 0.5
    rb = RefineBank(C).eval()
    x = torch.as_tensor(rand_motion(2))
    with torch.no_grad():
        out = rb(x, bank)
    assert torch.equal(out[..., 216:], x[..., 216:])


def test_seam_starts_the_kept_frames_at_the_real_past_and_its_velocity():
    # a generation step keeps refined[100:120]: with seam=f they start from input frame 99's pose and velocity, and
    # the offset from the decoded frames is critically damped (model.blend_weights(f)); frames before 99 are untouched
    from dataclasses import replace

    from nonstop.model.networks import blend_weights

    torch.manual_seed(0)
    x, bank = torch.as_tensor(rand_motion(2)), torch.randn(16, 16)
    plain, sewn = RefineBank(C).eval(), RefineBank(replace(C, seam=8.0)).eval()
    sewn.load_state_dict(plain.state_dict())
    with torch.no_grad():
        a, b = plain(x, bank), sewn(x, bank)
    assert torch.allclose(b[:, 99], x[:, 99], atol=1e-6) and not torch.allclose(a[:, 99], x[:, 99], atol=1e-2)
    assert torch.equal(a[:, :99], b[:, :99])
    x0 = x[:, 99] - a[:, 99]
    v0 = (x[:, 99] - x[:, 98]) - (a[:, 99] - a[:, 98])
    w = torch.as_tensor(blend_weights(8.0))
    want = a[:, 100:] + w[None, :, :1] * x0[:, None] + w[None, :, 1:] * v0[:, None]
    assert torch.allclose(b[:, 100:, :216], want[..., :216], atol=1e-5)
    # the first kept step moves as the input did, not as the decoded frames do
    gap_b = ((b[:, 100] - b[:, 99]) - (x[:, 99] - x[:, 98]))[:, :216].abs().mean()
    gap_a = ((a[:, 100] - a[:, 99]) - (x[:, 99] - x[:, 98]))[:, :216].abs().mean()
    assert float(gap_b) < 0.2 * float(gap_a)


def test_the_ground_band_lifts_what_is_under_the_floor_lowers_what_floats_and_leaves_the_rest():
    from nonstop.fk import fk_torch
    from nonstop.model.networks import ground
    from nonstop.spec import GROUND_BAND, GROUND_HEIGHT, GROUND_JOINTS

    assert GROUND_BAND > 0
    x = torch.as_tensor(rand_motion(1, 3)[0])
    low = lambda f: (
        fk_torch(f[..., :216].reshape(-1, 24, 3, 3), f[..., 216:])[..., list(GROUND_JOINTS), 1].min(-1).values
    )
    x[:, 217] += torch.tensor([-1.0, 0.0, 1.0]) - low(x) + GROUND_HEIGHT  # lowest joint 1 m under, at, 1 m over
    x[1, 217] += 0.5 * GROUND_BAND  # inside the band
    g = ground(x)
    assert torch.allclose(low(g), torch.tensor([0.0, 0.5 * GROUND_BAND, GROUND_BAND]) + GROUND_HEIGHT, atol=1e-5)
    assert torch.equal(g[1], x[1]) and torch.equal(g[:, :217], x[:, :217]) and torch.equal(g[:, 218], x[:, 218])


def _yaw(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _turn(x, theta):
    # (...,219) frames -> the same dance turned about y by theta (root rotation and translation)
    x = x.copy()
    Y = _yaw(theta)
    r0 = x[..., :9].reshape(*x.shape[:-1], 3, 3)
    x[..., :9] = (Y @ r0).reshape(*x.shape[:-1], 9)
    x[..., 216:] = x[..., 216:] @ Y.T
    return x


class _OneDance:
    """the smallest Windows stand-in for data.match_anchors: every sample is one window of a given dance."""

    def __init__(self, dance):
        self.paired, self.dance = [0], dance

    def pred_sample(self, s, rng, aug):
        return self.dance[:120], None, self.dance[120:140]


def _blend_predictor(dance, modes=3):
    from nonstop.model.networks import Predictor

    c = Config(d=32, heads=2, ff=64, z=16, bank=16, prior=2, seam=0, **{**SMALL, "modes": modes, "noise": 1}, blend=4.0)
    p = Predictor(c, False).eval()
    anchors, starts = windows.match_anchors(_OneDance(dance), modes, np.random.default_rng(0))
    with torch.no_grad():
        p.anchors.copy_(torch.as_tensor(anchors))
        p.starts.copy_(torch.as_tensor(starts))
    return p, anchors, starts


def test_blended_hypotheses_continue_a_past_that_is_their_own_start_exactly_whichever_way_it_faces():
    # an anchor cut from the same dance as the past: the offsets are 0, so the hypothesis is the dance's own future,
    # and it is, turned, for the same dance turned about y (anchors face +z at their start; the past's facing turns them)
    dance = rand_motion(1, 140)[0]
    dance[:, 216:] = np.cumsum(np.full((140, 3), 0.01), 0)
    p, anchors, starts = _blend_predictor(dance)
    R0 = starts[0, :9].reshape(3, 3)
    assert abs(R0[0, 2]) < 1e-5 and R0[2, 2] > 0  # the start faces +z
    music = torch.randn(1, 240, MUSIC_DIM)
    for theta in (0.0, 1.0, -2.5):
        x = _turn(dance, theta)
        past = torch.as_tensor(x[None, :120], dtype=torch.float32)
        vel = torch.cat([past[:, 1:2] - past[:, :1], past[:, 1:] - past[:, :-1]], 1)
        with torch.no_grad():
            hyp, cost = p.match(past, vel)
            drawn = p(past, music, noise=torch.zeros(1, 1))
        assert hyp.shape == (1, 3, 20, 219) and cost.shape == (1, 3)
        assert np.abs(hyp[0, 0].numpy() - x[120:]).max() < 1e-4
        assert float(cost.abs().max()) < 1e-6  # blending into one's own continuation costs nothing
        assert np.abs(drawn[0].numpy() - x[120:]).max() < 1e-4


def test_blended_hypotheses_start_from_the_past_and_end_near_the_anchors_poses():
    # a past from another dance: frame k is the anchor's pose plus the critically damped offset (weights
    # model.blend_weights); the offset's pose weight falls from 1 to near 0 within the step, its cost is positive
    from nonstop.model.networks import blend_weights

    dance = rand_motion(1, 140)[0]
    p, anchors, starts = _blend_predictor(dance, modes=1)
    other = torch.as_tensor(rand_motion(2, 120)[1:], dtype=torch.float32)  # yaw-free enough: check the body joints
    vel = torch.cat([other[:, 1:2] - other[:, :1], other[:, 1:] - other[:, :-1]], 1)
    with torch.no_grad():
        hyp, cost = p.match(other, vel)
    w = blend_weights(4.0)
    x0 = other[0, -1, 9:216].numpy() - starts[0, 9:216]
    v0 = vel[0, -4:].mean(0)[9:216].numpy() - starts[0, 216 + 9 :]
    want = anchors[0, :, 9:216] + w[:, :1] * x0 + w[:, 1:] * v0
    assert np.abs(hyp[0, 0, :, 9:216].numpy() - want).max() < 1e-5
    assert w[0, 0] > 0.9 and w[-1, 0] < 0.05 and w[0, 1] > 0.7  # x(1) ~ x0 + v0, x(20) ~ 0
    assert float(cost[0, 0]) > 0.1


def test_without_the_velocity_price_a_blend_costs_its_pose_distance_alone():
    import dataclasses

    from nonstop.model.networks import Predictor

    dance = rand_motion(1, 140)[0]
    q, anchors, starts = _blend_predictor(dance, modes=1)
    p = Predictor(dataclasses.replace(q.c, velocity_price=True), False).eval()
    p.load_state_dict(q.state_dict())
    other = torch.as_tensor(rand_motion(2, 120)[1:], dtype=torch.float32)
    vel = torch.cat([other[:, 1:2] - other[:, :1], other[:, 1:] - other[:, :-1]], 1)
    with torch.no_grad():
        (hp, cp), (hq, cq) = p.match(other, vel), q.match(other, vel)
    assert torch.equal(hp, hq)  # the same hypotheses: the blend carries the velocity over either way
    assert 0 < float(cq[0, 0]) < float(cp[0, 0])


def test_the_root_starts_with_the_pasts_step_and_the_logits_pay_for_a_different_travel():
    # two anchors with the same poses: one travels as the past does, one the other way. The root's first step is
    # (nearly) the past's for both (critically damped velocity offset, model.blend_weights(trans_blend)); by the end
    # of the step the offset has mostly gone, and the logits price the mismatch (trans_price x the pose price)
    from nonstop.model.networks import blend_weights

    dance = rand_motion(1, 140)[0]
    dance[:, 216:] = np.cumsum(np.tile([0.0, 0.0, 0.01], (140, 1)), 0)  # walks forward 0.6 m/s
    p, anchors, starts = _blend_predictor(dance, modes=2)
    with torch.no_grad():
        p.anchors[1, :, 216:] *= -1.0  # the second anchor walks backwards
    past = torch.as_tensor(dance[None, :120], dtype=torch.float32)
    vel = torch.cat([past[:, 1:2] - past[:, :1], past[:, 1:] - past[:, :-1]], 1)
    with torch.no_grad():
        hyp, cost = p.match(past, vel)
    root = torch.cat([past[:, -1:, 216:].expand(2, 1, 3), hyp[0, :, :, 216:]], 1)  # (2, 21, 3)
    step = root[:, 1:] - root[:, :-1]
    past_step = vel[0, -1, 216:]
    assert torch.allclose(step[0], past_step.expand(20, 3), atol=1e-6)  # the same travel: no offset
    w = blend_weights(p.c.trans_blend)[:, 1]
    assert (step[1, 0] - past_step).abs().max() < 0.1 * 0.02  # the first step keeps the past's (0.02 apart)
    last = past[0, -1, 216:]
    turned_back = last - (hyp[0, 0, :, 216:] - last)  # anchor 1's travel, turned to the past's facing
    want = turned_back + torch.as_tensor(w)[:, None] * (2 * past_step)  # offset: past step - (-past step)
    assert torch.allclose(hyp[0, 1, :, 216:], want, atol=1e-6)
    assert (step[1, -1] + past_step).abs().max() < 0.5 * 0.02  # by the last frame it mostly walks back
    assert float(cost[0, 1] - cost[0, 0]) > 0 and float(cost[0, 0]) < 1e-6
    std = p.vstats.std[[216, 218]]
    want = torch.nn.functional.softplus(p.cost_w[0].detach()) * p.c.trans_price * ((0.02 / std[1]) ** 2) / 2
    assert abs(float(cost[0, 1]) - float(want)) < 1e-4 * float(want)
