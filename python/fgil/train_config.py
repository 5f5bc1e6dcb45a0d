"""A training run's settings, its presets and its command line, without torch.

`fgil.train` trains; this module says what a run is, so that ``python -m fgil.train --help``
and every refusal of a bad flag or ``--config`` file come before torch is imported (seconds).
A setting is taken from its flag, else the ``--config`` file or the ``--preset`` (one of the
two), else the defaults of `TrainConfig` (which are the ``fgil`` preset's).
"""

from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

import numpy as np

from fgil._fgil import ParameterError
from fgil.dataset import ChannelRule, DatasetConfig
from fgil.layout import INPUT_ORDER

#: The paper's MLP: seven fully connected layers, six hidden of width 400, tanh between.
PAPER_MLP_SIZES = (35, 400, 400, 400, 400, 400, 400, 42)
#: The paper's LSTM baseline: six LSTM layers of 400 and one linear layer.
PAPER_LSTM_SIZES = (35, 400, 400, 400, 400, 400, 400, 42)
QUICK_MLP_SIZES = (35, 64, 64, 42)
QUICK_LSTM_SIZES = (35, 32, 32, 42)
#: The epochs of ``--quick`` (tests).
QUICK_EPOCHS = 4

#: How input noise is read (paper §4.3: "zero-mean Gaussian noise with a variance of 0.01 was
#: added to each collected data sequence", then the zero-phase low-pass "applied to the
#: training data"). "raw": once per trial on the raw 2 ms inputs in physical units, before the
#: filter (the sentence read literally); "normalized": white noise in normalized units, drawn
#: afresh for every batch (the first release's reading); "none".
NOISE_READINGS = ("raw", "normalized", "none")

#: What `config.json` beside a weight file declares itself as (`--config` reads it back).
CONFIG_FORMAT = "fgil-train-config/1"


def _usable_cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else max(os.cpu_count() or 1, 1)


#: The most torch CPU threads a run may ask for: 4 × the CPUs this process may use. More only
#: slows torch's kernels down (they split work finer than there are cores), and a count in the
#: tens of thousands crashed torch's thread pool (a segfault, not an error).
MAX_THREADS = 4 * _usable_cpus()
#: Seeds go to torch (a signed 64-bit seed) and numpy (non-negative only).
MAX_SEED = 2**63 - 1
#: Adam's learning rate: at most 10 (the paper's is 1e-4; far above 1 every step overshoots,
#: and 1e308 overflowed Adam's float32 step size into a RuntimeError), at least a float32's
#: smallest normal number (below it the rate rounds towards 0 in float32).
MAX_LR = 10.0
MIN_LR = float(np.finfo(np.float32).tiny)
#: The input noise's variance: at most 100 (a std of 10, in σ or physical units; the paper's is
#: 0.01), so that the noise fits float32 and the inputs stay numbers.
MAX_NOISE_VARIANCE = 100.0


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass
class TrainConfig:
    """Every setting of a run (stored in the weight file, metrics.json and config.json)."""

    model: str = "mlp"
    #: Input, hidden and output widths; the first and last follow the dataset's arm (5 and 6
    #: per learned joint: the CRANE-X7's 35 and 42), the run records the sizes it built.
    layer_sizes: tuple[int, ...] = PAPER_MLP_SIZES
    #: At most this many epochs: 40 finish on a laptop's CPU in well under an hour (the shipped
    #: MLP kept epoch 12 of 40); the paper's 5000 are ``--preset paper``.
    epochs: int = 40
    batch_size: int = 128
    lr: float = 1e-4
    #: Which reading of the paper's input noise (see NOISE_READINGS).
    noise: str = "normalized"
    #: Its variance (paper: 0.01; in normalized units for "normalized").
    noise_variance: float = 0.1
    #: The input blocks (of INPUT_ORDER) that get the "normalized" noise. Default: the reaction
    #: torque only, which keeps the network from copying the follower's torque into its force
    #: command (docs/training.md, "Noise on the torque inputs"); the paper: all.
    noise_inputs: tuple[str, ...] = ("tau",)
    #: Stop when the kept score has not improved for this many epochs (None: run all). 16 are
    #: 8 closed-loop scorings at the default `rollout_every`; the paper stops at its epochs.
    patience: int | None = 16
    #: Stop after this much wall time [min] (None: no limit); the best checkpoint is kept.
    max_minutes: float | None = None
    #: Which checkpoint is kept: "val_loss" (the paper) or "rollout" (closed-loop IoU).
    select: str = "rollout"
    #: Score a closed-loop rollout every this many epochs (0: never).
    rollout_every: int = 2
    #: LSTM only: train on windows of this many NN steps (0: whole padded sequences).
    lstm_window: int = 0
    #: Start from the network weights of this weight file (same architecture; its
    #: normalization is not used): a warm start, e.g. from an earlier release's model.
    init_weights: str | None = None
    seed: int = 0
    threads: int = 2
    device: str = "cpu"
    #: Also write the losses and closed-loop scores as TensorBoard events into this folder
    #: (needs the ``tensorboard`` package; None: no events).
    tensorboard: str | None = None
    channels: ChannelRule = field(default_factory=ChannelRule)
    #: The default preset's data: inputs as the runtime computes them (DatasetConfig's own
    #: defaults are the paper's, with low-passed inputs).
    data: DatasetConfig = field(default_factory=lambda: DatasetConfig(filter_inputs=False))

    def __post_init__(self) -> None:
        if self.model not in ("mlp", "lstm"):
            raise ParameterError(f"model {self.model!r} (--model): expected 'mlp' or 'lstm'")
        if self.device not in ("cpu", "cuda", "auto"):
            raise ParameterError(f"device {self.device!r} (--device): expected 'cpu', 'cuda' or 'auto'")
        if self.noise not in NOISE_READINGS:
            raise ParameterError(f"noise reading {self.noise!r}: expected one of {NOISE_READINGS}")
        bad = [b for b in self.noise_inputs if b not in INPUT_ORDER]
        if bad or not self.noise_inputs:
            raise ParameterError(f"noise inputs {list(self.noise_inputs)}: expected a non-empty subset of {list(INPUT_ORDER)}")
        if self.noise_inputs != INPUT_ORDER and self.noise != "normalized":
            raise ParameterError("noise inputs other than all need the normalized noise reading")
        if self.select not in ("val_loss", "rollout"):
            raise ParameterError(f"select {self.select!r}: expected 'val_loss' or 'rollout'")
        if self.select == "rollout" and self.rollout_every < 1:
            raise ParameterError("select 'rollout' needs rollout_every >= 1")
        self._check_numbers()

    def _check_numbers(self) -> None:
        """Every count and size in its range, before any work (the CLI's flags are named)."""
        ranges = [
            ("epochs", self.epochs, 1, None),
            ("batch_size", self.batch_size, 1, None),
            ("rollout_every", self.rollout_every, 0, None),
            ("lstm_window", self.lstm_window, 0, None),
            ("threads", self.threads, 0, MAX_THREADS),
            ("seed", self.seed, 0, MAX_SEED),
        ]
        if self.patience is not None:
            ranges.append(("patience", self.patience, 1, None))
        for name, v, lo, hi in ranges:
            if isinstance(v, bool) or not isinstance(v, int) or v < lo or (hi is not None and v > hi):
                span = f"in {lo}..{hi}" if hi is not None else f"an integer >= {lo}"
                why = f" (4 × the {_usable_cpus()} usable CPUs; 0: torch's default)" if name == "threads" else ""
                raise ParameterError(f"{name} = {v!r} (--{name.replace('_', '-')}): must be {span}{why}")
        positive = [("lr", self.lr), *([("max_minutes", self.max_minutes)] if self.max_minutes is not None else [])]
        for name, v in positive:
            if not (_is_number(v) and math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} = {v!r} (--{name.replace('_', '-')}): must be a finite number > 0")
        if not MIN_LR <= self.lr <= MAX_LR:
            raise ParameterError(f"lr = {self.lr!r} (--lr): must be in [{MIN_LR:.3g}, {MAX_LR:g}] (Adam runs in float32; the paper's rate is 1e-4)")
        v = self.noise_variance
        if not (_is_number(v) and math.isfinite(v) and 0 <= v <= MAX_NOISE_VARIANCE):
            raise ParameterError(f"noise_variance = {v!r} (--noise-variance): must be a finite number in [0, {MAX_NOISE_VARIANCE:g}]")

    def to_json(self) -> dict:
        """The settings as `config.json` holds them (`from_json` reads them back)."""
        return {"format": CONFIG_FORMAT, "settings": asdict(self)}

    @classmethod
    def from_json(cls, doc: object, where: str = "config") -> TrainConfig:
        """The settings of a `config.json` (or of a weight file's training metadata); an unknown
        key, a wrong type or a value out of range is refused naming it."""
        if not isinstance(doc, dict) or doc.get("format") != CONFIG_FORMAT or not isinstance(doc.get("settings"), dict):
            raise ParameterError(f"{where}: not an FGIL training config (expected an object with format {CONFIG_FORMAT!r} and 'settings')")
        return _config_of(doc["settings"], where)


def _dataclass_of(kind, values: dict, where: str, prefix: str = ""):
    """``kind(**values)`` with every key known and every tuple field a list of the right type."""
    known = {f.name: f for f in fields(kind)}
    unknown = sorted(set(values) - set(known))
    if unknown:
        raise ParameterError(f"{where}: unknown setting '{prefix}{unknown[0]}'")
    out = {}
    for k, v in values.items():
        if isinstance(v, list):
            v = tuple(v)
        out[k] = v
    try:
        return kind(**out)
    except (TypeError, ValueError, AttributeError) as e:  # a value of the wrong kind
        if isinstance(e, ParameterError):
            raise
        raise ParameterError(f"{where}: {prefix}{e}") from None


def _config_of(settings: dict, where: str) -> TrainConfig:
    """A TrainConfig from a config's settings; what they leave out is the default's (the
    fgil preset's data settings, not DatasetConfig's own, which are the paper's)."""
    s = dict(settings)
    parts = {}
    for key, kind in (("channels", ChannelRule), ("data", DatasetConfig)):
        given = s.pop(key, None)
        if given is not None and not isinstance(given, dict):
            raise ParameterError(f"{where}: '{key}' must be an object of settings, not {type(given).__name__}")
        defaults = asdict(getattr(DEFAULT, key))
        parts[key] = _dataclass_of(kind, {**defaults, **(given or {})}, where, f"{key}.")
    if not isinstance(s.get("layer_sizes", []), (list, tuple)):
        raise ParameterError(f"{where}: layer_sizes must be a list of widths")
    cfg = _dataclass_of(TrainConfig, s, where)
    if not all(isinstance(n, int) and not isinstance(n, bool) and n >= 1 for n in cfg.layer_sizes) or len(cfg.layer_sizes) < 2:
        raise ParameterError(f"{where}: layer_sizes {list(cfg.layer_sizes)} must be at least two integers >= 1")
    return replace(cfg, **parts)


def read_config(path: Path) -> TrainConfig:
    """A `config.json` written beside a weight file (``--config``)."""
    if not path.is_file():
        raise ParameterError(f"--config {path}: not a regular file")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as e:
        raise ParameterError(f"--config {path}: cannot read it as JSON ({str(e)[:120]})") from None
    return TrainConfig.from_json(doc, f"--config {path}")


def _preset_of(cfg: TrainConfig) -> dict:
    """The preset-controlled settings of ``cfg``, in the CLI's terms."""
    return {
        "epochs": cfg.epochs,
        "patience": cfg.patience,
        "channels": cfg.channels.mode,
        "noise": cfg.noise,
        "noise_variance": cfg.noise_variance,
        "noise_inputs": ",".join(cfg.noise_inputs),
        "upper_target": cfg.data.upper_target,
        "input_filter": "zero-phase" if cfg.data.filter_inputs else "none",
        "select": cfg.select,
        "rollout_every": cfg.rollout_every,
    }


#: The defaults of TrainConfig, one source for the API and the CLI.
DEFAULT = TrainConfig()
#: Named presets. "fgil" (default): what works best in closed loop here (docs/training.md);
#: "paper": the paper's settings exactly as read (5000 epochs, constant channels scaled by 1,
#: noise of variance 0.01 on the raw sequences, the sliding k+10 target, lowest validation loss
#: kept).
PRESETS = {
    "fgil": _preset_of(DEFAULT),
    "paper": {
        "epochs": 5000,
        "patience": None,
        "channels": "unit",
        "noise": "raw",
        "noise_variance": 0.01,
        "noise_inputs": ",".join(INPUT_ORDER),
        "upper_target": "sliding",
        "input_filter": "zero-phase",
        "select": "val_loss",
        "rollout_every": 0,
    },
}


def _both(key: str) -> str:
    """The preset values of one setting, for ``--help``."""
    f, p = PRESETS["fgil"][key], PRESETS["paper"][key]
    return f"(fgil: {f}; paper: {p})" if f != p else f"(default: {f})"


def _preset_flags(p: argparse.ArgumentParser) -> None:
    b = _both
    p.add_argument("--epochs", type=int, help=f"at most this many epochs, >= 1 {b('epochs')}; --quick: {QUICK_EPOCHS}")
    p.add_argument("--patience", type=int, help=f"stop after this many epochs without a better kept score; 0: never {b('patience')}")
    p.add_argument("--channels", choices=["floor", "unit"], help=f"constant channels: held at their training value with physical std floors (floor) or scaled by 1 (unit) {b('channels')}")
    p.add_argument("--noise", choices=NOISE_READINGS, help=f"input noise reading: raw (physical units, before the low-pass), normalized (per batch), none {b('noise')}")
    p.add_argument("--noise-variance", type=float, help=f"variance of that noise {b('noise_variance')}")
    p.add_argument("--noise-inputs", help=f"comma-separated input blocks of {','.join(INPUT_ORDER)} that get the normalized noise {b('noise_inputs')}")
    p.add_argument("--upper-target", choices=["sliding", "hold"], help=f"upper-layer input in training: the point k+10 (sliding, paper) or the chunk end (hold, as the runtime holds it) {b('upper_target')}")
    p.add_argument("--input-filter", choices=["zero-phase", "none"], help=f"low-pass the inputs as the targets (zero-phase, paper) or feed them as the runtime computes them (none) {b('input_filter')}")
    p.add_argument("--select", choices=["val_loss", "rollout"], help=f"keep the checkpoint with the lowest validation loss or the best closed-loop IoU {b('select')}")
    p.add_argument("--rollout-every", type=int, help=f"score closed-loop rollouts of the validation trials every N epochs; 0: never {b('rollout_every')}")


def parser() -> argparse.ArgumentParser:
    """``python -m fgil.train``'s flags; a flag not given is None, so that `config_from_args`
    can tell it from the ``--config`` file's and the preset's values."""
    d = DEFAULT
    p = argparse.ArgumentParser(
        prog="python -m fgil.train",
        description="Trains the lower layer (an MLP or the LSTM baseline) on a dataset from `fgil-sim collect`; writes <model>.safetensors, "
        "README.md (the model card), config.json, metrics.json, loss.png and checkpoint.pt into --out.",
        epilog="A setting comes from its flag, else --config (or --preset), else the default shown. docs/training.md explains each choice.",
    )
    p.add_argument("--data", type=Path, required=True, help="dataset directory (from `fgil-sim collect`)")
    p.add_argument("--model", choices=["mlp", "lstm"], help="the network (required unless --config names it)")
    p.add_argument("--out", type=Path, required=True, help="output directory; one that holds a run is refused unless --resume or --overwrite")
    p.add_argument("--preset", choices=sorted(PRESETS), help="fgil (what works best in closed loop here) or paper (the paper as read) (default: fgil)")
    p.add_argument("--config", type=Path, help="the settings of a config.json written beside a trained model, instead of a preset (flags given override it)")
    again = p.add_mutually_exclusive_group()
    again.add_argument("--resume", action="store_true", help="continue the run in --out from its checkpoint.pt (same settings)")
    again.add_argument("--overwrite", action="store_true", help="replace the run already in --out")
    p.add_argument("--quick", action="store_true", help=f"small networks ({QUICK_MLP_SIZES} / {QUICK_LSTM_SIZES}) and {QUICK_EPOCHS} epochs, for tests")
    _preset_flags(p)
    p.add_argument("--max-minutes", type=float, help="stop after this much wall time (> 0) in this sitting, the best checkpoint kept (default: none)")
    p.add_argument("--lstm-window", type=int, help=f"LSTM: truncated backpropagation over windows of N NN steps; 0: whole sequences (default: {d.lstm_window})")
    p.add_argument("--init-weights", type=Path, help="warm start from the network weights of this weight file (same architecture)")
    p.add_argument("--lr", type=float, help=f"Adam's learning rate, {MIN_LR:.3g} to {MAX_LR:g} (default: {d.lr})")
    p.add_argument("--batch-size", type=int, help=f">= 1 (default: {d.batch_size})")
    p.add_argument("--seed", type=int, help=f"0..2^63-1 (default: {d.seed})")
    p.add_argument(
        "--threads",
        type=int,
        help=f"torch CPU threads, 0..{MAX_THREADS}: at most 4 × the {_usable_cpus()} CPUs this process may use (more only slows the kernels, "
        f"and huge counts crash torch's thread pool); 0: torch's default (default: {d.threads})",
    )
    p.add_argument("--device", choices=["cpu", "cuda", "auto"], help=f"where to train; auto: CUDA if torch sees it, and says which (default: {d.device})")
    p.add_argument("--tensorboard", type=Path, help="also write TensorBoard events (losses, closed-loop scores) into this folder; needs the tensorboard package")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _noise_inputs(given: str | None, pick: dict) -> tuple[str, ...]:
    """The noisy input blocks: as given, else the preset's for its normalized noise, else all
    (the raw reading puts its noise on the whole state)."""
    if given is None and pick["noise"] != "normalized":
        return INPUT_ORDER
    return tuple(b.strip() for b in pick["noise_inputs"].split(","))


def _flag(args: argparse.Namespace, name: str, fallback):
    v = getattr(args, name, None)
    return fallback if v is None else v


def config_from_args(args: argparse.Namespace) -> TrainConfig:
    """The run's settings: each from its flag, else ``--config``, else ``--preset``, else the
    default; raises `fgil.ParameterError` on nonsense (every range is checked by TrainConfig
    itself, one place for the API and the CLI)."""
    if args.config is not None and args.preset is not None:
        raise ParameterError("--preset and --config: give one (a config file holds every setting a preset sets)")
    base = read_config(args.config) if args.config is not None else None
    model = args.model or (base.model if base else None)
    if model is None:
        raise ParameterError("--model: required (mlp or lstm) unless --config names it")
    pre = PRESETS[args.preset or "fgil"] if base is None else _preset_of(base)
    pick = {k: _flag(args, k, v) for k, v in pre.items()}
    if args.quick:
        sizes = QUICK_LSTM_SIZES if model == "lstm" else QUICK_MLP_SIZES
        pick["epochs"] = _flag(args, "epochs", QUICK_EPOCHS)
    elif base is not None and base.model == model:
        sizes = base.layer_sizes
    else:
        sizes = PAPER_LSTM_SIZES if model == "lstm" else PAPER_MLP_SIZES
    if args.patience == 0:
        pick["patience"] = None
    d = base or DEFAULT
    data = replace(d.data, upper_target=pick["upper_target"], filter_inputs=pick["input_filter"] == "zero-phase", dof_names=None)
    init = _flag(args, "init_weights", d.init_weights)
    board = _flag(args, "tensorboard", d.tensorboard)
    return TrainConfig(
        model=model,
        layer_sizes=tuple(sizes),
        epochs=pick["epochs"],
        batch_size=_flag(args, "batch_size", d.batch_size),
        lr=_flag(args, "lr", d.lr),
        noise=pick["noise"],
        noise_variance=pick["noise_variance"],
        noise_inputs=_noise_inputs(args.noise_inputs, pick),
        patience=pick["patience"],
        max_minutes=_flag(args, "max_minutes", d.max_minutes),
        select=pick["select"],
        rollout_every=pick["rollout_every"],
        lstm_window=_flag(args, "lstm_window", d.lstm_window),
        init_weights=str(init) if init else None,
        seed=_flag(args, "seed", d.seed),
        threads=_flag(args, "threads", d.threads),
        device=_flag(args, "device", d.device),
        tensorboard=str(board) if board else None,
        channels=replace(d.channels, mode=pick["channels"]),
        data=data,
    )


def read_args(argv: list[str] | None) -> tuple[argparse.Namespace, TrainConfig | None, str | None]:
    """The flags and the settings they make, or the reason they make none (argparse itself
    answers ``--help`` and a malformed flag, exiting)."""
    args = parser().parse_args(argv)
    try:
        return args, config_from_args(args), None
    except ParameterError as e:
        return args, None, str(e)
