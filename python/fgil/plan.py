"""Write any text without a teaching: the planned upper layer (crates/fgil-plan, docs/planner.md).

``fgil.plan.text("HELLO 42", height_m=0.01, out="plan.mcap")`` lays the text out in the stroke
font, times a nib path (hover, press, write, lift) under speed and acceleration limits, solves
the joint angles by QP inverse kinematics at every network step and writes an upper-layer
record; ``fgil.sim.run(plan.path, model=..., height_m=0.01, out_dir=...)`` then writes it with
the network, as from a teaching. Text the arm cannot reach raises ``ParameterError`` naming the
character and where it is, before anything is written.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from fgil import _fgil


@dataclass(frozen=True)
class Plan:
    """A planned text written to ``path``."""

    #: The upper-layer record (MCAP).
    path: Path
    #: Duration of the writing [s].
    secs: float
    #: Control ticks (2 ms).
    ticks: int
    #: Largest distance of the nib from the planned path at the solved network steps [m].
    max_ik_error_m: float


def text(
    text: str,
    *,
    height_m: float,
    out: str | os.PathLike[str],
    char_height_m: float = _fgil.DEFAULT_CHAR_HEIGHT_M,
    speed_m_s: float | None = None,
    free_spin: bool = False,
    robot: _fgil.RobotProfile | None = None,
) -> Plan:
    """Plans ``text`` (characters ``char_height_m`` high) on the board at ``height_m`` and
    writes it to ``out`` (``.mcap``; its folder is made once the text is planned). ``speed_m_s``: writing speed (default: the
    demonstrations'); ``free_spin``: leave the hand's spin about the pen free (by default it is
    held, as in every demonstration); ``robot``: the arm (a `fgil.RobotProfile`; None: the
    default arm)."""
    if robot is not None and not isinstance(robot, _fgil.RobotProfile):
        raise _fgil.ParameterError(f"robot = {robot!r}: must be a fgil.RobotProfile or None")
    path, secs, ticks, err = _fgil.plan_text(text, height_m, Path(out), char_height_m, speed_m_s, free_spin, robot)
    return Plan(path=Path(path), secs=secs, ticks=ticks, max_ik_error_m=err)
