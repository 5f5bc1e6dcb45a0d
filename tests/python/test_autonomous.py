"""Autonomous runs from Python and from the binary: results, interruption, refusal."""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

import fgil
from conftest import ROOT, wait_for_file

FIXTURES = ROOT / "crates" / "fgil-core" / "tests" / "fixtures"
# The shipped networks, for runs that must complete: a fixture's random weights command angles
# the safety supervisor's tracking guard stops at the first tick (docs/safety.md).
SHIPPED_MLP = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
SHIPPED_LSTM = ROOT / "assets" / "models" / "lstm" / "lstm.safetensors"


@pytest.fixture(scope="module")
def upper(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("upper") / "circle.mcap"
    fgil.sim.teach(out, height_m=0.01, shape="circle", seed=3, log_timing=False)
    return out


@pytest.fixture(scope="session")
def fgil_sim() -> Path:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "fgil-sim"


def test_run_and_playback_from_python(upper: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    r = fgil.sim.run(upper, model=SHIPPED_LSTM, height_m=0.01, out_dir=tmp_path / "lstm", settings=fgil.RunSettings(pid=fgil.PidGains(kp=1.6, ki=0.0, kd=0.2)))
    assert r.mcap.exists() and r.png.exists() and r.summary_json.exists()
    s = json.loads(r.summary_json.read_text())
    for key in ("iou", "chamfer_mm", "x_rmse_mm", "ink_coverage", "peak_tau_nm", "timing", "real_time_factor"):
        assert key in s, key
    assert s["driver"].startswith("lstm + PID (Kp 1.6")
    cols = fgil.load_trial(r.mcap)
    assert cols["nn_pred_theta_rad"].shape[1] == 7 and len(cols["nn_time_secs"]) == cols["pid_u_rad"].shape[0]
    p = fgil.sim.playback(upper, height_m=0.01, out_dir=tmp_path / "pb")
    assert p.fault is None and 0.0 <= p.iou <= 1.0
    # Same seed, no timing, a fixed time origin (docs/logs.md, Reproducibility): identical logs.
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1766400000")
    a = fgil.sim.playback(upper, height_m=0.01, out_dir=tmp_path / "a", seed=4, log_timing=False)
    b = fgil.sim.playback(upper, height_m=0.01, out_dir=tmp_path / "b", seed=4, log_timing=False)
    assert a.mcap.read_bytes() == b.mcap.read_bytes()
    assert a.summary.drawing == b.summary.drawing and a.summary.x_rmse_mm == b.summary.x_rmse_mm
    assert a.summary.run.ink_ticks == b.summary.run.ink_ticks and a.summary.run.variation == b.summary.run.variation


def test_a_wrong_model_is_refused_before_the_robot_moves(upper: Path, tmp_path: Path) -> None:
    with pytest.raises(fgil.WeightsError, match="nn_mlp_io.safetensors"):
        fgil.sim.run(upper, model=FIXTURES / "nn_mlp_io.safetensors", height_m=0.01, out_dir=tmp_path / "x")
    assert not (tmp_path / "x").exists()
    with pytest.raises(fgil.ParameterError, match="range"):
        fgil.sim.playback(upper, height_m=0.2, out_dir=tmp_path / "y")


@pytest.mark.parametrize("gain", ["--ki=-1000", "--kp=1e12", "--kd=nan"])
def test_gains_outside_their_range_are_refused_before_any_file(fgil_sim: Path, upper: Path, tmp_path: Path, gain: str) -> None:
    out = tmp_path / "o"
    cmd = [str(fgil_sim), "run", "--model", str(FIXTURES / "nn_mlp.safetensors"), "--upper", str(upper), "--height", "1cm", gain, "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "must be within [0, 100]" in r.stderr, r.stderr
    assert not out.exists()


def test_a_killed_run_leaves_a_readable_log_and_the_previous_run(fgil_sim: Path, upper: Path, tmp_path: Path) -> None:
    out = tmp_path / "killed"
    model = str(SHIPPED_MLP)
    first = subprocess.run([str(fgil_sim), "run", "--model", model, "--upper", str(upper), "--height", "1cm", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert first.returncode == 0, first.stderr
    before = {f: (out / f).read_bytes() for f in ("run.mcap", "summary.json", "overlay.png")}
    long_upper = tmp_path / "abcd.mcap"
    fgil.sim.teach(long_upper, height_m=0.0, text="ABCDABCDABCD", char_height_m=0.02, log_timing=False)
    cmd = [str(fgil_sim), "run", "--model", model, "--upper", str(long_upper), "--height", "0cm", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_file(out, "run.partial-*.mcap", proc, min_bytes=512 * 1024)  # a whole chunk
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    # Issue 13 item 4: the killed run clobbered nothing; its log is under the temporary name.
    assert {f: (out / f).read_bytes() for f in before} == before
    (partial,) = out.glob("run.partial-*.mcap")
    cols, info = fgil.load_trial_with_info(partial, allow_truncated=True)
    assert info.truncated and len(cols["time_secs"]) > 400, len(cols.get("time_secs", []))
    # The CLI can draw it too, when asked (issue 13: its error named a flag it did not have).
    render = [str(fgil_sim), "render", str(partial), "--out", str(tmp_path / "killed.png")]
    r = subprocess.run(render, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and "--allow-truncated" in r.stderr, r.stderr
    r = subprocess.run([*render, "--allow-truncated"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and (tmp_path / "killed.png").read_bytes()[:4] == b"\x89PNG", r.stderr
    # SIGINT, SIGTERM or SIGHUP instead: the run stops, closes its log, still writes the summary,
    # and exits 128 + the signal, as shells report it (issue 13: it exited 0).
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        out2 = tmp_path / f"interrupted-{sig.name}"
        cmd[-1] = str(out2)
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        wait_for_file(out2, "run.partial-*.mcap", proc)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=60)
        assert proc.returncode == 128 + sig, stderr
        assert "interrupted" in stdout and "interrupted" in stderr
        cols, info = fgil.load_trial_with_info(out2 / "run.mcap")
        assert not info.truncated and json.loads((out2 / "summary.json").read_text())["interrupted"]


def test_experiment_is_deterministic_and_writes_its_report(fgil_sim: Path, tmp_path: Path) -> None:
    outs = []
    for name in ("a", "b"):
        out = tmp_path / name
        cmd = [str(fgil_sim), "experiment", "gains", "--out", str(out), "--mlp", str(FIXTURES / "nn_mlp.safetensors"), "--lstm", str(FIXTURES / "nn_lstm.safetensors")]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
        outs.append(out)
    a, b = (json.loads((o / "results.json").read_text()) for o in outs)
    assert len(a) == 19 and a == b
    assert (outs[0] / "results.md").read_text() == (outs[1] / "results.md").read_text()
    for f in ("gains_kp_x.svg", "gains_kd_tau0.svg", "gains_ki_x.svg"):
        assert (outs[0] / f).read_text().startswith("<svg")
    assert {row["driver"] for row in a} >= {"kp_0.0", "kp_2.4", "kd_1.0", "ki_10"}


def test_demo_prints_the_table(fgil_sim: Path, tmp_path: Path) -> None:
    shipped = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
    if not shipped.exists():
        pytest.fail(f"the shipped model {shipped} is missing")
    r = subprocess.run([str(fgil_sim), "demo", "--out", str(tmp_path / "demo")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "| MLP without PID |" in r.stdout and "| MLP with PID" in r.stdout, r.stdout
    assert "| MLP with the paper's PID (Kp 2, Ki 0, Kd 0.2, on the prediction) |" in r.stdout, r.stdout
    for sub in ("mlp", "mlp_pid", "mlp_pid_paper"):
        s = json.loads((tmp_path / "demo" / sub / "summary.json").read_text())
        assert s["fault"] is None and s["ticks"] > 1000
        assert (tmp_path / "demo" / sub / "overlay.png").exists()


def recorded_upper_layer(record: Path):
    """The record's points as a Python upper layer (what RecordedUpper serves in Rust)."""
    cols = fgil.load_trial(record)
    theta, omega = cols["follower_theta_rad"][::10], cols["follower_omega_rad_s"][::10]
    last = len(theta) - 1

    def chunk(k0: int):
        idx = np.arange(k0 + 1, k0 + 11)
        past = idx > last
        idx = np.minimum(idx, last)
        om = omega[idx].copy()
        om[past] = 0.0
        return theta[idx], om

    return chunk


def test_a_python_upper_layer_drives_the_same_runtime(upper: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1766400000")  # one time origin for both logs
    model = SHIPPED_MLP
    rust = fgil.sim.run(upper, model=model, height_m=0.01, out_dir=tmp_path / "rust", log_timing=False)
    py = fgil.sim.run(upper, model=model, height_m=0.01, out_dir=tmp_path / "py", log_timing=False, upper_layer=recorded_upper_layer(upper))
    assert py.mcap.read_bytes() == rust.mcap.read_bytes(), "same points, same run"

    def broken(k0: int):
        if k0 >= 20:
            raise RuntimeError("planner lost")
        return recorded_upper_layer(upper)(k0)

    with pytest.raises(RuntimeError, match="planner lost"):
        fgil.sim.run(upper, model=model, height_m=0.01, out_dir=tmp_path / "broken", upper_layer=broken)
    s = json.loads((tmp_path / "broken" / "summary.json").read_text())
    assert "upper layer failed" in s["fault"]

    def wrong_shape(k0: int):
        return np.zeros((10, 7)), np.zeros((10, 7))

    with pytest.raises(fgil.ShapeError, match=r"expected shape \(10, 8\)"):
        fgil.sim.run(upper, model=model, height_m=0.01, out_dir=tmp_path / "shape", upper_layer=wrong_shape)


def test_experiment_from_python(tmp_path: Path) -> None:
    rows = fgil.sim.experiment("gains", tmp_path / "g", mlp=FIXTURES / "nn_mlp.safetensors", lstm=FIXTURES / "nn_lstm.safetensors", jobs=1)
    assert len(rows) == 19 and (tmp_path / "g" / "results.md").exists()
    with pytest.raises(fgil.ParameterError, match="expected gains"):
        fgil.sim.experiment("everything", tmp_path / "x", mlp=FIXTURES / "nn_mlp.safetensors", lstm=FIXTURES / "nn_lstm.safetensors")


def test_a_fifo_or_a_device_is_refused_not_read(fgil_sim: Path, upper: Path, tmp_path: Path) -> None:
    """Issue 13 item 6: `--upper FIFO` hung ignoring signals; `--model /dev/zero` read until
    memory ran out."""
    import os

    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    model = str(FIXTURES / "nn_mlp.safetensors")
    for m, u in ((model, str(fifo)), ("/dev/zero", str(upper))):
        out = tmp_path / "o"
        cmd = [str(fgil_sim), "run", "--model", m, "--upper", u, "--height", "1cm", "--out", str(out)]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=30)
        assert r.returncode != 0 and "not a regular file" in r.stderr, r.stderr
        assert not out.exists()
    with pytest.raises(fgil.WeightsError, match="not a regular file"):
        fgil.Policy.load("/dev/zero")


def test_experiment_refuses_a_model_of_the_other_kind(tmp_path: Path) -> None:
    """Issue 13 item 5: `experiment gains --mlp LSTM` ran, and the results called it MLP."""
    with pytest.raises(fgil.ParameterError, match="is an lstm network, expected an mlp"):
        fgil.sim.experiment("gains", tmp_path / "g", mlp=FIXTURES / "nn_lstm.safetensors", lstm=FIXTURES / "nn_lstm.safetensors")
    assert not (tmp_path / "g").exists()


def _comparable(summary: fgil.sim.RunSummary) -> dict:
    d = summary.to_dict()
    d["run"].pop("timing")
    d["run"].pop("real_time_factor")
    return d


def test_batched_rollouts_equal_the_logged_runs(upper: Path, tmp_path: Path) -> None:
    model = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
    rollouts = [
        fgil.sim.Rollout(upper, height_m=0.01, seed=0),
        fgil.sim.Rollout(
            upper, height_m=0.005, seed=1, settings=fgil.RunSettings(pid=fgil.PidGains(kp=1.0, kd=0.1), pid_feedback="measured")
        ),
        fgil.sim.Rollout(upper, height_m=0.01, seed=2, settings=fgil.RunSettings(pid=None, sliding=True, settle_secs=0.5)),
    ]
    batched = fgil.sim.run_batch(model, rollouts, batch=2, threads=2)
    assert len(batched) == 3
    for r, b in zip(rollouts, batched):
        assert b.run.ink_ticks > 0
        single = fgil.sim.run(upper, model=model, height_m=r.height_m, out_dir=tmp_path / str(r.seed), settings=r.settings, seed=r.seed)
        assert _comparable(b) == _comparable(single.summary)
    assert batched[2].run.ticks == batched[0].run.ticks + 100  # 0.2 s more settle at 2 ms
    assert _comparable(fgil.sim.run_batch(model, rollouts[1:2], batch=1)[0]) == _comparable(batched[1])


def test_bad_rollouts_are_refused_before_any_run(upper: Path, tmp_path: Path) -> None:
    model = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
    good = fgil.sim.Rollout(upper, height_m=0.01)
    with pytest.raises(fgil.ParameterError, match="height"):
        fgil.sim.run_batch(model, [good, fgil.sim.Rollout(upper, height_m=3.0)])
    with pytest.raises(fgil.ParameterError, match="settings"):
        fgil.sim.run_batch(model, [fgil.sim.Rollout(upper, height_m=0.01, settings=(2.0, 0.0, 0.2))])
    with pytest.raises(fgil.LogError, match="missing.mcap"):
        fgil.sim.run_batch(model, [fgil.sim.Rollout(tmp_path / "missing.mcap", height_m=0.01)])
    with pytest.raises(fgil.WeightsError):
        fgil.sim.run_batch(upper, [good])
    with pytest.raises(fgil.ParameterError, match="batch"):
        fgil.sim.run_batch(model, [good], batch=0)


def test_a_rollout_checks_its_settings_when_made(upper: Path) -> None:
    with pytest.raises(fgil.ParameterError, match="seed"):
        fgil.sim.Rollout(upper, height_m=0.01, seed=-1)
    with pytest.raises(fgil.ParameterError, match="settings"):
        fgil.sim.Rollout(upper, height_m=0.01, settings=(1.0, 0.2))
    r = fgil.sim.Rollout(upper, height_m=0, settings=fgil.RunSettings(pid=fgil.PidGains(kp=1)))
    assert r.settings is not None and r.settings.pid == fgil.PidGains(kp=1.0, ki=0.0, kd=0.2) and r.height_m == 0.0
    model = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
    for bad in ({"threads": 0}, {"batch": -3}, {"batch": True}, {"weights": "f8"}):
        with pytest.raises(fgil.ParameterError):
            fgil.sim.run_batch(model, [r], **bad)


def test_an_interrupted_experiment_starts_nothing_more_and_keeps_the_previous_tables(fgil_sim: Path, tmp_path: Path) -> None:
    """Issue 25: an interrupted `experiment` started every queued run (66 empty partial logs),
    printed the interrupted run as a result and replaced the previous complete summary."""
    out = tmp_path / "g"
    out.mkdir()
    previous = {"results.md": "# the previous complete study\n", "results.json": "[]\n"}
    for name, text in previous.items():
        (out / name).write_text(text)
    cmd = [str(fgil_sim), "experiment", "gains", "--jobs", "1", "--out", str(out), "--mlp", str(FIXTURES / "nn_mlp.safetensors")]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not list(out.glob("gains/*/*/run.mcap")) and time.monotonic() < deadline:
        time.sleep(0.05)  # until the first run is done: the interrupt lands among the runs
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    for name, text in previous.items():
        assert (out / name).read_text() == text, f"{name} was replaced by a study cut short"
    runs = list(out.glob("gains/*/*"))
    assert 1 <= len(runs) <= 3 and len(runs) < 19, [str(r) for r in runs]
    assert not list(out.rglob("*.partial-*")), "every run that started ended complete"
    assert "IoU" not in "".join(line for line in stderr.splitlines() if "interrupted" in line)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--runs", "0"], "--runs 0: must be in 1..=1000"),
        (["--runs", "1000000000"], "--runs 1000000000: must be in 1..=1000"),
        (["--jobs", "0"], "--jobs 0: must be in 1..=256"),
        (["--jobs", "100000"], "--jobs 100000: must be in 1..=256"),
    ],
)
def test_experiment_counts_are_bounded_before_any_work(fgil_sim: Path, tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "s"
    r = subprocess.run([str(fgil_sim), "experiment", "all", "--out", str(out), *args], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and message in r.stderr, r.stderr
    assert not out.exists(), "refused before any file"


def test_collect_and_batches_bound_their_threads(fgil_sim: Path, upper: Path, tmp_path: Path) -> None:
    r = subprocess.run([str(fgil_sim), "collect", "--jobs", "0", "--out", str(tmp_path / "d")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "--jobs 0: must be in 1..=256" in r.stderr, r.stderr
    rollout = fgil.sim.Rollout(upper, height_m=0.01)
    with pytest.raises(fgil.ParameterError, match="threads 100000: must be in 1..=256"):
        fgil.sim.run_batch(FIXTURES / "nn_mlp.safetensors", [rollout], threads=100_000)


def test_demo_refuses_a_model_its_table_would_mislabel(fgil_sim: Path, tmp_path: Path) -> None:
    """`demo --mlp lstm.safetensors` labelled the LSTM's rows "MLP"."""
    r = subprocess.run([str(fgil_sim), "demo", "--mlp", str(FIXTURES / "nn_lstm.safetensors"), "--out", str(tmp_path / "d")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1 and "is an lstm network, expected an mlp" in r.stderr, r.stderr
    assert not (tmp_path / "d").exists()


def test_a_run_that_faults_exits_1_with_its_outputs(fgil_sim: Path, upper: Path, tmp_path: Path) -> None:
    """`fgil-sim run` exited 0 on a FAULT (the hardware command exits 1)."""
    out = tmp_path / "r"
    cmd = [str(fgil_sim), "run", "--model", str(FIXTURES / "nn_mlp.safetensors"), "--upper", str(upper), "--height", "1cm", "--ood-sigma", "0.01", "--ood-fault", "--no-timing", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "FAULT" in r.stdout and "fault" in r.stderr, (r.stdout, r.stderr)
    assert json.loads((out / "summary.json").read_text())["fault"] is not None


@pytest.mark.parametrize(("command", "flag"), [(["write", "--text", "T", "--height", "1cm"], "--model"), (["demo"], "--mlp")])
def test_a_missing_shipped_model_names_the_commands_own_flag(fgil_sim: Path, tmp_path: Path, command: list[str], flag: str) -> None:
    """The hint said "--mlp / --lstm" to commands whose option is --model."""
    import os
    import shutil

    exe = tmp_path / "bin" / "fgil-sim"
    exe.parent.mkdir()
    shutil.copy(fgil_sim, exe)  # no assets/models above it
    env = {k: v for k, v in os.environ.items() if k != "FGIL_MODELS_DIR"}
    r = subprocess.run([str(exe), *command, "--out", str(tmp_path / "o")], capture_output=True, text=True, env=env, timeout=60)
    assert r.returncode == 1 and f"pass the weight file ({flag} FILE)" in r.stderr, r.stderr


def test_run_batch_memory_is_bounded_by_the_batch_not_the_rollouts(upper: Path, tmp_path: Path) -> None:
    """Issue 25: `run_batch` with 10 000 rollouts grew past 3.4 GB in 4 s whatever `batch` (a
    copy of the record per rollout, made before any ran). The records are shared now: a child
    process given 10 000 rollouts stays far below that for 8 s (then it is killed)."""
    import sys

    code = (
        "import sys, fgil\n"
        "r = fgil.sim.Rollout(sys.argv[1], height_m=0.01)\n"
        "fgil.sim.run_batch(sys.argv[2], [r] * 10_000, batch=8, threads=1)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code, str(upper), str(FIXTURES / "nn_mlp.safetensors")], stderr=subprocess.PIPE)
    peak_kib = 0
    try:
        deadline = time.monotonic() + 8.0
        while time.monotonic() < deadline and proc.poll() is None:
            with open(f"/proc/{proc.pid}/status") as f:
                rss = next(line for line in f if line.startswith("VmRSS"))
            peak_kib = max(peak_kib, int(rss.split()[1]))
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
    finally:
        proc.kill()
        proc.communicate(timeout=30)
    assert 0 < peak_kib < 1024 * 1024, f"{peak_kib / 1024:.0f} MiB"
