"""The shipped MLP writing planned text beside the same text written from a direct teaching.

    .venv/bin/python python/tools/planned_vs_taught.py [--out out/planned] [--seeds 0,1]

For every (text, board height): a direct teaching (`fgil.sim.teach`, seed 0) and a plan
(`fgil.plan.text`, spin held; and spin free for the first row), each the upper layer of the
shipped MLP with and without the PID and of playback, over the run seeds; prints a markdown
table of mean IoU and Chamfer (docs/planner.md quotes it).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import fgil

ROOT = Path(__file__).resolve().parents[2]
MLP = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
#: Texts none of the study's drawings use, at a trained and the unseen height.
CASES = (("HELLO", 0.01), ("42", 0.0), ("FGIL", 0.02))


def upper_layers(out: Path, text: str, h: float, first: bool) -> dict[str, Path]:
    tag = f"{text}_h{round(h * 1e3)}mm"
    taught = out / f"{tag}_teach.mcap"
    fgil.sim.teach(taught, height_m=h, text=text, seed=0, log_timing=False)
    uppers = {"taught": taught, "planned": fgil.plan.text(text, height_m=h, out=out / f"{tag}_plan.mcap").path}
    if first:
        uppers["planned, free spin"] = fgil.plan.text(text, height_m=h, out=out / f"{tag}_free.mcap", free_spin=True).path
    return uppers


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("out/planned"))
    ap.add_argument("--seeds", default="0,1")
    args = ap.parse_args()
    seeds = [int(s) for s in args.seeds.split(",")]
    args.out.mkdir(parents=True, exist_ok=True)
    print("| text, h | upper layer | driver | IoU | Chamfer [mm] |\n|---|---|---|---:|---:|")
    for i, (text, h) in enumerate(CASES):
        for kind, upper in upper_layers(args.out, text, h, i == 0).items():
            for label, pid in (("MLP + PID", fgil.PidGains()), ("MLP", None), ("playback", "playback")):
                ious, chamfers = [], []
                for s in seeds:
                    run_dir = args.out / f"{upper.stem}_{label.replace(' ', '').replace('+', '_')}_s{s}"
                    if pid == "playback":
                        r = fgil.sim.playback(upper, height_m=h, out_dir=run_dir, seed=s, log_timing=False)
                    else:
                        r = fgil.sim.run(upper, model=MLP, height_m=h, out_dir=run_dir, settings=fgil.RunSettings(pid=pid), seed=s, log_timing=False)
                    ious.append(r.iou)
                    chamfers.append(r.chamfer_mm if r.chamfer_mm is not None else np.nan)
                print(f"| {text}, {h * 100:.0f} cm | {kind} | {label} | {np.mean(ious):.3f} | {np.nanmean(chamfers):.2f} |")


if __name__ == "__main__":
    main()
