"""The lower-layer networks of the paper, in PyTorch (SPEC §1, paper §4.3).

Both map the 35 normalized inputs ``[theta, omega, tau, theta_upper, omega_upper]`` (7 DOF
each) to the 42 normalized outputs ``[theta, omega, tau, theta_cmd, omega_cmd, tau_cmd]``.
Their parameter names are the tensor names of the FGIL weight file.
"""

from __future__ import annotations

import torch
from torch import nn

from fgil._fgil import ParameterError

from fgil.train_config import PAPER_LSTM_SIZES, PAPER_MLP_SIZES  # noqa: F401 - the paper's sizes, re-exported


class Mlp(nn.Module):
    """Memoryless MLP, ``layer_sizes = (input, hidden..., output)``; tanh after all but the last."""

    architecture = "mlp"

    def __init__(self, layer_sizes=PAPER_MLP_SIZES):
        super().__init__()
        self.layer_sizes = tuple(int(n) for n in layer_sizes)
        pairs = zip(self.layer_sizes[:-1], self.layer_sizes[1:])
        self.mlp = nn.ModuleList(nn.Linear(a, b) for a, b in pairs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.mlp[:-1]:
            x = torch.tanh(layer(x))
        return self.mlp[-1](x)


class Lstm(nn.Module):
    """Stacked LSTM plus a linear head, ``layer_sizes = (input, H, ..., H, output)``."""

    architecture = "lstm"

    def __init__(self, layer_sizes=PAPER_LSTM_SIZES):
        super().__init__()
        self.layer_sizes = tuple(int(n) for n in layer_sizes)
        hidden = set(self.layer_sizes[1:-1])
        if len(hidden) != 1:
            raise ParameterError(f"LSTM layer sizes {layer_sizes} must repeat one hidden width")
        h = hidden.pop()
        self.lstm = nn.LSTM(self.layer_sizes[0], h, num_layers=len(self.layer_sizes) - 2, batch_first=True)
        self.head = nn.Linear(h, self.layer_sizes[-1])

    def forward(self, x: torch.Tensor, state=None):
        """``x`` is ``(batch, time, input)``; returns ``(y, (h, c))``."""
        out, state = self.lstm(x, state)
        return self.head(out), state
