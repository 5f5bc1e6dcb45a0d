"""Training the lower layer: ``python -m fgil.train --data DIR --model mlp|lstm --out DIR``.

Faithful to the paper (§4.3) by default: Gaussian input noise of variance 0.01, zero-phase
low-pass at 20 rad/s, 2 ms logs resampled to 20 ms from 10 shifted starts, padding by repeating
the last value, normalization to mean 0 / std 1, MSE, Adam (lr 1e-4), batch 128, up to 5000
epochs, the checkpoint with the lowest validation loss kept. Choices where the paper is silent
are in `docs/training.md` (noise in normalized units, fresh each batch; the upper-layer input is
the follower's own trajectory 10 NN steps ahead; LSTM batches are whole padded sequences).

Writes into ``--out``: ``<model>.safetensors`` (the runtime's weight file, with the training
settings in its metadata), ``metrics.json`` and ``loss.png``.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import signal
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn

from fgil.dataset import DatasetConfig, Sequences, build_sequences, normalization, read_manifest
from fgil.export import export
from fgil.models import PAPER_LSTM_SIZES, PAPER_MLP_SIZES, Lstm, Mlp

QUICK_MLP_SIZES = (35, 64, 64, 42)
QUICK_LSTM_SIZES = (35, 32, 32, 42)


@dataclass
class TrainConfig:
    """Every setting of a run (stored in the weight file and metrics.json)."""

    model: str = "mlp"
    layer_sizes: tuple[int, ...] = PAPER_MLP_SIZES
    epochs: int = 5000
    batch_size: int = 128
    lr: float = 1e-4
    noise_variance: float = 0.01
    #: Stop when validation has not improved for this many epochs (None: the paper, run all).
    patience: int | None = None
    #: Stop after this much wall time [min] (None: no limit); the best checkpoint is kept.
    max_minutes: float | None = None
    seed: int = 0
    threads: int = 0
    data: DatasetConfig = field(default_factory=DatasetConfig)


def _loader(x: torch.Tensor, y: torch.Tensor, batch: int, gen: torch.Generator):
    """Shuffled batches straight from in-memory tensors (no per-sample Python work)."""
    perm = torch.randperm(len(x), generator=gen)
    for i in range(0, len(x), batch):
        idx = perm[i : i + batch]
        yield x[idx], y[idx]


def _forward(model: nn.Module, x: torch.Tensor) -> torch.Tensor:
    return model(x)[0] if isinstance(model, Lstm) else model(x)


def _normalized(seqs: Sequences, stats: dict[str, np.ndarray], lstm: bool) -> tuple[torch.Tensor, torch.Tensor]:
    x, y = seqs.padded() if lstm else seqs.pairs()
    xn = (x - stats["input_mean"]) / stats["input_std"]
    yn = (y - stats["output_mean"]) / stats["output_std"]
    return torch.from_numpy(xn.astype(np.float32)), torch.from_numpy(yn.astype(np.float32))


def _plot(history: list[dict], best_epoch: int, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ep = [h["epoch"] for h in history]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.semilogy(ep, [h["train_loss"] for h in history], label="train (with input noise)")
    ax.semilogy(ep, [h["val_loss"] for h in history], label="validation")
    ax.axvline(best_epoch, color="gray", ls="--", lw=0.8, label=f"best epoch {best_epoch}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (normalized units)")
    ax.set_title(title)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


class _Run:
    """The state of one training run, so that the best checkpoint can be written at any time."""

    def __init__(self, data_dir: Path, out_dir: Path, cfg: TrainConfig) -> None:
        self.cfg, self.data_dir, self.out_dir = cfg, data_dir, out_dir
        torch.manual_seed(cfg.seed)
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.lstm = cfg.model == "lstm"
        t_load = time.perf_counter()
        train_files, val_files, self.manifest = read_manifest(data_dir)
        tr = build_sequences(train_files, cfg.data)
        va = build_sequences(val_files, cfg.data)
        x_raw, y_raw = tr.pairs()
        self.stats = normalization(x_raw, y_raw)
        self.x_tr, self.y_tr = _normalized(tr, self.stats, self.lstm)
        self.x_va, self.y_va = _normalized(va, self.stats, self.lstm)
        self.load_secs = time.perf_counter() - t_load
        self.counts = {
            "train_pairs": int(len(x_raw)),
            "train_sequences": len(tr.x),
            "val_sequences": len(va.x),
            "train_files": len(train_files),
            "val_files": len(val_files),
        }
        self.model = (Lstm if self.lstm else Mlp)(cfg.layer_sizes)
        self.opt = torch.optim.Adam(self.model.parameters(), lr=cfg.lr)
        self.history: list[dict] = []
        self.best = (math.inf, 0, copy.deepcopy(self.model.state_dict()))
        self.samples = 0
        self.stopped = "epochs"
        self.t0 = time.perf_counter()

    def epoch(self, epoch: int) -> None:
        cfg, model, loss_fn = self.cfg, self.model, nn.MSELoss()
        noise_std = math.sqrt(cfg.noise_variance)
        model.train()
        total, n = 0.0, 0
        for xb, yb in _loader(self.x_tr, self.y_tr, cfg.batch_size, self.gen):
            xb = xb + noise_std * torch.randn(xb.shape, generator=self.gen)
            self.opt.zero_grad(set_to_none=True)
            loss = loss_fn(_forward(model, xb), yb)
            loss.backward()
            self.opt.step()
            total += loss.item() * len(xb)
            n += len(xb)
        self.samples += n * (self.x_tr.shape[1] if self.lstm else 1)
        model.eval()
        with torch.no_grad():
            val = loss_fn(_forward(model, self.x_va), self.y_va).item()
        self.history.append({"epoch": epoch, "train_loss": total / n, "val_loss": val})
        if val < self.best[0]:
            self.best = (val, epoch, copy.deepcopy(model.state_dict()))

    def save(self) -> dict:
        """Exports the best checkpoint so far with its metrics and loss curve."""
        cfg = self.cfg
        train_secs = time.perf_counter() - self.t0
        final = copy.deepcopy(self.model)
        final.load_state_dict(self.best[2])
        final.eval()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        metrics = {
            "model": cfg.model,
            "best_epoch": self.best[1],
            "best_val_loss": self.best[0],
            "epochs_run": len(self.history),
            "stopped_by": self.stopped,
            **self.counts,
            "data_load_secs": self.load_secs,
            "train_secs": train_secs,
            "samples_per_sec": self.samples / train_secs if train_secs > 0 else 0.0,
            "dataset": {"dir": str(self.data_dir), "seed": self.manifest.get("seed")},
            "settings": asdict(cfg),
            "torch_version": torch.__version__,
            "history": self.history,
        }
        weights = export(
            final,
            self.out_dir / f"{cfg.model}.safetensors",
            **self.stats,
            nn_period_secs=cfg.data.dt_secs * cfg.data.stride,
            upper_chunk_steps=cfg.data.horizon,
            extra_metadata={"training": {k: v for k, v in metrics.items() if k != "history"}},
        )
        (self.out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
        if self.history:
            _plot(self.history, self.best[1], self.out_dir / "loss.png", f"{cfg.model} {list(cfg.layer_sizes)}")
        metrics["weights"] = str(weights)
        return metrics


def train(data_dir: Path, out_dir: Path, cfg: TrainConfig, progress: bool = True, save_every_secs: float = 300.0) -> dict:
    """Trains, keeps the best validation checkpoint, exports it; returns the metrics.

    The best checkpoint so far is also exported every ``save_every_secs`` and on Ctrl-C, so an
    interrupted run keeps its best model."""
    from tqdm import tqdm

    run = _Run(data_dir, out_dir, cfg)
    last_save = time.perf_counter()
    bar = tqdm(range(1, cfg.epochs + 1), desc=f"train {cfg.model}", unit="epoch", disable=not progress, file=sys.stderr)
    try:
        for epoch in bar:
            run.epoch(epoch)
            h = run.history[-1]
            bar.set_postfix(train=f"{h['train_loss']:.4g}", val=f"{h['val_loss']:.4g}", best=run.best[1])
            if cfg.patience is not None and epoch - run.best[1] >= cfg.patience:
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
    return run.save()


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m fgil.train", description=__doc__.split("\n\n")[0])
    p.add_argument("--data", type=Path, required=True, help="dataset directory (from `fgil-sim collect`)")
    p.add_argument("--model", choices=["mlp", "lstm"], required=True)
    p.add_argument("--out", type=Path, required=True, help="output directory")
    p.add_argument("--epochs", type=int, help="epochs (paper: 5000; --quick: 4)")
    p.add_argument("--quick", action="store_true", help=f"small networks ({QUICK_MLP_SIZES} / {QUICK_LSTM_SIZES}) and 4 epochs, for tests")
    p.add_argument("--patience", type=int, help="stop after this many epochs without a better validation loss")
    p.add_argument("--max-minutes", type=float, help="stop after this much wall time (the best checkpoint is kept)")
    p.add_argument("--upper-target", choices=["sliding", "hold"], default="sliding", help="upper-layer input in training: the point k+10 (paper) or the chunk end (as the runtime holds it)")
    p.add_argument("--noise-variance", type=float, default=0.01, help="input noise variance in normalized units (paper: 0.01); a deviation for ablations")
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def _interrupt(signum, frame):  # noqa: ARG001 - signal handler signature
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    # SIGINT (also when started in the background, where it is ignored by default) and SIGTERM
    # stop the run after exporting the best checkpoint so far.
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    if args.quick:
        sizes = QUICK_LSTM_SIZES if args.model == "lstm" else QUICK_MLP_SIZES
    else:
        sizes = PAPER_LSTM_SIZES if args.model == "lstm" else PAPER_MLP_SIZES
    epochs = args.epochs if args.epochs is not None else (4 if args.quick else 5000)
    if epochs < 1 or args.batch_size < 1 or not args.lr > 0 or not args.noise_variance >= 0:
        print("error: --epochs, --batch-size and --lr must be positive, --noise-variance not negative", file=sys.stderr)
        return 2
    cfg = TrainConfig(
        model=args.model,
        layer_sizes=tuple(sizes),
        epochs=epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        noise_variance=args.noise_variance,
        patience=args.patience,
        max_minutes=args.max_minutes,
        seed=args.seed,
        threads=args.threads,
        data=DatasetConfig(upper_target=args.upper_target),
    )
    try:
        m = train(args.data, args.out, cfg, progress=not args.no_progress)
    except (FileNotFoundError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(
        f"{m['weights']}: best epoch {m['best_epoch']} of {m['epochs_run']} "
        f"(validation MSE {m['best_val_loss']:.4g}), {m['samples_per_sec']:.0f} samples/s; "
        f"metrics.json and loss.png beside it"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
