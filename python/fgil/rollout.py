"""Closed-loop scoring of a weight file: short autonomous runs in the simulator.

One-step (teacher-forced) validation loss does not predict closed-loop quality (issue 9:
residual targets had the best one-step error and were unstable in closed loop), so
`fgil.train` can score its checkpoints by what they draw. A rollout set is a list of
direct-teaching records with their board heights; the score is the mean IoU and Chamfer
distance over them, with the PID the runtime uses by default.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import fgil
from fgil import _fgil, sim
from fgil._fgil import RobotProfile
from fgil.dataset import sha256_of_file

#: The runtime's default PID (Kp, Ki, Kd), the paper's comparison gains (from fgil-core).


@dataclass(frozen=True)
class RolloutCase:
    """One upper-layer record and the board height it is written at."""

    upper: Path
    height_m: float


@dataclass(frozen=True)
class RolloutScore:
    """Mean drawing metrics over a rollout set (IoU up is better, Chamfer down)."""

    iou: float
    chamfer_mm: float
    faults: int
    runs: int

    def as_dict(self) -> dict:
        return {"iou": self.iou, "chamfer_mm": self.chamfer_mm, "faults": self.faults, "runs": self.runs}


#: The default rollout set: drawings of our own, none of them in the study (`experiment`):
#: two of the dataset's shapes at its heights, and characters at all three heights, 1 cm
#: (never trained on) included. (kind, what, board height [m], character height [m])
ROLLOUT_SET = (
    ("shape", "circle-1", 0.0, 0.03),
    ("shape", "line-4", 0.02, 0.03),
    ("text", "E", 0.0, 0.03),
    ("text", "5", 0.01, 0.03),
    ("text", "H", 0.02, 0.03),
    ("text", "7", 0.01, 0.02),
)
#: A wider set of drawings of our own for choosing settings (never in the study nor in the
#: rollout set): new characters at every height, a training shape at the unseen 1 cm, and a
#: long line of small characters that spans more of the board than the training lines do.
VALIDATION_SET = (
    ("shape", "circle-2", 0.01, 0.03),
    ("text", "K", 0.0, 0.03),
    ("text", "8", 0.01, 0.03),
    ("text", "S", 0.02, 0.03),
    ("text", "W", 0.0, 0.03),
    ("text", "4", 0.02, 0.03),
    ("text", "HELLOWORLD", 0.01, 0.015),
)
#: Teaching seed of the validation set.
VALIDATION_TEACH_SEED = 11
#: Drawings, sizes and heights used for nothing but a check after a release's study (issue 9):
#: new characters, sizes 2–4 cm, board heights between the trained ones; run with other seeds.
CHECK_SET = (
    ("text", "Z", 0.005, 0.025),
    ("text", "9", 0.015, 0.025),
    ("text", "R", 0.0, 0.04),
    ("text", "MX", 0.02, 0.02),
    ("shape", "circle-1", 0.015, 0.03),
)
#: Teaching seed of the check set.
CHECK_TEACH_SEED = 23
#: The Chamfer distance counted for a run that laid no ink [mm] (about the board's half width).
NO_INK_CHAMFER_MM = 100.0
#: Teaching seed of the rollout set (the study's teachings use their own seeds).
ROLLOUT_TEACH_SEED = 7
#: The named sets of `python -m fgil.rollout`: (drawings, teaching seed).
SETS = {
    "rollout": (ROLLOUT_SET, ROLLOUT_TEACH_SEED),
    "validation": (VALIDATION_SET, VALIDATION_TEACH_SEED),
    "check": (CHECK_SET, CHECK_TEACH_SEED),
}


@functools.lru_cache(maxsize=1)
def _simulator_sha256() -> str:
    """The content of the code that makes the teachings (the native module: simulator, robot
    model and teacher): a rebuilt one may teach differently, so it keys the cache."""
    return sha256_of_file(Path(_fgil.__file__))


def _recipe(kind: str, what: str, height_m: float, char_m: float, seed: int, robot: str) -> dict:
    """Everything a cached teaching is computed from."""
    return {"kind": kind, "what": what, "height_m": height_m, "char_height_m": char_m, "seed": seed, "robot": robot, "fgil": fgil.__version__, "simulator_sha256": _simulator_sha256()}


def _cached(path: Path, index: Path, recipe: dict) -> bool:
    """Whether ``path`` is the teaching of ``recipe``, intact: its index names the recipe and
    the sha256 of its bytes. A replaced, edited, truncated or foreign entry is not (and is
    taught again); so is one whose index is missing or unreadable."""
    try:
        entry = json.loads(index.read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(entry, dict) or entry.get("recipe") != recipe or not path.is_file():
        return False
    return entry.get("sha256") == sha256_of_file(path)


def _teach_into(path: Path, index: Path, recipe: dict, robot: RobotProfile | None) -> None:
    """Teaches ``recipe`` under temporary names, then renames the record and its index into
    place: an interrupted teaching, or another training filling the same cache, never leaves
    a half record (and a record whose index lags is taught again, not trusted)."""
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mcap")
    args = {"text": recipe["what"]} if recipe["kind"] == "text" else {"shape": recipe["what"]}
    sim.teach(tmp, height_m=recipe["height_m"], char_height_m=recipe["char_height_m"], seed=recipe["seed"], log_timing=False, robot=robot, **args)
    tmp.with_suffix(".png").unlink(missing_ok=True)
    tmp_index = index.with_name(f".{index.name}.{os.getpid()}.tmp")
    tmp_index.write_text(json.dumps({"recipe": recipe, "sha256": sha256_of_file(tmp)}, indent=1))
    tmp.replace(path)
    tmp_index.replace(index)


def teach_cases(
    cache_dir: Path, drawings=ROLLOUT_SET, seed: int = ROLLOUT_TEACH_SEED, robot: RobotProfile | None = None
) -> list[RolloutCase]:
    """Direct teachings of ``drawings`` on the arm of ``robot`` (None: the default arm) in
    ``cache_dir`` (made once, reused), as a rollout set.

    An entry is keyed by the sha256 of its recipe (drawing, heights, seed, the simulator's own
    bytes) and reused only while its bytes hash as recorded in its index (``<entry>.json``):
    the scores it gives choose the kept checkpoint, so a replaced or damaged one is taught
    again, never trusted."""
    if cache_dir.exists() and not cache_dir.is_dir():
        raise fgil.ParameterError(f"rollout cache {cache_dir}: exists and is not a directory")
    cache_dir.mkdir(parents=True, exist_ok=True)
    cases = []
    for kind, what, height_m, char_m in drawings:
        recipe = _recipe(kind, what, height_m, char_m, seed, (robot or RobotProfile()).name)
        key = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()[:16]
        path = cache_dir / f"{kind}-{what}_h{round(height_m * 1000)}mm_c{round(char_m * 1000)}mm_s{seed}_{key}.mcap"
        index = path.with_suffix(".json")
        if path.exists() and not path.is_file():
            raise fgil.ParameterError(f"rollout cache entry {path}: is not a regular file; remove it")
        if not _cached(path, index, recipe):
            _teach_into(path, index, recipe, robot)
        cases.append(RolloutCase(path, height_m))
    return cases


def score(
    weights: Path,
    cases: list[RolloutCase],
    settings: sim.RunSettings | None = None,
    seeds: tuple[int, ...] = (0,),
    on_run=None,
    robot: RobotProfile | None = None,
) -> RolloutScore:
    """Runs ``weights`` on every case with every run seed and ``settings`` (None: the
    paper's, the default of `fgil.sim.run`) and averages what they drew;
    ``on_run(case, seed, iou, chamfer_mm)`` is called for each run, in order, once all have
    run. The runs are evaluation rollouts (`fgil.sim.run_batch`: no files, the network batched
    over the runs, two threads when there are two cores): the same scores as `fgil.sim.run`
    gives, bit for bit."""
    plan = [(c, seed) for c in cases for seed in seeds]
    rollouts = [sim.Rollout(c.upper, height_m=c.height_m, seed=seed, settings=settings) for c, seed in plan]
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    threads = 2 if cores >= 2 and len(rollouts) >= 2 else 1
    batch = min(32, max(1, math.ceil(len(rollouts) / threads)))
    summaries = sim.run_batch(weights, rollouts, batch=batch, threads=threads, robot=robot)
    ious, chamfers, faults = [], [], 0
    for (c, seed), s in zip(plan, summaries):
        iou, ch = s.drawing.iou, s.drawing.chamfer_mm
        # A run that drew nothing has no Chamfer distance: count it as the board's scale.
        chamfer = float(ch) if ch is not None and math.isfinite(ch) else NO_INK_CHAMFER_MM
        ious.append(iou)
        chamfers.append(chamfer)
        faults += s.run.fault is not None
        if on_run is not None:
            on_run(c, seed, iou, chamfer)
    n = len(ious)
    return RolloutScore(sum(ious) / n, sum(chamfers) / n, faults, n)


def default_cache() -> Path:
    """The rollout sets' teachings, kept between runs in the user's cache folder (never in a
    dataset or the working directory): ``$XDG_CACHE_HOME/fgil/rollout_uppers``."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base, "fgil", "rollout_uppers")


def _seeds(text: str) -> tuple[int, ...]:
    """``--seeds a,b,...``: run seeds, each an integer in 0..2^64-1, refused naming the flag."""
    try:
        seeds = tuple(int(x) for x in text.split(","))
    except ValueError:
        seeds = ()
    if not seeds or any(not 0 <= x < 2**64 for x in seeds):
        raise fgil.ParameterError(f"--seeds {text}: expected comma-separated run seeds, integers in 0..2^64-1 (e.g. 0,1)")
    return seeds


def main(argv: list[str] | None = None) -> int:
    """``python -m fgil.rollout --model M``: a weight file's closed-loop score on a named set."""
    p = argparse.ArgumentParser(prog="python -m fgil.rollout", description=main.__doc__)
    p.add_argument("--model", type=Path, required=True, help="weight file")
    p.add_argument("--set", choices=sorted(SETS), default="validation", help="drawings to score on")
    p.add_argument("--seeds", default="0,1", help="comma-separated run seeds (start pose, friction, board placement)")
    p.add_argument("--no-pid", action="store_true", help="without the PID around the network")
    p.add_argument("--cache", type=Path, default=default_cache(), help="where the set's teachings are kept (default: %(default)s)")
    args = p.parse_args(argv)
    try:
        seeds = _seeds(args.seeds)
        if not args.model.is_file():
            raise fgil.WeightsError(f"{args.model}: no such weight file")
        drawings, teach_seed = SETS[args.set]
        cases = teach_cases(args.cache, drawings, teach_seed)

        def show(c: RolloutCase, seed: int, iou: float, chamfer: float) -> None:
            print(f"{c.upper.stem:40s} seed {seed}: IoU {iou:.3f}  Chamfer {chamfer:6.2f} mm")

        settings = sim.RunSettings(pid=None) if args.no_pid else None
        s = score(args.model, cases, settings, seeds, show)
    except (ValueError, fgil.FgilError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. a read-only --cache: said, not a traceback
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"mean over {s.runs} runs: IoU {s.iou:.3f}  Chamfer {s.chamfer_mm:.2f} mm  faults {s.faults}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
