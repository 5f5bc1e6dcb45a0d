"""Evaluation rollouts from Python against `fgil.sim.run` in a loop: 8 rollouts of a circle
taught here, three rounds alternated in one process (this machine's speed drifts). Usage:
``.venv/bin/python python/tools/bench_rollouts.py`` (from the repository root)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import fgil

MODEL = Path(__file__).resolve().parents[2] / "assets" / "models" / "mlp" / "mlp.safetensors"
SEEDS = range(8)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        upper = Path(tmp) / "circle.mcap"
        fgil.sim.teach(upper, height_m=0.0, shape="circle", log_timing=False)

        def looped():
            return [
                fgil.sim.run(upper, model=MODEL, height_m=0.0, out_dir=Path(tmp) / str(s), seed=s, log_timing=False).summary
                for s in SEEDS
            ]

        def batched(threads: int):
            rollouts = [fgil.sim.Rollout(upper, height_m=0.0, seed=s) for s in SEEDS]
            return fgil.sim.run_batch(MODEL, rollouts, batch=len(rollouts) // threads, threads=threads)

        cases = (("fgil.sim.run x8", looped), ("run_batch, 1 thread", lambda: batched(1)), ("run_batch, 2 threads", lambda: batched(2)))
        for r in range(3):
            for name, f in cases:
                t0 = time.perf_counter()
                out = f()
                print(f"round {r} {name}: {time.perf_counter() - t0:.3f} s, mean IoU {sum(s.drawing.iou for s in out) / len(out):.4f}")


if __name__ == "__main__":
    main()
