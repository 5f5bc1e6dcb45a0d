"""The paper's PID around the memoryless network (eq. 1), discretized (see `docs/core.md`)::

    e_{k+1} = θ_{k+1} − θ̂_{k+1}
    I_{k+1} = I_k + (Δt/2)(e_{k+1} + e_k)                 (trapezoidal)
    u_{k+1} = Kp·e_{k+1} + Kd·(θ̇_{k+1} − θ̂̇_{k+1}) + Ki·I_{k+1}
    u̇_{k+1} = pseudo-derivative of u (cutoff 0.3 Hz, Tustin)
"""

from __future__ import annotations

from typing import Any

from fgil import _fgil


class NnPid:
    """``NnPid(kp=2.0, ki=0.0, kd=0.2, dt_secs=0.02, derivative_cutoff_hz=0.3)``: equal gains
    on every DOF; the DOF count is fixed by the first `step`."""

    def __init__(
        self,
        *,
        kp: float = _fgil.PAPER_PID_GAINS[0],
        ki: float = _fgil.PAPER_PID_GAINS[1],
        kd: float = _fgil.PAPER_PID_GAINS[2],
        dt_secs: float = _fgil.NN_PERIOD_SECS,
        derivative_cutoff_hz: float = _fgil.PID_DERIVATIVE_CUTOFF_HZ,
        method: str = "tustin",
    ) -> None:
        self._inner = _fgil.NnPid(kp, ki, kd, dt_secs, derivative_cutoff_hz, method)

    def step(self, theta_target: Any, theta_pred: Any, omega_target: Any, omega_pred: Any) -> tuple[Any, Any]:
        """One NN step → ``(u, u_dot)``: floats for float inputs, arrays for (n,) inputs."""
        return self._inner.step(theta_target, theta_pred, omega_target, omega_pred)

    def reset(self) -> None:
        """Clears the integral and the derivative filter."""
        self._inner.reset()

    @property
    def gains(self) -> tuple[float, float, float]:
        """``(kp, ki, kd)``."""
        return self._inner.gains


__all__ = ["NnPid"]
