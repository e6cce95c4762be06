"""Native onnxruntime (Python, CPU) on the same graphs and step as the page: ms per generation step (batch 1).
python bench/native.py MODELS_DIR STEPS THREADS -> one JSON line {variant: ms_per_step}."""
import json, sys, time
from pathlib import Path
import numpy as np
import onnxruntime as ort

models, steps, threads = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
m = json.loads((models / "manifest.json").read_text())
opt = ort.SessionOptions()
opt.intra_op_num_threads = threads
opt.inter_op_num_threads = 1
sess = lambda f: ort.InferenceSession(str(models / f), opt, providers=["CPUExecutionProvider"])
N, Z = m["N"], m["Z"]
blob = np.fromfile(models / m["genres"]["all"]["banks"], "<f4").reshape(3, N, Z)
seed = np.fromfile(models / m["genres"]["all"]["seed"], "<f4").reshape(1, 120, 219)
music = np.tile(np.asarray(m["feature_norm"]["mean"], np.float32), (1, 240, 1))
rb, tb = sess(m["rb"]), sess(m["tb"])
out = {}
for v in ("baseline", "full"):
    pred = sess(m["variants"][v]["predictor"])
    use = m["variants"][v]
    def step():
        feeds = {"motion": seed, "music": music}
        if m.get("noise"):
            feeds["noise"] = np.zeros((1, m["noise"]), np.float32)
        if use["tb"]:
            feeds["prior"] = tb.run(None, {"past": seed, "keys": blob[1], "values": blob[2]})[0]
        fut = pred.run(None, feeds)[0]
        if use["rb"]:
            win = np.concatenate([seed[:, 20:], fut], 1)
            rb.run(None, {"motion": win, "bank": blob[0]})
    for _ in range(5):
        step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    out[v] = 1000 * (time.perf_counter() - t0) / steps
print(json.dumps(out))
