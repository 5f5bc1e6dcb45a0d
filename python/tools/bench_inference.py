"""Batch-1, single-thread latency of the paper's MLP: FGIL's Rust kernel vs PyTorch eager vs
ONNX Runtime, on the same weights, in the same run.

Builds the paper-size MLP (35-400x6-42) with a fixed seed, writes the FGIL weight file and an
ONNX graph of the same weights (Gemm + Tanh nodes), times each engine per call, and prints a
markdown table of median / p99 / p99.9 and the ratios against PyTorch eager and ONNX Runtime.
The Rust numbers come from `policy_tool latency` (crates/fgil-core/examples/policy_tool.rs),
built in release mode by this script. The engines run in interleaved rounds (this machine is
a shared VM whose speed drifts by ±20 % over seconds); the table gives, per engine, the median
over rounds of each round's statistics, and each ratio is the median over rounds of the ratio
measured within the round.

Usage: python python/tools/bench_inference.py [--iters N] [--rounds R] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")
import onnx  # noqa: E402
import onnxruntime as ort  # noqa: E402
import torch  # noqa: E402
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
from fgil.export import NOTHING_HELD, export  # noqa: E402
from fgil.models import Mlp  # noqa: E402


def percentiles(samples_us) -> dict:
    s = np.sort(np.asarray(samples_us))
    q = lambda p: float(s[min(int(p * len(s)), len(s) - 1)])  # noqa: E731
    return {"median_us": q(0.5), "p99_us": q(0.99), "p999_us": q(0.999), "mean_us": float(s.mean()), "n": len(s)}


def time_calls(fn, inputs, iters: int) -> dict:
    for k in range(min(iters, 2000)):
        fn(inputs[k % len(inputs)])
    out = np.empty(iters)
    for k in range(iters):
        x = inputs[k % len(inputs)]
        t = time.perf_counter_ns()
        fn(x)
        out[k] = (time.perf_counter_ns() - t) * 1e-3
    return percentiles(out)


def onnx_graph(model: Mlp, path: Path) -> None:
    nodes, inits, prev = [], [], "x"
    for i, layer in enumerate(model.mlp):
        w, b = f"w{i}", f"b{i}"
        inits += [numpy_helper.from_array(layer.weight.detach().numpy(), w), numpy_helper.from_array(layer.bias.detach().numpy(), b)]
        out = "y" if i == len(model.mlp) - 1 else f"z{i}"
        nodes.append(helper.make_node("Gemm", [prev, w, b], [out], transB=1))
        if out != "y":
            nodes.append(helper.make_node("Tanh", [out], [f"h{i}"]))
            prev = f"h{i}"
    sizes = model.layer_sizes
    graph = helper.make_graph(
        nodes, "fgil_mlp",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, sizes[0]])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, sizes[-1]])],
        inits,
    )
    # IR version 9 (ONNX 1.15) is read by every onnxruntime of the last years.
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], ir_version=9), str(path))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iters", type=int, default=10000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    torch.manual_seed(0)
    torch.set_num_threads(1)
    torch.set_num_interop_threads(1)
    model = Mlp().eval()
    n_in, n_out = model.layer_sizes[0], model.layer_sizes[-1]
    rng = np.random.default_rng(0)
    xs = [rng.normal(size=(1, n_in)).astype(np.float32) for _ in range(64)]
    with tempfile.TemporaryDirectory() as tmp:
        weights = Path(tmp) / "mlp.safetensors"
        # Identity normalization so every engine computes the same function.
        export(model, weights, input_mean=np.zeros(n_in), input_std=np.ones(n_in), output_mean=np.zeros(n_out), output_std=np.ones(n_out), channels=NOTHING_HELD)
        onnx_path = Path(tmp) / "mlp.onnx"
        onnx_graph(model, onnx_path)

        so = ort.SessionOptions()
        so.intra_op_num_threads = 1
        so.inter_op_num_threads = 1
        sess = ort.InferenceSession(str(onnx_path), so, providers=["CPUExecutionProvider"])
        with torch.inference_mode():
            ref = model(torch.from_numpy(xs[0])).numpy()
        got = sess.run(None, {"x": xs[0]})[0]
        assert np.abs(ref - got).max() < 1e-5, "ONNX graph differs from the PyTorch model"

        subprocess.run(["cargo", "build", "--release", "--quiet", "-p", "fgil-core", "--example", "policy_tool"], cwd=ROOT, check=True)
        tool = ROOT / "target" / "release" / "examples" / "policy_tool"

        def rust(*flags) -> dict:
            out = subprocess.run([str(tool), "latency", str(weights), "--iters", str(args.iters), *flags], check=True, capture_output=True, text=True)
            return json.loads(out.stdout)

        engines = {
            "FGIL Rust f32": lambda: rust(),
            "PyTorch eager": lambda: time_calls(model, tx, args.iters),
            "ONNX Runtime": lambda: time_calls(lambda x: sess.run(None, {"x": x}), xs, args.iters),
            "FGIL Rust f16 weights (opt-in)": lambda: rust("--f16"),
        }
        rounds = []
        with torch.inference_mode():
            tx = [torch.from_numpy(x) for x in xs]
            for _ in range(args.rounds):
                rounds.append({name: run() for name, run in engines.items()})

    def med(values):
        return float(np.median(values))

    print("| engine (batch 1, 1 thread) | median µs | p99 µs | p99.9 µs | p99.9 / median | speed-up vs PyTorch eager | vs ONNX Runtime |")
    print("|---|---|---|---|---|---|---|")
    table = {}
    for name in engines:
        row = {k: med([r[name][k] for r in rounds]) for k in ("median_us", "p99_us", "p999_us")}
        row["p999_over_median"] = med([r[name]["p999_us"] / r[name]["median_us"] for r in rounds])
        row["vs_pytorch"] = med([r["PyTorch eager"]["median_us"] / r[name]["median_us"] for r in rounds])
        row["vs_onnxruntime"] = med([r["ONNX Runtime"]["median_us"] / r[name]["median_us"] for r in rounds])
        table[name] = row
        print(
            f"| {name} | {row['median_us']:.1f} | {row['p99_us']:.1f} | {row['p999_us']:.1f} | {row['p999_over_median']:.2f} "
            f"| {row['vs_pytorch']:.2f}× | {row['vs_onnxruntime']:.2f}× |"
        )
    results = {"table": table, "rounds": rounds}
    meta = {"torch": torch.__version__, "onnxruntime": ort.__version__, "iters": args.iters, "rounds": args.rounds, "weights_mb": 4 * sum(p.numel() for p in model.parameters()) / 1e6}
    print(f"\n{json.dumps(meta)}")
    if args.json:
        args.json.write_text(json.dumps({"meta": meta, "results": results}, indent=1) + "\n")


if __name__ == "__main__":
    main()
