"""Writing a trained network as the FGIL weight file (safetensors + metadata).

The layout is documented in ``crates/fgil-core/src/nn/weights.rs``; the runtime refuses a
file whose metadata do not match what it runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors.numpy import save_file

from fgil import _fgil
from fgil.layout import CRANE_X7_DOF_NAMES, INPUT_ORDER, OUTPUT_ORDER

#: Version 2 adds the required ``channels`` entry (issue 9): which channels are held at their
#: training value and the std floors used; the runtime refuses a file without it.
FORMAT = "fgil-policy/2"


#: The ``channels`` record of a network whose statistics are used as given: nothing held, no
#: floors (test fixtures, benchmarks, networks trained elsewhere).
NOTHING_HELD = {
    "rule": "unit",
    "std_floor": {"theta_rad": 0.0, "omega_rad_s": 0.0, "tau_nm": 0.0},
    "held_inputs": [],
    "held_outputs": [],
}


def export(
    model: torch.nn.Module,
    path: str | Path,
    *,
    input_mean,
    input_std,
    output_mean,
    output_std,
    channels: dict,
    dof_names=CRANE_X7_DOF_NAMES,
    control_period_secs: float = _fgil.CONTROL_PERIOD_SECS,
    nn_period_secs: float = _fgil.NN_PERIOD_SECS,
    upper_chunk_steps: int = _fgil.UPPER_CHUNK_STEPS,
    extra_metadata: dict | None = None,
) -> Path:
    """Writes ``model`` (an :class:`fgil.models.Mlp` or ``Lstm``), its normalization and its
    channel handling (``channels``: see `fgil.dataset.channels_metadata`) to ``path``."""
    tensors = {k: v.detach().cpu().to(torch.float32).contiguous().numpy() for k, v in model.state_dict().items()}
    stats = {
        "norm.input_mean": input_mean,
        "norm.input_std": input_std,
        "norm.output_mean": output_mean,
        "norm.output_std": output_std,
    }
    tensors.update({k: np.ascontiguousarray(np.asarray(v, dtype=np.float32)) for k, v in stats.items()})
    metadata = {
        "fgil.format": FORMAT,
        "architecture": model.architecture,
        "layer_sizes": json.dumps(list(model.layer_sizes)),
        "activation": "tanh",
        "dof_names": json.dumps(list(dof_names)),
        "input_order": json.dumps(list(INPUT_ORDER)),
        "output_order": json.dumps(list(OUTPUT_ORDER)),
        "control_period_secs": json.dumps(control_period_secs),
        "nn_period_secs": json.dumps(nn_period_secs),
        "upper_chunk_steps": json.dumps(upper_chunk_steps),
        "channels": json.dumps(channels),
    }
    for k, v in (extra_metadata or {}).items():
        metadata[k] = v if isinstance(v, str) else json.dumps(v)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(path), metadata=metadata)
    return path
