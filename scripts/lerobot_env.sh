#!/usr/bin/env bash
# LeRobot's own environment, beside the project's (.venv-lerobot): LeRobot 0.6.x pins its own
# torch (>= 2.7, < 2.12) and Python (>= 3.12), which the project's .venv does not share. With
# it, tests/python/test_lerobot.py also checks that LeRobot's loader reads `fgil.lerobot`'s
# datasets (without it that test skips, saying so). Downloads several GB (torch's Linux wheel
# carries CUDA libraries). PYTHON picks the interpreter (default: python3.12 on PATH, else
# pyenv's newest 3.12+).
set -euo pipefail
cd "$(dirname "$0")/.."
py=${PYTHON:-}
if [[ -z $py ]]; then
    # the first that runs (a pyenv shim may exist for a version that is not selected)
    for cand in python3.13 python3.12 $(ls -d "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.1[2-9]* 2>/dev/null | sort -V | sed 's|$|/bin/python3|'); do
        if "$cand" -c 'import sys; assert sys.version_info >= (3, 12)' 2>/dev/null; then py=$cand; break; fi
    done
    [[ -n $py ]] || { echo "no Python >= 3.12 found (LeRobot 0.6 needs one): set PYTHON" >&2; exit 1; }
fi
"$py" -c 'import sys; assert sys.version_info >= (3, 12), f"LeRobot 0.6 needs Python >= 3.12, {sys.executable} is {sys.version.split()[0]}"'
"$py" -m venv .venv-lerobot
.venv-lerobot/bin/pip install --quiet "lerobot[dataset]==0.6.1"
.venv-lerobot/bin/python -c 'import lerobot.datasets.lerobot_dataset; print("LeRobot", __import__("importlib.metadata").metadata.version("lerobot"), "in .venv-lerobot")'
