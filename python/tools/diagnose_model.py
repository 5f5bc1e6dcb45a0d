"""Why does a trained lower layer follow (or not follow) its upper layer? Three numbers per model:

1. teacher-forced one-step error of the command angle θ^cmd_{k+1} on the validation trials,
   next to how far the command moves per step (a model that copies the state has an error
   about as large as the motion);
2. the sensitivity of the command to the upper-layer input, ∂θ^cmd/∂θ^upper (diagonal, per
   DOF, finite differences at the validation states): the PID's correction u reaches the
   command scaled by this, so the loop gain of the PID is about Kp × sensitivity;
3. the sensitivity to the current angle, ∂θ^cmd/∂θ;
4. the same for a baseline fitted in closed form: linear least squares from the 35 inputs to
   θ^cmd on the training pairs (no noise), and the "copy the state" predictor θ^cmd = θ_k.

Usage: .venv/bin/python python/tools/diagnose_model.py --data DIR --model FILE [--json OUT]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import fgil
from fgil.dataset import DatasetConfig, build_sequences, read_manifest


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--model", type=Path, required=True)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    policy = fgil.Policy.load(args.model)
    train, val, _ = read_manifest(args.data)
    seqs = build_sequences(val, DatasetConfig(shifts=1))
    x, y = seqs.pairs()
    xt, yt = build_sequences(train, DatasetConfig()).pairs()
    d = 7
    pred = policy.predict(x)
    step_err = np.abs(pred[:, 3 * d : 4 * d] - y[:, 3 * d : 4 * d]).mean(axis=0)
    motion = np.abs(y[:, 3 * d : 4 * d] - x[:, :d]).mean(axis=0)
    rng = np.random.default_rng(0)
    rows = x[rng.choice(len(x), size=min(200, len(x)), replace=False)]
    h = 1e-2

    def sens(col0: int) -> np.ndarray:
        out = np.zeros(d)
        for j in range(d):
            dx = np.zeros(x.shape[1], np.float32)
            dx[col0 + j] = h
            out[j] = np.mean((policy.predict(rows + dx)[:, 3 * d + j] - policy.predict(rows - dx)[:, 3 * d + j]) / (2 * h))
        return out

    w, *_ = np.linalg.lstsq(np.c_[xt, np.ones(len(xt))], yt[:, 3 * d : 4 * d], rcond=None)
    lin = np.c_[x, np.ones(len(x))] @ w
    r5 = lambda a: [round(float(v), 5) for v in a]  # noqa: E731
    report = {
        "model": str(args.model),
        "best_epoch": policy.metadata.get("training", {}).get("best_epoch"),
        "one_step_cmd_error_rad": [round(float(v), 5) for v in step_err],
        "cmd_motion_per_step_rad": [round(float(v), 5) for v in motion],
        "d_cmd_d_upper": [round(float(v), 3) for v in sens(3 * d)],
        "d_cmd_d_theta": [round(float(v), 3) for v in sens(0)],
        "linear_one_step_cmd_error_rad": r5(np.abs(lin - y[:, 3 * d : 4 * d]).mean(axis=0)),
        "copy_state_cmd_error_rad": r5(np.abs(x[:, :d] - y[:, 3 * d : 4 * d]).mean(axis=0)),
        "linear_d_cmd_d_upper": [round(float(v), 3) for v in np.diag(w[3 * d : 4 * d])],
        "linear_d_cmd_d_theta": [round(float(v), 3) for v in np.diag(w[:d])],
    }
    print(json.dumps(report, indent=2))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
