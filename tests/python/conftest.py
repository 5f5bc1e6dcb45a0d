"""Shared helpers of the Python test suite."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
# The fgil package is the installed wheel (scripts/test.sh builds it), never python/ itself:
# the source tree has no native module.
sys.path.insert(0, str(ROOT / "python" / "tools"))
try:
    import fgil  # noqa: E402,F401
except ImportError as e:  # pragma: no cover - a setup error, said clearly
    raise SystemExit(f"the fgil wheel is not installed in this interpreter ({e}); run scripts/test.sh") from e


@pytest.fixture(scope="session")
def policy_tool() -> Path:
    """The release build of crates/fgil-core/examples/policy_tool.rs."""
    subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "fgil-core", "--example", "policy_tool"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "examples" / "policy_tool"


@pytest.fixture(scope="session")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The paper's 70-trial dataset, recorded once per test session through `fgil.sim`."""
    import fgil

    out = tmp_path_factory.mktemp("dataset")
    trials = fgil.sim.collect(out, seed=0)
    assert len(trials) == 70
    return out
