"""Training (issue 9): held channels, noise readings, resumption, closed-loop scoring, and the
shipped MLP drawing in closed loop."""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors import safe_open
from safetensors.torch import load_file

import fgil
from fgil.layout import INPUT_ORDER
from conftest import ROOT
from fgil.dataset import ChannelRule, DatasetConfig, build_sequences, normalization, read_manifest
from fgil.train import QUICK_MLP_SIZES, TrainConfig, train

HAND = 6  # the hand is the 7th learned DOF: channel 6 of every block


def quick(**kw) -> TrainConfig:
    # Noise on (so the RNG state matters to resumption), no rollouts unless a test asks.
    base = dict(model="mlp", layer_sizes=QUICK_MLP_SIZES, epochs=4, threads=1, noise="normalized", select="val_loss", rollout_every=0)
    return TrainConfig(**{**base, **kw})


def test_the_constant_hand_is_held_and_floors_are_physical(dataset: Path) -> None:
    train_files, _, _ = read_manifest(dataset)
    x, y = build_sequences(train_files, DatasetConfig()).pairs()
    st = normalization(x, y)
    # The hand's angle, velocity and reaction torque, in the state and the upper-layer input.
    for block in (0, 1, 2, 3, 4):
        assert block * 7 + HAND in st["held_inputs"]
    for block in range(6):
        assert block * 7 + HAND in st["held_outputs"]
    rule = ChannelRule()
    assert np.all(st["input_std"][:7] >= rule.theta_rad)
    assert np.all(st["input_std"][14:21] >= rule.tau_nm)
    unit = normalization(x, y, ChannelRule(mode="unit"))
    assert unit["held_inputs"] == [] and unit["input_std"][HAND] == 1.0


def test_held_channels_are_recorded_and_the_runtime_honours_them(dataset: Path, tmp_path: Path) -> None:
    m = train(dataset, tmp_path, quick(epochs=1), progress=False)
    path = Path(m["weights"])
    with safe_open(str(path), "np") as f:
        channels = json.loads(f.metadata()["channels"])
        mean = f.get_tensor("norm.output_mean")
    assert channels["rule"] == "floor" and HAND in channels["held_inputs"]
    policy = fgil.Policy.load(path)
    x = np.zeros(35, np.float32)
    y0 = policy.predict(x)
    x[HAND] = 3.0  # the hand 3 rad from where it always was
    y1 = policy.predict(x)
    assert np.array_equal(y0, y1), "a held input does not reach the network"
    for b in range(6):
        assert y1[b * 7 + HAND] == mean[b * 7 + HAND], "a held output is its training mean"


def test_the_noise_readings(dataset: Path) -> None:
    train_files, _, _ = read_manifest(dataset)
    files = train_files[:2]
    clean = build_sequences(files, DatasetConfig())
    raw = build_sequences(files, DatasetConfig(raw_input_noise_variance=0.01, noise_seed=1))
    again = build_sequences(files, DatasetConfig(raw_input_noise_variance=0.01, noise_seed=1))
    assert np.array_equal(raw.x[0], again.x[0]), "the raw noise is seeded"
    assert np.array_equal(raw.y[0], clean.y[0]), "targets stay clean"
    d = raw.x[0][:, :7] - clean.x[0][:, :7]
    # White noise of std 0.1 rad through the 20 rad/s zero-phase low-pass at 2 ms is a slow
    # wander of about a tenth of that: far smaller than the white noise of std 0.1 σ.
    assert 0.002 < d.std() < 0.03
    # Slow: consecutive 20 ms samples differ by ~0.28 σ (white noise: 1.13 σ).
    assert np.abs(np.diff(d, axis=0)).mean() < 0.5 * d.std()
    with pytest.raises(fgil.ParameterError, match="noise reading"):
        quick(noise="loud")


def test_inputs_can_be_left_as_the_runtime_computes_them(dataset: Path) -> None:
    train_files, _, _ = read_manifest(dataset)
    f = train_files[:1]
    filt = build_sequences(f, DatasetConfig())
    raw = build_sequences(f, DatasetConfig(filter_inputs=False))
    assert np.array_equal(raw.y[0], filt.y[0]), "targets are low-passed either way"
    cols = fgil.load_trial(f[0])
    # The first input column is the encoder angle of J1 itself, every 10th tick.
    assert np.array_equal(raw.x[0][:, 0], cols["follower_theta_rad"][::10, 0])
    assert not np.array_equal(filt.x[0][:, 0], raw.x[0][:, 0])


def test_a_resumed_run_equals_an_uninterrupted_one(dataset: Path, tmp_path: Path) -> None:
    whole = train(dataset, tmp_path / "whole", quick(epochs=4), progress=False)
    train(dataset, tmp_path / "split", quick(epochs=2), progress=False)
    split = train(dataset, tmp_path / "split", quick(epochs=4), progress=False, resume=True)
    assert [h["val_loss"] for h in split["history"]] == [h["val_loss"] for h in whole["history"]]
    a, b = (load_file(str(tmp_path / run / "checkpoint.pt")) for run in ("whole", "split"))
    assert set(a) == set(b) and all(torch.equal(a[k], b[k]) for k in a if k.startswith(("model/", "best/", "optimizer/")))
    assert split["train_secs"] >= split["history"][1]["wall_secs"]
    with pytest.raises(fgil.ParameterError, match="other settings"):
        train(dataset, tmp_path / "split", quick(epochs=6, lr=1e-3), progress=False, resume=True)
    with pytest.raises(fgil.ParameterError, match="nothing to resume"):
        train(dataset, tmp_path / "none", quick(), progress=False, resume=True)


def test_an_interrupt_inside_an_epoch_resumes_exactly(dataset: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import fgil.train as ft

    whole = train(dataset, tmp_path / "whole", quick(epochs=3), progress=False)
    calls = {"n": 0}
    real = ft._Run.loss
    per_epoch = -(-whole["train_pairs"] // 128) + 1  # training batches + the validation loss

    def interrupting(self, pred, target):
        calls["n"] += 1
        if calls["n"] == per_epoch + per_epoch // 2:  # in the middle of the second epoch
            raise KeyboardInterrupt
        return real(self, pred, target)

    monkeypatch.setattr(ft._Run, "loss", interrupting)
    cut = train(dataset, tmp_path / "cut", quick(epochs=3), progress=False)
    assert cut["stopped_by"] == "interrupted" and cut["epochs_run"] == 1
    monkeypatch.setattr(ft._Run, "loss", real)
    resumed = train(dataset, tmp_path / "cut", quick(epochs=3), progress=False, resume=True)
    assert [h["val_loss"] for h in resumed["history"]] == [h["val_loss"] for h in whole["history"]]


def test_checkpoints_can_be_kept_by_a_closed_loop_score(dataset: Path, tmp_path: Path) -> None:
    m = train(dataset, tmp_path, quick(epochs=3, select="rollout", rollout_every=2), progress=False)
    rolled = [h for h in m["history"] if "rollout_iou" in h]
    # Epoch 2 by the schedule, epoch 3 because the run ended there.
    assert [h["epoch"] for h in rolled] == [2, 3]
    assert m["selected_by"] == "rollout" and m["best_epoch"] in (2, 3)
    assert all(0.0 <= h["rollout_iou"] <= 1.0 for h in rolled)
    with pytest.raises(fgil.ParameterError, match="rollout_every"):
        quick(select="rollout", rollout_every=0)


def test_the_shipped_mlp_writes_in_closed_loop(tmp_path: Path) -> None:
    """The product's point: the shipped model, with the PID, draws a training shape."""
    upper = tmp_path / "circle-1.mcap"
    fgil.sim.teach(upper, height_m=0.0, shape="circle-1", seed=11, log_timing=False)
    t0 = time.perf_counter()
    r = fgil.sim.run(upper, model=ROOT / "assets/models/mlp/mlp.safetensors", height_m=0.0, out_dir=tmp_path / "run", log_timing=False)
    assert time.perf_counter() - t0 < 10.0
    assert r.fault is None
    # "Draws": ink on the shape (the first release's model scored IoU 0.000 and ~15 mm on a
    # circle; the shipped one 0.31 and 1.1 mm on this one).
    assert r.iou >= 0.2, r.summary
    assert r.chamfer_mm is not None and r.chamfer_mm <= 2.0, r.summary
    assert r.summary.run.ood is not None and r.summary.run.ood.nn_steps > 0


def test_an_out_of_distribution_input_is_logged_and_counted(tmp_path: Path) -> None:
    """A model whose training statistics are narrow sees the real arm far outside them."""
    src = ROOT / "crates/fgil-core/tests/fixtures/nn_mlp.safetensors"
    upper = tmp_path / "line.mcap"
    fgil.sim.teach(upper, height_m=0.0, shape="line-1", seed=2, log_timing=False)
    # the fixture's commands trip the tracking guard at the first tick in either PID form; the
    # guard is seen over the brake's 25 NN steps, whose inputs leave the narrow training range
    # under the paper's PID (24 flagged) and not under the default's measured form (0)
    settings = fgil.RunSettings.paper()
    r = fgil.sim.run(upper, model=src, height_m=0.0, out_dir=tmp_path / "run", log_timing=False, settings=settings)
    ood = r.summary.run.ood
    assert ood is not None and ood.nn_steps_flagged > 0 and ood.channels[0].max_sigma > ood.threshold_sigma
    from mcap.reader import make_reader

    with open(r.mcap, "rb") as f:
        events = [m.data for _, _, m in make_reader(f).iter_messages(topics=["/runtime/event"])]
    assert any(b"out of distribution" in e for e in events), "the guard logs on /runtime/event"


def test_paper_preset_is_the_paper_as_read() -> None:
    from fgil.train_config import config_from_args
    from fgil.train_config import parser as _parser

    cfg = config_from_args(_parser().parse_args(["--data", "d", "--model", "mlp", "--out", "o", "--preset", "paper"]))
    assert (cfg.channels.mode, cfg.noise, cfg.noise_variance, cfg.select) == ("unit", "raw", 0.01, "val_loss")
    assert (cfg.lr, cfg.batch_size, cfg.epochs, cfg.data.lowpass_rad_s) == (1e-4, 128, 5000, 20.0)
    assert cfg.noise_inputs == INPUT_ORDER
    cfg = config_from_args(_parser().parse_args(["--data", "d", "--model", "mlp", "--out", "o", "--noise", "raw"]))
    assert cfg.noise == "raw" and cfg.channels.mode == "floor" and cfg.noise_inputs == INPUT_ORDER
    assert replace(cfg, epochs=1).epochs == 1
    cfg = config_from_args(_parser().parse_args(["--data", "d", "--model", "mlp", "--out", "o"]))
    assert (cfg.noise, cfg.noise_variance, cfg.noise_inputs) == ("normalized", 0.1, ("tau",))
    with pytest.raises(fgil.ParameterError, match="noise inputs"):
        config_from_args(_parser().parse_args(["--data", "d", "--model", "mlp", "--out", "o", "--noise-inputs", "torque"]))
    with pytest.raises(fgil.ParameterError, match="normalized"):
        config_from_args(_parser().parse_args(["--data", "d", "--model", "mlp", "--out", "o", "--noise", "raw", "--noise-inputs", "tau"]))


def test_the_noise_lands_on_the_chosen_input_blocks_only(dataset: Path, tmp_path: Path) -> None:
    from fgil.train import _Run

    run = _Run(dataset, tmp_path, quick(noise_inputs=("tau", "omega_upper")))
    mask = run.noise_mask.numpy()
    tau, omega_upper = slice(14, 21), slice(28, 35)
    held = set(run.stats["held_inputs"])
    for i in range(35):
        chosen = tau.start <= i < tau.stop or omega_upper.start <= i < omega_upper.stop
        assert mask[i] == (1.0 if chosen and i not in held else 0.0), i


def test_the_device_is_chosen_and_a_missing_gpu_is_said_clearly(dataset: Path, tmp_path: Path) -> None:
    from fgil.train import _device

    assert _device("cpu").type == "cpu"
    assert _device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    if not torch.cuda.is_available():
        with pytest.raises(fgil.ParameterError, match="no CUDA device"):
            _device("cuda")
    m = train(dataset, tmp_path, quick(epochs=1, device="auto"), progress=False)
    assert m["device"] in ("cpu", "cuda:0", "cuda")


def test_the_rollout_cli_scores_a_model_and_refuses_nonsense(tmp_path: Path, capsys) -> None:
    from fgil.rollout import SETS, main

    assert {"rollout", "validation", "check"} <= set(SETS)
    shipped = ROOT / "assets" / "models" / "mlp" / "mlp.safetensors"
    assert main(["--model", str(shipped), "--set", "check", "--seeds", "5", "--cache", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "mean over 5 runs: IoU" in out and "faults 0" in out
    iou = float(out.split("mean over 5 runs: IoU ")[1].split()[0])
    assert iou > 0.15, out  # the shipped MLP + PID writes drawings it never saw
    assert main(["--model", str(tmp_path / "none.safetensors")]) == 2
    assert main(["--model", str(shipped), "--seeds", "x"]) == 2


def test_a_second_arm_s_dataset_trains_a_network_of_its_shape_for_that_arm(tmp_path: Path) -> None:
    """Issue 22: the dataset's arm (its manifest's robot) sets the learned joints, the
    network's 5·n → 6·n ends and the weight file's robot; the runtime runs it on that arm
    and refuses it on another."""
    omx = fgil.RobotProfile("open_manipulator_x")
    data = tmp_path / "omx"
    assert len(fgil.sim.collect(data, seed=0, jobs=1, robot=omx)) == 70
    m = train(data, tmp_path / "run", quick(epochs=1), progress=False)
    with safe_open(m["weights"], "np") as f:
        meta = f.metadata()
        assert f.get_tensor("norm.input_mean").shape == (25,)
        assert f.get_tensor("norm.output_mean").shape == (30,)
    assert meta["robot"] == "open_manipulator_x"
    assert json.loads(meta["dof_names"]) == ["joint1", "joint2", "joint3", "joint4", "gripper_left_joint"]
    assert fgil.Policy.load(m["weights"]).predict(np.zeros(25, np.float32)).shape == (30,)
    upper = tmp_path / "line.mcap"
    fgil.sim.teach(upper, height_m=0.01, shape="line-1", log_timing=False, robot=omx)
    out = fgil.sim.run(upper, model=m["weights"], height_m=0.01, out_dir=tmp_path / "out", log_timing=False, robot=omx)
    assert out.summary.run.ticks > 0
    with pytest.raises(fgil.FgilError, match="joint order"):  # the record is the other arm's
        fgil.sim.run(upper, model=m["weights"], height_m=0.01, out_dir=tmp_path / "refused", log_timing=False)
    x7_upper = tmp_path / "x7_line.mcap"
    fgil.sim.teach(x7_upper, height_m=0.01, shape="line-1", log_timing=False)
    with pytest.raises(fgil.FgilError, match="open_manipulator_x"):  # so is the weight file
        fgil.sim.run(x7_upper, model=m["weights"], height_m=0.01, out_dir=tmp_path / "refused2", log_timing=False)
