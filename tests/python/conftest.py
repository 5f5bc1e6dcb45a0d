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


def wait_for_file(folder: Path, pattern: str, proc: subprocess.Popen, min_bytes: int = 64 * 1024, timeout_secs: float = 180.0) -> Path | None:
    """Until a file matching `pattern` in `folder` holds `min_bytes` (a run's partial log with
    a flushed chunk of ticks: 64 KiB): the file, or None if `proc` ended first (the caller's
    assertions on its outcome then say why). Tests that signal a run wait for this event, never
    for a fixed time: on a loaded machine a fixed 0.15–1.5 s landed in the set-up, where a run
    now writes nothing."""
    import time

    deadline = time.monotonic() + timeout_secs
    while time.monotonic() < deadline and proc.poll() is None:
        for p in folder.glob(pattern):
            try:
                if p.stat().st_size >= min_bytes:
                    return p
            except FileNotFoundError:  # renamed into place between glob and stat
                continue
        time.sleep(0.005)
    if proc.poll() is not None:
        return None
    raise AssertionError(f"no {pattern} of {min_bytes} bytes in {folder} after {timeout_secs} s")
