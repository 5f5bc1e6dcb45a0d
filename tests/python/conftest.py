"""Shared helpers of the Python test suite."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(ROOT / "python" / "tools"))


@pytest.fixture(scope="session")
def policy_tool() -> Path:
    """The release build of crates/fgil-core/examples/policy_tool.rs."""
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "fgil-core", "--example", "policy_tool"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "examples" / "policy_tool"
