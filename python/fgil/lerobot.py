"""FGIL datasets as LeRobot datasets (format v3.0) and back.

``fgil.lerobot.to_lerobot("data/paper", "out/lerobot")`` writes the trials of a dataset from
``fgil-sim collect`` as a LeRobot dataset: one episode per trial (the 56 training trials first,
then the 14 validation ones: ``splits`` ``{"train": "0:56", "validation": "56:70"}``), at
``fps`` frames per second (default 50, the network's rate: every 10th 2 ms tick; 500 keeps
every tick). Per frame:

- ``observation.state``: the follower's angles, velocities and reaction torques, every axis of
  the arm (``<axis>.pos`` [rad or m], ``<axis>.vel``, ``<axis>.effort`` [N·m or N]);
- ``action``: the leader's, in the same order (the bilateral teaching's command);
- the task: the drawing and the board's height (``"write line-1 on the board at h = 0 mm"``).

``from_lerobot(root, out)`` reads such a dataset of a current-controlled arm (state and action
laid out as above, at the control rate, 500 fps) back into trial logs and a manifest that
``python -m fgil.train`` trains on. Written with pyarrow alone (the ``lerobot`` extra); LeRobot's
own loader reads the result (``tests/python/test_lerobot.py``, in the environment of
``scripts/lerobot_env.sh``: LeRobot pins another torch). On the command line:
``python -m fgil.lerobot export DATA OUT [--fps N]`` and ``python -m fgil.lerobot import ROOT OUT``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np

from fgil import _fgil
from fgil._fgil import LogError, ParameterError
from fgil.dataset import read_manifest
from fgil.trial import load_trial_with_info

CODEBASE_VERSION = "v3.0"
#: The ticks of the control loop per second (every FGIL log is at this rate).
CONTROL_FPS = round(1.0 / _fgil.CONTROL_PERIOD_SECS)
SIGNALS = (("theta_rad", "pos"), ("omega_rad_s", "vel"), ("tau_res_nm", "effort"))
DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    "frame_index": {"dtype": "int64", "shape": [1], "names": None},
    "episode_index": {"dtype": "int64", "shape": [1], "names": None},
    "index": {"dtype": "int64", "shape": [1], "names": None},
    "task_index": {"dtype": "int64", "shape": [1], "names": None},
}
DATA_FILE = "data/chunk-000/file-000.parquet"
EPISODES_FILE = "meta/episodes/chunk-000/file-000.parquet"


def _pa():
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ModuleNotFoundError:  # pragma: no cover - depends on the install
        raise ModuleNotFoundError("fgil.lerobot needs pyarrow: pip install 'fgil[lerobot]'") from None
    return pa, pq


TASK = re.compile(r"write (?P<drawing>.+?) on the board(?: at h = (?P<mm>-?[0-9.]+) mm)?")


def _task(meta: dict[str, str], name: str) -> str:
    drawing = meta.get("drawing", Path(name).stem)
    height = meta.get("board_height_m")
    at = f" at h = {float(height) * 1e3:.0f} mm" if height is not None else ""
    return f"write {drawing} on the board{at}"


def _trial_metadata(task: str) -> dict[str, str]:
    """A trial's drawing and board height back from its task (an FGIL export's wording; any
    other task is kept whole as the drawing)."""
    m = TASK.fullmatch(task)
    if m is None:
        return {"drawing": task, "task": task}
    out = {"drawing": m["drawing"], "task": task}
    if m["mm"] is not None:
        out["board_height_m"] = repr(float(m["mm"]) * 1e-3)
    return out


def _episode(path: Path, stride: int) -> tuple[np.ndarray, np.ndarray, list[str], str]:
    """One trial's state and action frames (every ``stride``-th tick), its axes and task."""
    cols, info = load_trial_with_info(path)
    if "leader_theta_rad" not in cols:
        raise ParameterError(f"{path}: no leader signals (a direct teaching has no action to export)")
    state = np.concatenate([cols[f"follower_{k}"][::stride] for k, _ in SIGNALS], axis=1)
    action = np.concatenate([cols[f"leader_{k}"][::stride] for k, _ in SIGNALS], axis=1)
    return state.astype(np.float32), action.astype(np.float32), info.joint_names, _task(info.metadata, path.name)


def _stats(a: np.ndarray) -> dict[str, list]:
    a = a.reshape(len(a), -1).astype(np.float64)
    out = {"min": a.min(0), "max": a.max(0), "mean": a.mean(0), "std": a.std(0), "count": np.array([len(a)])}
    for q in (1, 10, 50, 90, 99):
        out[f"q{q:02d}"] = np.quantile(a, q / 100, axis=0)
    return {k: v.tolist() for k, v in out.items()}


def _vectors(pa, a: np.ndarray):
    return pa.FixedSizeListArray.from_arrays(pa.array(a.reshape(-1), type=pa.float32()), a.shape[1])


def _tasks_table(pa, tasks: list[str]):
    """meta/tasks.parquet: the task string is the table's (pandas) index, as LeRobot reads it."""
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    pandas = {
        "index_columns": ["task"],
        "column_indexes": [],
        "columns": [
            {"name": "task_index", "field_name": "task_index", "pandas_type": "int64", "numpy_type": "int64", "metadata": None},
            {"name": "task", "field_name": "task", "pandas_type": "unicode", "numpy_type": "object", "metadata": None},
        ],
    }
    return table.replace_schema_metadata({b"pandas": json.dumps(pandas).encode()})


def _check_fps(fps: object) -> int:
    if isinstance(fps, bool) or not isinstance(fps, int) or fps < 1 or CONTROL_FPS % fps:
        raise ParameterError(f"fps = {fps!r}: must divide the control rate, {CONTROL_FPS} (e.g. 50, the network's rate, or {CONTROL_FPS})")
    return fps


def _fresh_output(out: Path, inputs: list[Path]) -> Path:
    if out.exists():
        raise ParameterError(f"{out}: exists; choose a new folder (an export never replaces anything)")
    if any(out.resolve() == i.resolve() or i.resolve() in out.resolve().parents for i in inputs):
        raise ParameterError(f"{out}: inside the input {inputs[0]}")
    out.parent.mkdir(parents=True, exist_ok=True)
    return out.with_name(f".{out.name}.{os.getpid()}.partial")


def to_lerobot(data_dir: str | os.PathLike[str], out: str | os.PathLike[str], *, fps: int = 50) -> Path:
    """Writes the dataset ``data_dir`` (``fgil-sim collect``'s) as a LeRobot v3.0 dataset in the
    new folder ``out`` (built under a temporary name, then renamed); returns ``out``."""
    pa, pq = _pa()
    data_dir, out, fps = Path(data_dir), Path(out), _check_fps(fps)
    train, val, manifest = read_manifest(data_dir)
    tmp = _fresh_output(out, [data_dir])
    episodes = [_episode(p, CONTROL_FPS // fps) for p in [*train, *val]]
    axes = episodes[0][2]
    if any(e[2] != axes for e in episodes):
        raise LogError(f"{data_dir}: its trials do not share one arm's axes")
    tasks = sorted({e[3] for e in episodes})
    try:
        _write(pa, pq, tmp, episodes, tasks, (fps, manifest.get("robot", _fgil.RobotProfile().name), len(train)))
        tmp.replace(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def _write(pa, pq, root: Path, episodes: list, tasks: list[str], how: tuple[int, str, int]) -> None:
    fps, robot, n_train = how
    lengths = np.array([len(e[0]) for e in episodes])
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    frame = np.concatenate([np.arange(n) for n in lengths]).astype(np.int64)
    cols = {
        "observation.state": np.concatenate([e[0] for e in episodes]),
        "action": np.concatenate([e[1] for e in episodes]),
        "timestamp": (frame / fps).astype(np.float32),
        "frame_index": frame,
        "episode_index": np.repeat(np.arange(len(episodes)), lengths).astype(np.int64),
        "index": np.arange(lengths.sum(), dtype=np.int64),
        "task_index": np.repeat([tasks.index(e[3]) for e in episodes], lengths).astype(np.int64),
    }
    table = {k: (_vectors(pa, v) if v.ndim == 2 else pa.array(v)) for k, v in cols.items()}
    for rel in (DATA_FILE, EPISODES_FILE):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(pa.table(table), root / DATA_FILE)
    pq.write_table(_tasks_table(pa, tasks), root / "meta/tasks.parquet")
    zeros = [0] * len(episodes)
    pq.write_table(
        pa.table(
            {
                "episode_index": pa.array(range(len(episodes)), pa.int64()),
                "tasks": pa.array([[e[3]] for e in episodes], pa.list_(pa.string())),
                "length": pa.array(lengths, pa.int64()),
                "data/chunk_index": pa.array(zeros, pa.int64()),
                "data/file_index": pa.array(zeros, pa.int64()),
                "dataset_from_index": pa.array(starts, pa.int64()),
                "dataset_to_index": pa.array(starts + lengths, pa.int64()),
                "meta/episodes/chunk_index": pa.array(zeros, pa.int64()),
                "meta/episodes/file_index": pa.array(zeros, pa.int64()),
            }
        ),
        root / EPISODES_FILE,
    )
    (root / "meta/stats.json").write_text(json.dumps({k: _stats(v) for k, v in cols.items()}, indent=2))
    names = [f"{a}.{s}" for _, s in SIGNALS for a in episodes[0][2]]
    vector = {"dtype": "float32", "shape": [len(names)], "names": names}
    info = {
        "codebase_version": CODEBASE_VERSION,
        "robot_type": robot,
        "total_episodes": len(episodes),
        "total_frames": int(lengths.sum()),
        "total_tasks": len(tasks),
        "chunks_size": 1000,
        "data_files_size_in_mb": 100,
        "video_files_size_in_mb": 200,
        "fps": fps,
        "splits": {"train": f"0:{n_train}", "validation": f"{n_train}:{len(episodes)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": None,
        "features": {"observation.state": vector, "action": dict(vector), **DEFAULT_FEATURES},
    }
    (root / "meta/info.json").write_text(json.dumps(info, indent=2) + "\n")


def _split(info: dict, n: int) -> tuple[range, range]:
    """The training and validation episodes: the dataset's ``splits`` when they name a
    validation range, else the last fifth held out (LeRobot's own writer records only
    ``train``)."""
    splits = info.get("splits") or {}
    val = splits.get("validation", splits.get("val"))

    def span(text: object) -> range:
        try:
            a, b = (int(x) for x in str(text).split(":"))
        except ValueError:
            raise LogError(f"splits range {text!r}: expected 'start:end' episode indices") from None
        if not 0 <= a <= b <= n:
            raise LogError(f"splits range {text!r} outside the {n} episodes")
        return range(a, b)

    if not isinstance(splits, dict):
        raise LogError(f"splits {splits!r}: expected an object of 'start:end' ranges")

    if val is not None:
        v = span(val)
        return (span(splits["train"]) if "train" in splits else range(0, v.start)), v
    cut = n - max(1, n // 5)
    return range(0, cut), range(cut, n)


def _axes_of(info: dict) -> list[str]:
    """The axes of ``observation.state`` and ``action`` laid out as FGIL exports them."""
    feats = info.get("features")
    if not isinstance(feats, dict) or not all(isinstance(feats.get(k), dict) for k in ("observation.state", "action")):
        raise ParameterError("meta/info.json: needs the features observation.state and action")
    names = [feats[k].get("names") for k in ("observation.state", "action")]
    if not (isinstance(names[0], list) and all(isinstance(v, str) for v in names[0])) or not names[0] or names[0] != names[1]:
        raise ParameterError("observation.state and action must name the same values, <axis>.pos, <axis>.vel, <axis>.effort for every axis (the follower's and the leader's)")
    n = len(names[0]) // 3
    axes = [v.rsplit(".", 1)[0] for v in names[0][:n]]
    want = [f"{a}.{s}" for _, s in SIGNALS for a in axes]
    if len(names[0]) != 3 * n or names[0] != want:
        raise ParameterError(f"observation.state names {names[0][:4]}...: expected {want[:4]}... (angle, velocity and torque of a current-controlled arm)")
    return axes


def from_lerobot(root: str | os.PathLike[str], out: str | os.PathLike[str], *, robot: str | None = None) -> Path:
    """Reads the LeRobot dataset ``root`` (v3.0, at the control rate) into a new FGIL dataset
    folder ``out``: one bilateral trial log per episode and a manifest (its ``robot``: the
    dataset's ``robot_type`` unless ``robot`` names the profile), that ``fgil.train`` trains on."""
    pa, pq = _pa()
    root, out = Path(root), Path(out)
    try:
        info = json.loads((root / "meta/info.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as e:
        raise LogError(f"{root}: no readable meta/info.json ({e})") from None
    if not isinstance(info, dict):
        raise LogError(f"{root}/meta/info.json: not an object")
    if not str(info.get("codebase_version", "")).startswith("v3."):
        raise LogError(f"{root}: LeRobot format {info.get('codebase_version')!r}; this reads v3.x (convert older ones with LeRobot's converter)")
    if info.get("fps") != CONTROL_FPS:
        raise ParameterError(f"{root}: {info.get('fps')} fps; FGIL trains on its control rate, {CONTROL_FPS} fps (export with fps={CONTROL_FPS})")
    axes = _axes_of(info)
    arm = _fgil.RobotProfile(robot or str(info.get("robot_type")))
    if list(arm.axes) != axes:
        raise ParameterError(f"{root}: its axes {axes} are not the arm {arm.name!r}'s {list(arm.axes)}")
    table, names = _read_tables(pa, pq, root)
    episodes = sorted({int(e) for e in table.column("episode_index").to_numpy()})
    tr, va = _split(info, len(episodes))
    train, val = ([e for e in episodes if e in r] for r in (tr, va))
    if not train or not val or set(train) & set(val):
        raise ParameterError(f"{root}: the split gives {len(train)} training and {len(val)} validation episodes (overlapping: {bool(set(train) & set(val))}); fgil.train needs both, apart")
    tmp = _fresh_output(out, [root])
    try:
        listed = _write_trials(tmp, table, (axes, arm), names)
        manifest = {"format": "fgil-dataset/1", "complete": True, "robot": arm.name, "source": f"lerobot:{root}", "train": [listed[e] for e in train], "validation": [listed[e] for e in val]}
        (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n")
        tmp.replace(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return out


def _read_tables(pa, pq, root: Path):
    """The frames (state, action, indices) of every data file and the task strings; a file
    pyarrow cannot read as LeRobot's is a LogError."""
    files = sorted((root / "data").glob("*/*.parquet"))
    if not files:
        raise LogError(f"{root}: no data/*/*.parquet")
    try:
        table = pa.concat_tables([pq.read_table(f, columns=["observation.state", "action", "episode_index", "index", "task_index"]) for f in files])
        tasks = pq.read_table(root / "meta/tasks.parquet").to_pydict() if (root / "meta/tasks.parquet").is_file() else {}
    except (pa.ArrowException, OSError, KeyError) as e:
        raise LogError(f"{root}: not LeRobot data FGIL can read ({type(e).__name__}: {str(e)[:200]})") from None
    return table, dict(zip(tasks.get("task_index", []), tasks.get("task", [])))


def _vectors_of(column, width: int, what: str) -> np.ndarray:
    flat = np.asarray(column.combine_chunks().flatten(), dtype=np.float64)
    if flat.size % width:
        raise LogError(f"{what}: {flat.size} values are no whole number of rows of {width} (the names' count)")
    return flat.reshape(-1, width)


def _write_trials(folder: Path, table, arm: tuple[list[str], _fgil.RobotProfile], task_names: dict) -> dict[int, str]:
    """One trial log per episode, its name by episode index."""
    axes, profile = arm
    folder.mkdir(parents=True)
    n = len(axes)
    order = np.argsort(table.column("index").to_numpy(), kind="stable")
    state = _vectors_of(table.column("observation.state"), 3 * n, "observation.state")[order]
    action = _vectors_of(table.column("action"), 3 * n, "action")[order]
    ep, task = table.column("episode_index").to_numpy()[order], table.column("task_index").to_numpy()[order]
    listed = {}
    for e in np.unique(ep):
        rows = ep == e
        arms = [tuple(np.ascontiguousarray(x[rows][:, i * n : (i + 1) * n]) for i in range(3)) for x in (state, action)]
        name = f"episode_{int(e):06d}.mcap"
        meta = {**_trial_metadata(str(task_names.get(int(task[rows][0]), "lerobot episode"))), "source": "lerobot"}
        _fgil.write_trial(str(folder / name), axes, arms[0], arms[1], meta, profile)
        listed[int(e)] = name
    return listed


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fgil.lerobot", description="FGIL datasets as LeRobot v3.0 datasets, and back.")
    sub = p.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export", help="an FGIL dataset (fgil-sim collect) -> a LeRobot dataset")
    ex.add_argument("data", type=Path)
    ex.add_argument("out", type=Path)
    ex.add_argument("--fps", type=int, default=50, help=f"frames per second, a divisor of {CONTROL_FPS} (default: 50, the network's rate)")
    im = sub.add_parser("import", help="a LeRobot dataset at the control rate -> an FGIL dataset for fgil.train")
    im.add_argument("root", type=Path)
    im.add_argument("out", type=Path)
    im.add_argument("--robot", help="the arm's profile (default: the dataset's robot_type)")
    args = p.parse_args(argv)
    try:
        done = to_lerobot(args.data, args.out, fps=args.fps) if args.command == "export" else from_lerobot(args.root, args.out, robot=args.robot)
    except (_fgil.FgilError, OSError, ModuleNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(done)
    return 0


if __name__ == "__main__":
    sys.exit(main())
