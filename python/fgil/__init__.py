"""FGIL: force generative imitation learning.

The control runtime (Rust, `fgil._fgil`) and the CRANE-X7 simulator, one import away::

    import fgil
    trial = fgil.load_trial("data/line-1_h0mm_t0.mcap")   # dict of numpy arrays
    policy = fgil.Policy.load("assets/models/mlp/mlp.safetensors")
    y = policy.predict(x)                                  # (35,) -> (42,)

Training lives in `fgil.train` (needs torch: ``pip install .[train]``). Every error FGIL
raises is a `fgil.FgilError`; see `docs/python.md`.
"""

from __future__ import annotations

from fgil._fgil import (
    DTypeError,
    FgilError,
    LogError,
    NonFiniteError,
    ParameterError,
    PidGains,
    RobotProfile,
    RunSettings,
    ShapeError,
    UrdfError,
    WeightsError,
    __version__,
)
from fgil import control, filters, layout, plan, robot, sim
from fgil.policy import Policy
from fgil.trial import load_trial, load_trial_with_info, TrialInfo

__all__ = [
    "__version__",
    "FgilError",
    "ShapeError",
    "DTypeError",
    "NonFiniteError",
    "ParameterError",
    "UrdfError",
    "WeightsError",
    "LogError",
    "Policy",
    "RunSettings",
    "RobotProfile",
    "PidGains",
    "load_trial",
    "load_trial_with_info",
    "TrialInfo",
    "control",
    "filters",
    "layout",
    "plan",
    "robot",
    "sim",
]
