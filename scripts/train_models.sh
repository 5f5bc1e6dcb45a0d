#!/usr/bin/env bash
# Regenerates the shipped models in assets/models/ with the project's own pipeline:
# `fgil-sim collect` (the paper's 70 trials, seed 0) → `python -m fgil.train` with the paper's
# settings (MLP 35→6×400→42, LSTM 6×400 + linear; Adam 1e-4, batch 128, noise variance 0.01,
# 20 rad/s zero-phase low-pass, 10 shifted 20 ms resamplings), one torch thread each, the two
# trainings side by side. EPOCHS_MLP / EPOCHS_LSTM default to what the shipped models ran
# (a wall-time budget, see assets/models/README.md); with the same epochs, seed and one
# thread the runs repeat. Needs the .venv of scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
EPOCHS_MLP=${EPOCHS_MLP:?set EPOCHS_MLP (see assets/models/README.md)}
EPOCHS_LSTM=${EPOCHS_LSTM:?set EPOCHS_LSTM (see assets/models/README.md)}
cargo run --release -p fgil-sim -- collect --out data/paper --seed 0
.venv/bin/python -m fgil.train --data data/paper --model mlp --out runs/mlp --threads 1 --epochs "$EPOCHS_MLP" &
.venv/bin/python -m fgil.train --data data/paper --model lstm --out runs/lstm --threads 1 --epochs "$EPOCHS_LSTM" &
wait
for m in mlp lstm; do
    mkdir -p "assets/models/$m"
    cp "runs/$m/$m.safetensors" "runs/$m/metrics.json" "runs/$m/loss.png" "assets/models/$m/"
done
