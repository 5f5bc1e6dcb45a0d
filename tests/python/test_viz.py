"""A run in Rerun (issue 24 item 2): `fgil.viz` saves a recording of a log, read back by Rerun's
own reader: the arm from the log's URDF by Rerun's URDF loader, its frames on the timeline, all
the ink, the nib's force."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

import fgil
from conftest import ROOT

rr = pytest.importorskip("rerun", reason="the viz extra is optional (pip install 'fgil[viz]')")
from rerun.chunk import RrdReader  # noqa: E402

import fgil.viz  # noqa: E402


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    out = tmp_path_factory.mktemp("viz") / "t.mcap"
    subprocess.run([str(ROOT / "target/release/fgil-sim"), "teach", "--text", "A", "--height", "1cm", "--out", str(out)], check=True, capture_output=True)
    return out


def test_a_recording_of_a_log_holds_the_arm_its_motion_and_all_its_ink(log: Path, tmp_path: Path) -> None:
    out = fgil.viz.to_rerun(log, out=tmp_path / "run.rrd")
    assert out == tmp_path / "run.rrd" and not list(tmp_path.glob(".*tmp"))
    chunks = list(RrdReader(out).stream())
    paths = {c.entity_path for c in chunks}
    assert any(p.startswith("/crane_x7_pen/visual_geometries/") for p in paths), "the URDF's shapes, loaded by Rerun"
    assert {"/transforms/pen_nib_link", "/world/ink", "/world/nib_force", "/plots/nib_force_z_n"} <= paths
    moving = [c for c in chunks if c.entity_path == "/transforms/crane_x7_shoulder_revolute_part_link"]
    steps = sum(c.num_rows for c in moving if not c.is_static)
    trial = fgil.load_trial(log)
    assert steps == len(trial["time_secs"][::10]), "one transform per network step"
    ink = [c.to_record_batch() for c in chunks if c.entity_path == "/world/ink"]
    last = max(((b.column("sim_time")[i].as_py(), b.column("Points3D:positions")[i]) for b in ink for i in range(b.num_rows)), key=lambda x: x[0])
    assert len(last[1]) == len(trial["ink_position_m"]), "the last frame holds every ink point"


def test_bad_input_is_refused_before_any_file(log: Path, tmp_path: Path) -> None:
    with pytest.raises(fgil.ParameterError, match="must end in .rrd"):
        fgil.viz.to_rerun(log, out=tmp_path / "run.png")
    with pytest.raises(fgil.ParameterError, match="one of the two"):
        fgil.viz.to_rerun(log)
    (tmp_path / "x.mcap").write_bytes(b"not a log")
    with pytest.raises(fgil.LogError, match="cannot read it as an MCAP log"):
        fgil.viz.to_rerun(tmp_path / "x.mcap", out=tmp_path / "x.rrd")
    assert fgil.viz.main([str(tmp_path / "none.mcap"), "--out", str(tmp_path / "n.rrd")]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.mcap"]
