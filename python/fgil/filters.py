"""Discrete-time first-order filters of the runtime (see `docs/core.md` for the equations).

Each filter is one block per channel: `step` takes one sample — a float (one channel) or an
array of shape (C,) (C channels, fixed by the first step) — and returns the filtered sample in
the same form. `filter` runs a whole signal (T,) or (T, C) from the current state. The
discretization is Tustin unless ``method`` says "backward_euler" or "forward_euler".
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fgil import _fgil


class _Filter:
    _kind = ""

    def __init__(
        self,
        *,
        dt_secs: float,
        cutoff_hz: float | None = None,
        cutoff_rad_s: float | None = None,
        method: str = "tustin",
    ) -> None:
        self._inner = _fgil.Filter(self._kind, dt_secs, cutoff_hz, cutoff_rad_s, method)

    def step(self, x: Any) -> Any:
        """One sample in (float or (C,)), one sample out."""
        return self._inner.step(x)

    def filter(self, signal: Any) -> np.ndarray:
        """A signal (T,) or (T, C) through the filter from its current state."""
        return self._inner.filter(signal)

    def reset(self) -> None:
        """Back to the initial state; the next sample primes it."""
        self._inner.reset()


class PseudoDifferentiator(_Filter):
    """Velocity from position, ``g·s/(s+g)``: ``PseudoDifferentiator(cutoff_hz=…, dt_secs=…)``.

    The first sample primes the filter (output 0 at rest), so a non-zero start is no step.
    """

    _kind = "pseudo_differentiator"


class LowPass(_Filter):
    """First-order low-pass ``g/(s+g)``: ``LowPass(cutoff_hz=…, dt_secs=…)`` (or ``cutoff_rad_s``)."""

    _kind = "low_pass"


def zero_phase_low_pass(
    signal: Any, *, dt_secs: float, cutoff_hz: float | None = None, cutoff_rad_s: float | None = None
) -> np.ndarray:
    """Forward–backward first-order low-pass along axis 0 of (T,) or (T, C): no phase lag,
    magnitude ``1/(1 + (ω/g)²)`` (−6 dB at the cutoff). Each pass starts at rest at its first
    sample. Used on the training data (the paper's 20 rad/s filter)."""
    return _fgil.zero_phase_low_pass(signal, dt_secs, cutoff_hz, cutoff_rad_s)


__all__ = ["PseudoDifferentiator", "LowPass", "zero_phase_low_pass"]
