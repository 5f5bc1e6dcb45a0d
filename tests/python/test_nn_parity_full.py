"""Paper-size MLP and LSTM: the Rust kernels equal PyTorch on the same weights and inputs.

The small networks are checked by `cargo test` against committed fixtures; here the paper's
sizes (35-400x6-42) are generated afresh by PyTorch and run through `policy_tool eval`.
"""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
from safetensors.numpy import load_file

import make_nn_fixtures as mnf
from fgil.models import PAPER_LSTM_SIZES, PAPER_MLP_SIZES


@pytest.mark.parametrize("arch,sizes", [("mlp", PAPER_MLP_SIZES), ("lstm", PAPER_LSTM_SIZES)])
def test_paper_size_network_equals_pytorch(tmp_path, policy_tool, arch, sizes):
    mnf.make(arch, sizes, tmp_path, seed=11, steps=24)
    weights, io = tmp_path / f"nn_{arch}.safetensors", load_file(str(tmp_path / f"nn_{arch}_io.safetensors"))
    out = tmp_path / "y.safetensors"
    subprocess.run([str(policy_tool), "eval", str(weights), str(tmp_path / f"nn_{arch}_io.safetensors"), str(out)], check=True)
    y = load_file(str(out))["y"]
    assert y.shape == io["y"].shape and y.dtype == np.float32
    std = load_file(str(weights))["norm.output_std"]
    # Compare in normalized units, where the parity bound is stated.
    err = np.abs((y - io["y"]) / std).max()
    assert err <= 2e-6, f"{arch}: max normalized |Δ| {err:.2e}"


def test_eval_refuses_a_wrong_input_width(tmp_path, policy_tool):
    mnf.make("mlp", mnf.SMALL_MLP, tmp_path, seed=1, steps=4)
    from safetensors.numpy import save_file

    bad = tmp_path / "bad.safetensors"
    save_file({"x": np.zeros((4, 34), np.float32)}, str(bad))
    r = subprocess.run([str(policy_tool), "eval", str(tmp_path / "nn_mlp.safetensors"), str(bad), str(tmp_path / "y.safetensors")], capture_output=True, text=True)
    assert r.returncode != 0
    assert "expected [T, 35]" in r.stderr
