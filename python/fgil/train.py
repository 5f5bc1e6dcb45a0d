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


def train(data_dir: Path, out_dir: Path, cfg: TrainConfig, progress: bool = True) -> dict:
    """Trains, keeps the best validation checkpoint, exports it; returns the metrics."""
    from tqdm import tqdm

    torch.manual_seed(cfg.seed)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    gen = torch.Generator().manual_seed(cfg.seed)
    lstm = cfg.model == "lstm"
    t_load = time.perf_counter()
    train_files, val_files, manifest = read_manifest(data_dir)
    tr = build_sequences(train_files, cfg.data)
    va = build_sequences(val_files, cfg.data)
    x_tr_raw, y_tr_raw = tr.pairs()
    stats = normalization(x_tr_raw, y_tr_raw)
    x_tr, y_tr = _normalized(tr, stats, lstm)
    x_va, y_va = _normalized(va, stats, lstm)
    load_secs = time.perf_counter() - t_load

    model = (Lstm if lstm else Mlp)(cfg.layer_sizes)
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    loss_fn = nn.MSELoss()
    noise_std = math.sqrt(cfg.noise_variance)
    history: list[dict] = []
    best = (math.inf, 0, copy.deepcopy(model.state_dict()))
    t0 = time.perf_counter()
    samples = 0
    bar = tqdm(range(1, cfg.epochs + 1), desc=f"train {cfg.model}", unit="epoch", disable=not progress, file=sys.stderr)
    stopped = "epochs"
    for epoch in bar:
        model.train()
        total, n = 0.0, 0
        for xb, yb in _loader(x_tr, y_tr, cfg.batch_size, gen):
            xb = xb + noise_std * torch.randn(xb.shape, generator=gen)
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(_forward(model, xb), yb)
            loss.backward()
            opt.step()
            total += loss.item() * len(xb)
            n += len(xb)
        samples += n * (x_tr.shape[1] if lstm else 1)
        model.eval()
        with torch.no_grad():
            val = loss_fn(_forward(model, x_va), y_va).item()
        history.append({"epoch": epoch, "train_loss": total / n, "val_loss": val})
        if val < best[0]:
            best = (val, epoch, copy.deepcopy(model.state_dict()))
        bar.set_postfix(train=f"{total / n:.4g}", val=f"{val:.4g}", best=best[1])
        if cfg.patience is not None and epoch - best[1] >= cfg.patience:
            stopped = "patience"
            break
        if cfg.max_minutes is not None and time.perf_counter() - t0 > 60 * cfg.max_minutes:
            stopped = "max_minutes"
            break
    train_secs = time.perf_counter() - t0
    model.load_state_dict(best[2])
    model.eval()

    out_dir.mkdir(parents=True, exist_ok=True)
    settings = asdict(cfg)
    metrics = {
        "model": cfg.model,
        "best_epoch": best[1],
        "best_val_loss": best[0],
        "epochs_run": len(history),
        "stopped_by": stopped,
        "train_pairs": int(len(x_tr_raw)),
        "train_sequences": len(tr.x),
        "val_sequences": len(va.x),
        "data_load_secs": load_secs,
        "train_secs": train_secs,
        "samples_per_sec": samples / train_secs if train_secs > 0 else 0.0,
        "dataset": {"dir": str(data_dir), "seed": manifest.get("seed"), "train": len(train_files), "validation": len(val_files)},
        "settings": settings,
        "torch_version": torch.__version__,
        "history": history,
    }
    weights = export(
        model,
        out_dir / f"{cfg.model}.safetensors",
        **stats,
        nn_period_secs=cfg.data.dt_secs * cfg.data.stride,
        upper_chunk_steps=cfg.data.horizon,
        extra_metadata={
            "training": {k: v for k, v in metrics.items() if k != "history"},
        },
    )
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    _plot(history, best[1], out_dir / "loss.png", f"{cfg.model} {list(cfg.layer_sizes)}")
    metrics["weights"] = str(weights)
    return metrics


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
    p.add_argument("--lr", type=float, default=1e-4)
    p.add_argument("--batch-size", type=int, default=128)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.quick:
        sizes = QUICK_LSTM_SIZES if args.model == "lstm" else QUICK_MLP_SIZES
    else:
        sizes = PAPER_LSTM_SIZES if args.model == "lstm" else PAPER_MLP_SIZES
    epochs = args.epochs if args.epochs is not None else (4 if args.quick else 5000)
    if epochs < 1 or args.batch_size < 1 or not args.lr > 0:
        print("error: --epochs, --batch-size and --lr must be positive", file=sys.stderr)
        return 2
    cfg = TrainConfig(
        model=args.model,
        layer_sizes=tuple(sizes),
        epochs=epochs,
        batch_size=args.batch_size,
        lr=args.lr,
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
