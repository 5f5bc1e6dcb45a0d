#!/usr/bin/env python3
"""The ceiling of the study's scores (issue 26, item 1): how well one teaching matches
another of the same drawing by the same simulated operator, a different seed.

For each drawing and board height of the study's comparison and generalization sets, the
study's own teaching (its seed, `teach_seed` in crates/fgil-study/src/experiment.rs) is the
reference, as in the study. Scored against it: ``--pairs`` more teachings of the same drawing
by the same simulated operator with other seeds (its variation: ±3 mm placement, ±8 % size,
±15 % speed, ±20 % pressing), and the shipped MLP + PID run on the reference (what the study
scores). Each by the study's IoU, Chamfer and ink coverage (``fgil.sim.compare_ink``) and by an
*aligned* IoU: the best IoU over shifts of ±6 mm and sizes of ±10 % of the drawn ink, rasters
of the nib's 2 mm width at 0.25 mm as the study's (numpy here, not the study's code). Prints
Markdown tables; writes ``--out``'s ``ceiling.json``.

    .venv/bin/python python/tools/teacher_ceiling.py --out runs/ceiling
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import sys
from pathlib import Path

import numpy as np
from scipy import ndimage, signal

import fgil
import fgil.sim

#: The study's raster (crates/fgil-study/src/metrics.rs): 0.25 mm pixels, the nib 2 mm wide.
PIXEL_M, NIB_M = 0.25e-3, 2e-3
#: The aligned IoU's search: shifts up to this far, sizes in this range.
SHIFT_M, SIZES = 6e-3, np.linspace(0.90, 1.10, 21)

#: The study's drawings (crates/fgil-study/src/experiment.rs): key, text or shape, character
#: height [m], and their order there (for the teaching's seed).
ITEMS = [
    ("circle", None, "circle", 0.03),
    ("A", "A", None, 0.03),
    ("B", "B", None, 0.03),
    ("2", "2", None, 0.03),
    ("3", "3", None, 0.03),
    ("ABCDx4", "ABCDABCDABCDABCD", None, 0.015),
]
#: Where each experiment draws them: (experiment, drawing keys, heights [mm]).
SETS = [("compare", ["circle", "A", "B"], [0]), ("generalize", ["2", "3", "ABCDx4"], [0, 10, 20])]


def teach_seed(key: str, h_mm: int) -> int:
    """The seed of the study's teaching of ``key`` at ``h_mm`` (the study's own formula)."""
    i = [k for k, *_ in ITEMS].index(key)
    return 1000 + 10 * i + h_mm // 10


def teaching(out: Path, key: str, h_mm: int, seed: int, robot: fgil.RobotProfile) -> Path:
    """The teaching of ``key`` at ``h_mm`` with ``seed`` on ``robot`` (kept: a rerun reuses it)."""
    path = out / f"{robot.name}_{key}_h{h_mm}mm_seed{seed}.mcap"
    if not path.exists():
        _, text, shape, char_height_m = next(i for i in ITEMS if i[0] == key)
        fgil.sim.teach(path, height_m=h_mm * 1e-3, text=text, shape=shape, char_height_m=char_height_m, seed=seed, log_timing=False, robot=robot)
    return path


def ink_xy(path: Path) -> np.ndarray:
    """The ink points of a log, world (x, y) [m]."""
    return fgil.load_trial(path)["ink_position_m"][:, :2]


def raster(p: np.ndarray, lo: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Pixels within half the nib's width of a point."""
    hit = np.zeros(shape, bool)
    ij = np.round((p - lo) / PIXEL_M).astype(int)
    ok = (ij >= 0).all(1) & (ij[:, 0] < shape[0]) & (ij[:, 1] < shape[1])
    hit[ij[ok, 0], ij[ok, 1]] = True
    return ndimage.distance_transform_edt(~hit) * PIXEL_M <= NIB_M / 2


def aligned_iou(drawn: np.ndarray, ref: np.ndarray) -> float:
    """The best IoU of ``drawn`` over shifts and sizes about its centroid, against ``ref``."""
    if len(drawn) == 0 or len(ref) == 0:
        return 0.0
    margin = SHIFT_M + NIB_M + 0.1 * np.ptp(np.vstack([drawn, ref]), axis=0).max()
    lo = np.minimum(drawn.min(0), ref.min(0)) - margin
    shape = tuple(np.ceil((np.maximum(drawn.max(0), ref.max(0)) + margin - lo) / PIXEL_M).astype(int) + 1)
    b = raster(ref, lo, shape).astype(float)
    k = int(SHIFT_M / PIXEL_M)
    best, c = 0.0, drawn.mean(0)
    for size in SIZES:
        a = raster(c + size * (drawn - c), lo, shape).astype(float)
        inter = signal.fftconvolve(b, a[::-1, ::-1], mode="full")  # inter[shift] = Σ b·a(shifted)
        oy, ox = a.shape[0] - 1, a.shape[1] - 1
        window = np.round(inter[oy - k : oy + k + 1, ox - k : ox + k + 1])
        union = a.sum() + b.sum() - window
        best = max(best, float((window / union).max()))
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="working folder (teachings kept; ceiling.json)")
    ap.add_argument("--pairs", type=int, default=3, help="other teachings per case (default 3)")
    ap.add_argument("--robot", default=fgil._fgil.DEFAULT_ROBOT, help="the arm: a built-in profile's name or a folder (default: %(default)s)")
    ap.add_argument("--model", type=Path, help="the MLP's weight file (default: the shipped MLP; another arm needs its own)")
    a = ap.parse_args()
    if not 1 <= a.pairs <= 20:
        ap.error(f"--pairs {a.pairs}: 1 to 20")
    robot = fgil.RobotProfile(a.robot)
    a.out.mkdir(parents=True, exist_ok=True)
    model = a.model or Path(__file__).resolve().parents[2] / "assets" / "models" / "mlp" / "mlp.safetensors"
    model_key = hashlib.sha256(model.read_bytes()).hexdigest()[:12]  # a cached run is this model's
    rows = []
    for experiment, keys, heights in SETS:
        for key in keys:
            for h in heights:
                ref = teaching(a.out, key, h, teach_seed(key, h), robot)
                drawn = {f"teacher {j}": teaching(a.out, key, h, 7000 + 100 * j + teach_seed(key, h), robot) for j in range(a.pairs)}
                run_dir = a.out / "mlp_pid" / f"{robot.name}_{key}_h{h}mm_{model_key}"
                if not (run_dir / "run.mcap").exists():
                    fgil.sim.run(ref, model=model, height_m=h * 1e-3, out_dir=run_dir, log_timing=False, robot=robot)
                drawn["mlp_pid"] = run_dir / "run.mcap"
                for who, path in drawn.items():
                    m = fgil.sim.compare_ink(path, ref)
                    rows.append({"experiment": experiment, "drawing": key, "height_mm": h, "who": who.split()[0], "iou": m.iou, "chamfer_mm": m.chamfer_mm, "ink_coverage": m.ink_coverage, "aligned_iou": aligned_iou(ink_xy(path), ink_xy(ref))})
    for who in ("teacher", "mlp_pid"):
        table(rows, who)
    tmp = a.out / f".ceiling.json.{os.getpid()}"
    tmp.write_text(json.dumps({"pairs": a.pairs, "rows": rows}, indent=1))
    tmp.replace(a.out / "ceiling.json")
    return 0


def table(rows: list[dict], who: str) -> None:
    """The Markdown table of ``who``'s rows (mean ± std over pairs or seeds)."""
    print(f"\n{who}:\n\n| experiment | drawing | h [mm] | IoU | aligned IoU | Chamfer [mm] | coverage |\n|---|---|---:|---:|---:|---:|---:|")
    rows = [r for r in rows if r["who"] == who]

    def cell(v: list) -> str:
        v = [x for x in v if x is not None]  # Chamfer: None when a drawing has no ink
        return f"{statistics.mean(v):.3f} ± {statistics.pstdev(v):.3f}" if v else "—"

    for experiment, keys, heights in SETS:
        for key in keys:
            for h in heights:
                r = [x for x in rows if (x["experiment"], x["drawing"], x["height_mm"]) == (experiment, key, h)]
                print(f"| {experiment} | {key} | {h} | {cell([x['iou'] for x in r])} | {cell([x['aligned_iou'] for x in r])} | {cell([x['chamfer_mm'] for x in r])} | {cell([x['ink_coverage'] for x in r])} |")
        r = [x for x in rows if x["experiment"] == experiment]
        print(f"| {experiment} | **all** | | **{cell([x['iou'] for x in r])}** | **{cell([x['aligned_iou'] for x in r])}** | **{cell([x['chamfer_mm'] for x in r])}** | **{cell([x['ink_coverage'] for x in r])}** |")


if __name__ == "__main__":
    sys.exit(main())
