"""Native onnxruntime (Python, CPU) on the same graphs and step as the page: ms per generation step (batch 1).
python bench/native.py MODELS_DIR STEPS THREADS [CALLS] -> one JSON line {variant: ms_per_step}.

The step of each variant is the graphs src/model/generate.ts runs: baseline its predictor; the app variant in beat time
(manifest "beat_time") its tb and the chooser (a choice) and its rb. CALLS, a JSON object {variant: {graph file:
calls per step}} (bench/run.ts counts them in generate()'s loop), weighs each graph by how often a step runs it (in
beat time a choice is made once a unit and RefineBank runs only by a seam); without it each runs once a step."""
import json, sys, time
from pathlib import Path
import numpy as np
import onnxruntime as ort

models, steps, threads = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
calls = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
m = json.loads((models / "manifest.json").read_text())
opt = ort.SessionOptions()
opt.intra_op_num_threads = threads
opt.inter_op_num_threads = 1
sess = lambda f: ort.InferenceSession(str(models / f), opt, providers=["CPUExecutionProvider"])
codes, width = m["bank"]["codes"], m["bank"]["latent_width"]
bt = m.get("beat_time")
app = m.get("app_variant", "full")


def step_graphs(v):
    # variant -> [(graph file, feeds builder)] in the order a step runs them
    beat = bt is not None and v == app
    rb_f, tb_f = (bt.get("rb", m["rb"]), bt.get("tb", m["tb"])) if beat else (m["rb"], m["tb"])
    banks = bt.get("banks", {}).get("all", m["genres"]["all"]["banks"]) if beat else m["genres"]["all"]["banks"]
    blob = np.fromfile(models / banks, "<f4").reshape(3, codes, width)
    seed = np.fromfile(models / m["genres"]["all"]["seed"], "<f4").reshape(1, 120, 219)
    mdim = m["dims"].get("music_input", m["dims"]["music"])
    music = np.zeros((1, 240, mdim), np.float32)
    use = {"rb": True, "tb": True} if beat else m["variants"][v]
    pred_f = bt["chooser"] if beat else m["variants"][v]["predictor"]
    state = {}
    out = []
    if use["tb"]:
        out.append((tb_f, lambda: {"past": seed, "keys": blob[1], "values": blob[2]}, "prior"))

    def pred_feeds():
        feeds = {"motion": seed, "music": music}
        if m.get("noise") and not beat:
            feeds["noise"] = np.zeros((1, m["noise"]), np.float32)
        if use["tb"]:
            feeds["prior"] = state["prior"]
        return feeds

    out.append((pred_f, pred_feeds, "future"))
    if use["rb"]:
        win = np.concatenate([seed[:, 20:], seed[:, :20]], 1)
        out.append((rb_f, lambda: {"motion": win, "bank": blob[0]}, None))
    return out, state


out = {}
for v in ("baseline", app):
    graphs, state = step_graphs(v)
    sessions = {f: sess(f) for f, _, _ in graphs}
    weight = calls.get(v)  # None: each graph once a step

    def call(f, feeds, keep):
        y = sessions[f].run(None, feeds())[0]
        if keep:
            state[keep] = y

    per = {}
    for f, feeds, keep in graphs:
        for _ in range(5):
            call(f, feeds, keep)
        t0 = time.perf_counter()
        for _ in range(steps):
            call(f, feeds, keep)
        per[f] = 1000 * (time.perf_counter() - t0) / steps
    out[v] = sum(ms * (1.0 if weight is None else float(weight.get(f, 0.0))) for f, ms in per.items())
print(json.dumps(out))
