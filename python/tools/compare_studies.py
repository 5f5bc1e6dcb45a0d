"""Two runs of the study (`fgil-sim experiment all --out A`, then with another setting into
B), the MLP's runs compared group by group: mean IoU, Chamfer and x RMSE of each, and how far
each run's IoU moved. What docs/benchmarks.md quotes for `--weights f16`. Usage::

    python3 python/tools/compare_studies.py A/results.json B/results.json
"""

from __future__ import annotations

import json
import statistics as st
import sys


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    a, b = (json.load(open(p)) for p in argv)
    if len(a) != len(b):
        print("the two studies have different runs", file=sys.stderr)
        return 1
    key = ("experiment", "drawing", "height_mm", "driver", "seed")
    groups: dict[tuple[str, str], list] = {}
    for x, y in zip(a, b):
        if tuple(x[k] for k in key) != tuple(y[k] for k in key):
            print(f"runs differ: {x['dir']} / {y['dir']}", file=sys.stderr)
            return 1
        if x["driver"].startswith(("mlp", "kp", "kd", "ki")):
            name = "the whole sweep" if x["experiment"] == "gains" else x["driver"]
            groups.setdefault((x["experiment"], name), []).append((x, y))

    def mean(pairs, field, i):
        return st.mean(p[i][field] for p in pairs if p[i][field] is not None)

    print("| experiment, driver | runs | IoU A | IoU B | mean |ΔIoU| | Chamfer A / B [mm] | x RMSE A / B [mm] |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for (exp, name), v in groups.items():
        d = st.mean(abs(x["iou"] - y["iou"]) for x, y in v)
        print(
            f"| {exp}, {name} | {len(v)} | {mean(v, 'iou', 0):.3f} | {mean(v, 'iou', 1):.3f} | {d:.3f} "
            f"| {mean(v, 'chamfer_mm', 0):.2f} / {mean(v, 'chamfer_mm', 1):.2f} "
            f"| {mean(v, 'x_rmse_mm', 0):.2f} / {mean(v, 'x_rmse_mm', 1):.2f} |"
        )
    every = [p for v in groups.values() for p in v]
    moved = [abs(x["iou"] - y["iou"]) for x, y in every]
    same = sum(1 for x, y in every if x["iou"] == y["iou"])
    print(f"\n{len(every)} runs: |ΔIoU| mean {st.mean(moved):.3f}, max {max(moved):.3f}; {same} unchanged")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
