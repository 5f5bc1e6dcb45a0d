"""Closed-loop scoring of a weight file: short autonomous runs in the simulator.

One-step (teacher-forced) validation loss does not predict closed-loop quality (issue 9:
residual targets had the best one-step error and were unstable in closed loop), so
`fgil.train` can score its checkpoints by what they draw. A rollout set is a list of
direct-teaching records with their board heights; the score is the mean IoU and Chamfer
distance over them, with the PID the runtime uses by default.
"""

from __future__ import annotations

import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from fgil import sim

#: The runtime's default PID (Kp, Ki, Kd), the paper's comparison gains.
DEFAULT_PID = (2.0, 0.0, 0.2)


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
#: The Chamfer distance counted for a run that laid no ink [mm] (about the board's half width).
NO_INK_CHAMFER_MM = 100.0
#: Teaching seed of the rollout set (the study's teachings use their own seeds).
ROLLOUT_TEACH_SEED = 7


def teach_cases(cache_dir: Path, drawings=ROLLOUT_SET, seed: int = ROLLOUT_TEACH_SEED) -> list[RolloutCase]:
    """Direct teachings of ``drawings`` in ``cache_dir`` (made once, reused), as a rollout set."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    cases = []
    for kind, what, height_m, char_m in drawings:
        path = cache_dir / f"{kind}-{what}_h{round(height_m * 1000)}mm_c{round(char_m * 1000)}mm_s{seed}.mcap"
        if not path.is_file():
            # Taught under a temporary name and renamed: an interrupted teaching, or another
            # training filling the same cache, never leaves a half record that would be reused.
            tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.mcap")
            args = {"text": what} if kind == "text" else {"shape": what}
            sim.teach(tmp, height_m=height_m, char_height_m=char_m, seed=seed, log_timing=False, **args)
            tmp.with_suffix(".png").unlink(missing_ok=True)
            tmp.replace(path)
        cases.append(RolloutCase(path, height_m))
    return cases


def score(weights: Path, cases: list[RolloutCase], pid: tuple[float, float, float] | None = DEFAULT_PID) -> RolloutScore:
    """Runs ``weights`` on every case (seed 0, no timing log) and averages what they drew."""
    ious, chamfers, faults = [], [], 0
    with tempfile.TemporaryDirectory(prefix="fgil-rollout-") as tmp:
        for i, c in enumerate(cases):
            r = sim.run(c.upper, model=weights, height_m=c.height_m, out_dir=Path(tmp) / str(i), pid=pid, log_timing=False)
            ious.append(r.iou)
            ch = r.summary.get("chamfer_mm")
            # A run that drew nothing has no Chamfer distance: count it as the board's scale.
            chamfers.append(float(ch) if ch is not None and math.isfinite(ch) else NO_INK_CHAMFER_MM)
            faults += r.fault is not None
    n = len(cases)
    return RolloutScore(sum(ious) / n, sum(chamfers) / n, faults, n)
