#!/usr/bin/env bash
# All of FGIL's tests, from a fresh clone: Rust lint + tests, then a Python venv with the pinned
# tools (torch, pinocchio, onnxruntime, maturin, ...), the fgil wheel built from this checkout, and
# the pytest suite. Re-runs reuse .venv when
# python/requirements-dev.txt has not changed.
set -euo pipefail
cd "$(dirname "$0")/.."

step() { printf '\n==> %s\n' "$*"; }

step "the crates' READMEs: what each may depend on, and the paths the docs name"
python3 scripts/check_crates.py

step "cargo fmt --check"
cargo fmt --all --check

step "cargo clippy (warnings are errors; the whole workspace, bindings included)"
cargo clippy --workspace --release --all-targets -- -D warnings

step "the bindings without the simulator (the log reader builds without rapier)"
cargo check --release -p fgil-py --no-default-features
if cargo tree -p fgil-py --no-default-features -e normal | grep -q rapier; then
    echo "fgil-py without its sim feature still depends on rapier" >&2
    exit 1
fi

step "the real arm's driver without the simulator"
if cargo tree -p fgil-hw -e normal | grep -q rapier; then
    echo "fgil-hw (the real arm's driver) depends on rapier: the emulator belongs in fgil-emu" >&2
    exit 1
fi

step "cargo test (release: the simulation tests run real physics)"
cargo test --release

step "Python venv (.venv)"
req=python/requirements-dev.txt
stamp=.venv/.requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)
if [[ ! -x .venv/bin/python ]]; then
    python3 -m venv .venv
fi
if [[ ! -f $stamp || $(cat "$stamp") != "$want" ]]; then
    .venv/bin/pip install --quiet -r "$req"
    echo "$want" > "$stamp"
fi

step "the fgil wheel (maturin, into .venv)"
# maturin is found on PATH by its build hook.
PATH="$PWD/.venv/bin:$PATH" .venv/bin/pip install --quiet --no-build-isolation --no-deps .

step "pytest (warnings are errors)"
.venv/bin/python -m pytest -W error "$@"
