"""`fgil.Policy` against PyTorch, its bad-input errors, and the --quick train round trip."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

import fgil
from fgil.export import NOTHING_HELD, export
from fgil.models import PAPER_LSTM_SIZES, PAPER_MLP_SIZES, Lstm, Mlp

TOL = 2e-6  # normalized units (the bound)


def random_stats(rng: np.random.Generator, n_in: int, n_out: int) -> dict:
    return {
        "channels": NOTHING_HELD,
        "input_mean": rng.normal(0.0, 0.5, n_in).astype(np.float32),
        "input_std": rng.uniform(0.2, 2.0, n_in).astype(np.float32),
        "output_mean": rng.normal(0.0, 0.5, n_out).astype(np.float32),
        "output_std": rng.uniform(0.2, 2.0, n_out).astype(np.float32),
    }


@pytest.fixture(scope="module")
def paper_mlp(tmp_path_factory: pytest.TempPathFactory) -> tuple[Mlp, Path, dict]:
    torch.manual_seed(1)
    model = Mlp(PAPER_MLP_SIZES).eval()
    stats = random_stats(np.random.default_rng(1), 35, 42)
    path = export(model, tmp_path_factory.mktemp("w") / "mlp.safetensors", **stats)
    return model, path, stats


def test_mlp_parity_with_pytorch(paper_mlp: tuple[Mlp, Path, dict]) -> None:
    model, path, stats = paper_mlp
    policy = fgil.Policy.load(path)
    assert policy.architecture == "mlp" and (policy.input_dim, policy.output_dim) == (35, 42)
    x_n = np.random.default_rng(2).normal(size=(64, 35)).astype(np.float32)
    with torch.no_grad():
        want = model(torch.from_numpy(x_n)).numpy()
    got = policy.predict_normalized(x_n)
    assert np.abs(got - want).max() < TOL
    one = policy.predict_normalized(x_n[3])
    assert one.shape == (42,) and np.abs(one - want[3]).max() < TOL
    # Physical units: normalization inside.
    x = stats["input_mean"] + stats["input_std"] * x_n
    y = policy.predict(x)
    y_n = (y - stats["output_mean"]) / stats["output_std"]
    assert np.abs(y_n - want).max() < 1e-5


def test_lstm_parity_step_by_step(tmp_path: Path) -> None:
    torch.manual_seed(3)
    model = Lstm(PAPER_LSTM_SIZES).eval()
    path = export(model, tmp_path / "lstm.safetensors", **random_stats(np.random.default_rng(3), 35, 42))
    policy = fgil.Policy.load(path, architecture="lstm")
    x_n = np.random.default_rng(4).normal(size=(40, 35)).astype(np.float32)
    state, want = None, []
    with torch.no_grad():
        for k in range(len(x_n)):
            y, state = model(torch.from_numpy(x_n[k]).view(1, 1, -1), state)
            want.append(y.view(-1).numpy())
    got = np.stack([policy.predict_normalized(x_n[k]) for k in range(len(x_n))])
    err = np.abs(got - np.stack(want)).max(axis=1)
    assert err.max() < TOL, f"step {err.argmax()}: {err.max():.2e}"
    # The state is carried: a batch call continues, reset starts over.
    policy.reset()
    again = policy.predict_normalized(x_n)
    assert np.abs(again - np.stack(want)).max() < TOL
    assert np.abs(policy.predict_normalized(x_n[0]) - want[0]).max() > 1e-4


def test_policy_bad_input(paper_mlp: tuple[Mlp, Path, dict], tmp_path: Path) -> None:
    _, path, _ = paper_mlp
    policy = fgil.Policy.load(path)
    x64 = np.random.default_rng(5).normal(size=35)
    np.testing.assert_array_equal(policy.predict(x64), policy.predict(x64.astype(np.float32)))
    np.testing.assert_array_equal(policy.predict(list(x64)), policy.predict(x64.astype(np.float32)))
    for shape in [(34,), (2, 36), (2, 3, 35)]:
        with pytest.raises(ValueError, match=r"expected shape \(35,\) or \(N, 35\)"):
            policy.predict(np.zeros(shape, np.float32))
    with pytest.raises(TypeError, match="complex"):
        policy.predict(np.zeros(35, np.complex64))
    with pytest.raises(fgil.NonFiniteError, match="row 0, column 4"):
        policy.predict(np.r_[np.zeros(4), np.nan, np.zeros(30)])
    with pytest.raises(fgil.NonFiniteError, match=r"beyond float32's range .* value 1e300 at row 0, column 3"):  # issue 13: was "inf"
        policy.predict(np.r_[np.zeros(3), 1e300, np.zeros(31)])
    with pytest.raises(fgil.NonFiniteError, match="row 2, column 7"):  # issue 13: was "channel 77"
        policy.predict(np.where(np.arange(105).reshape(3, 35) == 77, np.nan, 0.0))
    with pytest.raises(fgil.WeightsError, match="missing.safetensors"):
        fgil.Policy.load(tmp_path / "missing.safetensors")
    corrupt = tmp_path / "corrupt.safetensors"
    corrupt.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(fgil.WeightsError, match="corrupt.safetensors"):
        fgil.Policy.load(corrupt)
    with pytest.raises(fgil.WeightsError, match="not the lstm"):
        fgil.Policy.load(path, architecture="lstm")


def test_wrong_tensor_shape_is_refused(tmp_path: Path) -> None:
    from safetensors.numpy import load_file as np_load, save_file

    torch.manual_seed(0)
    path = export(Mlp((35, 16, 42)), tmp_path / "m.safetensors", **random_stats(np.random.default_rng(0), 35, 42))
    tensors = np_load(str(path))
    tensors["mlp.0.weight"] = np.zeros((16, 34), np.float32)
    from safetensors import safe_open

    with safe_open(str(path), "np") as f:
        meta = f.metadata()
    bad = tmp_path / "bad.safetensors"
    save_file(tensors, str(bad), metadata=meta)
    with pytest.raises(fgil.WeightsError, match="bad.safetensors.*mlp.0.weight"):
        fgil.Policy.load(bad)


@pytest.mark.parametrize("arch", ["mlp", "lstm"])
def test_quick_train_export_load_predict(dataset: Path, tmp_path: Path, arch: str) -> None:
    t0 = time.perf_counter()
    out = tmp_path / arch
    cmd = [sys.executable, "-m", "fgil.train", "--data", str(dataset), "--model", arch, "--out", str(out), "--quick", "--no-progress", "--threads", "2"]
    # A generous bound, not a speed check: with both cores busy the MLP's run (14 s idle, 54 s
    # measured loaded) once passed 300 s.
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=1500)
    assert r.returncode == 0, r.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["epochs_run"] == 4 and metrics["train_sequences"] == 560 and metrics["val_sequences"] == 140
    assert (out / "loss.png").read_bytes()[:4] == b"\x89PNG"
    hist = metrics["history"]
    assert metrics["best_val_loss"] == min(h["val_loss"] for h in hist)
    policy = fgil.Policy.load(out / f"{arch}.safetensors", architecture=arch)
    meta = policy.metadata
    assert meta["training"]["settings"]["lr"] == 1e-4 and meta["training"]["settings"]["batch_size"] == 128
    assert meta["dof_names"][2] == "crane_x7_upper_arm_revolute_part_rotate_joint"
    # Parity of the exported checkpoint with the same weights in PyTorch.
    sizes = meta["layer_sizes"]
    model = (Mlp if arch == "mlp" else Lstm)(sizes).eval()
    state = {k: v for k, v in load_file(str(out / f"{arch}.safetensors")).items() if not k.startswith("norm.")}
    model.load_state_dict(state)
    x_n = np.random.default_rng(6).normal(size=(20, 35)).astype(np.float32)
    with torch.no_grad():
        want = model(torch.from_numpy(x_n)) if arch == "mlp" else model(torch.from_numpy(x_n)[None])[0][0]
    assert np.abs(policy.predict_normalized(x_n) - want.numpy()).max() < TOL
    # A physical input from the data gives a physical prediction of the right size.
    y = policy.predict(np.zeros((3, 35)))
    assert y.shape == (3, 42) and np.all(np.isfinite(y))
    print(f"{arch} --quick round trip: {time.perf_counter() - t0:.1f} s")


def wait_for_epoch(proc: subprocess.Popen, epochs: int, timeout_secs: float = 600.0) -> bytes:
    """Reads the training's progress bar (stderr) until `epochs` epochs are done: what the
    test waits for is the event, not a time (a loaded machine loaded the data in more than the
    8 s this test used to sleep, and the signal then came before any epoch)."""
    import os
    import re
    import select

    seen = b""

    def done() -> int:
        return max((int(n) for n in re.findall(rb"(\d+)/\d+ \[", seen)), default=0)

    deadline = time.monotonic() + timeout_secs
    while done() < epochs and time.monotonic() < deadline and proc.poll() is None:
        if select.select([proc.stderr], [], [], 1.0)[0]:
            seen += os.read(proc.stderr.fileno(), 65536)
    assert done() >= epochs, seen[-2000:]
    return seen


def test_sigterm_keeps_the_best_checkpoint(dataset: Path, tmp_path: Path) -> None:
    import signal as sig

    out = tmp_path / "term"
    cmd = [sys.executable, "-m", "fgil.train", "--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--epochs", "100000", "--threads", "1"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_epoch(proc, 1)
    proc.send_signal(sig.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr  # 128 + SIGTERM: interrupted, everything written
    said = stderr.decode().strip().splitlines()[-1]
    assert said.startswith("interrupted at epoch ") and " of 100000: " in said and "continue with --resume" in said, said
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped_by"] == "interrupted" and metrics["epochs_run"] >= 1
    assert fgil.Policy.load(out / "mlp.safetensors").metadata["training"]["best_epoch"] == metrics["best_epoch"]


def test_a_policy_shared_by_threads(tmp_path: Path) -> None:
    """Issue 13: an MLP is memoryless, so threads may share it; the results are the serial ones."""
    from concurrent.futures import ThreadPoolExecutor

    path = export(Mlp((35, 64, 42)), tmp_path / "m.safetensors", **random_stats(np.random.default_rng(1), 35, 42))
    policy = fgil.Policy.load(path)
    xs = np.random.default_rng(2).normal(size=(2000, 35)).astype(np.float32)
    want = np.stack([policy.predict(x) for x in xs])  # serial, the same single-row kernel
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda i: policy.predict(xs[i]), range(len(xs))))
    assert np.array_equal(np.stack(got), want)


def test_a_busy_lstm_refuses_another_thread(tmp_path: Path) -> None:
    """Issue 13 item 1: an LSTM carries state, so a second thread is refused with a clear
    fgil error (it was a bare "Already borrowed"); nothing else is raised."""
    from concurrent.futures import ThreadPoolExecutor

    path = export(Lstm((35, 64, 64, 42)), tmp_path / "l.safetensors", **random_stats(np.random.default_rng(5), 35, 42))
    policy = fgil.Policy.load(path)
    xs = np.random.default_rng(6).normal(size=(3000, 35)).astype(np.float32)

    def call(_: int) -> str:
        try:
            policy.predict(xs)
            return "ok"
        except fgil.ParameterError as e:
            assert "another thread" in str(e) and "Policy.load" in str(e), e
            return "refused"

    with ThreadPoolExecutor(4) as pool:
        outcomes = list(pool.map(call, range(16)))
    assert "refused" in outcomes and "ok" in outcomes, outcomes


def test_an_lstm_batch_with_a_bad_row_runs_nothing(tmp_path: Path) -> None:
    """Issue 13: the whole batch is checked first, so the LSTM's state is not advanced."""
    path = export(Lstm((35, 16, 16, 42)), tmp_path / "l.safetensors", **random_stats(np.random.default_rng(3), 35, 42))
    a, b = fgil.Policy.load(path), fgil.Policy.load(path)
    xs = np.random.default_rng(4).normal(size=(6, 35)).astype(np.float32)
    bad = xs.copy()
    bad[3, 7] = np.nan
    with pytest.raises(fgil.NonFiniteError, match="row 3, column 7"):
        a.predict(bad)
    assert np.array_equal(a.predict(xs), b.predict(xs)), "the failed call left the state as it was"
