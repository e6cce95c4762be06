"""Generation through the app's own CLI for the evaluation: the Node CLI (`npm run generate`, src/model/cli.ts) on
the shipped ONNX graphs, its BVH read back into (T,219) frames, with a cache per manifest version."""

import hashlib
import json
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from nonstop.data.datasets import bvh as bvh_io
from nonstop.skeleton import JOINT_INDEX, NUM_JOINTS, OFFSETS
from nonstop.spec import ROT

REPO = Path(__file__).resolve().parents[3]


def read_bvh(path) -> np.ndarray:
    """A BVH on the SMPL joints (src/export/bvh.ts: any Euler channel order, cm or m) -> (N,219) canonical frames.

    Parsed by nonstop.data.datasets.bvh; the root position is the pelvis, so trans = position - offset_0.
    """
    b = bvh_io.read_bvh(path)
    unknown = [j for j in b.names if j not in JOINT_INDEX]
    if unknown or len(b.names) != NUM_JOINTS:
        raise ValueError(f"{path}: expected the {NUM_JOINTS} SMPL joints, got {len(b.names)} (unknown: {unknown[:5]})")
    ref = b.names.index("left_hip")
    scale = np.linalg.norm(b.offsets[ref]) / np.linalg.norm(OFFSETS[JOINT_INDEX["left_hip"]])  # file units per metre
    rots, poss = bvh_io.local_transforms(b)
    n = len(b.motion)
    rot = np.empty((n, NUM_JOINTS, 3, 3))
    for name, R in zip(b.names, rots):
        rot[:, JOINT_INDEX[name]] = R
    trans = poss[b.names.index("pelvis")] / scale - OFFSETS[0]
    return np.concatenate([rot.reshape(n, ROT), trans], 1)


def cli_command(
    song,
    variant: str,
    out_bvh,
    models=None,
    seed=None,
    start: float | None = None,
    frames: int | None = None,
    genre: str | None = None,
    features=None,
    take: int = 0,
) -> list[str]:
    """Arguments -> the `npm run generate` command line (src/model/cli.ts); song may be None with features+frames."""
    absolute = lambda p: str(Path(p).resolve())  # the CLI runs from the repository root
    cmd = (
        ["npm", "run", "-s", "generate", "--"]
        + ([absolute(song)] if song is not None else [])
        + ["--variant", variant, "--out", absolute(out_bvh), "--json", "--quiet"]
    )
    if features is not None:
        cmd += ["--features", absolute(features)]
    if models is not None:
        cmd += ["--models", str(Path(models).resolve())]
    # the Tang evaluation dances the Tang genres by tempo ("all", as models 0.8 did), not the CLI's Auto
    cmd += ["--genre", genre or "all"]
    if seed is not None:
        cmd += ["--seed", absolute(seed)]
    if start is not None:
        cmd += ["--start", f"{start:.6f}"]
    if frames is not None:
        cmd += ["--frames", str(int(frames))]
    if take:
        cmd += ["--take", str(int(take))]
    return cmd


def generate(song, variant: str, workdir, models=None, return_summary: bool = False, **kw):
    """One CLI call -> (N,219) frames read back from the BVH it writes [, the CLI's --json summary].
    Raises with the CLI's own message on failure."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    bvh = workdir / f"{Path(song if song is not None else kw.get('features')).stem}_{variant}.bvh"
    cmd = cli_command(song, variant, bvh, models=models, **kw)
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr.strip()[-2000:]}")
    x = read_bvh(bvh)
    try:
        summary = json.loads(r.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        summary = None
    if summary and int(summary.get("frames", len(x))) != len(x):
        raise ValueError(f"{bvh}: {len(x)} frames, but the CLI reported {summary['frames']}")
    return (x, summary) if return_summary else x


class Generator:
    """Runs the CLI once per (song, variant, segment), caching what it reads back under `cache` (.npy). The paper
    protocol seeds each segment with its ground truth (the CLI's --seed/--start/--frames)."""

    def __init__(self, models, cache, log=print):
        self.models, self.cache, self.log = Path(models), Path(cache), log
        self.calls, self.seconds = 0, 0.0

    def __call__(self, song, variant, genre=None, seed=None, start=None, frames=None, tag="", features=None, take=0):
        """-> (N,219) frames. Without a seed: the whole song, or its first `frames` (from its features); take N
        (CLI --take) dances it another way (take 0: the key of earlier runs' cache)."""
        feats = features if features is not None and Path(features).exists() else None
        mode = "song" if seed is None else "seeded"
        tag = f"{tag}_take{int(take)}" if take else tag
        if feats is not None:  # features recomputed (another beat tracker, say) are another dance: another key
            tag = f"{tag}_f{hashlib.sha1(Path(feats).read_bytes()).hexdigest()[:10]}"
        hit = self.cache / f"{Path(song).stem}__{variant}__{tag}__{mode}.npy"
        if hit.exists():
            return np.load(hit).astype(np.float64)
        t0 = time.time()
        with tempfile.TemporaryDirectory() as tmp:
            if seed is not None:
                np.save(Path(tmp) / "seed.npy", np.asarray(seed, np.float32))
                x = generate(
                    None if feats else song,
                    variant,
                    tmp,
                    models=self.models,
                    genre=genre,
                    seed=Path(tmp) / "seed.npy",
                    start=start,
                    frames=frames,
                    features=feats,
                    take=take,
                )
            elif feats is not None:  # the song (or its first `frames`) from its precomputed features
                n = int(np.load(feats, mmap_mode="r").shape[0])
                x = generate(
                    None,
                    variant,
                    tmp,
                    models=self.models,
                    genre=genre,
                    features=feats,
                    frames=min(int(frames), n) if frames else n,
                    take=take,
                )
            else:
                x = generate(song, variant, tmp, models=self.models, genre=genre, take=take)
        self.calls += 1
        self.seconds += time.time() - t0
        self.cache.mkdir(parents=True, exist_ok=True)
        x = x.astype(np.float32)  # score exactly what the cache holds, so a rerun from cache gives the same numbers
        np.save(hit, x)
        return x.astype(np.float64)


def stretched(song, tempo: float, seconds: float, folder) -> tuple[Path, Path]:
    """ffmpeg atempo (pitch kept): the first `seconds` of the song played at `tempo` x -> (folder/<stem>_x<tempo>.wav,
    its features folder/<stem>_x<tempo>.npy by `npm run features`); both reused when already there."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{Path(song).stem}_x{tempo:.2f}_{seconds:.0f}s"
    wav, npy = folder / f"{stem}.wav", folder / f"{stem}.npy"
    if not wav.exists():
        tmp = folder / f"{stem}.part.wav"
        cmd = ["ffmpeg", "-v", "error", "-y", "-t", f"{seconds * tempo:.3f}", "-i", str(song)]
        cmd += ["-filter:a", f"atempo={tempo}", "-ac", "1", "-ar", "44100", str(tmp)]
        r = subprocess.run(cmd, capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"{song}: ffmpeg could not play it at {tempo}x: {r.stderr[-500:]}")
        tmp.rename(wav)
    if not npy.exists():
        features_of(wav, npy)
    return wav, npy


def features_of(wav, npy) -> Path:
    """a song -> its features at npy by `npm run features` (the app's own); an error with its output if it fails."""
    cmd = ["npm", "run", "-s", "features", "--", str(Path(wav).resolve()), "--out", str(Path(npy).resolve())]
    r = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True)
    if r.returncode != 0 or not Path(npy).exists():
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr.strip()[-2000:]}")
    return Path(npy)


# ---------------------------------------------------------------- the chooser's probabilities (music share)
#
# A chooser's probabilities over its options at one step are read from the shipped predictor graph through
# onnxruntime. Hook: a graph with an output named "probs" (or "logits", softmaxed here) is read as it is; models
# 0.7.0 have neither, so the hook exposes their choice softmax (the Softmax whose output feeds the CumSum that draws
# an anchor with the step's noise) as an extra output of a copy held in memory. Nothing is written to models/.

CHOICE_OUTPUTS = ("probs", "logits")


def choice_tensor(graph) -> tuple[str, str] | None:
    """onnx GraphProto -> (tensor name, "probs" | "logits") of the chooser's distribution over its options: an
    output named probs/logits, else a Softmax output that feeds a CumSum (the draw); None without one."""
    outs = {o.name for o in graph.output}
    for k in CHOICE_OUTPUTS:
        if k in outs:
            return k, k
    cumsum_inputs = {i for n in graph.node if n.op_type == "CumSum" for i in n.input}
    soft = [n.output[0] for n in graph.node if n.op_type == "Softmax" and n.output[0] in cumsum_inputs]
    return (soft[0], "probs") if len(soft) == 1 else None


class ChoiceProbe:
    """models dir + variant -> callable (past (N,120,219) recentred world frames, music (N,240,music_input), genre)
    -> (N, M) the predictor's choice probabilities (tb/full: the prior from tb.onnx on the genre's bank, as the app
    feeds it); raises ValueError naming the graph when it has no choice tensor."""

    def __init__(self, models, manifest: dict, variant: str):
        import onnx  # heavy: onnx and onnxruntime only when a graph's choice is probed
        import onnxruntime as ort  # heavy: as onnx

        self.models, self.manifest, self.variant = Path(models), manifest, variant
        v = manifest["variants"][variant]
        path = self.models / v["predictor"]
        g = onnx.load(str(path))
        found = choice_tensor(g.graph)
        if found is None:
            raise ValueError(f"{path}: no probs/logits output and no Softmax feeding a CumSum (no choice to read)")
        self.tensor, self.kind = found
        if self.tensor not in {o.name for o in g.graph.output}:
            g.graph.output.append(onnx.helper.make_tensor_value_info(self.tensor, onnx.TensorProto.FLOAT, None))
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        self.pred = ort.InferenceSession(g.SerializeToString(), opts, providers=["CPUExecutionProvider"])
        self.inputs = {i.name: i for i in self.pred.get_inputs()}
        self.tb = (
            ort.InferenceSession(str(self.models / manifest["tb"]), opts, providers=["CPUExecutionProvider"])
            if v.get("tb")
            else None
        )
        self.source = f"{path.name}:{self.tensor}"

    def bank(self, genre: str):
        # genre -> (keys, values) (codes, latent_width) float32 of banks/<genre>.bin (bank ++ keys ++ values, export.py)
        bank = self.manifest["bank"]
        blob = np.fromfile(self.models / self.manifest["genres"][genre]["banks"], "<f4").reshape(
            3, int(bank["codes"]), int(bank["latent_width"])
        )
        return blob[1], blob[2]

    def __call__(self, past, music, genre: str) -> np.ndarray:
        past, music = np.asarray(past, np.float32), np.asarray(music, np.float32)
        feeds = {"motion": past, "music": music}
        if self.tb is not None:
            keys, values = self.bank(genre)
            feeds["prior"] = self.tb.run(["prior"], {"past": past, "keys": keys, "values": values})[0]
        if "noise" in self.inputs:  # the draw comes after the probabilities: any noise gives the same ones
            feeds["noise"] = np.zeros((len(past), int(self.manifest.get("noise", 1))), np.float32)
        out = np.asarray(self.pred.run([self.tensor], feeds)[0], np.float64)
        out = out.reshape(len(past), -1)
        if self.kind == "logits":
            out = np.exp(out - out.max(-1, keepdims=True))
            out /= out.sum(-1, keepdims=True)
        return out


def choice_hook(models, manifest: dict, variant: str):
    """The default model-specific hook: models dir, manifest, variant -> (probe, None), or (None, why) where there is
    no choice to read. A probe is called probe(past (N,120,219), music (N,240,D), genre) -> (N, M) probabilities;
    the music is the song's frame-time music input [t - 2 s, t + 2 s) (evaluate.choice_inputs). A chooser with
    another music input (the beat-time chooser of manifest "beat_time", music in beat time) needs its own hook
    (evaluate(..., hook=...)); until one is written its variant reads n/a here rather than a wrong number."""
    bt = manifest.get("beat_time")
    if bt and variant == manifest.get("app_variant"):
        return None, f"{bt.get('chooser', 'chooser.onnx')}: a beat-time chooser (music in beat time) needs its own hook"
    try:
        return ChoiceProbe(models, manifest, variant), None
    except (ValueError, KeyError) as e:
        return None, str(e)
