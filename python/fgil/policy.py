"""`fgil.Policy`: a trained lower-layer network, run by the runtime's own kernels."""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from fgil import _fgil, shipped


def _decode(value: str) -> Any:
    try:
        return json.loads(value)
    except ValueError:
        return value


class Policy:
    """An MLP or LSTM loaded from an FGIL weight file (safetensors + metadata).

    Inputs and outputs are in physical units, in the order stored in the file (for the paper's
    CRANE-X7 model: 35 inputs ``[θ, θ̇, τ, θ^upper, θ̇^upper]`` and 42 outputs
    ``[θ, θ̇, τ, θ^cmd, θ̇^cmd, τ^cmd]``, 7 DOF each); the file's normalization is applied inside.
    Computation is float32: float64 inputs are converted (rounded to float32).
    """

    def __init__(self, inner: _fgil.Policy) -> None:
        self._inner = inner

    @classmethod
    def load(cls, path: str | os.PathLike[str], *, architecture: str | None = None, robot: str | None = None) -> Policy:
        """Reads and checks ``path``, a weight file or the name of a shipped model (``"mlp"``,
        ``"lstm"``: `fgil.shipped.path`, for ``robot``'s arm, None: the default one);
        ``architecture`` ("mlp"/"lstm"), if given, must match.

        Raises `fgil.WeightsError` naming the file when it is missing, corrupt, or its tensors
        do not match its metadata.
        """
        if isinstance(path, str) and path in shipped.NAMES and not os.path.isfile(path):
            path = shipped.path(path, robot)
        policy = cls(_fgil.Policy.load(os.fspath(path), architecture))
        recorded = policy.metadata.get("robot", _fgil.RobotProfile().name)
        if robot is not None and recorded != robot:
            raise _fgil.WeightsError(f"{os.fspath(path)}: trained for the arm {recorded!r}, not {robot!r}")
        return policy

    def predict(self, x: Any) -> np.ndarray:
        """``x`` of shape ``(D,)`` → ``(O,)``, or ``(N, D)`` → ``(N, O)``.

        An MLP treats rows independently. An LSTM steps through the rows in order carrying its
        internal state, across calls too: call `reset` before a new sequence.
        Raises `fgil.ShapeError` (a ValueError) naming the expected shape, `fgil.DTypeError`
        (a TypeError) for non-numeric input, `fgil.NonFiniteError` for NaN/inf.
        """
        return self._inner.predict(x)

    def predict_normalized(self, x: Any) -> np.ndarray:
        """As `predict` in normalized units: what the PyTorch module computes."""
        return self._inner.predict_normalized(x)

    def reset(self) -> None:
        """Clears an LSTM's state; no effect on an MLP."""
        self._inner.reset()

    @property
    def metadata(self) -> dict[str, Any]:
        """The file's metadata, JSON values decoded (layer sizes, DOF names, rates, training)."""
        return {k: _decode(v) for k, v in self._inner.raw_metadata.items()}

    @property
    def architecture(self) -> str:
        """``"mlp"`` or ``"lstm"``."""
        return self._inner.architecture

    @property
    def input_dim(self) -> int:
        return self._inner.input_dim

    @property
    def output_dim(self) -> int:
        return self._inner.output_dim

    @property
    def path(self) -> str:
        return os.fspath(self._inner.path)

    def __repr__(self) -> str:
        return f"Policy({self.architecture}, {self.input_dim} → {self.output_dim}, {self.path!r})"
