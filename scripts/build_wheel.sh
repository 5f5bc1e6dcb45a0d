#!/usr/bin/env bash
# The wheel a user installs in seconds: one abi3 wheel (CPython >= 3.9) for manylinux2014
# (glibc >= 2.17: Ubuntu 20.04, RHEL 8 and newer), linked by zig (maturin --zig; no manylinux
# container needed), with the shipped models inside and the `fgil` console script. Then it is
# tested the way a user meets it: installed from the file into a fresh venv of the oldest and of
# the newest CPython found here, without cargo on PATH, running the demo from Python and the
# console script.
#
#   scripts/build_wheel.sh   # -> dist/fgil-<version>-cp39-abi3-manylinux2014_x86_64.manylinux_2_17_x86_64.whl
#   PYTHONS="python3.9 python3.13" scripts/build_wheel.sh
#
# Needs the .venv of scripts/test.sh (maturin) and network access to PyPI for ziglang and the
# wheel's own dependency (numpy). A full build compiles ~200 crates (~10 min on 2 cores; cargo
# prints each).
set -euo pipefail
cd "$(dirname "$0")/.."
step() { printf '\n==> %s\n' "$*"; }

step "ziglang (the linker for an old glibc) into .venv"
.venv/bin/pip install --quiet "ziglang==0.17.0"

step "the wheel (maturin --zig, manylinux2014, abi3)"
rm -rf dist/.build && mkdir -p dist/.build
PATH="$PWD/.venv/bin:$PATH" .venv/bin/maturin build --release --zig --compatibility manylinux2014 --out dist/.build
wheel=$(ls dist/.build/*.whl)
mv "$wheel" dist/ && rmdir dist/.build
wheel="dist/$(basename "$wheel")"
ls -l "$wheel"
case $wheel in *-cp39-abi3-*manylinux_2_17_x86_64.whl) ;; *) echo "unexpected wheel tag: $wheel" >&2; exit 1 ;; esac

# The oldest and newest CPython on this machine (pyenv's, else the system's).
pythons=${PYTHONS:-}
if [[ -z $pythons ]]; then
    found=$(ls -d "${PYENV_ROOT:-$HOME/.pyenv}"/versions/3.* 2>/dev/null | sort -V | awk -F/ '{print $NF}' | awk -F. '$2 >= 9')
    if [[ -n $found ]]; then
        pythons="${PYENV_ROOT:-$HOME/.pyenv}/versions/$(echo "$found" | head -1)/bin/python3 ${PYENV_ROOT:-$HOME/.pyenv}/versions/$(echo "$found" | tail -1)/bin/python3"
    else
        pythons=python3
    fi
fi

for py in $pythons; do
    step "install into a fresh venv of $($py --version) and run it"
    venv=$(mktemp -d)/venv
    "$py" -m venv "$venv"
    "$venv/bin/pip" install --quiet "$wheel"
    work=$(mktemp -d)
    # No cargo, no source tree: PATH holds the venv and the system only, the run is elsewhere.
    (cd "$work" && env -i HOME="$HOME" PATH="$venv/bin:/usr/bin:/bin" "$venv/bin/python" - <<'EOF'
import fgil, fgil.sim
# the demo from Python: teach "ABCD" at 1 cm, write it with the shipped MLP and the default PID
t = fgil.sim.teach("demo/teach.mcap", height_m=0.01, text="ABCD")
r = fgil.sim.run(t.mcap, model=fgil.shipped.path("mlp"), height_m=0.01, out_dir="demo/run")
print(f"demo from Python: MLP with PID, IoU {r.iou:.3f}, Chamfer {r.chamfer_mm:.2f} mm")
EOF
    )
    user() { (cd "$work" && env -i HOME="$HOME" PATH="$venv/bin:/usr/bin:/bin" "$@"); }
    user fgil demo --out demo-cli | tail -5
    user fgil write --text HI --height 1cm --out hi | tail -2
    # the README's Python route on: a 3D view of the run (Rerun >= 0.28 needs CPython >= 3.10)
    # and a LeRobot dataset of the 70 trials
    if "$venv/bin/python" -c 'import sys; sys.exit(sys.version_info < (3, 10))'; then
        "$venv/bin/pip" install --quiet "$wheel[viz,lerobot]"
        user fgil view demo-cli/mlp_pid/run.mcap --out demo-cli/run.rrd
        test -f "$work/demo-cli/run.rrd"
    else
        "$venv/bin/pip" install --quiet "$wheel[lerobot]"
        echo "(fgil view: Rerun >= 0.28 needs CPython >= 3.10; not tried on $($py --version))"
    fi
    user fgil collect --out data | tail -1
    user python -m fgil.lerobot export data lerobot
    test -f "$work/lerobot/meta/info.json"
    "$venv/bin/python" -c "import importlib.metadata as m; d = m.metadata('fgil'); assert d['Summary'] and d.get_all('Classifier') and 'fgil demo' in (d.get_payload() or ''), 'metadata'"
    rm -rf "$venv" "$work"
done
step "done: $wheel"
