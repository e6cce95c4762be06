"""How training's pick of a hypothesis would move, before any training: for random paired training windows, every
hypothesis of a predictor that blends into real futures (model.Predictor.match), and the one each rule picks.

    python -m research.pick_probe --config configs/ship.json --modes 256 --blend 8

The hypotheses hold no learned part, so this needs no checkpoint. Prints, per rule, the picked future's rotation
speed over the truth's (1 = the truth), its pose error over the motion std against the truth's future (a still pose
at the last past frame beside it) and its rotation acceleration (the truth's beside it). Rules: "cosine" (the
highest cosine of rotation velocities), "distance" (the nearest in pose and velocity: training's rule), "pose" (the
nearest in pose alone), "cost" (the lowest blend cost: what an untrained predictor draws most often).
"""

import argparse
import json

import numpy as np
import torch
import torch.nn.functional as F

from nonstop.model.networks import recentre
from nonstop.spec import ROT
from nonstop.train.train import TrainConfig, build_models, load_config, load_data, open_run


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="configs/ship.json")
    ap.add_argument("--modes", type=int, default=256)
    ap.add_argument("--blend", type=float, default=8.0)
    ap.add_argument("--windows", type=int, default=256)
    a = ap.parse_args()
    cfg = load_config(a.config)
    cfg["model"] = {**cfg.get("model", {}), "modes": a.modes, "blend": a.blend}
    cfg = TrainConfig.from_dict(cfg)
    run = open_run("runs/pick_probe")
    data = load_data(cfg, run)
    p = build_models(cfg, data, run.dev).preds["baseline"]
    mstd, vstd = p.mstats.std[:ROT], p.vstats.std[:ROT]
    rng = np.random.default_rng(5)
    rows, truth_speed, truth_acc, still = {}, [], [], []
    with torch.no_grad():
        for _ in range(a.windows // 32):
            past, _, fut, _ = data.win.pred_batch(rng, 32, steps=1)
            past, fut = torch.as_tensor(past).float(), torch.as_tensor(fut).float()
            local, tl = recentre(past, past[:, :1]), recentre(fut, past[:, :1])
            vel = torch.cat([local[:, 1:2] - local[:, :1], local[:, 1:] - local[:, :-1]], 1)
            hyp, cost = p.match(local, vel)
            own = torch.cat([local[:, None, -1:].expand(-1, hyp.shape[1], -1, -1), hyp], 2)
            true = torch.cat([local[:, -1:], tl], 1)
            va = (own.diff(dim=2)[..., :ROT] / vstd).flatten(2)
            vt = (true[:, None].diff(dim=2)[..., :ROT] / vstd).flatten(2)
            pose = ((hyp - tl[:, None])[..., :ROT] / mstd).pow(2).mean((-1, -2))
            picks = {
                "cosine": F.cosine_similarity(va, vt, dim=-1).argmax(1),
                "distance": (pose + (va - vt).pow(2).mean(-1)).argmin(1),
                "pose": pose.argmin(1),
                "cost": cost.argmin(1),
            }
            truth_speed.append(true.diff(dim=1)[..., :ROT].norm(dim=-1).mean(1))
            truth_acc.append(true.diff(dim=1)[..., :ROT].diff(dim=1).norm(dim=-1).mean(1))
            still.append(((local[:, -1:] - tl)[..., :ROT] / mstd).pow(2).mean((-1, -2)))
            for k, pk in picks.items():
                ch = own[torch.arange(len(pk)), pk]
                rows.setdefault(k, []).append(
                    torch.stack(
                        [
                            ch.diff(dim=1)[..., :ROT].norm(dim=-1).mean(1),
                            pose[torch.arange(len(pk)), pk],
                            ch.diff(dim=1)[..., :ROT].diff(dim=1).norm(dim=-1).mean(1),
                        ],
                        1,
                    )
                )
    ts = torch.cat(truth_speed).mean()
    out = {
        "modes": a.modes,
        "blend": a.blend,
        "windows": a.windows,
        "still_pose_error": float(torch.cat(still).mean()),
        "truth_acceleration": float(torch.cat(truth_acc).mean()),
    }
    for k, v in rows.items():
        v = torch.cat(v)
        out[k] = {
            "speed_ratio": round(float(v[:, 0].mean() / ts), 3),
            "pose_error": round(float(v[:, 1].mean()), 3),
            "acceleration": round(float(v[:, 2].mean()), 4),
        }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
