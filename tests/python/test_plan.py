"""The planner: its QP against SciPy, a planned text written in closed loop, refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

import fgil
from fgil import _fgil

ROOT = Path(__file__).resolve().parents[2]
MLP = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"


def scipy_box_qp(p: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The same QP by SciPy's L-BFGS-B with the exact gradient: an independent solver."""
    res = minimize(
        lambda x: 0.5 * x @ p @ x + c @ x,
        np.clip(np.zeros_like(c), lo, hi),
        jac=lambda x: p @ x + c,
        bounds=list(zip(lo, hi)),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 10_000},
    )
    assert res.success, res.message
    return res.x


def test_the_qp_matches_scipy_on_random_instances_with_active_bounds() -> None:
    rng = np.random.default_rng(7)
    active_seen = 0
    for _ in range(200):
        n = int(rng.integers(2, 9))
        m = rng.standard_normal((n, n))
        p = m @ m.T + 1e-3 * np.eye(n)
        c = 3.0 * rng.standard_normal(n)
        lo = -rng.uniform(0.05, 1.0, n)
        hi = rng.uniform(0.05, 1.0, n)
        x = _fgil.solve_box_qp(p, c, lo, hi)
        ref = scipy_box_qp(p, c, lo, hi)
        f = lambda v: 0.5 * v @ p @ v + c @ v  # noqa: E731
        assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
        assert f(x) <= f(ref) + 1e-7 * (1.0 + abs(f(ref)))
        assert np.allclose(x, ref, atol=1e-4), (x, ref)
        active_seen += int(np.any(np.isclose(ref, lo, atol=1e-8) | np.isclose(ref, hi, atol=1e-8)))
    assert active_seen > 100, active_seen  # most instances have a bound active


def test_the_qp_refuses_bad_input() -> None:
    with pytest.raises(fgil.ShapeError, match=r"p \(2, 2\)"):
        _fgil.solve_box_qp(np.eye(3), np.zeros(2), -np.ones(2), np.ones(2))
    with pytest.raises(fgil.ParameterError, match="lo ≤ hi"):
        _fgil.solve_box_qp(np.eye(2), np.zeros(2), np.ones(2), -np.ones(2))


def test_a_planned_text_is_written_by_the_shipped_mlp(tmp_path: Path) -> None:
    plan = fgil.plan.text("LT", height_m=0.01, out=tmp_path / "plan.mcap", char_height_m=0.03)
    assert plan.path.is_file() and plan.secs > 2.0 and plan.max_ik_error_m < 1e-5
    trial = fgil.load_trial(plan.path)
    assert trial["follower_theta_rad"].shape == (plan.ticks, 8)
    r = fgil.sim.run(plan.path, model=MLP, height_m=0.01, out_dir=tmp_path / "run", log_timing=False)
    assert r.fault is None and r.iou > 0.05 and r.chamfer_mm is not None and r.chamfer_mm < 5.0


def test_text_out_of_reach_is_refused_before_anything_is_written(tmp_path: Path) -> None:
    out = tmp_path / "plan.mcap"
    with pytest.raises(fgil.ParameterError, match=r"character 'H' \(#1\) at \(u, v\) = "):
        fgil.plan.text("HELLO WORLD", height_m=0.0, out=out, char_height_m=0.1)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(fgil.ParameterError, match="speed_m_s"):
        fgil.plan.text("HI", height_m=0.0, out=out, speed_m_s=5.0)


def test_fgil_sim_write_plans_and_runs_and_refuses_unreachable_text(tmp_path: Path) -> None:
    import subprocess

    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "fgil-sim"
    ok = subprocess.run(
        [exe, "write", "--text", "T", "--height", "1cm", "--no-timing", "--out", tmp_path / "w"],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert "planned \"T\"" in ok.stdout and "IoU" in ok.stdout
    assert {p.name for p in (tmp_path / "w").iterdir()} >= {"plan.mcap", "run.mcap", "overlay.png", "summary.json"}
    bad = subprocess.run(
        [exe, "plan", "--text", "HELLO WORLD", "--char-height", "10cm", "--height", "0cm", "--out", tmp_path / "p.mcap"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode != 0 and "character 'H' (#1)" in bad.stderr, bad.stderr
    assert not (tmp_path / "p.mcap").exists()


def test_write_refuses_bad_gains_and_outputs_before_touching_anything(tmp_path: Path) -> None:
    import subprocess

    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "fgil-sim"
    out = tmp_path / "w"
    out.mkdir()
    (out / "plan.mcap").write_bytes(b"the previous plan")
    bad_gain = subprocess.run([exe, "write", "--text", "T", "--height", "1cm", "--kp", "nan", "--out", out], capture_output=True, text=True)
    assert bad_gain.returncode != 0 and "kp" in bad_gain.stderr, bad_gain.stderr
    (out / "overlay.png").mkdir()
    a_dir = subprocess.run([exe, "write", "--text", "T", "--height", "1cm", "--out", out], capture_output=True, text=True)
    assert a_dir.returncode != 0 and "overlay.png is an existing directory" in a_dir.stderr, a_dir.stderr
    assert (out / "plan.mcap").read_bytes() == b"the previous plan"  # nothing clobbered
    assert sorted(p.name for p in out.iterdir()) == ["overlay.png", "plan.mcap"]  # nothing left


def test_plan_outputs_and_long_text_are_refused_before_planning(tmp_path: Path) -> None:
    (tmp_path / "d.mcap").mkdir()
    for out, said in ((tmp_path / "d.mcap", "existing directory"), (tmp_path / "no" / "x.mcap", "does not exist"), (tmp_path / "x.txt", "must end in .mcap")):
        with pytest.raises(fgil.FgilError, match=said):
            fgil.plan.text("HI", height_m=0.0, out=out)
    with pytest.raises(fgil.ParameterError, match="at most 200"):
        fgil.plan.text("A" * 100_000, height_m=0.0, out=tmp_path / "long.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap"]


def test_a_run_never_overwrites_its_inputs(tmp_path: Path) -> None:
    plan = fgil.plan.text("T", height_m=0.01, out=tmp_path / "run.mcap")  # named like a run output
    before = plan.path.read_bytes()
    with pytest.raises(fgil.ParameterError, match="refusing to overwrite an input"):
        fgil.sim.playback(plan.path, height_m=0.01, out_dir=tmp_path)
    assert plan.path.read_bytes() == before
