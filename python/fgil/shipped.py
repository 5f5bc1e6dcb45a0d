"""The models shipped with FGIL, found by name: inside the installed package (the wheel
carries them) or, in a source checkout, in ``assets/models`` (the package's ``_models`` is a
link to it)::

    fgil.shipped.path("mlp")                              # the CRANE-X7's MLP
    fgil.shipped.path("mlp", robot="open_manipulator_x")  # another arm's, in a folder of its name
    fgil.Policy.load("mlp")                               # the same, loaded

Each folder holds the weight file, its model card (README.md), config.json, metrics.json and
loss.png.
"""

from __future__ import annotations

from pathlib import Path

from fgil._fgil import ParameterError, RobotProfile

#: The shipped models by name (the weight file's name without `.safetensors`).
NAMES = ("mlp", "lstm")


def models_dir() -> Path:
    """The folder of the shipped models (the layout of ``assets/models``: the default arm's at
    the top, another arm's in a folder of its name)."""
    return Path(__file__).resolve().parent / "_models"


def path(name: str, robot: str | None = None) -> Path:
    """The weight file of the shipped model ``name`` (``"mlp"`` or ``"lstm"``) for ``robot``
    (a profile's name; None: the default arm)."""
    if name not in NAMES:
        raise ParameterError(f"shipped model {name!r}: expected one of {NAMES} (or the path of a weight file)")
    default = RobotProfile().name
    arm = robot or default
    rel = Path(name, f"{name}.safetensors") if arm == default else Path(arm, name, f"{name}.safetensors")
    found = models_dir() / rel
    if not found.is_file():
        have = sorted(str(p.relative_to(models_dir()).parent) for p in models_dir().glob("**/*.safetensors"))
        raise ParameterError(f"no shipped {name} for the arm {arm!r} (shipped: {', '.join(have) or 'none'})")
    return found
