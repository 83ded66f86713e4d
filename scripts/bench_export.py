"""Latency per call of the exported actor on one CPU core: eager vs TorchScript vs torch.export vs ONNX Runtime.

Usage: python scripts/bench_export.py CHECKPOINT [--calls 2000]  (actor in every format + the whole pipeline)
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import torch

from trl_nav.io.export import DeployableActor, export_actor
from trl_nav.train.policy import load_actor


def timeit(fn, obs, calls: int) -> float:
    for _ in range(50):
        fn(obs)
    t0 = time.perf_counter()
    for _ in range(calls):
        fn(obs)
    return 1e6 * (time.perf_counter() - t0) / calls


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("checkpoint")
    ap.add_argument("--calls", type=int, default=2000)
    args = ap.parse_args()
    torch.set_num_threads(1)
    actor, cfg, _ = load_actor(args.checkpoint)
    eager = DeployableActor(actor.module, 64, cfg.env.history)
    obs = torch.rand(1, cfg.env.history * 66) * 4
    rows = {}
    with torch.no_grad(), tempfile.TemporaryDirectory() as tmp:
        rows["eager"] = timeit(eager, obs, args.calls)
        ts, _ = export_actor(args.checkpoint, "torchscript", Path(tmp) / "a.ts")
        rows["torchscript"] = timeit(torch.jit.load(str(ts)), obs, args.calls)
        pt2, _ = export_actor(args.checkpoint, "export", Path(tmp) / "a.pt2")
        rows["torch.export"] = timeit(torch.export.load(str(pt2)).module(), obs, args.calls)
        from trl_nav.io.export import export_pipeline

        pipe_path, _ = export_pipeline(args.checkpoint, Path(tmp) / "planner.ts")
        pipe = torch.jit.load(str(pipe_path))
        k = 10
        gen = torch.Generator().manual_seed(0)
        rel_pos = torch.rand(1, k, 2, generator=gen) * 4
        rel_vel = torch.randn(1, k, 2, generator=gen)
        mask = torch.ones(1, k, dtype=torch.bool)
        scan, goal, vel = obs[:, :64], obs[:, 64:66], torch.tensor([[0.5, 0.0]])
        rows["pipeline (APP + actor + SFM, TorchScript, 10 tracks)"] = timeit(
            lambda _: pipe(scan, goal, rel_pos, rel_vel, mask, vel), obs, args.calls)
        try:
            import onnxruntime as ort

            on, _ = export_actor(args.checkpoint, "onnx", Path(tmp) / "a.onnx")
            opts = ort.SessionOptions()
            opts.intra_op_num_threads = 1
            sess = ort.InferenceSession(str(on), opts)
            x = obs.numpy()
            rows["onnxruntime"] = timeit(lambda _: sess.run(None, {"obs": x}), obs, args.calls)
        except ImportError:
            pass
    print(f"actor latency, batch 1, 1 thread, torch {torch.__version__}")
    print("| runtime | µs / call | vs eager |")
    print("|---|---|---|")
    for k, v in rows.items():
        print(f"| {k} | {v:.1f} | {v / rows['eager']:.2f}x |")


if __name__ == "__main__":
    main()
