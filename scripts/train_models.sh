#!/usr/bin/env bash
# Regenerates the shipped models in assets/models/ with the project's default pipeline
# (`python -m fgil.train --preset fgil`, docs/training.md): `fgil-sim collect` (the paper's 70
# trials, seed 0), then the paper's networks (MLP 35→6×400→42, LSTM 6×400 + linear) with held
# constant channels, checkpoints kept by their closed-loop IoU on the rollout set, one torch
# thread each, the two trainings side by side. Both runs are resumable: run the script again
# with larger EPOCHS_* and it continues from runs/*/checkpoint.pt (RESUME=1).
# EPOCHS_MLP / EPOCHS_LSTM / LSTM_WINDOW default to what the shipped models ran (see
# assets/models/README.md). Needs the .venv of scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
EPOCHS_MLP=${EPOCHS_MLP:?set EPOCHS_MLP (see assets/models/README.md)}
EPOCHS_LSTM=${EPOCHS_LSTM:?set EPOCHS_LSTM (see assets/models/README.md)}
LSTM_WINDOW=${LSTM_WINDOW:-100}
resume=(--overwrite)
[[ ${RESUME:-0} == 1 ]] && resume=(--resume)
cargo run --release --bin fgil-sim -- collect --out data/paper --seed 0
# The LSTM starts from the first release's LSTM (62 epochs on whole sequences, commit 47c0464):
# an LSTM step costs ~10× an MLP step here, and the warm start saves its first ~300 steps.
mkdir -p runs
init=runs/lstm_release1.safetensors
[[ -f $init ]] || git show 47c0464:assets/models/lstm/lstm.safetensors > "$init" \
    || { echo "error: commit 47c0464 is not in this clone (a shallow clone?): git fetch --unshallow" >&2; exit 1; }
# Each training teaches its rollout set into its own --out/rollout_uppers (never into the
# dataset), so the two can run side by side. The shipped models ran all their epochs (no
# patience: --patience 0).
train() { .venv/bin/python -m fgil.train --data data/paper --threads 1 --no-progress --patience 0 "${resume[@]}" "$@"; }
train --model mlp --out runs/mlp --epochs "$EPOCHS_MLP" &
mlp=$!
train --model lstm --out runs/lstm --epochs "$EPOCHS_LSTM" --lstm-window "$LSTM_WINDOW" --init-weights "$init" &
lstm=$!
wait "$mlp"
wait "$lstm"
for m in mlp lstm; do
    mkdir -p "assets/models/$m"
    cp "runs/$m/$m.safetensors" "runs/$m/metrics.json" "runs/$m/loss.png" "runs/$m/README.md" "runs/$m/config.json" "assets/models/$m/"
done
