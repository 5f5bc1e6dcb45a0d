"""The model card and config.json beside a trained weight file, as model hubs read them.

`fgil.train` writes both at every save; ``python -m fgil.model_card DIR`` writes them for a
folder trained before they existed, from its ``metrics.json`` and its weight file's metadata
(what the run recorded, nothing typed by hand). The card is a README.md with the YAML front
matter of the Hugging Face Hub (library, license, tags, dataset, the closed-loop scores as a
``model-index``), then what the model is, how it was trained and how to run it.
"""

from __future__ import annotations

import argparse
import json
import os
import struct
import sys
import tempfile
from pathlib import Path

from fgil._fgil import ParameterError


def _yaml(v) -> str:
    """A YAML scalar: JSON's strings and numbers are YAML's."""
    return json.dumps(v)


def _front_matter(m: dict, robot: str) -> list[str]:
    kept = m.get("kept", {})
    data = m.get("dataset", {})
    lines = [
        "---",
        "library_name: fgil",
        "license: apache-2.0",
        "pipeline_tag: robotics",
        "tags:",
        *(f"- {_yaml(t)}" for t in ("robotics", "imitation-learning", "force-control", "fgil", robot, m["model"])),
        "datasets:",
        f"- {_yaml(str(data.get('dir', 'unknown')))}",
        "model-index:",
        f"- name: {_yaml('fgil-' + robot + '-' + m['model'])}",
        "  results:",
        "  - task:",
        "      type: robotics",
        "      name: closed-loop writing on the simulated whiteboard",
        "    dataset:",
        "      name: the validation rollout set (fgil.rollout)",
        f"      type: {_yaml(str(data.get('dir', 'unknown')))}",
        "    metrics:",
    ]
    scores = (("rollout_iou", "iou", "IoU of the drawing with the teaching's"), ("rollout_chamfer_mm", "chamfer_mm", "Chamfer distance [mm]"))
    for key, kind, name in scores:
        if key in kept:
            lines += [f"    - type: {kind}", f"      name: {_yaml(name)}", f"      value: {kept[key]:.4g}"]
    if not any(k in kept for k, _, _ in scores):
        lines += ["    - type: val_loss", '      name: "validation MSE (normalized)"', f"      value: {m['best_val_loss']:.4g}"]
    return [*lines, "---"]


def model_card(m: dict, weights_name: str, robot: str | None = None) -> str:
    """The README.md of a weight file, from its run's metrics (`fgil.train`'s metrics.json)."""
    robot = robot or m.get("robot") or "crane_x7"
    s, kept = m["settings"], m.get("kept", {})
    sizes = " → ".join(str(n) for n in s["layer_sizes"])
    named = (("rollout_iou", "IoU {:.3f}"), ("rollout_chamfer_mm", "Chamfer {:.2f} mm"))
    score = ", ".join(f.format(kept[k]) for k, f in named if k in kept) or "not scored in closed loop"
    runs = f"--robot {robot} " if robot != "crane_x7" else ""
    body = [
        "",
        f"# FGIL lower layer: {m['model'].upper()} for the {robot}",
        "",
        "The lower layer of force generative imitation learning (bilateral-control imitation learning that",
        "outputs force commands): it maps the follower's joint angles, velocities and reaction torques and the",
        "upper layer's target 10 steps ahead to the next state and the next position, velocity and torque",
        "commands, every 20 ms, inside a PID loop. Trained in simulation by FGIL; not tested on a real arm.",
        "",
        f"- **Network**: {m['model']}, layer sizes {sizes}",
        f"- **Arm**: `{robot}`",
        f"- **Data**: `{m.get('dataset', {}).get('dir')}` (seed {m.get('dataset', {}).get('seed')}), "
        f"{m.get('train_files', '?')} training and {m.get('val_files', '?')} validation trials",
        f"- **Kept**: epoch {m['best_epoch']} of {m['epochs_run']} by {m['selected_by']} (stopped by {m['stopped_by']}); "
        f"validation MSE {m['best_val_loss']:.4g}; on the validation rollout set {score}",
        f"- **Training**: {m['optimizer_steps']} Adam steps at lr {s['lr']:g}, batch {s['batch_size']}, seed {s['seed']}, "
        f"noise {s['noise']} (variance {s['noise_variance']:g}), selection {s['select']}; torch {m.get('torch_version', '?')}, "
        f"{m.get('train_secs', 0) / 60:.1f} min on {m.get('device', '?')}. Every setting: `config.json`",
        "",
        "## Use",
        "",
        "```sh",
        f"fgil-sim write {runs}--model {weights_name} --text AB --height 1cm --out out/ab       # a planned text",
        f"fgil-sim run {runs}--model {weights_name} --upper TEACHING.mcap --height 1cm --out out/run   # a teaching",
        "python -m fgil.train --data DATA --out OUT --config config.json   # retrain with these settings",
        "```",
        "",
        "(`fgil` instead of `fgil-sim` from a pip install.)",
        "",
        "```python",
        "import fgil",
        f'policy = fgil.Policy.load("{weights_name}")   # the runtime checks its layout, statistics and arm',
        "```",
        "",
        "## Limitations",
        "",
        "- Trained and scored in FGIL's rapier simulation of the arm writing on a whiteboard; the scores",
        "  above are that simulation's, on the validation drawings (docs/results.md has the study's).",
        "- It writes within the workspace its demonstrations covered; the runtime's out-of-distribution",
        "  guard counts the steps outside it.",
        "",
    ]
    if m["model"] == "lstm":
        body[-1:-1] = ["- The LSTM is a baseline of the paper and far less trained than the MLP (docs/results.md).", ""]
    return "\n".join([*_front_matter(m, robot), *body])


def weight_file_robot(path: Path) -> str | None:
    """The arm a safetensors weight file records in its metadata (read from its JSON header;
    None if it records none or is not a safetensors file)."""
    with path.open("rb") as f:
        head = f.read(8)
        if len(head) != 8:
            return None
        (n,) = struct.unpack("<Q", head)
        if n > 100_000_000:
            return None
        try:
            meta = json.loads(f.read(n)).get("__metadata__", {})
        except (ValueError, AttributeError):
            return None
    robot = meta.get("robot") if isinstance(meta, dict) else None
    return robot if isinstance(robot, str) else None


def _write(path: Path, text: str) -> None:
    """``text`` written whole, then renamed over ``path`` (mode as the umask gives); the
    temporary file is removed if anything fails."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        mask = os.umask(0)
        os.umask(mask)
        os.chmod(tmp, 0o666 & ~mask)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def write_for(folder: Path) -> list[Path]:
    """README.md and config.json for a trained folder from its metrics.json and weight file."""
    from fgil.train_config import TrainConfig

    try:
        m = json.loads((folder / "metrics.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise ParameterError(f"{folder}: no readable metrics.json ({e})") from None
    need = ("model", "settings", "best_epoch", "epochs_run", "selected_by", "stopped_by", "best_val_loss", "optimizer_steps")
    if not isinstance(m, dict) or not isinstance(m.get("settings"), dict) or any(k not in m for k in need):
        raise ParameterError(f"{folder}/metrics.json: not the metrics of an fgil.train run (needs {', '.join(need)})")
    weights = folder / f"{m.get('model')}.safetensors"
    if not weights.is_file():
        raise ParameterError(f"{folder}: metrics.json names a {m.get('model')} but {weights.name} is not there")
    settings = dict(m["settings"])
    settings.setdefault("tensorboard", None)
    cfg = TrainConfig.from_json({"format": "fgil-train-config/1", "settings": settings}, f"{folder}/metrics.json")
    try:
        card = model_card(m, weights.name, weight_file_robot(weights))
    except (TypeError, ValueError, KeyError, AttributeError) as e:
        raise ParameterError(f"{folder}/metrics.json: a value of the wrong kind ({type(e).__name__}: {e})") from None
    _write(folder / "config.json", json.dumps(cfg.to_json(), indent=2) + "\n")
    _write(folder / "README.md", card)
    return [folder / "README.md", folder / "config.json"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fgil.model_card", description="Writes README.md (the model card) and config.json beside a trained model.")
    p.add_argument("folders", nargs="+", type=Path, help="folders holding metrics.json and <model>.safetensors")
    args = p.parse_args(argv)
    try:
        for folder in args.folders:
            print(*write_for(folder))
    except (ParameterError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
