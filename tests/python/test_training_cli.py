"""Training's command-line manners (issue 24 items 4 and 5): defaults in --help, answers before
torch is imported, an existing run refused, the model card and config.json beside every weight
file and --config reading them back, the interrupt's advice, TensorBoard events."""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

import fgil
from conftest import ROOT
from fgil.train_config import DEFAULT, PRESETS, TrainConfig, config_from_args, parser, read_config

CLI = [sys.executable, "-m", "fgil.train"]
QUICK = ["--model", "mlp", "--quick", "--epochs", "1", "--threads", "1", "--no-progress", "--rollout-every", "0", "--select", "val_loss"]


def _imports_torch(args: list[str]) -> tuple[subprocess.CompletedProcess, bool]:
    """Runs the CLI with Python's import trace: whether torch was imported at all."""
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "fgil.train", *args], capture_output=True, text=True, timeout=120)
    imported = [line.rsplit("|", 1)[-1].strip() for line in proc.stderr.splitlines() if line.startswith("import time:")]
    return proc, "torch" in imported


def test_help_shows_the_defaults_of_both_presets_without_importing_torch() -> None:
    proc, torch = _imports_torch(["--help"])
    assert proc.returncode == 0 and not torch
    text = " ".join(proc.stdout.split())
    assert f"(fgil: {DEFAULT.epochs}; paper: 5000)" in text and "(fgil: 16; paper: None)" in text
    assert "(default: 0.0001)" in text and "(default: 128)" in text and "--overwrite" in text


@pytest.mark.parametrize(
    ("flags", "said"),
    [
        (["--epochs", "0"], "--epochs"),
        (["--lr", "nan"], "--lr"),
        (["--config", "/nonexistent/config.json"], "--config"),
        ([], "--model: required"),
    ],
)
def test_a_bad_setting_is_refused_before_torch(tmp_path: Path, flags: list[str], said: str) -> None:
    model = [] if said.startswith("--model") or "--config" in flags else ["--model", "mlp"]
    proc, torch = _imports_torch(["--data", str(tmp_path), "--out", str(tmp_path / "o"), *model, *flags])
    assert proc.returncode == 2 and not torch, proc.stderr[-500:]
    assert said in proc.stderr.splitlines()[-1]


def test_the_default_length_finishes_on_a_laptop_and_the_paper_is_one_flag_away() -> None:
    def cfg(*flags: str) -> TrainConfig:
        return config_from_args(parser().parse_args(["--data", "d", "--out", "o", "--model", "mlp", *flags]))

    assert (cfg().epochs, cfg().patience) == (40, 16) == (PRESETS["fgil"]["epochs"], PRESETS["fgil"]["patience"])
    assert (cfg("--preset", "paper").epochs, cfg("--preset", "paper").patience) == (5000, None)
    assert cfg("--patience", "0").patience is None and cfg("--quick").epochs == 4


def test_an_existing_run_is_refused_unless_resumed_or_overwritten(dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    first = subprocess.run([*CLI, "--data", str(dataset), "--out", str(out), *QUICK], capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr[-2000:]
    weights = (out / "mlp.safetensors").read_bytes()
    again = subprocess.run([*CLI, "--data", str(dataset), "--out", str(out), *QUICK], capture_output=True, text=True, timeout=300)
    assert again.returncode == 2 and "already holds a run" in again.stderr and "--overwrite" in again.stderr
    assert (out / "mlp.safetensors").read_bytes() == weights, "nothing replaced"
    both = subprocess.run([*CLI, "--data", str(dataset), "--out", str(out), *QUICK, "--resume", "--overwrite"], capture_output=True, text=True, timeout=60)
    assert both.returncode == 2 and "not allowed with" in both.stderr
    over = subprocess.run([*CLI, "--data", str(dataset), "--out", str(out), *QUICK, "--overwrite", "--seed", "3"], capture_output=True, text=True, timeout=300)
    assert over.returncode == 0, over.stderr[-2000:]
    assert (out / "mlp.safetensors").read_bytes() != weights
    assert "stopped after 1 epochs (all 1 epochs)" in over.stdout


def test_every_weight_file_has_its_card_and_config_which_train_it_again(dataset: Path, tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    mask = os.umask(0o022)
    try:
        proc = subprocess.run([*CLI, "--data", str(dataset), "--out", str(a), *QUICK, "--seed", "5", "--lr", "3e-4"], capture_output=True, text=True, timeout=300)
    finally:
        os.umask(mask)
    assert proc.returncode == 0, proc.stderr[-2000:]
    for name in ("mlp.safetensors", "README.md", "config.json", "metrics.json"):
        assert stat.S_IMODE((a / name).stat().st_mode) == 0o644, name  # readable like any output
    card = (a / "README.md").read_text()
    front = card.split("---\n")[1]
    assert "library_name: fgil" in front and '- "crane_x7"' in front and "model-index:" in front
    assert "value: " in front and f'- "{dataset}"' in front
    cfg = read_config(a / "config.json")
    assert (cfg.seed, cfg.lr, cfg.epochs, cfg.layer_sizes[1:-1]) == (5, 3e-4, 1, (64, 64))
    again = subprocess.run([*CLI, "--data", str(dataset), "--out", str(b), "--config", str(a / "config.json"), "--no-progress"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr[-2000:]
    ma, mb = (json.loads((d / "metrics.json").read_text()) for d in (a, b))
    assert ma["settings"] == mb["settings"]
    assert (a / "mlp.safetensors").read_bytes() != b"" and ma["best_val_loss"] == mb["best_val_loss"], "the same settings train the same MLP"


def test_a_config_file_is_checked_key_by_key(tmp_path: Path) -> None:
    good = DEFAULT.to_json()
    assert TrainConfig.from_json(json.loads(json.dumps(good))) == DEFAULT
    cases = {
        "format": ({**good, "format": "other/1"}, "not an FGIL training config"),
        "unknown": ({**good, "settings": {**good["settings"], "epoch": 3}}, "unknown setting 'epoch'"),
        "nested": ({**good, "settings": {**good["settings"], "data": {"stride2": 1}}}, "unknown setting 'data.stride2'"),
        "range": ({**good, "settings": {**good["settings"], "epochs": -1}}, "--epochs"),
    }
    for name, (doc, said) in cases.items():
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(doc))
        with pytest.raises(fgil.ParameterError, match=said):
            read_config(path)
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(fgil.ParameterError, match="cannot read it as JSON"):
        read_config(tmp_path / "bad.json")


def test_auto_device_says_what_it_chose(dataset: Path, tmp_path: Path) -> None:
    proc = subprocess.run([*CLI, "--data", str(dataset), "--out", str(tmp_path / "o"), *QUICK, "--device", "auto"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "--device auto: training on cpu" in proc.stderr or "--device auto: training on cuda" in proc.stderr


def test_tensorboard_events_are_written_when_asked(dataset: Path, tmp_path: Path) -> None:
    pytest.importorskip("tensorboard", reason="the tensorboard package is optional (pip install tensorboard)")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from fgil.train import train

    cfg = TrainConfig(model="mlp", layer_sizes=(35, 64, 64, 42), epochs=2, threads=1, select="val_loss", rollout_every=0, tensorboard=str(tmp_path / "tb"))
    m = train(dataset, tmp_path / "o", cfg, progress=False)
    acc = EventAccumulator(str(tmp_path / "tb"))
    acc.Reload()
    vals = [e.value for e in acc.Scalars("val_loss")]
    assert [e.step for e in acc.Scalars("val_loss")] == [1, 2]
    assert vals == pytest.approx([h["val_loss"] for h in m["history"]], rel=1e-6)


def test_the_small_manners(tmp_path: Path) -> None:
    import fgil.rollout

    assert fgil.layout.INPUT_ORDER[0] == "theta"  # imported by `import fgil`
    assert fgil.rollout.main(["--model", str(ROOT / "assets/models/mlp/mlp.safetensors"), "--seeds", "a,b"]) == 2
    with pytest.raises(fgil.ParameterError, match="--seeds a,b"):
        fgil.rollout._seeds("a,b")
    assert fgil.rollout.default_cache().parts[-2:] == ("fgil", "rollout_uppers")
    plan = fgil.plan.text("I", height_m=0.0, out=tmp_path / "new" / "deeper" / "plan.mcap")
    assert plan.path.is_file()


def test_the_shipped_model_cards_commands_run(tmp_path: Path) -> None:
    """The card's "Use" block is a command that works: run from the model's folder."""
    import shutil

    folder = tmp_path / "mlp"
    shutil.copytree(ROOT / "assets/models/mlp", folder)
    card = (folder / "README.md").read_text()
    line = next(x for x in card.splitlines() if x.startswith("fgil-sim write "))
    argv = line.split("#")[0].split()
    r = subprocess.run([str(ROOT / "target/release/fgil-sim"), *argv[1:]], cwd=folder, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (folder / "out/ab/summary.json").is_file()
