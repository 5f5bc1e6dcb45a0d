"""Training under hostile or damaged input: checkpoints that are never unpickled and are
checked whole, counts in range before any work, SIGHUP, manifests that cannot leak validation
trials or escape their folder, a rollout cache keyed by content and kept out of the dataset,
weight files with impossible statistics, and outputs of the ordinary mode."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import save_file

import fgil
from fgil.train import MAX_THREADS, QUICK_MLP_SIZES, TrainConfig, train

CLI = [sys.executable, "-m", "fgil.train"]


def quick(**kw) -> TrainConfig:
    base = dict(model="mlp", layer_sizes=QUICK_MLP_SIZES, epochs=1, threads=1, select="val_loss", rollout_every=0)
    return TrainConfig(**{**base, **kw})


def run_cli(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(r: subprocess.CompletedProcess, code: int, *words: str) -> None:
    """A user error: the exit code, one line on stderr naming the problem, no traceback."""
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith("error: ") and all(w in r.stderr for w in words), r.stderr


@pytest.fixture(scope="module")
def trained(dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run of one epoch, whose checkpoint the tests below damage (in copies)."""
    out = tmp_path_factory.mktemp("trained")
    train(dataset, out, quick(), progress=False)
    return out


def copy_run(trained: Path, tmp_path: Path) -> Path:
    out = tmp_path / "run"
    shutil.copytree(trained, out)
    return out


# -- 1, 2: checkpoints ---------------------------------------------------------------------


class _Marker:
    """Unpickling this creates a file: what a crafted checkpoint could do instead."""

    def __init__(self, path: Path) -> None:
        self.path = str(path)

    def __reduce__(self):
        return (exec, (f"open({self.path!r}, 'w').close()",))


def test_a_crafted_pickle_checkpoint_runs_nothing(dataset: Path, trained: Path, tmp_path: Path) -> None:
    out = copy_run(trained, tmp_path)
    marker = tmp_path / "pwned"
    torch.save({"config": _Marker(marker), "model": {}}, out / "checkpoint.pt")
    r = run_cli("--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--epochs", "1", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--resume", "--no-progress")
    assert not marker.exists(), "the checkpoint was unpickled"
    assert_one_line_error(r, 2, "pickle", "never loaded", "without --resume")


def test_an_old_pickled_checkpoint_says_to_restart(dataset: Path, trained: Path, tmp_path: Path) -> None:
    """A checkpoint of an earlier release (torch.save of plain state) is refused with the fix."""
    out = copy_run(trained, tmp_path)
    torch.save({"model": {"mlp.0.weight": torch.zeros(2)}, "history": []}, out / "checkpoint.pt")
    with pytest.raises(fgil.WeightsError, match="is a pickle .* train again without --resume"):
        train(dataset, out, quick(), progress=False, resume=True)


def _edit_checkpoint(path: Path, edit, sign: bool = True) -> None:
    """``edit(tensors, values)`` applied to a checkpoint, signed again (its sha256 recomputed,
    as a crafted file would be) unless ``sign`` is False: the checks of the values themselves
    are then what refuses it."""
    from fgil.train import _checkpoint_sha256

    with safe_open(str(path), "pt") as f:
        meta = f.metadata()
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    values = json.loads(meta["fgil.checkpoint"])
    edit(tensors, values)
    if sign and isinstance(values, dict):
        values = json.loads(json.dumps(values))
        values["sha256"] = _checkpoint_sha256(tensors, values)
    save_file(tensors, str(path), metadata={"fgil.checkpoint": json.dumps(values)})


def _raw_record(path: Path, record: str) -> None:
    """The checkpoint's tensors with ``record`` as its metadata, verbatim."""
    with safe_open(str(path), "pt") as f:
        tensors = {k: f.get_tensor(k) for k in f.keys()}
    save_file(tensors, str(path), metadata={"fgil.checkpoint": record})


def _flip_a_tensor_bit(path: Path) -> None:
    """One bit of the tensor data flipped (the header, and so the record, intact)."""
    b = bytearray(path.read_bytes())
    start = 8 + int.from_bytes(b[:8], "little")
    b[start + (len(b) - start) // 2] ^= 0x01
    path.write_bytes(bytes(b))


def _with_rollouts(v: dict, iou=0.5, chamfer=3.0, faults=0) -> None:
    v["history"][0].update(rollout_iou=iou, rollout_chamfer_mm=chamfer, rollout_faults=faults)


def _deep(levels: int) -> str:
    return "[" * levels + "]" * levels


def _set(tensors: dict, name: str, index: int, value: float) -> None:
    t = tensors[name].clone()
    t.view(-1)[index] = value
    tensors[name] = t


DAMAGE = {
    "truncated": (lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]), "damaged or not a checkpoint"),
    "random bytes": (lambda p: p.write_bytes(np.random.default_rng(0).bytes(5000)), "damaged or not a checkpoint"),
    "empty": (lambda p: p.write_bytes(b""), "damaged or not a checkpoint"),
    "a missing tensor": (lambda p: _edit_checkpoint(p, lambda t, v: t.pop("optimizer/0/exp_avg")), r"missing \['optimizer/0/exp_avg'\]"),
    "a wrong shape": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"model/mlp.0.weight": torch.zeros(64, 34)})), r"'model/mlp.0.weight' is torch.float32 \[64, 34\], expected torch.float32 \[64, 35\]"),
    "a wrong dtype": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"rng/torch": t["rng/torch"].float()})), "'rng/torch' is torch.float32"),
    "a NaN weight": (lambda p: _edit_checkpoint(p, lambda t, v: _set(t, "model/mlp.1.bias", 3, float("nan"))), r"'model/mlp.1.bias' has a non-finite value \(nan\) at flat index 3"),
    "an inf in Adam's state": (lambda p: _edit_checkpoint(p, lambda t, v: _set(t, "optimizer/2/exp_avg_sq", 7, float("inf"))), r"'optimizer/2/exp_avg_sq' has a non-finite value \(inf\) at flat index 7"),
    "a NaN in the kept model": (lambda p: _edit_checkpoint(p, lambda t, v: _set(t, "best/mlp.0.weight", 0, float("nan"))), "'best/mlp.0.weight' has a non-finite value"),
    "no history": (lambda p: _edit_checkpoint(p, lambda t, v: v.pop("history")), r"other keys than a checkpoint's \(missing \['history'\]"),
    "history not a list": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(history={})), "'history' is not a list"),
    "a history out of order": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(epoch=5)), r"'history'\[0\] is epoch 5, expected 1"),
    "a loss that is text": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(val_loss="low")), r"'history'\[0\] lacks a number for val_loss"),
    "a kept epoch never run": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(epoch=9)), r"'best.epoch' = 9"),
    "a foreign format": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(format="other/1")), "format 'other/1'"),
    "no record": (lambda p: save_file({"a": torch.zeros(1)}, str(p)), "lacks a readable 'fgil.checkpoint' record"),
    # -- the re-audit: values of the right type, out of their range or inconsistent
    "Adam's step negative": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"optimizer/0/step": torch.tensor(-1.0)})), r"'optimizer/0/step' = -1 is not the \d+ optimizer steps of its 1 epochs"),
    "Adam's step 3e38": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"optimizer/3/step": torch.tensor(3e38)})), "'optimizer/3/step' = 3e\\+38 is not the"),
    "Adam's step fractional": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"optimizer/1/step": t["optimizer/1/step"] + 0.5})), "'optimizer/1/step' = .* is not the"),
    "Adam's step one more": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"optimizer/2/step": t["optimizer/2/step"] + 1})), "'optimizer/2/step' = .* is not the"),
    "a negative second moment": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"optimizer/0/exp_avg_sq": -t["optimizer/0/exp_avg_sq"] - 1.0})), r"'optimizer/0/exp_avg_sq' has a negative second moment \(-1.*\) at flat index 0"),
    "a random torch RNG state": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"rng/torch": torch.randint(0, 256, t["rng/torch"].shape, dtype=torch.uint8, generator=torch.Generator().manual_seed(1))})), "'rng/torch' is not a state of torch's random generator"),
    "a random data RNG state": (lambda p: _edit_checkpoint(p, lambda t, v: t.update({"rng/generator": torch.randint(0, 256, t["rng/generator"].shape, dtype=torch.uint8, generator=torch.Generator().manual_seed(2))})), "'rng/generator' is not a state of torch's random generator"),
    "a NaN score": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(score=[float("nan")])), r"'best' \(epoch 1, score \[nan\]\) is not what its history selects by val_loss \(epoch 1, score"),
    "a score of -inf": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(score=[float("-inf")])), r"'best' \(epoch 1, score \[-inf\]\) is not what"),
    "a score of another epoch": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(score=[-1e30])), r"score \[-1e\+30\]\) is not what its history selects"),
    "kept epoch 0 of 1": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(epoch=0, score=[float("inf")])), r"'best' \(epoch 0, score \[inf\]\) is not what its history selects by val_loss \(epoch 1"),
    "a kept epoch of 1.0": (lambda p: _edit_checkpoint(p, lambda t, v: v["best"].update(epoch=1.0)), r"'best.epoch' = 1.0 is not an epoch"),
    "a NaN validation loss": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(val_loss=float("nan"))), r"'history'\[0\].val_loss = nan is not a finite loss >= 0"),
    "an infinite training loss": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(train_loss=float("inf"))), r"'history'\[0\].train_loss = inf is not a finite loss"),
    "a negative loss": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(train_loss=-0.5)), r"'history'\[0\].train_loss = -0.5 is not"),
    "an IoU of 2.5": (lambda p: _edit_checkpoint(p, lambda t, v: _with_rollouts(v, iou=2.5)), r"'history'\[0\].rollout_iou = 2.5 is not an IoU in \[0, 1\]"),
    "an IoU alone": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(rollout_iou=0.5)), r"'history'\[0\] lacks a number for rollout_chamfer_mm, rollout_faults"),
    "a NaN Chamfer distance": (lambda p: _edit_checkpoint(p, lambda t, v: _with_rollouts(v, chamfer=float("nan"))), r"rollout_chamfer_mm = nan is not a distance"),
    "more faults than rollouts": (lambda p: _edit_checkpoint(p, lambda t, v: _with_rollouts(v, faults=7)), r"rollout_faults = 7 is not a count of faults in 0..6"),
    "an epoch before its predecessor": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(wall_secs=-1.0)), r"'history'\[0\].wall_secs = -1.0 is not a time"),
    "samples 10^400": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(samples=10**400)), r"'samples' = <an integer of 1329 bits> is not the 1 epochs' \d+ samples"),
    "samples one more": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(samples=v["samples"] + 1)), r"'samples' = \d+ is not the 1 epochs'"),
    "no steps per epoch": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(steps_per_epoch=0)), r"'steps_per_epoch' = 0, 'samples_per_epoch' = \d+ are not counts"),
    "a wall time of 1e308": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(wall_secs=1e308)), r"'wall_secs' = 1e\+308 is not a duration"),
    "an unknown key": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(zzz=1)), r"unexpected \['zzz'\]"),
    "an unknown key in an epoch": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(extra=[])), r"'history'\[0\] has keys no epoch has: \['extra'\]"),
    "the previous format": (lambda p: _edit_checkpoint(p, lambda t, v: v.update(format="fgil-checkpoint/1")), "is of an earlier release .*without a checksum"),
    "a record nested 100 000 deep": (lambda p: _raw_record(p, _deep(100_000)), "record nests 100000 levels deep \\(at most 16\\)"),
    "a setting nested 100 000 deep": (lambda p: _raw_record(p, _read_record(p)[:-1] + ', "deep": ' + '{"a": ' * 100_000 + "null" + "}" * 100_000 + "}"), "record nests 100001 levels deep"),
    "an integer of 5000 digits": (lambda p: _raw_record(p, '{"samples": ' + "9" * 5000 + "}"), "lacks a readable 'fgil.checkpoint' record \\(Exceeds the limit"),
    # -- damage that keeps every value plausible: only the checksum tells
    "a bit flipped in a tensor": (_flip_a_tensor_bit, "do not match the sha256 they were written with"),
    "a loss edited, not signed": (lambda p: _edit_checkpoint(p, lambda t, v: v["history"][0].update(val_loss=v["history"][0]["val_loss"] * 0.5), sign=False), "do not match the sha256"),
    "a weight edited, not signed": (lambda p: _edit_checkpoint(p, lambda t, v: _set(t, "best/mlp.0.weight", 0, 0.25), sign=False), "do not match the sha256"),
    "no checksum": (lambda p: _edit_checkpoint(p, lambda t, v: v.pop("sha256"), sign=False), "do not match the sha256"),
}


def _read_record(path: Path) -> str:
    with safe_open(str(path), "pt") as f:
        return f.metadata()["fgil.checkpoint"]


def _no_data_load(*_args, **_kw):
    raise AssertionError("the data were loaded before the input was refused")


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_a_damaged_checkpoint_is_refused_naming_why(dataset: Path, trained: Path, tmp_path: Path, damage: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import fgil.train as ft

    out = copy_run(trained, tmp_path)
    apply, message = DAMAGE[damage]
    apply(out / "checkpoint.pt")
    before = (out / "mlp.safetensors").read_bytes()
    monkeypatch.setattr(ft, "build_sequences", _no_data_load)
    with pytest.raises(fgil.WeightsError, match=message) as e:
        train(dataset, out, quick(epochs=2), progress=False, resume=True)
    assert "checkpoint.pt" in str(e.value) and "without --resume" in str(e.value)
    assert (out / "mlp.safetensors").read_bytes() == before, "nothing written"


def test_a_damaged_checkpoint_is_one_line_on_the_cli(dataset: Path, trained: Path, tmp_path: Path) -> None:
    out = copy_run(trained, tmp_path)
    _edit_checkpoint(out / "checkpoint.pt", lambda t, v: _set(t, "model/mlp.0.weight", 2, float("nan")))
    r = run_cli("--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--epochs", "2", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--resume", "--no-progress")
    assert_one_line_error(r, 2, "'model/mlp.0.weight'", "non-finite")


@pytest.mark.parametrize("damage", ["Adam's step negative", "a random data RNG state", "a record nested 100 000 deep", "samples 10^400", "a negative second moment", "a bit flipped in a tensor"])
def test_the_re_audits_checkpoints_are_one_line_on_the_cli(dataset: Path, trained: Path, tmp_path: Path, damage: str) -> None:
    """Each was a traceback (ZeroDivisionError, "Invalid mt19937 state", RecursionError), a run
    lost to an OverflowError at its end, NaN losses, or a silent resume."""
    out = copy_run(trained, tmp_path)
    DAMAGE[damage][0](out / "checkpoint.pt")
    before = _outputs(out)
    r = run_cli("--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--epochs", "4", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--resume", "--no-progress")
    assert_one_line_error(r, 2, "checkpoint.pt", "train again without --resume")
    assert _outputs(out) == before


def test_a_checkpoint_resumes_only_on_its_own_data(dataset: Path, trained: Path, tmp_path: Path) -> None:
    """The same settings on other trials would continue another run's Adam state and counts."""
    from fgil.dataset import read_manifest

    train_files, val_files, _ = read_manifest(dataset)
    other = tmp_path / "other"
    other.mkdir()
    for f in [*train_files[:-5], *val_files]:
        os.link(f, other / f.name)
    manifest = {"format": "fgil-dataset/1", "complete": True, "train": [f.name for f in train_files[:-5]], "validation": [f.name for f in val_files]}
    (other / "manifest.json").write_text(json.dumps(manifest))
    out = copy_run(trained, tmp_path)
    before = _outputs(out)
    with pytest.raises(fgil.ParameterError, match=r"checkpoint.pt: was trained on other data \(\d+ optimizer steps, \d+ samples per epoch; .*other gives"):
        train(other, out, quick(epochs=2), progress=False, resume=True)
    assert _outputs(out) == before


def test_the_checkpoint_holds_no_pickle_and_resumes(dataset: Path, trained: Path, tmp_path: Path) -> None:
    out = copy_run(trained, tmp_path)
    head = (out / "checkpoint.pt").read_bytes()[:16]
    assert not head.startswith(b"PK") and head[:1] != b"\x80"
    with safe_open(str(out / "checkpoint.pt"), "pt") as f:
        record = json.loads(f.metadata()["fgil.checkpoint"])
    assert record["format"] == "fgil-checkpoint/2" and len(record["sha256"]) == 64
    m = train(dataset, out, quick(epochs=2), progress=False, resume=True)
    assert [h["epoch"] for h in m["history"]] == [1, 2]


# -- 3: counts in range, before any work ---------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"threads": 100000}, rf"threads = 100000 \(--threads\): must be in 0..{MAX_THREADS}"),
        ({"threads": -1}, "threads = -1"),
        ({"epochs": 0}, r"epochs = 0 \(--epochs\): must be an integer >= 1"),
        ({"batch_size": 0}, "batch_size = 0"),
        ({"batch_size": -5}, "batch_size = -5"),
        ({"patience": 0}, "patience = 0"),
        ({"lstm_window": -1}, "lstm_window = -1"),
        ({"rollout_every": -2}, "rollout_every = -2"),
        ({"seed": -1}, "seed = -1"),
        ({"epochs": 2.5}, "epochs = 2.5"),
        ({"lr": float("inf")}, "lr = inf"),
        ({"lr": float("nan")}, "lr = nan"),
        ({"lr": 1e30}, r"lr = 1e\+30 \(--lr\): must be in \[1.18e-38, 10\]"),
        ({"lr": 1e308}, r"lr = 1e\+308 \(--lr\): must be in"),
        ({"lr": 10.5}, "lr = 10.5"),
        ({"lr": 1e-45}, "lr = 1e-45"),
        ({"lr": True}, "lr = True"),
        ({"noise_variance": 1e6}, r"noise_variance = 1000000.0 \(--noise-variance\): must be a finite number in \[0, 100\]"),
        ({"max_minutes": 0.0}, "max_minutes = 0.0"),
        ({"noise_variance": float("nan")}, "noise_variance = nan"),
    ],
)
def test_counts_outside_their_range_are_refused(kw: dict, message: str) -> None:
    with pytest.raises(fgil.ParameterError, match=message):
        quick(**kw)


def test_the_cli_refuses_a_bad_count_before_any_work(tmp_path: Path) -> None:
    out = tmp_path / "out"
    for flags, name in ((["--lr", "1e30"], "--lr"), (["--lr", "1e308"], "--lr"), (["--threads", "100000"], "--threads"), (["--threads", "-3"], "--threads"), (["--epochs", "0"], "--epochs"), (["--batch-size", "0"], "--batch-size"), (["--patience", "-1"], "--patience")):
        r = run_cli("--data", str(tmp_path / "no-such-dataset"), "--model", "mlp", "--out", str(out), "--quick", *flags)
        assert_one_line_error(r, 2, name)
        assert not out.exists()
    r = run_cli("--help")
    assert f"0..{MAX_THREADS}" in " ".join(r.stdout.split()) and "4 × the" in r.stdout, r.stdout
    assert MAX_THREADS == 4 * len(os.sched_getaffinity(0))


# -- 4: SIGHUP -------------------------------------------------------------------------------


def test_sighup_keeps_the_best_checkpoint(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "hup"
    cmd = [*CLI, "--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--epochs", "100000", "--select", "val_loss", "--rollout-every", "0", "--threads", "1"]
    seen: list[bytes] = []
    # the stop signals as a terminal's child has them: a suite run under `nohup` passes its
    # ignored SIGHUP on, and the run (rightly) kept going (the CI's 120 s timeout)
    with subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=_default_stop_signals) as proc:
        reader = threading.Thread(target=lambda: seen.extend(iter(lambda: proc.stderr.read1(4096), b"")), daemon=True)
        reader.start()
        deadline = time.monotonic() + 120
        while b"val=" not in b"".join(seen) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)  # the progress bar shows the losses once an epoch is done
        proc.send_signal(signal.SIGHUP)
        proc.wait(timeout=120)
        reader.join(timeout=10)
    stderr = b"".join(seen).decode(errors="replace")
    assert proc.returncode == 129, stderr  # 128 + SIGHUP: interrupted, everything written
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["stopped_by"] == "interrupted" and metrics["epochs_run"] >= 1
    assert fgil.Policy.load(out / "mlp.safetensors").metadata["training"]["best_epoch"] == metrics["best_epoch"]
    resumed = train(dataset, out, quick(epochs=metrics["epochs_run"] + 1, noise="normalized", select="val_loss"), progress=False, resume=True)
    assert resumed["epochs_run"] == metrics["epochs_run"] + 1


def test_under_nohup_a_sighup_is_still_ignored(dataset: Path, tmp_path: Path) -> None:
    """`nohup` asks a run to outlive its terminal: the inherited SIG_IGN is kept."""
    nohup = shutil.which("nohup")
    if nohup is None:
        pytest.skip("no nohup here")
    cmd = [nohup, *CLI, "--data", str(dataset), "--model", "mlp", "--out", str(tmp_path / "o"), "--quick", "--epochs", "100000", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--no-progress"]
    with subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, cwd=tmp_path) as proc:
        time.sleep(4)
        proc.send_signal(signal.SIGHUP)
        time.sleep(2)
        assert proc.poll() is None, "a SIGHUP under nohup stopped the run"
        proc.send_signal(signal.SIGTERM)
        _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr


# -- 6: manifests ------------------------------------------------------------------------------


GOOD = {"format": "fgil-dataset/1", "complete": True, "train": ["a.mcap", "b.mcap"], "validation": ["c.mcap"]}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"validation": ["a.mcap", "b.mcap"]}, r"'validation' shares 2 of its 2 trials with 'train' \(e.g. 'a.mcap'\)"),
        ({"validation": ["c.mcap", "./b.mcap"]}, "'validation' shares 1 of its 2 trials with 'train'"),
        ({"train": ["../other/a.mcap"]}, r"'train'\[0\] = '../other/a.mcap' is not a file name inside the dataset folder"),
        ({"validation": ["/etc/passwd"]}, r"'validation'\[0\] = '/etc/passwd' is not a file name inside"),
        ({"train": ["a.mcap", "sub/../../x.mcap"]}, r"'train'\[1\]"),
        ({"train": ["a.mcap", 3]}, r"'train'\[1\] = 3"),
        ({"train": [""]}, r"'train'\[0\] = ''"),
        ({"train": ["a.mcap", "a.mcap"]}, "'train' lists 'a.mcap' twice"),
        ({"validation": []}, "'validation' is empty"),
        ({"format": "fgil-dataset/9"}, "'format' = 'fgil-dataset/9' is not 'fgil-dataset/1'"),
        ({"complete": "yes"}, "'complete' = 'yes'"),
    ],
)
def test_a_manifest_that_leaks_or_escapes_is_refused(tmp_path: Path, edit: dict, message: str) -> None:
    from fgil.dataset import read_manifest

    (tmp_path / "manifest.json").write_text(json.dumps({**GOOD, **edit}))
    with pytest.raises(fgil.LogError, match=message):
        read_manifest(tmp_path)


def _trial_files(folder: Path, *names: str) -> None:
    """Files named as trials, each of its own bytes (read_manifest does not decode them)."""
    for name in names:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(f"a trial of its own: {name}".encode())


def test_a_good_manifest_reads_with_or_without_format(tmp_path: Path) -> None:
    from fgil.dataset import read_manifest

    _trial_files(tmp_path, "a.mcap", "b.mcap", "c.mcap", "sub/b.mcap")
    for doc in (GOOD, {k: v for k, v in GOOD.items() if k != "format"}, {**GOOD, "train": ["./a.mcap", "sub/b.mcap"]}):
        (tmp_path / "manifest.json").write_text(json.dumps(doc))
        train_files, val_files, _ = read_manifest(tmp_path)
        assert train_files[0] == tmp_path / "a.mcap" and val_files == [tmp_path / "c.mcap"]


def _linked_dataset(tmp_path: Path) -> Path:
    """A dataset folder ``ds`` of trials a, b, c, beside a folder ``other`` of one trial x, with
    the links a manifest could use to reach outside, or to name one file twice."""
    ds, other = tmp_path / "ds", tmp_path / "other"
    ds.mkdir()
    other.mkdir()
    _trial_files(ds, "a.mcap", "b.mcap", "c.mcap")
    _trial_files(other, "x.mcap")
    (ds / "ext.mcap").symlink_to(other / "x.mcap")  # a trial that is a link out of the folder
    (ds / "up").symlink_to("..")  # a directory link: up/other/x.mcap is other's trial
    (ds / "a_link.mcap").symlink_to("a.mcap")
    os.link(ds / "a.mcap", ds / "a_hard.mcap")
    shutil.copyfile(ds / "a.mcap", ds / "a_copy.mcap")
    (ds / "inside.mcap").symlink_to("c.mcap")  # a link within the folder: fine alone
    (ds / "dir.mcap").mkdir()
    return ds


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        ({"train": ["a.mcap", "ext.mcap"]}, r"'train'\[1\] = 'ext.mcap' resolves to .*/other/x.mcap, outside the dataset folder"),
        ({"validation": ["up/other/x.mcap"]}, r"'validation'\[0\] = 'up/other/x.mcap' resolves to .*/other/x.mcap, outside"),
        ({"validation": ["a_link.mcap"]}, r"'validation'\[0\] = 'a_link.mcap' is the same file as 'train'\[0\] = 'a.mcap' \(a validation trial must not be trained on\)"),
        ({"validation": ["a_hard.mcap"]}, r"'validation'\[0\] = 'a_hard.mcap' is the same file as 'train'\[0\] = 'a.mcap'"),
        ({"validation": ["up//ds/a.mcap"]}, r"'validation'\[0\] = 'up/ds/a.mcap' is the same file as 'train'\[0\] = 'a.mcap'"),
        ({"validation": ["a_copy.mcap"]}, r"'validation'\[0\] = 'a_copy.mcap' has the same bytes as 'train'\[0\] = 'a.mcap'"),
        ({"train": ["a.mcap", "b.mcap", "a_hard.mcap"]}, r"'train'\[2\] = 'a_hard.mcap' is the same file as 'train'\[0\] = 'a.mcap' \(a trial is listed once\)"),
        ({"train": ["a.mcap", "up/ds/b.mcap", "b.mcap"]}, r"'train'\[2\] = 'b.mcap' is the same file as 'train'\[1\]"),
        ({"train": ["a.mcap", "missing.mcap"]}, r"'train'\[1\] = 'missing.mcap': no such file in the dataset folder"),
        ({"validation": ["dir.mcap"]}, r"'validation'\[0\] = 'dir.mcap' is not a regular file"),
    ],
)
def test_a_manifest_is_checked_against_the_files_it_resolves_to(tmp_path: Path, edit: dict, message: str) -> None:
    """Links defeated the name checks: a trial linked out of the folder, a directory link
    `up -> ..`, validation trials that were training files under another name (symlink, hard
    link, `up//ds/...`), one file listed twice, a copy."""
    from fgil.dataset import read_manifest

    ds = _linked_dataset(tmp_path)
    (ds / "manifest.json").write_text(json.dumps({**GOOD, **edit}))
    with pytest.raises(fgil.LogError, match=message):
        read_manifest(ds)
    # A link that stays inside the folder and names no other entry's file is a trial.
    (ds / "manifest.json").write_text(json.dumps({**GOOD, "validation": ["inside.mcap"]}))
    assert read_manifest(ds)[1] == [ds / "inside.mcap"]


def test_the_cli_refuses_a_trial_outside_the_folder(tmp_path: Path) -> None:
    ds = _linked_dataset(tmp_path)
    (ds / "manifest.json").write_text(json.dumps({**GOOD, "validation": ["up/other/x.mcap"]}))
    r = run_cli("--data", str(ds), "--model", "mlp", "--out", str(tmp_path / "out"), "--quick")
    assert_one_line_error(r, 2, "'validation'[0] = 'up/other/x.mcap' resolves to", "outside the dataset folder")
    assert not (tmp_path / "out").exists()


def test_the_cli_names_the_manifest_key(tmp_path: Path) -> None:
    (tmp_path / "manifest.json").write_text(json.dumps({**GOOD, "validation": GOOD["train"]}))
    r = run_cli("--data", str(tmp_path), "--model", "mlp", "--out", str(tmp_path / "out"), "--quick")
    assert_one_line_error(r, 2, "'validation' shares", "'train'")


# -- 7, 8: the rollout cache ---------------------------------------------------------------


def _tree(root: Path) -> dict[str, tuple[int, int]]:
    return {str(p.relative_to(root)): (p.stat().st_mtime_ns, p.stat().st_size) for p in [root, *sorted(root.rglob("*"))]}


def test_the_rollout_cache_is_keyed_by_content(tmp_path: Path) -> None:
    from fgil.rollout import ROLLOUT_SET, teach_cases

    drawings = ROLLOUT_SET[:2]
    first = teach_cases(tmp_path, drawings)
    a, b = (c.upper for c in first)
    index_a = json.loads(a.with_suffix(".json").read_text())
    good_a = a.read_bytes()
    stamps = {p: p.stat().st_mtime_ns for p in (a, b)}
    assert [c.upper for c in teach_cases(tmp_path, drawings)] == [a, b]
    assert {p: p.stat().st_mtime_ns for p in (a, b)} == stamps, "an intact entry is reused"
    # Replaced by another teaching: a valid log, but not this drawing's.
    a.write_bytes(b.read_bytes())
    teach_cases(tmp_path, drawings)
    assert a.read_bytes() != b.read_bytes() and json.loads(a.with_suffix(".json").read_text())["recipe"] == index_a["recipe"]
    assert fgil.load_trial_with_info(a)[1].truncated is False
    # Damaged (truncated), then its index edited to claim another recipe: taught again.
    for damage in (lambda: a.write_bytes(good_a[:1000]), lambda: a.with_suffix(".json").write_text(json.dumps({**index_a, "recipe": {**index_a["recipe"], "seed": 8}})), lambda: a.with_suffix(".json").unlink()):
        damage()
        teach_cases(tmp_path, drawings)
        entry = json.loads(a.with_suffix(".json").read_text())
        assert entry["recipe"] == index_a["recipe"] and entry["sha256"] == _sha256(a)
        assert not fgil.load_trial_with_info(a)[1].truncated
    assert b.stat().st_mtime_ns == stamps[b], "the other entry was not touched"


def _sha256(path: Path) -> str:
    import hashlib

    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_training_never_writes_into_its_dataset(dataset: Path, tmp_path: Path) -> None:
    data = tmp_path / "data"
    shutil.copytree(dataset, data, ignore=shutil.ignore_patterns("rollout_uppers"))
    before = _tree(data)
    modes = {p: p.stat().st_mode for p in [data, *data.rglob("*")]}
    for p in modes:
        p.chmod(p.stat().st_mode & ~0o222)  # read-only (a root user could still write: the listing says)
    try:
        out = tmp_path / "out"
        m = train(data, out, quick(epochs=1, select="rollout", rollout_every=1), progress=False)
        assert "rollout_iou" in m["history"][0]
        assert _tree(data) == before, "the dataset folder was written"
        assert len(list((out / "rollout_uppers").glob("*.mcap"))) == 6
        with pytest.raises(fgil.ParameterError, match="inside the dataset folder"):
            train(data, data / "runs", quick(), progress=False)
        with pytest.raises(fgil.ParameterError, match="inside the dataset folder"):
            train(data, data, quick(), progress=False)
    finally:
        for p, mode in modes.items():
            p.chmod(mode)
    assert _tree(data) == before


# -- 5: weight files with impossible statistics -------------------------------------------


def _weights_with(tmp_path: Path, **edit) -> Path:
    from fgil.export import NOTHING_HELD, export
    from fgil.models import Mlp

    path = export(Mlp((35, 8, 42)), tmp_path / "ok.safetensors", input_mean=np.zeros(35), input_std=np.ones(35), output_mean=np.zeros(42), output_std=np.ones(42), channels=NOTHING_HELD)
    with safe_open(str(path), "pt") as f:
        meta, tensors = f.metadata(), {k: f.get_tensor(k) for k in f.keys()}
    for name, (i, v) in edit.items():
        _set(tensors, name.replace("__", "."), i, v)
    bad = tmp_path / "bad.safetensors"
    save_file(tensors, str(bad), metadata=meta)
    return bad


@pytest.mark.parametrize(("value", "shown"), [(1e-38, "1e-38"), (-2.0, "-2"), (0.0, "0"), (1e-20, "1e-20")])
def test_the_runtime_refuses_a_tiny_or_negative_std(tmp_path: Path, value: float, shown: str) -> None:
    bad = _weights_with(tmp_path, norm__input_std=(4, value))
    with pytest.raises(fgil.WeightsError, match=rf"'norm.input_std'\[4\] = {shown} must be > 0, at least 1e-12"):
        fgil.Policy.load(bad)
    bad = _weights_with(tmp_path, norm__output_std=(41, value))
    with pytest.raises(fgil.WeightsError, match=r"'norm.output_std'\[41\]"):
        fgil.Policy.load(bad)


def test_the_runtime_refuses_a_negative_std_floor(tmp_path: Path) -> None:
    from fgil.export import NOTHING_HELD

    path = _weights_with(tmp_path)
    with safe_open(str(path), "pt") as f:
        meta, tensors = f.metadata(), {k: f.get_tensor(k) for k in f.keys()}
    meta["channels"] = json.dumps({**NOTHING_HELD, "std_floor": {"theta_rad": 0.0, "omega_rad_s": 0.0, "tau_nm": -0.1}})
    save_file(tensors, str(path), metadata=meta)
    with pytest.raises(fgil.WeightsError, match=r"channels.std_floor.tau_nm = -0.1 must be finite and ≥ 0"):
        fgil.Policy.load(path)


def test_export_refuses_statistics_the_runtime_would_refuse(tmp_path: Path) -> None:
    from fgil.export import NOTHING_HELD, export
    from fgil.models import Mlp

    std = np.ones(35)
    std[3] = 1e-38
    with pytest.raises(fgil.ParameterError, match=r"input_std\[3\] = 1e-38"):
        export(Mlp((35, 8, 42)), tmp_path / "w.safetensors", input_mean=np.zeros(35), input_std=std, output_mean=np.zeros(42), output_std=np.ones(42), channels=NOTHING_HELD)
    with pytest.raises(fgil.ParameterError, match=r"std_floor.theta_rad = -1"):
        export(Mlp((35, 8, 42)), tmp_path / "w.safetensors", input_mean=np.zeros(35), input_std=np.ones(35), output_mean=np.zeros(42), output_std=np.ones(42), channels={**NOTHING_HELD, "std_floor": {"theta_rad": -1.0, "omega_rad_s": 0.0, "tau_nm": 0.0}})
    # the hand listed as held, its std not the floor the trainer would have stored: the
    # runtime's own check (issue 26), run on the file before it takes its name
    floors = {"theta_rad": 0.0015, "omega_rad_s": 0.024, "tau_nm": 0.0048}
    held = {"rule": "floor", "std_floor": floors, "held_inputs": [6], "held_outputs": []}
    with pytest.raises(fgil.WeightsError, match=r"channels.held_inputs lists channel 6"):
        export(Mlp((35, 8, 42)), tmp_path / "w.safetensors", input_mean=np.zeros(35), input_std=np.ones(35), output_mean=np.zeros(42), output_std=np.ones(42), channels=held)
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "nothing written, no temporary left"


# -- 10: modes of the outputs ----------------------------------------------------------------


@pytest.mark.parametrize("umask", [0o022, 0o027])
def test_outputs_get_the_mode_of_a_normal_file(dataset: Path, tmp_path: Path, umask: int) -> None:
    from fgil.export import NOTHING_HELD, export
    from fgil.models import Mlp

    old = os.umask(umask)
    try:
        out = tmp_path / "run"
        train(dataset, out, quick(), progress=False)
        w = export(Mlp((35, 8, 42)), tmp_path / "w.safetensors", input_mean=np.zeros(35), input_std=np.ones(35), output_mean=np.zeros(42), output_std=np.ones(42), channels=NOTHING_HELD)
    finally:
        os.umask(old)
    want = 0o666 & ~umask
    made = ["README.md", "checkpoint.pt", "config.json", "loss.png", "metrics.json", "mlp.safetensors"]
    files = [w, *(out / n for n in made)]
    assert {f.name: oct(f.stat().st_mode & 0o777) for f in files} == {f.name: oct(want) for f in files}
    assert sorted(p.name for p in out.iterdir()) == made, "no temporary left"


def test_a_bad_warm_start_is_refused_before_the_data(dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import fgil.train as ft

    monkeypatch.setattr(ft, "build_sequences", _no_data_load)
    junk = tmp_path / "junk.safetensors"
    junk.write_bytes(np.random.default_rng(1).bytes(300))
    for path, message in ((junk, "cannot read"), (tmp_path, "not a regular file")):
        with pytest.raises(fgil.WeightsError, match=f"--init-weights .*{message}"):
            train(dataset, tmp_path / "out", quick(init_weights=str(path)), progress=False)
    assert not (tmp_path / "out").exists()


# -- 11: the simulator's counts from Python ------------------------------------------------


def _sim_calls(tmp_path: Path):
    sim = fgil.sim
    model = Path(__file__).resolve().parents[2] / "crates/fgil-core/tests/fixtures/nn_mlp.safetensors"
    r = sim.Rollout(tmp_path / "upper.mcap", height_m=0.0)
    out = tmp_path / "out"
    return {
        "collect jobs 2^64": (lambda: sim.collect(out, jobs=2**64), "jobs 18446744073709551616: must be in 1..=256"),
        "collect jobs -1": (lambda: sim.collect(out, jobs=-1), "jobs -1: must be in 1..=256"),
        "collect jobs True": (lambda: sim.collect(out, jobs=True), "jobs True: must be an integer in 1..=256.*not a bool"),
        "collect jobs 2.0": (lambda: sim.collect(out, jobs=2.0), "jobs 2.0: must be an integer"),
        "collect seed -1": (lambda: sim.collect(out, seed=-1), r"seed -1: must be in 0..=2\^64-1"),
        "collect seed 2^64": (lambda: sim.collect(out, seed=2**64), "seed 18446744073709551616: must be in 0"),
        "teach seed 10^400": (lambda: sim.teach(tmp_path / "t.mcap", height_m=0.0, shape="line-1", seed=10**400), "seed <an integer of 1329 bits>: must be in 0"),
        "run seed -1": (lambda: sim.run(tmp_path / "u.mcap", model=model, height_m=0.0, out_dir=out, seed=-1), "seed -1"),
        "playback seed False": (lambda: sim.playback(tmp_path / "u.mcap", height_m=0.0, out_dir=out, seed=False), "seed False: must be an integer"),
        "run_batch threads -1": (lambda: sim.run_batch(model, [r], threads=-1), "threads -1: must be in 1..=256"),
        "run_batch threads 2^64": (lambda: sim.run_batch(model, [r], threads=2**64), "threads 18446744073709551616"),
        "run_batch batch -1": (lambda: sim.run_batch(model, [r], batch=-1), r"batch -1: must be in 1..=2\^64-1"),
        "run_batch batch 2^64": (lambda: sim.run_batch(model, [r], batch=2**64), "batch 18446744073709551616"),
        "run_batch not a rollout": (lambda: sim.run_batch(model, [r, (1, 2)]), r"rollouts\[1\] = \(1, 2\): must be a fgil.sim.Rollout"),
        "rollout seed 2^64": (lambda: sim.Rollout(tmp_path / "u.mcap", height_m=0.0, seed=2**64), "seed 18446744073709551616"),
        "experiment runs 2^64": (lambda: sim.experiment("gains", out, mlp=model, lstm=model, runs=2**64), "runs 18446744073709551616: must be in 1..=1000"),
        "experiment runs True": (lambda: sim.experiment("gains", out, mlp=model, lstm=model, runs=True), "runs True: must be an integer"),
        "experiment jobs 0": (lambda: sim.experiment("gains", out, mlp=model, lstm=model, jobs=0), "jobs 0: must be in 1..=256"),
    }


@pytest.mark.parametrize("case", sorted(_sim_calls(Path("/nonexistent"))))
def test_the_simulators_counts_are_refused_naming_the_range(tmp_path: Path, case: str) -> None:
    """A count beyond 64 bits or negative was a bare OverflowError (no name, no range), and a
    bool was taken as 1 (`collect(jobs=True)` ran): now a ParameterError before any work."""
    call, message = _sim_calls(tmp_path)[case]
    with pytest.raises(fgil.ParameterError, match=message):
        call()
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "nothing written"


def test_numpy_integers_are_counts(tmp_path: Path) -> None:
    r = fgil.sim.Rollout(tmp_path / "u.mcap", height_m=0.0, seed=np.uint64(3))
    assert r.seed == 3 and type(r.seed) is int
    with pytest.raises(fgil.ParameterError, match="batch 0"):
        fgil.sim.run_batch(tmp_path / "m.safetensors", [r], batch=np.int64(0))


# -- 12: no untrained or diverged model is ever written --------------------------------------


def _outputs(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(out.iterdir()) if p.is_file()}


def test_an_interrupt_before_the_first_epoch_keeps_the_previous_model(dataset: Path, trained: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Interrupted inside its first epoch, a run wrote the random initial network over the
    trained model in --out ("kept epoch 0 of 0 ... MSE inf", exit 130)."""
    import fgil.train as ft

    out = copy_run(trained, tmp_path)
    before = _outputs(out)
    real, calls = ft._Run.loss, {"n": 0}

    def interrupted(self, pred, target):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt
        return real(self, pred, target)

    monkeypatch.setattr(ft._Run, "loss", interrupted)
    with pytest.raises(KeyboardInterrupt):  # even asked to overwrite it
        train(dataset, out, quick(epochs=3), progress=False, overwrite=True)
    assert _outputs(out) == before, "the previous run's files are kept"
    calls["n"] = 0
    with pytest.raises(KeyboardInterrupt):  # the same into a new folder: none is made
        train(dataset, tmp_path / "new", quick(epochs=3), progress=False)
    assert not (tmp_path / "new").exists()


def test_a_sigint_in_the_first_epoch_writes_nothing_and_exits_130(dataset: Path, trained: Path, tmp_path: Path) -> None:
    out = copy_run(trained, tmp_path)
    before = _outputs(out)
    # The paper's MLP: its first epoch takes seconds, so the signal lands inside it.
    cmd = [*CLI, "--data", str(dataset), "--model", "mlp", "--out", str(out), "--overwrite", "--epochs", "30", "--select", "val_loss", "--rollout-every", "0", "--threads", "1"]
    seen: list[bytes] = []
    with subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE) as proc:
        reader = threading.Thread(target=lambda: seen.extend(iter(lambda: proc.stderr.read1(4096), b"")), daemon=True)
        reader.start()
        deadline = time.monotonic() + 120
        while b"train mlp" not in b"".join(seen) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)  # the progress bar appears once the data are loaded
        proc.send_signal(signal.SIGINT)
        # stderr has one reader, the thread (communicate() also read it, and under load took the
        # final line from it)
        proc.wait(timeout=120)
        reader.join(timeout=10)
        stdout = proc.stdout.read()
    stderr = b"".join(seen).decode(errors="replace")
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted before the first epoch was complete: nothing written" in stderr, stderr
    assert b"kept epoch" not in stdout
    assert _outputs(out) == before, "the trained model was replaced"


@pytest.mark.parametrize("where", ["a training batch", "the validation loss"])
def test_a_run_whose_losses_stop_being_numbers_writes_nothing(dataset: Path, trained: Path, tmp_path: Path, where: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """`--lr 1e30` exited 0 with "kept epoch 0 ... MSE nan": losses that become NaN or infinite
    stop the run with an error, and nothing new is written (not the epoch before either)."""
    import fgil.train as ft

    out = copy_run(trained, tmp_path)
    before = _outputs(out)
    real = ft._Run.loss

    def poisoned(self, pred, target):
        loss = real(self, pred, target)
        epoch2 = len(self.history) == 1
        is_val = pred.shape[0] == self.x_va.shape[0] and not torch.is_grad_enabled()
        hit = epoch2 and (is_val if where == "the validation loss" else not is_val)
        return loss * float("nan") if hit else loss

    monkeypatch.setattr(ft._Run, "loss", poisoned)
    which = "validation" if where == "the validation loss" else "training"
    with pytest.raises(ft.TrainingDiverged, match=rf"the {which} loss became nan in epoch 2: training diverged \(learning rate 0.0001.*nothing written"):
        train(dataset, out, quick(epochs=3), progress=False, overwrite=True)
    assert _outputs(out) == before


def test_the_cli_says_a_diverged_run_in_one_line(dataset: Path, tmp_path: Path) -> None:
    # A run made to diverge from outside: a hook that poisons the first loss, loaded by -c.
    code = (
        "import sys, fgil.train as ft; real = ft._Run.loss; "
        "ft._Run.loss = lambda self, p, t: real(self, p, t) * float('inf'); "
        "sys.argv = ['fgil.train', *sys.argv[1:]]; sys.exit(ft.main())"
    )
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-c", code, "--data", str(dataset), "--model", "mlp", "--out", str(out), "--quick", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--no-progress"], capture_output=True, text=True, timeout=120)
    assert_one_line_error(r, 2, "the training loss became", "in epoch 1: training diverged", "nothing written")
    assert not (out / "mlp.safetensors").exists() and not (out / "checkpoint.pt").exists()


# -- 13: a stop signal while starting (torch imports for seconds) -----------------------------


def _start_and_signal_inside_torchs_import(cmd: list[str], sig: int, preexec=None) -> subprocess.Popen:
    """Starts ``cmd`` and sends ``sig`` once torch's shared library is mapped: the signal lands
    while torch is being imported (a second or more), before `main` runs."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=preexec)
    deadline = time.monotonic() + 60
    while proc.poll() is None and time.monotonic() < deadline:
        with contextlib.suppress(OSError):
            if "libtorch" in Path(f"/proc/{proc.pid}/maps").read_text():
                break
        time.sleep(0.002)
    assert proc.poll() is None, "the command ended before torch was imported"
    proc.send_signal(sig)
    return proc


def _default_stop_signals() -> None:
    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, signal.SIG_DFL)


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc/<pid>/maps")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGHUP, signal.SIGTERM])
def test_a_stop_signal_while_torch_is_imported_is_one_line_and_128_plus_its_number(tmp_path: Path, sig: int) -> None:
    """SIGINT there was a KeyboardInterrupt traceback (exit -2), SIGHUP and SIGTERM killed the
    process by their default action (-1, -15)."""
    out = tmp_path / "out"
    cmd = [*CLI, "--data", str(tmp_path / "no-dataset"), "--model", "mlp", "--out", str(out), "--quick", "--no-progress"]
    proc = _start_and_signal_inside_torchs_import(cmd, sig, preexec=_default_stop_signals)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 128 + sig, stderr
    assert stderr == f"interrupted by {signal.Signals(sig).name} while starting: nothing written\n", stderr
    assert not out.exists()


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="needs /proc/<pid>/maps")
def test_under_nohup_a_sighup_while_starting_is_still_ignored(dataset: Path, tmp_path: Path) -> None:
    def nohup() -> None:
        _default_stop_signals()
        signal.signal(signal.SIGHUP, signal.SIG_IGN)

    cmd = [*CLI, "--data", str(dataset), "--model", "mlp", "--out", str(tmp_path / "o"), "--quick", "--epochs", "100000", "--select", "val_loss", "--rollout-every", "0", "--threads", "1", "--no-progress"]
    proc = _start_and_signal_inside_torchs_import(cmd, signal.SIGHUP, preexec=nohup)
    time.sleep(1.0)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143 and "Traceback" not in stderr, stderr
