"""The ``fgil`` command of a pip install: the simulator's commands without cargo.

``fgil demo``, ``fgil write --text HI``, ``fgil run``, ``fgil teach``, ``fgil collect``,
``fgil experiment``, ``fgil analyze``, … are ``fgil-sim``'s commands with its options, parsed
and run by the same Rust code in this process (`fgil._fgil.run_cli`), with the models the
wheel carries (`fgil.shipped`) unless ``FGIL_MODELS_DIR`` names others. Two more:
``fgil view LOG`` shows a log in Rerun (`fgil.viz`, the ``viz`` extra) and
``fgil train ...`` is ``python -m fgil.train`` (the ``train`` extra).
"""

from __future__ import annotations

import os
import sys

EXTRA = """
Also, from Python:
  view LOG [--out FILE.rrd]  show a log in Rerun (pip install 'fgil[viz]')
  train ...                  train a network: python -m fgil.train (pip install 'fgil[train]')
"""


def _train(argv: list[str]) -> int:
    """``python -m fgil.train``: the flags read (``--help`` answered, a bad flag refused) before
    torch is imported, as that command does."""
    from fgil.train_config import read_args

    early = read_args(argv)
    if early[2] is not None:
        print(f"error: {early[2]}", file=sys.stderr)
        return 2
    from fgil import train

    train._EARLY = early
    return train.main()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    try:
        if args[:1] == ["view"]:
            from fgil import viz

            return viz.main(args[1:])
        if args[:1] == ["train"]:
            return _train(args[1:])
    except ModuleNotFoundError as e:  # an extra not installed: said, not a traceback
        print(f"error: {e}", file=sys.stderr)
        return 2
    from fgil import _fgil, shipped

    if "FGIL_MODELS_DIR" not in os.environ and shipped.models_dir().is_dir():
        os.environ["FGIL_MODELS_DIR"] = str(shipped.models_dir())
    sys.stdout.flush()
    code = _fgil.run_cli(["fgil", *args])
    if not args or args[0] in ("-h", "--help", "help"):
        print(EXTRA.rstrip())
    return code


if __name__ == "__main__":
    sys.exit(main())
