"""Wall time of two commands, run in turn (A B A B ...), and the ratio A/B taken pair by pair:
pairing keeps the ratio meaningful on a machine whose speed drifts. Prints the median ratio
with its range. Usage::

    python3 python/tools/ab_ratio.py --pairs 10 --a "CMD A ..." --b "CMD B ..."

Each command is split as a shell splits words and run without a shell; its output is
discarded; a failing command stops the measurement.
"""

from __future__ import annotations

import argparse
import shlex
import statistics
import subprocess
import sys
import time


def wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="ab_ratio.py", description=__doc__.splitlines()[0])
    p.add_argument("--a", required=True, help="command A (the one measured)")
    p.add_argument("--b", required=True, help="command B (the baseline)")
    p.add_argument("--pairs", type=int, default=10, help="pairs timed after one warm-up pair")
    args = p.parse_args(argv)
    if args.pairs < 1:
        p.error("--pairs must be at least 1")
    a, b = shlex.split(args.a), shlex.split(args.b)
    wall(a), wall(b)  # warm-up: page cache, first-run costs
    ta, tb = [], []
    for _ in range(args.pairs):
        ta.append(wall(a))
        tb.append(wall(b))
    ratios = sorted(x / y for x, y in zip(ta, tb))
    print(f"A wall median {statistics.median(ta):.3f} s, B wall median {statistics.median(tb):.3f} s")
    print(f"A/B median {statistics.median(ratios):.3f} (range {ratios[0]:.3f}–{ratios[-1]:.3f}, {args.pairs} pairs)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
