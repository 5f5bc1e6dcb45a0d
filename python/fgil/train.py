"""Training the lower layer: ``python -m fgil.train --data DIR --model mlp|lstm --out DIR``.

The paper's networks and optimizer (§4.3): zero-phase low-pass at 20 rad/s, 2 ms logs
resampled to 20 ms from 10 shifted starts, padding by repeating the last value,
normalization to mean 0 / std 1, MSE, Adam (lr 1e-4), batch 128. By default (preset ``fgil``,
what works best in closed loop here) at most 40 epochs with a patience of 16, constant channels
held with physical std floors, the inputs fed as the runtime computes them (only the targets
low-passed), noise on the reaction-torque inputs, and the checkpoint with the best closed-loop
IoU on the rollout set kept; ``--preset paper`` is the paper as read (5000 epochs). The
settings and the command line: `fgil.train_config`. Every choice and its measured effect:
`docs/training.md` and `docs/results.md`.

Writes into ``--out``: ``<model>.safetensors`` (the runtime's weight file, with the training
settings in its metadata), ``README.md`` (the model card), ``config.json`` (the settings,
``--config`` reads them back), ``metrics.json``, ``loss.png`` and ``checkpoint.pt``
(``--resume``; a safetensors file with JSON metadata, never a pickle, checked whole before it is
used).
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import hashlib
import json
import math
import os
import re
import signal
import sys
import threading
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path


def _stop_while_starting(signum, frame):  # noqa: ARG001 - signal handler signature
    """A stop signal before `main` has installed its own handlers: torch takes seconds to import,
    and a SIGINT there was a KeyboardInterrupt traceback, a SIGHUP or SIGTERM the default
    action. Nothing has been written yet: one line, and the exit status a shell reports."""
    os.write(2, f"interrupted by {signal.Signals(signum).name} while starting: nothing written\n".encode())
    os._exit(128 + signum)


#: Under ``python -m fgil.train``: the flags, read before torch is imported, so that ``--help``
#: and a bad flag or ``--config`` answer at once (torch takes seconds to import).
_EARLY: tuple | None = None

if __name__ == "__main__":  # `python -m fgil.train`: before the heavy imports below
    for _s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        if _s != signal.SIGHUP or signal.getsignal(_s) is not signal.SIG_IGN:  # `nohup` kept
            signal.signal(_s, _stop_while_starting)
    from fgil.train_config import read_args

    _EARLY = read_args(sys.argv[1:])
    if _EARLY[2] is not None:  # refused: said before the seconds of torch's import
        print(f"error: {_EARLY[2]}", file=sys.stderr)
        sys.exit(2)

import numpy as np  # noqa: E402 - after the signal handlers of `python -m fgil.train`

try:
    import torch
    import tqdm  # noqa: F401 - the progress bar, imported here to fail early
    from torch import nn
except ModuleNotFoundError as e:  # pragma: no cover - depends on the install
    raise ModuleNotFoundError(f"fgil.train needs the training extra: pip install 'fgil[train]' ({e.name} is missing)") from None

from fgil._fgil import FgilError, ParameterError, RobotProfile, WeightsError
from fgil.dataset import ChannelRule, DatasetConfig, Sequences, build_sequences, channels_metadata, normalization, read_manifest
from fgil.export import export, give_output_mode
from fgil.model_card import model_card
from fgil.layout import INPUT_ORDER, OUTPUT_ORDER, dof_names
from fgil.models import Lstm, Mlp
from fgil.rollout import ROLLOUT_SET, score, teach_cases
from fgil.train_config import (  # noqa: F401 - re-exported: the API's names for a run's settings
    DEFAULT,
    MAX_LR,
    MAX_NOISE_VARIANCE,
    MAX_SEED,
    MAX_THREADS,
    MIN_LR,
    NOISE_READINGS,
    PAPER_LSTM_SIZES,
    PAPER_MLP_SIZES,
    PRESETS,
    QUICK_LSTM_SIZES,
    QUICK_MLP_SIZES,
    TrainConfig,
    _is_number,
    _usable_cpus,
    config_from_args,
    parser,
    read_args,
    read_config,
)

def _loader(n: int, batch: int, gen: torch.Generator):
    """Shuffled index batches (no per-sample Python work)."""
    perm = torch.randperm(n, generator=gen)
    for i in range(0, n, batch):
        yield perm[i : i + batch]


def _forward(model: nn.Module, x: torch.Tensor) -> torch.Tensor:
    return model(x)[0] if isinstance(model, Lstm) else model(x)


def _normalized(seqs: Sequences, stats: dict, lstm: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """Normalized inputs and targets; held input channels are exactly 0 (their mean)."""
    x, y = seqs.padded() if lstm else seqs.pairs()
    xn = (x - stats["input_mean"]) / stats["input_std"]
    yn = (y - stats["output_mean"]) / stats["output_std"]
    xn[..., stats["held_inputs"]] = 0.0
    return torch.from_numpy(xn.astype(np.float32)), torch.from_numpy(yn.astype(np.float32))


def _windows(seqs: Sequences, length: int) -> Sequences:
    """Every sequence cut into windows of ``length`` NN steps (truncated backpropagation through
    time): back to back from the start, plus one window ending at the sequence's end; a
    sequence shorter than a window is kept whole (padded with the others)."""
    xs, ys, files = [], [], []
    for x, y, f in zip(seqs.x, seqs.y, seqs.files):
        starts = list(range(0, max(len(x) - length, 0) + 1, length))
        if len(x) > length and starts[-1] != len(x) - length:
            starts.append(len(x) - length)
        for a in starts:
            xs.append(x[a : a + length])
            ys.append(y[a : a + length])
            files.append(f)
    return Sequences(xs, ys, files)


def _load_network(model: nn.Module, path: Path) -> None:
    """Copies the network tensors of a weight file into ``model`` (not its normalization)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    if not path.is_file():  # a FIFO or a device would be read (or mapped) without end
        raise WeightsError(f"--init-weights {path}: not a regular file")
    try:
        tensors = load_file(str(path))
    except (OSError, RuntimeError, SafetensorError) as e:
        raise WeightsError(f"--init-weights {path}: cannot read ({e})") from None
    net = {k: v for k, v in tensors.items() if not k.startswith("norm.")}
    want = model.state_dict()
    if set(net) != set(want) or any(net[k].shape != want[k].shape or net[k].dtype != want[k].dtype for k in want):
        raise WeightsError(f"--init-weights {path}: its tensors do not match a {model.architecture} of sizes {list(model.layer_sizes)}")
    bad = next((k for k in sorted(net) if not bool(torch.isfinite(net[k]).all())), None)
    if bad is not None:
        raise WeightsError(f"--init-weights {path}: tensor '{bad}' has a non-finite value")
    model.load_state_dict(net)


class _Board:
    """TensorBoard events of a run's epochs: losses and closed-loop scores by epoch."""

    @staticmethod
    def check(folder: str | None, data_dir: Path) -> None:
        """Before any work: the package is there, the folder is one (or will be) and is not
        inside the dataset (an input that training never writes)."""
        if folder is None:
            return
        try:
            import torch.utils.tensorboard  # noqa: F401
        except ImportError:
            raise ParameterError(f"--tensorboard {folder}: the tensorboard package is not installed (pip install tensorboard)") from None
        path, data = Path(folder).resolve(), data_dir.resolve()
        if Path(folder).exists() and not Path(folder).is_dir():
            raise ParameterError(f"--tensorboard {folder}: exists and is not a directory")
        if path == data or data in path.parents:
            raise ParameterError(f"--tensorboard {folder} is inside the dataset folder {data_dir}: training never writes into its input")

    def __init__(self, folder: str | None) -> None:
        self.writer = None
        if folder is not None:
            from torch.utils.tensorboard import SummaryWriter

            self.writer = SummaryWriter(log_dir=folder)

    def write(self, h: dict) -> None:
        if self.writer is None:
            return
        for k in ("train_loss", "val_loss", "rollout_iou", "rollout_chamfer_mm"):
            if k in h:
                self.writer.add_scalar(k, h[k], h["epoch"])
        self.writer.flush()


def _device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ParameterError("--device cuda: torch sees no CUDA device here (use cpu or auto)")
    return torch.device(name)


def _plot(history: list[dict], best_epoch: int, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.semilogy(ep, [h["train_loss"] for h in history], label="train")
    ax.semilogy(ep, [h["val_loss"] for h in history], label="validation")
    ax.axvline(best_epoch, color="gray", ls="--", lw=0.8, label=f"kept: epoch {best_epoch}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalized units)")
    ax.set_title(title)
    rolled = [h for h in history if "rollout_iou" in h]
    if rolled:
        ax2 = ax.twinx()
        ax2.plot([h["epoch"] for h in rolled], [h["rollout_iou"] for h in rolled], "o-", color="C3", ms=3, label="rollout IoU")
        ax2.set_ylabel("closed-loop IoU (validation rollouts)")
        ax2.legend(loc="upper center")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, format="png")
    plt.close(fig)


def _atomic_write(path: Path, write) -> None:
    """``write(tmp)`` then rename over ``path``: a reader never sees a half-written file. The
    temporary name is this process's (two runs writing one folder never share one), and the
    file gets the mode of a normal file under the umask, whatever its writer gave it."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        write(tmp)
        give_output_mode(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def _config_key(cfg: TrainConfig) -> dict:
    """The settings a resumed run must share with the run it continues (not epochs/limits)."""
    d = asdict(cfg)
    for k in ("epochs", "patience", "max_minutes", "threads", "device", "tensorboard"):
        d.pop(k, None)
    return d


def _comparable(key: dict) -> dict:
    """A stored config key without what the dataset's arm sets (the learned joints, the
    network's first and last widths: the tensors' shapes check those), so that a checkpoint
    written before they were recorded resumes."""
    d = json.loads(json.dumps(key))
    if not isinstance(d, dict):
        return d
    if isinstance(d.get("data"), dict):
        d["data"].pop("dof_names", None)
    if isinstance(d.get("layer_sizes"), list):
        d["layer_sizes"] = d["layer_sizes"][1:-1]
    return d


class _Run:
    """The state of one training run, so that the best checkpoint can be written at any time."""

    def __init__(self, data_dir: Path, out_dir: Path, cfg: TrainConfig, resume: bool = False, overwrite: bool = False) -> None:
        self.cfg, self.data_dir, self.out_dir = cfg, data_dir, out_dir
        torch.manual_seed(cfg.seed)
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        self.device = _device(cfg.device)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.lstm = cfg.model == "lstm"
        # Every input is checked before the data are loaded (seconds): the manifest, the output
        # folder, the warm start and the checkpoint to resume from.
        train_files, val_files, self.manifest = read_manifest(data_dir)
        _check_out_dir(out_dir, data_dir, resume, overwrite)
        _Board.check(cfg.tensorboard, data_dir)
        # The dataset's arm: its learned joints shape the network (5 and 6 values per joint in
        # and out; the configured first and last sizes are the default arm's).
        self.robot = _dataset_robot(data_dir, self.manifest)
        dof = dof_names(self.robot)
        sizes = (len(INPUT_ORDER) * len(dof), *cfg.layer_sizes[1:-1], len(OUTPUT_ORDER) * len(dof))
        self.cfg = cfg = replace(cfg, layer_sizes=sizes, data=replace(cfg.data, dof_names=dof))
        self.model = (Lstm if self.lstm else Mlp)(cfg.layer_sizes)
        if cfg.init_weights:
            _load_network(self.model, Path(cfg.init_weights))
        self.model = self.model.to(self.device)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=cfg.lr)
        self.history: list[dict] = []
        self.best = {"score": (math.inf,), "epoch": 0, "state": copy.deepcopy(self.model.state_dict())}
        self.samples = 0
        self.secs_before = 0.0  # wall time of earlier sittings of a resumed run
        if resume:
            self.resume()
        self._load(train_files, val_files)
        if resume:
            self._check_resumed_counts()
        self.board = _Board(cfg.tensorboard)  # after every check: a refused run writes nothing
        self.stopped = "epochs"
        self._mark = None
        self.t0 = time.perf_counter()
        # The rollout set's teachings are cached in the run's own folder, never in the dataset
        # (an input, perhaps read-only or shared), and checked against their hashes at every
        # scoring (`fgil.rollout.teach_cases`).
        self.cache_dir = out_dir / "rollout_uppers"

    def _load(self, train_files: list[Path], val_files: list[Path]) -> None:
        """The training and validation pairs, normalized, on the device."""
        cfg, t_load = self.cfg, time.perf_counter()
        data = cfg.data
        if cfg.noise == "raw":
            data = replace(data, raw_input_noise_variance=cfg.noise_variance, noise_seed=cfg.seed)
        tr = build_sequences(train_files, data)
        va = build_sequences(val_files, cfg.data)  # validation inputs stay clean
        x_clean, y_raw = build_sequences(train_files, cfg.data).pairs() if cfg.noise == "raw" else tr.pairs()
        self.stats = normalization(x_clean, y_raw, cfg.channels)
        self._tensors(tr, va)
        self.load_secs = time.perf_counter() - t_load
        self.counts = {
            "train_pairs": int(len(y_raw)),
            "train_sequences": len(tr.x),
            "val_sequences": len(va.x),
            "train_files": len(train_files),
            "val_files": len(val_files),
        }

    def _tensors(self, tr: Sequences, va: Sequences) -> None:
        dev = self.device
        if self.lstm and self.cfg.lstm_window > 0:
            tr = _windows(tr, self.cfg.lstm_window)
        self.x_tr, self.y_tr = (t.to(dev) for t in _normalized(tr, self.stats, self.lstm))
        self.x_va, self.y_va = (t.to(dev) for t in _normalized(va, self.stats, self.lstm))
        out = self.y_tr.shape[-1]
        mask = torch.ones(out, dtype=torch.bool)
        mask[self.stats["held_outputs"]] = False
        self.loss_cols = mask.to(dev)
        # Noise is never put on a held input: the network must see it as the constant it was.
        dof = self.x_tr.shape[-1] // len(INPUT_ORDER)
        in_mask = torch.zeros(self.x_tr.shape[-1])
        for b in self.cfg.noise_inputs:
            i = INPUT_ORDER.index(b)
            in_mask[i * dof : (i + 1) * dof] = 1.0
        in_mask[self.stats["held_inputs"]] = 0.0
        self.noise_mask = in_mask.to(dev)

    def loss(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """MSE over the channels that are not held (a held output is the training constant)."""
        return torch.mean((pred[..., self.loss_cols] - target[..., self.loss_cols]) ** 2)

    def epoch(self, epoch: int) -> None:
        cfg, model = self.cfg, self.model
        noise_std = math.sqrt(cfg.noise_variance) if cfg.noise == "normalized" else 0.0
        model.train()
        total, n = 0.0, 0
        for idx in _loader(len(self.x_tr), cfg.batch_size, self.gen):
            idx = idx.to(self.device)
            xb, yb = self.x_tr[idx], self.y_tr[idx]
            if noise_std > 0:
                xb = xb + noise_std * torch.randn(xb.shape, generator=self.gen).to(self.device) * self.noise_mask
            self.opt.zero_grad(set_to_none=True)
            loss = self.loss(_forward(model, xb), yb)
            value = loss.item()
            if not math.isfinite(value):  # before the step: it would make the weights NaN
                raise self._diverged(epoch, "training", value)
            loss.backward()
            self.opt.step()
            total += value * len(xb)
            n += len(xb)
        self.samples += n * (self.x_tr.shape[1] if self.lstm else 1)
        model.eval()
        with torch.no_grad():
            val = self.loss(_forward(model, self.x_va), self.y_va).item()
        if not (math.isfinite(val) and math.isfinite(total)):
            raise self._diverged(epoch, "validation" if math.isfinite(total) else "training", val if math.isfinite(total) else total)
        h = {"epoch": epoch, "train_loss": total / n, "val_loss": val, "wall_secs": self.wall_secs()}
        if cfg.rollout_every > 0 and epoch % cfg.rollout_every == 0:
            h.update(self.rollout())
        self._consider(h)
        # Last: until here an interrupt rolls the whole epoch back (see `rollback`).
        self.history.append(h)
        self.board.write(h)

    def _diverged(self, epoch: int, which: str, value: float) -> TrainingDiverged:
        cfg = self.cfg
        noise = f", noise variance {cfg.noise_variance:g}" if cfg.noise != "none" else ""
        return TrainingDiverged(
            f"the {which} loss became {value} in epoch {epoch}: training diverged (learning rate {cfg.lr:g}{noise}; "
            f"try a smaller --lr); nothing written for this run, the files already in {self.out_dir} are kept"
        )

    def mark(self, epoch: int) -> None:
        """Remembers the state at the start of ``epoch`` (a few MB, copied in milliseconds)."""
        self._mark = (
            epoch,
            copy.deepcopy(self.best),
            copy.deepcopy(self.model.state_dict()),
            copy.deepcopy(self.opt.state_dict()),
            self.gen.get_state(),
            torch.get_rng_state(),
            self.samples,
        )

    def rollback(self, epoch: int) -> None:
        """After an interrupt inside epoch ``epoch``, back to its start, so that the saved state
        is that of the last complete epoch and a resumed run repeats this one whole."""
        if len(self.history) >= epoch or self._mark is None or self._mark[0] != epoch:
            return
        _, best, model, opt, gen, rng, samples = self._mark
        self.best = best
        self.model.load_state_dict(model)
        self.opt.load_state_dict(opt)
        self.gen.set_state(gen)
        torch.set_rng_state(rng)
        self.samples = samples

    def _consider(self, h: dict) -> None:
        """Keeps the current weights if epoch ``h`` scores best so far. By rollout, equal IoUs
        (e.g. a model that draws nothing yet) fall back to the validation loss."""
        if self.cfg.select == "val_loss":
            score = (h["val_loss"],)
        elif "rollout_iou" in h:
            score = (-h["rollout_iou"], h["val_loss"])
        else:
            return
        if score < self.best["score"]:
            self.best = {"score": score, "epoch": h["epoch"], "state": copy.deepcopy(self.model.state_dict())}

    def finish(self) -> None:
        """Selecting by rollouts, the last epoch is scored too if its turn had not come."""
        if self.cfg.select == "rollout" and self.history and "rollout_iou" not in self.history[-1]:
            self.history[-1].update(self.rollout())
            self._consider(self.history[-1])
            self.board.write(self.history[-1])

    def rollout(self) -> dict:
        """Closed-loop score of the current weights on the validation rollout set."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        cases = teach_cases(self.cache_dir, robot=self.robot)
        path = self.out_dir / f".rollout.{self.cfg.model}.{os.getpid()}.safetensors"
        self._export(self.model, path, {})
        try:
            r = score(path, cases, robot=self.robot)
        finally:
            path.unlink(missing_ok=True)
        return {"rollout_iou": r.iou, "rollout_chamfer_mm": r.chamfer_mm, "rollout_faults": r.faults}

    def wall_secs(self) -> float:
        return self.secs_before + time.perf_counter() - self.t0

    def _export(self, model: nn.Module, path: Path, training: dict) -> Path:
        cfg = self.cfg
        stats = {k: self.stats[k] for k in ("input_mean", "input_std", "output_mean", "output_std")}
        return export(
            model,
            path,
            **stats,
            channels=channels_metadata(self.stats, cfg.channels),
            dof_names=cfg.data.dof_names,
            robot=self.robot.name,
            nn_period_secs=cfg.data.dt_secs * cfg.data.stride,
            upper_chunk_steps=cfg.data.horizon,
            extra_metadata={"training": training},
        )

    def metrics(self) -> dict:
        cfg, secs = self.cfg, self.wall_secs()
        best_val = min((h["val_loss"] for h in self.history), default=math.inf)
        kept = next((h for h in self.history if h["epoch"] == self.best["epoch"]), {})
        return {
            "model": cfg.model,
            "robot": self.robot.name,
            "best_epoch": self.best["epoch"],
            "selected_by": cfg.select,
            "kept": kept,
            "best_val_loss": best_val,
            "epochs_run": len(self.history),
            "optimizer_steps": len(self.history) * math.ceil(len(self.x_tr) / cfg.batch_size),
            "stopped_by": self.stopped,
            **self.counts,
            "held_inputs": self.stats["held_inputs"],
            "held_outputs": self.stats["held_outputs"],
            "data_load_secs": self.load_secs,
            "train_secs": secs,
            "samples_per_sec": self.samples / secs if secs > 0 else 0.0,
            "device": str(self.device),
            "dataset": {"dir": str(self.data_dir), "seed": self.manifest.get("seed")},
            "settings": asdict(cfg),
            "torch_version": torch.__version__,
            "history": self.history,
        }

    def save(self) -> dict:
        """Exports the kept checkpoint so far with its metrics and loss curve, and the state
        a ``--resume`` continues from; every file is written whole, then renamed."""
        cfg = self.cfg
        final = copy.deepcopy(self.model)
        final.load_state_dict(self.best["state"])
        final.eval()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        metrics = self.metrics()
        weights = self.out_dir / f"{cfg.model}.safetensors"
        training = {k: v for k, v in metrics.items() if k != "history"}
        _atomic_write(weights, lambda tmp: self._export(final, tmp, training))
        _atomic_write(self.out_dir / "metrics.json", lambda tmp: tmp.write_text(json.dumps(metrics, indent=2)))
        if self.history:
            title = f"{cfg.model} {list(cfg.layer_sizes)}"
            _atomic_write(self.out_dir / "loss.png", lambda tmp: _plot(self.history, self.best["epoch"], tmp, title))
        _atomic_write(self.out_dir / "checkpoint.pt", lambda tmp: _write_checkpoint(tmp, *self.state()))
        _atomic_write(self.out_dir / "config.json", lambda tmp: tmp.write_text(json.dumps(cfg.to_json(), indent=2) + "\n"))
        _atomic_write(self.out_dir / "README.md", lambda tmp: tmp.write_text(model_card(metrics, weights.name)))
        metrics["weights"] = str(weights)
        return metrics

    def state(self) -> tuple[dict[str, torch.Tensor], dict]:
        """What ``--resume`` continues from: the tensors (model, kept model, Adam's moments, the
        RNG states) and the rest of the state as plain JSON values."""
        tensors = {f"model/{k}": v for k, v in self.model.state_dict().items()}
        tensors.update({f"best/{k}": v for k, v in self.best["state"].items()})
        for i, st in self.opt.state_dict()["state"].items():
            tensors.update({f"optimizer/{i}/{k}": v for k, v in st.items()})
        tensors.update({"rng/generator": self.gen.get_state(), "rng/torch": torch.get_rng_state()})
        values = {
            "format": CHECKPOINT_FORMAT,
            "config": _config_key(self.cfg),
            "history": self.history,
            "best": {"score": list(self.best["score"]), "epoch": self.best["epoch"]},
            "samples": self.samples,
            "wall_secs": self.wall_secs(),
            **self.per_epoch(),
        }
        return tensors, values

    def per_epoch(self) -> dict[str, int]:
        """The optimizer steps and samples of one epoch on this run's data: a checkpoint's Adam
        step count and sample count are these times its epochs."""
        n = len(self.x_tr)
        return {"steps_per_epoch": math.ceil(n / self.cfg.batch_size), "samples_per_epoch": n * (self.x_tr.shape[1] if self.lstm else 1)}

    def _check_resumed_counts(self) -> None:
        """The resumed checkpoint's epochs are epochs of this data (checked once it is loaded):
        other data under the same settings would continue another run's optimizer state."""
        saved, here = self._resumed_per_epoch, self.per_epoch()
        if saved != here:
            path = self.out_dir / "checkpoint.pt"
            raise ParameterError(
                f"{path}: was trained on other data ({saved['steps_per_epoch']} optimizer steps, {saved['samples_per_epoch']} samples per epoch; "
                f"{self.data_dir} gives {here['steps_per_epoch']} and {here['samples_per_epoch']}); resume it on its own dataset, or train again without --resume"
            )

    def resume(self) -> int:
        """Loads ``checkpoint.pt`` from the output directory, checked whole before any of it is
        used; returns the last epoch run."""
        path = self.out_dir / "checkpoint.pt"
        if not path.is_file():
            raise ParameterError(f"{path}: nothing to resume (run without --resume first)")
        tensors, values = _read_checkpoint(path)
        saved, want = _comparable(values["config"]), _comparable(_config_key(self.cfg))  # as JSON stores it
        if saved != want:
            diff = sorted(k for k in set(saved) | set(want) if saved.get(k) != want.get(k))
            raise ParameterError(f"{path}: was trained with other settings ({', '.join(diff)}); resume with the same ones")
        _check_checkpoint_tensors(path, tensors, self._expected_tensors(len(values["history"]) > 0), values)

        def part(prefix: str) -> dict[str, torch.Tensor]:
            return {k[len(prefix) :]: v for k, v in tensors.items() if k.startswith(prefix)}

        self.model.load_state_dict(part("model/"))
        opt = self.opt.state_dict()  # this run's param_groups: the settings are the same
        n = len(list(self.model.parameters()))
        opt["state"] = {i: part(f"optimizer/{i}/") for i in range(n) if f"optimizer/{i}/step" in tensors}
        self.opt.load_state_dict(opt)
        self.gen.set_state(tensors["rng/generator"])
        torch.set_rng_state(tensors["rng/torch"])
        self.best = {"score": tuple(values["best"]["score"]), "epoch": values["best"]["epoch"], "state": part("best/")}
        self.history, self.samples = values["history"], values["samples"]
        self.secs_before = values["wall_secs"]
        self._resumed_per_epoch = {k: values[k] for k in ("steps_per_epoch", "samples_per_epoch")}
        return len(self.history)

    def _expected_tensors(self, stepped: bool) -> dict[str, tuple[torch.Size, torch.dtype]]:
        """Name → (shape, dtype) of every tensor a checkpoint of this run holds; Adam's state
        only once it has stepped (a run interrupted in its first epoch has none)."""
        want = {}
        for k, v in self.model.state_dict().items():
            want[f"model/{k}"] = want[f"best/{k}"] = (v.shape, v.dtype)
        if stepped:
            for i, p in enumerate(self.model.parameters()):
                want[f"optimizer/{i}/step"] = (torch.Size([]), torch.float32)
                want[f"optimizer/{i}/exp_avg"] = want[f"optimizer/{i}/exp_avg_sq"] = (p.shape, p.dtype)
        want["rng/generator"] = (self.gen.get_state().shape, torch.uint8)
        want["rng/torch"] = (torch.get_rng_state().shape, torch.uint8)
        return want


#: The layout of ``checkpoint.pt`` since pickles are no longer read: a safetensors file (tensors
#: only, parsed by a bounded reader) whose metadata hold the rest of the state as JSON. A
#: pickle (``torch.save``, what earlier releases wrote) runs code when it is loaded, so a
#: crafted ``checkpoint.pt`` could run anything; it is refused unread. Version 2 adds the
#: sha256 of the whole state and the per-epoch counts (version 1 is refused: no checksum).
CHECKPOINT_FORMAT = "fgil-checkpoint/2"
#: The keys of a checkpoint's record, and of an epoch of its history (the rollout keys are
#: there together or not at all).
_RECORD_KEYS = {"format", "config", "history", "best", "samples", "wall_secs", "steps_per_epoch", "samples_per_epoch", "sha256"}
_EPOCH_KEYS = {"epoch", "train_loss", "val_loss", "wall_secs"}
_ROLLOUT_KEYS = {"rollout_iou", "rollout_chamfer_mm", "rollout_faults"}
#: The deepest nesting of a record's JSON (this release's is 4): deeper is refused before it is
#: parsed (100 000 levels made the parser raise RecursionError).
MAX_RECORD_DEPTH = 16
#: The largest count a checkpoint may hold (samples, steps): exact in a float64.
MAX_COUNT = 2**53
#: The longest wall time a checkpoint may record [s]: ten years.
MAX_WALL_SECS = 10 * 365.25 * 86400
#: The largest mean Chamfer distance of a rollout [mm] (the board is 0.2 m wide; a run that
#: lays no ink counts 100 mm).
MAX_CHAMFER_MM = 1e4
#: A float32 counts every integer up to this; Adam's step count saturates there.
_F32_EXACT = 2**24


def _checkpoint_sha256(tensors: dict[str, torch.Tensor], values: dict) -> str:
    """sha256 of every tensor (name, dtype, shape, bytes) and of the record without its
    ``sha256``, serialized canonically (sorted keys; a float as repr writes it, so the value read
    back serializes the same)."""
    h = hashlib.sha256()
    for name in sorted(tensors):
        t = tensors[name].detach().cpu().contiguous()
        h.update(json.dumps([name, str(t.dtype), list(t.shape)]).encode() + b"\0")
        h.update(t.reshape(-1).numpy().tobytes())
    rest = {k: v for k, v in values.items() if k != "sha256"}
    h.update(json.dumps(rest, sort_keys=True).encode())
    return h.hexdigest()


def _write_checkpoint(path: Path, tensors: dict[str, torch.Tensor], values: dict) -> None:
    from safetensors.torch import save_file

    # Copies: safetensors refuses tensors that share memory, and the file must own its bytes.
    owned = {k: v.detach().cpu().clone().contiguous() for k, v in tensors.items()}
    values = json.loads(json.dumps(values))  # hashed as it will be read back
    values["sha256"] = _checkpoint_sha256(owned, values)
    save_file(owned, str(path), metadata={"fgil.checkpoint": json.dumps(values)})


def _json_depth(text: str) -> int:
    """How deep the arrays and objects of JSON ``text`` nest, counted without parsing it
    (linear time: escapes dropped, then strings, then everything but brackets)."""
    bare = re.sub(r'"[^"]*"', "", re.sub(r"\\.", "", text, flags=re.S))
    brackets = np.frombuffer(re.sub(r"[^\[\]{}]", "", bare).encode(), np.uint8)
    if not brackets.size:
        return 0
    steps = np.where((brackets == ord("[")) | (brackets == ord("{")), 1, -1)
    return int(np.cumsum(steps).max())


def _read_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], dict]:
    """The tensors and values of a checkpoint, or `fgil.WeightsError` saying what is wrong."""
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), "pt") as f:
            meta = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}
    except (SafetensorError, OSError, RuntimeError, ValueError) as e:
        raise _bad_checkpoint(path, _unreadable_why(path, e)) from None
    record = meta.get("fgil.checkpoint")
    if not isinstance(record, str):
        raise _bad_checkpoint(path, "lacks a readable 'fgil.checkpoint' record (none)")
    depth = _json_depth(record)
    if depth > MAX_RECORD_DEPTH:
        raise _bad_checkpoint(path, f"its 'fgil.checkpoint' record nests {depth} levels deep (at most {MAX_RECORD_DEPTH})")
    try:
        values = json.loads(record)
    except (ValueError, RecursionError) as e:  # JSONDecodeError, an integer of over 4300 digits
        raise _bad_checkpoint(path, f"lacks a readable 'fgil.checkpoint' record ({str(e)[:200]})") from None
    if not isinstance(values, dict) or values.get("format") != CHECKPOINT_FORMAT:
        got = values.get("format") if isinstance(values, dict) else type(values).__name__
        if got == "fgil-checkpoint/1":
            raise _bad_checkpoint(path, "is of an earlier release (format 'fgil-checkpoint/1', without a checksum)")
        raise _bad_checkpoint(path, f"format {_short(got)} is not {CHECKPOINT_FORMAT!r}")
    if values.get("sha256") != _checkpoint_sha256(tensors, values):
        raise _bad_checkpoint(path, "its tensors or record do not match the sha256 they were written with (damaged or edited since)")
    _check_checkpoint_values(path, values)
    return tensors, values


def _unreadable_why(path: Path, e: Exception) -> str:
    """Why a checkpoint is not a safetensors file: a pickle is named as such (it is never
    unpickled), anything else is damaged."""
    try:
        with open(path, "rb") as f:
            head = f.read(2)
    except OSError:
        head = b""
    # torch.save writes a zip archive of pickles; a bare pickle (protocol 2+) starts with 0x80.
    if head == b"PK" or head[:1] == b"\x80":
        return "is a pickle (an earlier release's checkpoint, or a crafted file) and is never loaded: unpickling can run code"
    return f"damaged or not a checkpoint ({e})"


def _bad_checkpoint(path: Path, why: str) -> WeightsError:
    return WeightsError(f"{path}: {why}; train again without --resume")


def _short(v) -> str:
    """``v`` for a message, cut to 60 characters (a record may hold anything)."""
    if isinstance(v, int) and not isinstance(v, bool) and v.bit_length() > 128:
        return f"<an integer of {v.bit_length()} bits>"
    r = repr(v)
    return r if len(r) <= 60 else r[:57] + "..."


def _is_count(v, lo: int = 0, hi: int = MAX_COUNT) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and lo <= v <= hi


def _in_range(v, lo: float, hi: float) -> bool:
    return _is_number(v) and math.isfinite(v) and lo <= v <= hi


def _selection(select: str, hist: list[dict]) -> tuple[int, list[float]]:
    """The epoch and score ``_Run._consider`` keeps over ``hist``: the first best."""
    best: tuple = (math.inf,)
    epoch = 0
    for h in hist:
        if select == "val_loss":
            score: tuple = (h["val_loss"],)
        elif "rollout_iou" in h:
            score = (-h["rollout_iou"], h["val_loss"])
        else:
            continue
        if score < best:
            best, epoch = score, h["epoch"]
    return epoch, list(best)


def _check_checkpoint_values(path: Path, v: dict) -> None:
    """The JSON part: every value the run reads, of its type, in its range and finite, and
    consistent with the others (the history's epochs in order and in time, the kept epoch the
    one the history selects, the counts those of the epochs run); an unknown key is refused."""

    def bad(why: str) -> WeightsError:
        return _bad_checkpoint(path, why)

    if set(v) != _RECORD_KEYS:
        raise bad(f"its record has other keys than a checkpoint's (missing {sorted(_RECORD_KEYS - set(v))}, unexpected {sorted(set(v) - _RECORD_KEYS)[:3]})")
    if not isinstance(v["config"], dict):
        raise bad("'config' is not a record of settings")
    hist = v["history"]
    if not isinstance(hist, list) or not all(isinstance(h, dict) for h in hist):
        raise bad("'history' is not a list of epochs")
    last_secs = 0.0
    for i, h in enumerate(hist):
        if h.get("epoch") != i + 1 or isinstance(h.get("epoch"), bool):
            raise bad(f"'history'[{i}] is epoch {_short(h.get('epoch'))}, expected {i + 1}")
        keys = set(h)
        missing = sorted((_EPOCH_KEYS | (_ROLLOUT_KEYS if keys & _ROLLOUT_KEYS else set())) - keys)
        if missing:
            raise bad(f"'history'[{i}] lacks a number for {', '.join(missing)}")
        if keys - _EPOCH_KEYS - _ROLLOUT_KEYS:
            raise bad(f"'history'[{i}] has keys no epoch has: {sorted(keys - _EPOCH_KEYS - _ROLLOUT_KEYS)[:3]}")
        wrong = [k for k in ("train_loss", "val_loss", "wall_secs", *sorted(keys & _ROLLOUT_KEYS)) if not _is_number(h[k])]
        if wrong:
            raise bad(f"'history'[{i}] lacks a number for {', '.join(wrong)}")
        ranges = {
            "train_loss": (0.0, math.inf, "a finite loss >= 0"),
            "val_loss": (0.0, math.inf, "a finite loss >= 0"),
            "wall_secs": (last_secs, MAX_WALL_SECS, f"a time in [{last_secs:g}, {MAX_WALL_SECS:g}] s (the epochs are in time order)"),
            "rollout_iou": (0.0, 1.0, "an IoU in [0, 1]"),
            "rollout_chamfer_mm": (0.0, MAX_CHAMFER_MM, f"a distance in [0, {MAX_CHAMFER_MM:g}] mm"),
        }
        for k, (lo, hi, what) in ranges.items():
            if k in h and not _in_range(h[k], lo, hi):
                raise bad(f"'history'[{i}].{k} = {_short(h[k])} is not {what}")
        if "rollout_faults" in h and not _is_count(h["rollout_faults"], 0, len(ROLLOUT_SET)):
            raise bad(f"'history'[{i}].rollout_faults = {_short(h['rollout_faults'])} is not a count of faults in 0..{len(ROLLOUT_SET)}")
        last_secs = h["wall_secs"]
    best = v["best"]
    if not isinstance(best, dict) or set(best) != {"score", "epoch"}:
        raise bad("'best' is not a record of the kept epoch and its score")
    score, epoch = best["score"], best["epoch"]
    if not isinstance(score, list) or not 1 <= len(score) <= 2 or not all(_is_number(x) for x in score):
        raise bad("'best.score' is not a list of one or two numbers")
    if not _is_count(epoch, 0, len(hist)):
        raise bad(f"'best.epoch' = {_short(epoch)} is not an epoch of the history (0..{len(hist)})")
    select = v["config"].get("select")
    if select not in ("val_loss", "rollout"):
        raise bad(f"'config.select' = {_short(select)} is not 'val_loss' or 'rollout'")
    want_epoch, want_score = _selection(select, hist)
    if epoch != want_epoch or [float(x) for x in score] != want_score:
        raise bad(f"'best' (epoch {epoch}, score {_short(score)}) is not what its history selects by {select} (epoch {want_epoch}, score {want_score})")
    spe, sape = v["steps_per_epoch"], v["samples_per_epoch"]
    if not _is_count(sape, 1) or not _is_count(spe, 1, sape):
        raise bad(f"'steps_per_epoch' = {_short(spe)}, 'samples_per_epoch' = {_short(sape)} are not counts (1 <= steps <= samples <= 2^53)")
    samples = v["samples"]
    if not _is_count(samples) or samples != len(hist) * sape:
        raise bad(f"'samples' = {_short(samples)} is not the {len(hist)} epochs' {len(hist) * sape} samples")
    secs = v["wall_secs"]
    if not _in_range(secs, last_secs, MAX_WALL_SECS):
        raise bad(f"'wall_secs' = {_short(secs)} is not a duration in [{last_secs:g}, {MAX_WALL_SECS:g}] s")


def _check_checkpoint_tensors(path: Path, tensors: dict[str, torch.Tensor], want: dict, values: dict) -> None:
    """Exactly the tensors of this run, of their shapes and dtypes, finite, and of their range:
    Adam's second moments >= 0 and its step count that of the epochs run, the RNG states ones
    torch can restore (a NaN or a negative moment would silently poison every later epoch)."""
    missing, extra = sorted(set(want) - set(tensors)), sorted(set(tensors) - set(want))
    if missing or extra:
        raise _bad_checkpoint(path, f"holds other tensors than this run's (missing {missing[:3]}, unexpected {extra[:3]})")
    for name, (shape, dtype) in want.items():
        t = tensors[name]
        if t.shape != shape or t.dtype != dtype:
            raise _bad_checkpoint(path, f"tensor '{name}' is {t.dtype} {list(t.shape)}, expected {dtype} {list(shape)}")
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            i = int((~torch.isfinite(t)).flatten().nonzero()[0])
            raise _bad_checkpoint(path, f"tensor '{name}' has a non-finite value ({t.flatten()[i].item()}) at flat index {i}: it cannot be resumed")
        if name.endswith("/exp_avg_sq") and bool((t < 0).any()):
            i = int((t < 0).flatten().nonzero()[0])
            raise _bad_checkpoint(path, f"tensor '{name}' has a negative second moment ({t.flatten()[i].item()}) at flat index {i}")
    steps = len(values["history"]) * values["steps_per_epoch"]
    # Adam counts its steps in a float32: exact up to 2^24, where adding 1 no longer changes it.
    lo, hi = (steps, steps) if steps <= _F32_EXACT else (_F32_EXACT, steps)
    for name in sorted(k for k in want if k.endswith("/step")):
        step = float(tensors[name])
        if not (step.is_integer() and lo <= step <= hi):
            raise _bad_checkpoint(path, f"tensor '{name}' = {step:g} is not the {steps} optimizer steps of its {len(values['history'])} epochs")
    for name in ("rng/generator", "rng/torch"):
        try:
            torch.Generator().set_state(tensors[name])  # a scratch generator: nothing is changed
        except (RuntimeError, ValueError, TypeError) as e:
            raise _bad_checkpoint(path, f"tensor '{name}' is not a state of torch's random generator ({str(e)[:100]})") from None


def _dataset_robot(data_dir: Path, manifest: dict) -> RobotProfile:
    """The arm a dataset was recorded on: its manifest's ``robot``, looked for as the command
    line does (``$FGIL_ROBOTS_DIR/<name>``, then the built-in profiles); a hand-written
    manifest without one: the default arm."""
    name = manifest.get("robot", RobotProfile().name)
    robots_dir = os.environ.get("FGIL_ROBOTS_DIR")
    folder = Path(robots_dir, str(name)) if robots_dir else None
    try:
        return RobotProfile(str(folder) if folder and (folder / "profile.toml").is_file() else str(name))
    except FgilError as e:
        raise ParameterError(f"{data_dir / 'manifest.json'}: robot {name!r}: {e}") from None


#: The files that make a folder hold a run (a new run there is refused unless it resumes or
#: overwrites).
RUN_FILES = ("checkpoint.pt", "mlp.safetensors", "lstm.safetensors", "metrics.json", "config.json")


def _check_out_dir(out_dir: Path, data_dir: Path, resume: bool = False, overwrite: bool = False) -> None:
    """The output folder is a folder (or will be one), not inside the dataset (an input that
    training never writes), and holds no earlier run unless this one resumes or replaces it."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"--out {out_dir}: exists and is not a directory")
    out, data = out_dir.resolve(), data_dir.resolve()
    if out == data or data in out.parents:
        raise ParameterError(f"--out {out_dir} is inside the dataset folder {data_dir}: training never writes into its input; choose another folder")
    held = [f for f in RUN_FILES if (out_dir / f).exists()]
    if held and not (resume or overwrite):
        raise ParameterError(f"--out {out_dir} already holds a run ({', '.join(held)}): continue it with --resume, replace it with --overwrite, or choose another folder")


class TrainingDiverged(ParameterError):
    """The losses stopped being numbers (a learning rate too high for the data): the run
    stops at once and writes nothing (a model of NaNs, or the epoch before it, is no result)."""


def train(
    data_dir: Path,
    out_dir: Path,
    cfg: TrainConfig,
    progress: bool = True,
    save_every_secs: float = 300.0,
    resume: bool = False,
    overwrite: bool = False,
) -> dict:
    """Trains, keeps the best checkpoint (by ``cfg.select``), exports it; returns the metrics.

    The kept checkpoint and the resumable state are also written every ``save_every_secs`` and
    on Ctrl-C/SIGTERM/SIGHUP, so an interrupted run keeps its best model and ``resume=True`` goes on
    from where it stopped (for the MLP, bit-identical to an uninterrupted run).

    Nothing is written without a trained epoch to keep: interrupted before its first epoch
    is complete, the run raises KeyboardInterrupt and leaves ``out_dir`` as it was (a previous
    run's model is not replaced by the untrained network). A folder that holds a run is refused
    unless ``resume`` continues it or ``overwrite`` replaces it; losses that become NaN or infinite
    raise `TrainingDiverged` (a `fgil.ParameterError`), also writing nothing."""
    from tqdm import tqdm

    run = _Run(data_dir, out_dir, cfg, resume=resume, overwrite=overwrite)
    first = len(run.history) + 1
    last_save = time.perf_counter()
    bar = tqdm(range(first, cfg.epochs + 1), desc=f"train {cfg.model}", unit="epoch", disable=not progress, file=sys.stderr)
    epoch = first
    try:
        for epoch in bar:
            run.mark(epoch)
            run.epoch(epoch)
            h = run.history[-1]
            bar.set_postfix(train=f"{h['train_loss']:.4g}", val=f"{h['val_loss']:.4g}", kept=run.best["epoch"], **({"iou": f"{h['rollout_iou']:.3f}"} if "rollout_iou" in h else {}))
            if cfg.patience is not None and epoch - run.best["epoch"] >= cfg.patience:
                run.stopped = "patience"
                break
            if cfg.max_minutes is not None and time.perf_counter() - run.t0 > 60 * cfg.max_minutes:
                run.stopped = "max_minutes"
                break
            if time.perf_counter() - last_save > save_every_secs:
                run.stopped = f"running (periodic save at epoch {epoch})"
                run.save()
                run.stopped = "epochs"
                last_save = time.perf_counter()
    except KeyboardInterrupt:
        run.stopped = "interrupted"
        run.rollback(epoch)
        if not run.history:  # not one epoch complete: nothing to keep, nothing is replaced
            raise
    with _signals_deferred():
        run.finish()
        if run.best["epoch"] == 0:  # no epoch with a score to keep (cannot happen with finite losses)
            raise TrainingDiverged(f"no epoch of this run has a score to keep: nothing written, the files already in {out_dir} are kept")
        return run.save()


#: The signals that stop a run after writing everything: Ctrl-C, `kill`, and a closed terminal
#: or ssh session (SIGHUP, whose default action would kill the run without its checkpoint;
#: under `nohup` it stays ignored).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def _signals_deferred():
    """A second Ctrl-C/SIGTERM/SIGHUP must not cut the final files short: the signals are ignored
    while they are written (from the main thread; elsewhere Python delivers none)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, signal.SIG_IGN) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


_SIGNAL_SEEN: list[int] = []


def _interrupt(signum, frame):  # noqa: ARG001 - signal handler signature
    _SIGNAL_SEEN.append(signum)
    raise KeyboardInterrupt


def _exiting() -> None:
    """From here the process only reports and exits: a further stop signal is ignored (it
    would otherwise be a KeyboardInterrupt traceback in the middle of the report)."""
    if threading.current_thread() is threading.main_thread():
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)


def main(argv: list[str] | None = None) -> int:
    args, cfg, refused = _EARLY if argv is None and _EARLY is not None else read_args(argv)
    if refused is not None:
        print(f"error: {refused}", file=sys.stderr)
        return 2
    # SIGINT (also when started in the background, where it is ignored by default), SIGTERM and
    # SIGHUP stop the run after exporting the best checkpoint so far. A SIGHUP ignored by the
    # parent stays ignored: that is `nohup`, asking the run to outlive its terminal. (Until
    # here, under `python -m`, `_stop_while_starting` exits at once.)
    for s in STOP_SIGNALS:
        if s != signal.SIGHUP or signal.getsignal(s) is not signal.SIG_IGN:
            signal.signal(s, _interrupt)
    try:
        if cfg.device == "auto":
            print(f"--device auto: training on {_device('auto')} ({'CUDA' if torch.cuda.is_available() else 'no CUDA device'} seen by torch)", file=sys.stderr)
        m = train(args.data, args.out, cfg, progress=not args.no_progress, resume=args.resume, overwrite=args.overwrite)
        _exiting()
    except (FgilError, ValueError) as e:
        _exiting()
        print(f"error: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # e.g. --out on a full or read-only disk: said, not a traceback
        _exiting()
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        _exiting()
        print(f"interrupted before the first epoch was complete: nothing written (the files already in {args.out} are kept)", file=sys.stderr)
        return 128 + (_SIGNAL_SEEN[0] if _SIGNAL_SEEN else signal.SIGINT)
    return _report(m, cfg, args.out)


def _report(m: dict, cfg: TrainConfig, out: Path) -> int:
    """One line of what was kept; an interrupted run says where it stopped and how to go on,
    and exits as shells report a process ended by a signal: 128 + its number (SIGINT 130,
    SIGTERM 143, SIGHUP 129)."""
    kept = f"kept epoch {m['best_epoch']} by {m['selected_by']} (best validation MSE {m['best_val_loss']:.4g})"
    if m["stopped_by"] == "interrupted":
        print(
            f"interrupted at epoch {m['epochs_run']} of {cfg.epochs}: {m['weights']} {kept}; continue with --resume "
            f"(python -m fgil.train --data ... --out {out} --resume, the same settings)",
            file=sys.stderr,
        )
        return 128 + (_SIGNAL_SEEN[0] if _SIGNAL_SEEN else signal.SIGINT)
    why = {"epochs": f"all {cfg.epochs} epochs", "patience": f"no better score for {cfg.patience} epochs", "max_minutes": f"{cfg.max_minutes} minutes"}
    print(
        f"{m['weights']}: {kept}, stopped after {m['epochs_run']} epochs ({why.get(m['stopped_by'], m['stopped_by'])}), "
        f"{m['samples_per_sec']:.0f} samples/s; README.md, config.json, metrics.json, loss.png and checkpoint.pt beside it"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
