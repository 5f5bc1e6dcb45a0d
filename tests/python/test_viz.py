"""A run in Rerun (issue 24 item 2): `fgil.viz` saves a recording of a log, read back by Rerun's
own reader: the arm from the log's URDF by Rerun's URDF loader, its frames on the timeline, all
the ink, the nib's force."""

from __future__ import annotations

import os
import subprocess
import sys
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
    assert {"/transforms/base_link", "/transforms/crane_x7_wrist_link", "/world/ink", "/world/nib_force", "/plots/nib_force_z_n", "/plots/theta_rad"} <= paths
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


def _bright_share_of_3d_view(png: Path) -> float:
    """The share of bright pixels in the blueprint's 3D view (the left three fifths, below the
    top bar): the arm's light-grey shapes on the viewer's dark background."""
    import matplotlib.image

    rgb = matplotlib.image.imread(png)[..., :3]
    h, w = rgb.shape[:2]
    return float((rgb[int(0.06 * h) : int(0.95 * h), : int(0.58 * w)].mean(axis=-1) > 0.6).mean())


def test_the_recording_renders_the_arm_in_rerun(log: Path, tmp_path: Path) -> None:
    """A screenshot of Rerun's own viewer, under Xvfb with Mesa's software Vulkan (lavapipe):
    Debian's xvfb and mesa-vulkan-drivers, which .ci/run installs. The same viewer on a
    recording without the arm is the control."""
    import shutil

    viewer = Path(sys.executable).parent / "rerun"
    icd = Path("/usr/share/vulkan/icd.d/lvp_icd.x86_64.json")
    if not (shutil.which("xvfb-run") and icd.is_file() and viewer.is_file()):
        pytest.skip("no headless viewer here: needs xvfb-run and Mesa's lavapipe (apt install xvfb xauth mesa-vulkan-drivers)")
    home = tmp_path / "home"
    (home / ".config/rerun").mkdir(parents=True)
    (home / ".config/rerun/analytics.json").write_text('{"analytics_enabled": false}')
    env = {**os.environ, "HOME": str(home), "XDG_CONFIG_HOME": str(home / ".config"), "RUST_LOG": "error"}
    arm = fgil.viz.to_rerun(log, out=tmp_path / "arm.rrd")
    empty = tmp_path / "empty.rrd"
    with rr.RecordingStream("fgil-control") as rec:
        rec.save(empty)
        rec.log("plots/x", rr.Scalars(1.0))
    shares = []
    for rrd in (arm, empty):
        png = tmp_path / f"{rrd.stem}.png"
        cmd = ["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", str(viewer), "--renderer", "vulkan", "--window-size", "1280x800", "--screenshot-to", str(png), str(rrd)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
        assert r.returncode == 0 and png.is_file(), r.stderr[-2000:]
        shares.append(_bright_share_of_3d_view(png))
    assert shares[0] > 0.05 > 0.01 > shares[1], shares
