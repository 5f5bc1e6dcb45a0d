"""One MCAP trial as numpy arrays, decoded in Rust (fgil-log's reader)."""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from fgil import _fgil


@dataclass(frozen=True)
class TrialInfo:
    """What a trial file says about itself besides its signals."""

    #: Joint names of the joint-state columns, in column order.
    joint_names: list[str]
    #: The log's ``fgil`` metadata record (mode, drawing, board height, seed, ...).
    metadata: dict[str, str] = field(default_factory=dict)
    #: The file had no summary (a killed run) and was read up to its last complete chunk.
    truncated: bool = False


def load_trial_with_info(
    path: str | os.PathLike[str], *, allow_truncated: bool = False
) -> tuple[dict[str, np.ndarray], TrialInfo]:
    """`load_trial` plus the file's joint names, metadata and truncation flag."""
    columns, names, metadata, truncated = _fgil.load_trial(os.fspath(path), allow_truncated)
    return columns, TrialInfo(joint_names=names, metadata=metadata, truncated=truncated)


def load_trial(path: str | os.PathLike[str], *, allow_truncated: bool = False) -> dict[str, np.ndarray]:
    """Reads one FGIL trial log into arrays (float64; flags bool), one row per 2 ms tick.

    Keys (present when the log has them; leader columns for bilateral trials only):

    ============================  ==========  ===================================================
    ``time_secs``                 (N,)        tick time [s]
    ``follower_theta_rad``        (N, 8)      encoder angles θ
    ``follower_omega_rad_s``      (N, 8)      velocity θ̇ (pseudo-differentiated)
    ``follower_tau_res_nm``       (N, 8)      reaction torque τ^res (RFOB)
    ``follower_tau_ref_nm``       (N, 8)      torque reference τ^ref (the command to the motors)
    ``leader_*``                  (N, 8)      the same for the leader
    ``nib_force_n``               (N, 3)      ground truth: board force on the nib, world frame
    ``nib_position_m``            (N, 3)      ground truth: nib position, world frame
    ``nib_orientation_xyzw``      (N, 4)      ground truth: nib orientation (quaternion)
    ``ink_time_secs``             (M,)        time of each ink sample
    ``ink_position_m``            (M, 3)      ink point on the board plane, world frame
    ``timing_compute_secs``       (N,)        wall-clock compute time of the tick
    ``timing_period_secs``        (N,)        tick period
    ``timing_deadline_missed``    (N,) bool   compute time exceeded the period
    ============================  ==========  ===================================================

    A file that ends early raises `fgil.LogError` unless ``allow_truncated``; then the
    messages of its complete chunks are returned. A missing or corrupt file raises
    `fgil.LogError` naming the path.
    """
    return load_trial_with_info(path, allow_truncated=allow_truncated)[0]
