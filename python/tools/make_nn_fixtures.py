"""PyTorch reference outputs for the Rust MLP and LSTM kernels.

Writes, into crates/fgil-core/tests/fixtures/ (or --out), for each of a small MLP and a small
LSTM: the weight file FGIL loads (``nn_<arch>.safetensors``) and an I/O file
(``nn_<arch>_io.safetensors``) with inputs ``x`` (T × 35, physical units), the normalized
inputs ``x_n``, PyTorch's normalized outputs ``y_n`` and physical outputs ``y``. The LSTM is
run as one sequence from zero state, step by step. --full writes the paper's sizes instead.
Usage: python python/tools/make_nn_fixtures.py [--out DIR] [--full] [--seed N]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from safetensors.numpy import save_file

ROOT = Path(__file__).resolve().parents[2]

from fgil.export import export  # noqa: E402
from fgil.models import PAPER_LSTM_SIZES, PAPER_MLP_SIZES, Lstm, Mlp  # noqa: E402

SMALL_MLP = (35, 64, 64, 64, 42)
SMALL_LSTM = (35, 48, 48, 48, 42)


def make(arch: str, sizes, out: Path, seed: int, steps: int) -> None:
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = (Mlp if arch == "mlp" else Lstm)(sizes).eval()
    n_in, n_out = sizes[0], sizes[-1]
    stats = dict(
        input_mean=rng.normal(0.0, 0.5, n_in).astype(np.float32),
        input_std=rng.uniform(0.2, 2.0, n_in).astype(np.float32),
        output_mean=rng.normal(0.0, 0.5, n_out).astype(np.float32),
        output_std=rng.uniform(0.2, 2.0, n_out).astype(np.float32),
    )
    # One held input and output channel each (the hand's angle, as training holds it), so the
    # parity covers the held handling: the input is fed as 0, the output is the mean.
    held = {"held_inputs": [6, 20], "held_outputs": [6, 13]}
    channels = {"rule": "floor", "std_floor": {"theta_rad": 0.0015, "omega_rad_s": 0.024, "tau_nm": 0.0048}, **held}
    # as the trainer stores a held channel, its std is its quantity's floor (the runtime refuses
    # held lists that disagree with the statistics): inputs theta[6] and tau[6], outputs
    # theta[6] and omega[6]
    stats["input_std"][[6, 20]] = [0.0015, 0.0048]
    stats["output_std"][[6, 13]] = [0.0015, 0.024]
    export(model, out / f"nn_{arch}.safetensors", **stats, channels=channels, extra_metadata={"fixture_seed": seed})
    x = (stats["input_mean"] + stats["input_std"] * rng.normal(0.0, 1.0, (steps, n_in))).astype(np.float32)
    x_n = ((torch.from_numpy(x) - torch.from_numpy(stats["input_mean"])) / torch.from_numpy(stats["input_std"]))
    x_n[:, held["held_inputs"]] = 0.0
    with torch.no_grad():
        if arch == "mlp":
            y_n = model(x_n)
        else:
            state, rows = None, []
            for k in range(steps):
                y_k, state = model(x_n[k].view(1, 1, -1), state)
                rows.append(y_k.view(-1))
            y_n = torch.stack(rows)
        y = torch.from_numpy(stats["output_mean"]) + torch.from_numpy(stats["output_std"]) * y_n
        y[:, held["held_outputs"]] = torch.from_numpy(stats["output_mean"][held["held_outputs"]])
    save_file(
        {"x": x, "x_n": x_n.numpy(), "y_n": y_n.numpy().astype(np.float32), "y": y.numpy().astype(np.float32)},
        str(out / f"nn_{arch}_io.safetensors"),
        metadata={"torch_version": torch.__version__, "generator": "python/tools/make_nn_fixtures.py"},
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "crates" / "fgil-core" / "tests" / "fixtures")
    ap.add_argument("--full", action="store_true", help="the paper's sizes (35-400x6-42)")
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--steps", type=int, default=64)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    make("mlp", PAPER_MLP_SIZES if args.full else SMALL_MLP, args.out, args.seed, args.steps)
    make("lstm", PAPER_LSTM_SIZES if args.full else SMALL_LSTM, args.out, args.seed + 1, args.steps)
    print(f"wrote fixtures to {args.out}")


if __name__ == "__main__":
    main()
