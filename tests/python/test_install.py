"""What a pip user gets (issue 24 item 1): the shipped models inside the package, found by name,
and the `fgil` console script running fgil-sim's own command line through the bindings."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import fgil
import fgil.shipped
from conftest import ROOT

FGIL = Path(sys.executable).parent / "fgil"


def test_the_shipped_models_are_in_the_package_and_found_by_name() -> None:
    mlp = fgil.shipped.path("mlp")
    assert mlp.is_file() and mlp.is_relative_to(Path(fgil.__file__).resolve().parent)
    assert fgil.Policy.load("mlp").metadata["architecture"] == "mlp"
    assert fgil.Policy.load("lstm").metadata["architecture"] == "lstm"
    omx = fgil.Policy.load("mlp", robot="open_manipulator_x")
    assert omx.metadata["robot"] == "open_manipulator_x"
    for folder in (mlp.parent, fgil.shipped.path("mlp", "open_manipulator_x").parent):
        assert {"README.md", "config.json", "metrics.json", "mlp.safetensors"} <= {p.name for p in folder.iterdir()}
    with pytest.raises(fgil.ParameterError, match="expected one of"):
        fgil.shipped.path("gru")
    with pytest.raises(fgil.ParameterError, match="no shipped lstm for the arm 'open_manipulator_x'"):
        fgil.shipped.path("lstm", "open_manipulator_x")


def test_the_console_script_is_fgil_sim(tmp_path: Path) -> None:
    """`fgil write` and `fgil-sim write` take the same options and draw the same thing."""
    assert FGIL.is_file(), "the wheel installs the `fgil` console script"
    help_text = subprocess.run([str(FGIL), "--help"], capture_output=True, text=True, timeout=60)
    assert help_text.returncode == 0 and "write" in help_text.stdout and "view LOG" in help_text.stdout
    env = {k: v for k, v in os.environ.items() if k != "FGIL_MODELS_DIR"}
    args = ["write", "--text", "HI", "--height", "1cm", "--seed", "3"]
    ours = subprocess.run([str(FGIL), *args, "--out", str(tmp_path / "py")], capture_output=True, text=True, timeout=300, env=env)
    assert ours.returncode == 0, ours.stderr
    sim = shutil.which("fgil-sim") or str(ROOT / "target/release/fgil-sim")
    theirs = subprocess.run([sim, *args, "--out", str(tmp_path / "rs")], capture_output=True, text=True, timeout=300)
    assert theirs.returncode == 0, theirs.stderr
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("py", "rs"))
    assert (a["iou"], a["chamfer_mm"], a["ticks"], a["ink_ticks"]) == (b["iou"], b["chamfer_mm"], b["ticks"], b["ink_ticks"])
    bad = subprocess.run([str(FGIL), "write", "--text", "HI", "--height", "1parsec", "--out", str(tmp_path / "x")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 1 and "Error:" in bad.stderr and not (tmp_path / "x").exists()
    usage = subprocess.run([str(FGIL), "frobnicate"], capture_output=True, text=True, timeout=60)
    assert usage.returncode == 2 and "unrecognized subcommand" in usage.stderr
