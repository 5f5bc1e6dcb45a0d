"""Is training input-bound? Samples/s of one epoch of `fgil.train`'s loop (shuffled batches
indexed from in-memory tensors) next to a plain PyTorch DataLoader over a TensorDataset (the
baseline), measured in the same run, with the paper's MLP and batch 128 — and the data path:
`fgil.load_trial` of every trial and the whole pair building.

Usage: .venv/bin/python python/tools/bench_training.py --data DIR [--batches N] [--json OUT]
(DIR from `cargo run --release --bin fgil-sim -- collect --out DIR`).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

import fgil
from fgil.dataset import DatasetConfig, build_sequences, normalization, read_manifest
from fgil.models import PAPER_MLP_SIZES, Mlp
from fgil.train import _loader


def timed_epoch(batches, model: nn.Module | None, max_batches: int) -> tuple[float, int]:
    opt = torch.optim.Adam(model.parameters(), lr=1e-4) if model is not None else None
    loss_fn = nn.MSELoss()
    n = 0
    t0 = time.perf_counter()
    for i, (xb, yb) in enumerate(batches):
        if i == max_batches:
            break
        xb = xb + 0.1 * torch.randn_like(xb)
        if model is not None:
            opt.zero_grad(set_to_none=True)
            loss_fn(model(xb), yb).backward()
            opt.step()
        n += len(xb)
    return time.perf_counter() - t0, n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", type=Path, required=True)
    ap.add_argument("--batches", type=int, default=300, help="batches per measurement")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    torch.manual_seed(0)
    files = sorted(args.data.glob("*.mcap"))
    t0 = time.perf_counter()
    for f in files:
        fgil.load_trial(f)
    load_secs = time.perf_counter() - t0
    t0 = time.perf_counter()
    train, _val, _ = read_manifest(args.data)
    seqs = build_sequences(train, DatasetConfig())
    x, y = seqs.pairs()
    stats = normalization(x, y)
    build_secs = time.perf_counter() - t0
    xt = torch.from_numpy((x - stats["input_mean"]) / stats["input_std"])
    yt = torch.from_numpy((y - stats["output_mean"]) / stats["output_std"])
    gen = torch.Generator().manual_seed(0)
    rows = []
    for label, with_model in [("input pipeline only", False), ("paper MLP, forward + backward + Adam", True)]:
        model = Mlp(PAPER_MLP_SIZES) if with_model else None
        ours = timed_epoch(_loader(xt, yt, 128, gen), model, args.batches)
        model = Mlp(PAPER_MLP_SIZES) if with_model else None
        base = timed_epoch(DataLoader(TensorDataset(xt, yt), batch_size=128, shuffle=True), model, args.batches)
        rows.append({"setup": label, "fgil_samples_per_s": ours[1] / ours[0], "dataloader_samples_per_s": base[1] / base[0]})
    print(f"load_trial × {len(files)}: {load_secs:.2f} s; pairs from {len(train)} training trials: {build_secs:.2f} s ({len(x)} pairs)")
    print("| setup | fgil.train loop [samples/s] | DataLoader(TensorDataset) [samples/s] | ratio |")
    print("|---|---:|---:|---:|")
    for r in rows:
        print(f"| {r['setup']} | {r['fgil_samples_per_s']:.0f} | {r['dataloader_samples_per_s']:.0f} | {r['fgil_samples_per_s'] / r['dataloader_samples_per_s']:.1f}× |")
    if args.json:
        args.json.write_text(json.dumps({"load_trial_secs": load_secs, "build_secs": build_secs, "rows": rows, "torch_threads": torch.get_num_threads()}, indent=2))


if __name__ == "__main__":
    main()
