"""The planner: its QP against the KKT-certified optimum, a planned text written in closed loop, refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import fgil
from fgil import _fgil

ROOT = Path(__file__).resolve().parents[2]
MLP = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"


def exact_box_qp(p: np.ndarray, c: np.ndarray, lo: np.ndarray, hi: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The exact optimum of the strictly convex box QP, certified by its KKT conditions.

    A primal-dual active-set iteration started from the solver's `x` (an interior-point
    solver stops a little inside a bound, so the set read off `x` may miss one): on an active
    set the optimum solves one linear system exactly (the free variables' gradient is zero,
    the others sit on their bounds); a free variable past a bound joins the set, a bound
    whose multiplier has the wrong sign leaves it, until neither happens. The point it ends
    on is checked against every KKT condition (feasible; at a lower bound the gradient is
    ≥ 0, at an upper bound ≤ 0): P is positive definite, so that point is *the* optimum. An
    oracle that cannot fail to converge unnoticed (SciPy's L-BFGS-B, the previous reference,
    ended "ABNORMAL" on one of these instances with SciPy 1.17)."""
    np.linalg.cholesky(p)  # the certificate needs P positive definite: raises otherwise
    n = len(c)
    tol = 1e-6 * (1.0 + np.maximum(np.abs(lo), np.abs(hi)))
    at_lo, at_hi = x <= lo + tol, x >= hi - tol
    for _ in range(4 * n + 4):
        free = ~(at_lo | at_hi)
        ref = np.where(at_lo, lo, np.where(at_hi, hi, 0.0))
        if free.any():
            rhs = -(c[free] + p[np.ix_(free, ~free)] @ ref[~free])
            ref[free] = np.linalg.solve(p[np.ix_(free, free)], rhs)
        g = p @ ref + c
        scale = 1e-9 * (1.0 + np.abs(g).max())
        below, above = free & (ref < lo), free & (ref > hi)
        wrong_lo, wrong_hi = at_lo & (g < -scale), at_hi & (g > scale)
        if not (below.any() or above.any() or wrong_lo.any() or wrong_hi.any()):
            break
        at_lo, at_hi = (at_lo & ~wrong_lo) | below, (at_hi & ~wrong_hi) | above
    assert np.all(ref >= lo - 1e-12) and np.all(ref <= hi + 1e-12), "not feasible"
    assert np.all(g[at_lo] >= -scale) and np.all(g[at_hi] <= scale), "a bound's multiplier has the wrong sign"
    assert np.all(np.abs(g[~(at_lo | at_hi)]) <= scale), "the free gradient is not zero"
    return ref


def test_the_qp_matches_the_kkt_certified_optimum_on_random_instances_with_active_bounds() -> None:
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
        ref = exact_box_qp(p, c, lo, hi, x)
        assert np.all(x >= lo - 1e-9) and np.all(x <= hi + 1e-9)
        f = lambda v: 0.5 * v @ p @ v + c @ v  # noqa: E731
        # an interior-point solver stops ~1e-5 inside a bound: close to the optimum, and as good
        assert np.allclose(x, ref, atol=1e-4), (x, ref)
        assert f(x) <= f(ref) + 1e-7 * (1.0 + abs(f(ref)))
        active_seen += int(np.any(np.isclose(ref, lo, atol=1e-8) | np.isclose(ref, hi, atol=1e-8)))
    assert active_seen > 100, active_seen  # most instances have a bound active


def test_the_kkt_oracle_finds_the_optimum_from_a_wrong_start_and_certifies_it() -> None:
    """The oracle is exact from any start (a wrong active set is corrected, not trusted), and
    it refuses a problem where KKT certifies nothing (P not positive definite)."""
    p, c = np.diag([1.0, 2.0]), np.array([-0.5, 0.2])
    lo, hi = -np.ones(2), np.ones(2)
    for start in ([0.5, -0.1], [1.0, -0.1], [-1.0, 1.0], [0.0, 0.0]):
        np.testing.assert_allclose(exact_box_qp(p, c, lo, hi, np.array(start)), [0.5, -0.1], atol=1e-15)
    p, c = np.eye(2), np.array([-5.0, 0.0])  # the optimum (1, 0): x0 at its upper bound
    np.testing.assert_allclose(exact_box_qp(p, c, lo, hi, np.array([0.2, 0.0])), [1.0, 0.0], atol=1e-15)
    with pytest.raises(np.linalg.LinAlgError):
        exact_box_qp(-np.eye(2), np.array([0.1, 0.1]), lo, hi, np.zeros(2))  # concave: KKT is no certificate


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


def test_the_second_arm_writes_a_planned_text_with_its_shipped_model(tmp_path: Path) -> None:
    """Issue 22: `--robot open_manipulator_x` alone picks the arm and its shipped model; the
    planned text (never taught) is written legibly."""
    import json
    import subprocess

    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "fgil-sim"
    args = ["write", "--robot", "open_manipulator_x", "--text", "AB", "--height", "1cm", "--no-timing"]
    ok = subprocess.run([exe, *args, "--out", tmp_path / "w"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    summary = json.loads((tmp_path / "w" / "summary.json").read_text())
    assert "open_manipulator_x" in summary["model"] and summary["fault"] is None
    # measured: 0.293 (the network alone on the same plan: 0.144)
    assert summary["iou"] > 0.2, summary["iou"]
    wrong = subprocess.run([exe, *args, "--model", MLP, "--out", tmp_path / "x"], capture_output=True, text=True)
    assert wrong.returncode != 0 and "crane_x7" in wrong.stderr, wrong.stderr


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


def test_a_write_whose_run_fails_keeps_the_previous_plan_beside_the_previous_run(tmp_path: Path) -> None:
    """Issue 25: `write` replaced plan.mcap, then its run failed, leaving the new plan beside the
    previous run's run.mcap. A file-size limit that the new plan fits under but its run log
    does not makes the run fail after the plan is written."""
    import resource
    import signal
    import subprocess

    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    exe = ROOT / "target" / "release" / "fgil-sim"
    out = tmp_path / "w"
    first = subprocess.run([exe, "write", "--text", "T", "--height", "1cm", "--no-timing", "--out", out], capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    before = {n: (out / n).read_bytes() for n in ("plan.mcap", "run.mcap", "summary.json")}
    probe = tmp_path / "i.mcap"
    assert subprocess.run([exe, "plan", "--text", "I", "--height", "1cm", "--out", probe], capture_output=True).returncode == 0
    limit = max(probe.stat().st_size, len(before["plan.mcap"])) + 4096
    assert limit < len(before["run.mcap"]), "the run log must be the larger file"

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    second = subprocess.run([exe, "write", "--text", "I", "--height", "1cm", "--no-timing", "--out", out], capture_output=True, text=True, preexec_fn=limited)
    assert second.returncode == 1 and "File too large" in second.stderr, second.stderr
    for name, data in before.items():
        assert (out / name).read_bytes() == data, f"{name} is not the previous one"
    assert not list(out.glob("plan.previous-*")), "the kept plan is not left behind"


def test_plan_outputs_and_long_text_are_refused_before_planning(tmp_path: Path) -> None:
    (tmp_path / "d.mcap").mkdir()
    (tmp_path / "file").write_text("")
    for out, said in ((tmp_path / "d.mcap", "existing directory"), (tmp_path / "file" / "x.mcap", "is not a directory"), (tmp_path / "x.txt", "must end in .mcap")):
        with pytest.raises(fgil.FgilError, match=said):
            fgil.plan.text("HI", height_m=0.0, out=out)
    with pytest.raises(fgil.ParameterError, match="at most 200"):
        fgil.plan.text("A" * 100_000, height_m=0.0, out=tmp_path / "new" / "long.mcap")
    with pytest.raises(fgil.ParameterError, match="no glyph"):
        fgil.plan.text("A\u00e9", height_m=0.0, out=tmp_path / "new" / "accent.mcap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.mcap", "file"], "a refused text makes no folder"


def test_a_run_never_overwrites_its_inputs(tmp_path: Path) -> None:
    plan = fgil.plan.text("T", height_m=0.01, out=tmp_path / "run.mcap")  # named like a run output
    before = plan.path.read_bytes()
    with pytest.raises(fgil.ParameterError, match="refusing to overwrite an input"):
        fgil.sim.playback(plan.path, height_m=0.01, out_dir=tmp_path)
    assert plan.path.read_bytes() == before
