"""The training ablation table of docs/results.md, from runs already made.

For each ``NAME=RUN_DIR:STUDY_DIR`` argument: the kept epoch and its closed-loop score on the
rollout set (RUN_DIR/metrics.json, from ``python -m fgil.train``), and from STUDY_DIR (the
output of ``fgil-sim experiment generalize`` and ``compare`` into the same directory, or two
directories joined by ``+``) the generalization totals without/with PID, the total Chamfer
with PID, and the circle's IoU with PID in the comparison.
Usage: python python/tools/ablation_table.py "default=runs/mlp:out/abl/default" ...
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def study_rows(dirs: str) -> list[dict]:
    rows: list[dict] = []
    for d in dirs.split("+"):
        rows += json.loads((Path(d) / "results.json").read_text())
    return rows


def mean_std(rows: list[dict], key: str, **where) -> str:
    v = [r[key] for r in rows if all(r.get(k) == w for k, w in where.items()) and r.get(key) is not None]
    return f"{np.mean(v):.3f} ± {np.std(v):.3f}" if v else "–"


def row(name: str, run_dir: str, study: str) -> str:
    m = json.loads((Path(run_dir) / "metrics.json").read_text())
    kept = m.get("kept", {})
    rs = study_rows(study)
    g = {"experiment": "generalize"}
    return (
        f"| {name} | {m['best_epoch']} / {m['epochs_run']} | {kept.get('rollout_iou', float('nan')):.3f} | {m['best_val_loss']:.5f} "
        f"| {mean_std(rs, 'iou', driver='mlp', **g)} | {mean_std(rs, 'iou', driver='mlp_pid', **g)} "
        f"| {mean_std(rs, 'chamfer_mm', driver='mlp_pid', **g)} "
        f"| {mean_std(rs, 'iou', experiment='compare', drawing='circle', driver='mlp_pid')} |"
    )


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    print("| variant | kept / run epochs | rollout IoU (kept) | best val MSE | generalization IoU without PID | with PID | Chamfer with PID [mm] | circle IoU, MLP + PID |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    for a in argv:
        name, rest = a.split("=", 1)
        run_dir, study = rest.split(":", 1)
        print(row(name, run_dir, study))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
