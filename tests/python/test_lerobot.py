"""LeRobot datasets out and in (issue 24 item 3): the 70 trials as a LeRobot v3.0 dataset, read
by LeRobot's own loader in its own environment, and a LeRobot dataset of the control rate back
into a dataset fgil.train trains on."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import fgil
from conftest import ROOT
from fgil.dataset import read_manifest

pq = pytest.importorskip("pyarrow.parquet", reason="fgil.lerobot needs pyarrow (the lerobot extra)")
import fgil.lerobot as lr  # noqa: E402

#: LeRobot's Python: $FGIL_LEROBOT_PYTHON, else the environment scripts/lerobot_env.sh makes.
LEROBOT_PYTHON = Path(os.environ.get("FGIL_LEROBOT_PYTHON", ROOT / ".venv-lerobot/bin/python"))


@pytest.fixture(scope="module")
def exported(dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return lr.to_lerobot(dataset, tmp_path_factory.mktemp("lerobot") / "fgil50")


def test_the_trials_become_episodes_with_the_split_and_the_tasks(dataset: Path, exported: Path) -> None:
    train, val, _ = read_manifest(dataset)
    info = json.loads((exported / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 50 and info["robot_type"] == "crane_x7"
    assert info["splits"] == {"train": "0:56", "validation": "56:70"} and info["total_episodes"] == 70 == len(train) + len(val)
    data = pq.read_table(exported / lr.DATA_FILE)
    first = fgil.load_trial(train[0])
    rows = data.filter(data.column("episode_index").to_numpy() == 0)
    assert rows.num_rows == len(first["time_secs"][::10]) and info["total_frames"] == data.num_rows
    state = np.stack(rows.column("observation.state").to_numpy(zero_copy_only=False))
    np.testing.assert_array_equal(state[:, :8], first["follower_theta_rad"][::10].astype(np.float32))
    np.testing.assert_array_equal(state[:, 16:], first["follower_tau_res_nm"][::10].astype(np.float32))
    action = np.stack(rows.column("action").to_numpy(zero_copy_only=False))
    np.testing.assert_array_equal(action[:, 8:16], first["leader_omega_rad_s"][::10].astype(np.float32))
    np.testing.assert_allclose(rows.column("timestamp").to_numpy(), np.arange(rows.num_rows) / 50, atol=1e-6)
    tasks = pq.read_table(exported / "meta/tasks.parquet").column("task").to_pylist()
    assert "write line-1 on the board at h = 0 mm" in tasks and len(tasks) == 14  # 7 drawings × 2 heights


def test_lerobots_own_loader_reads_it(exported: Path) -> None:
    if not LEROBOT_PYTHON.is_file():
        pytest.skip(f"LeRobot's environment is absent ({LEROBOT_PYTHON}): scripts/lerobot_env.sh makes it (LeRobot pins its own torch)")
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_HOME": str(exported.parent / "hf")}
    r = subprocess.run([str(LEROBOT_PYTHON), str(ROOT / "tests/python/lerobot_loads.py"), str(exported)], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    data = pq.read_table(exported / lr.DATA_FILE)
    assert (got["frames"], got["episodes"], got["fps"], got["state_shape"]) == (data.num_rows, 70, 50, [24])
    assert got["state0"] == [float(v) for v in data.column("observation.state")[0].as_py()]
    assert got["action_last"] == [float(v) for v in data.column("action")[-1].as_py()] and got["episode_last"] == 69
    assert got["task0"].startswith("write ") and got["chunk_shape"] == [3, 24] and "observation.state" in got["stats_keys"]


def test_a_lerobot_dataset_of_the_control_rate_trains(dataset: Path, tmp_path: Path) -> None:
    from fgil.train import QUICK_MLP_SIZES, TrainConfig, train

    full = lr.to_lerobot(dataset, tmp_path / "fgil500", fps=500)
    back = lr.from_lerobot(full, tmp_path / "back")
    train_files, val_files, manifest = read_manifest(back)
    assert (len(train_files), len(val_files), manifest["robot"]) == (56, 14, "crane_x7")
    original = fgil.load_trial(read_manifest(dataset)[0][0])
    again = fgil.load_trial(train_files[0])
    for k in ("follower_theta_rad", "follower_tau_res_nm", "leader_theta_rad", "leader_omega_rad_s"):
        np.testing.assert_array_equal(again[k], original[k].astype(np.float32).astype(np.float64))
    assert again["time_secs"][1] == 0.002 and len(again["time_secs"]) == len(original["time_secs"])
    cfg = TrainConfig(model="mlp", layer_sizes=QUICK_MLP_SIZES, epochs=1, threads=1, select="val_loss", rollout_every=0)
    m = train(back, tmp_path / "run", cfg, progress=False)
    assert m["train_files"] == 56 and np.isfinite(m["best_val_loss"])


def test_bad_input_is_refused_before_any_file(dataset: Path, exported: Path, tmp_path: Path) -> None:
    with pytest.raises(fgil.ParameterError, match="must divide the control rate, 500"):
        lr.to_lerobot(dataset, tmp_path / "x", fps=7)
    with pytest.raises(fgil.ParameterError, match="exists"):
        lr.to_lerobot(dataset, exported)
    with pytest.raises(fgil.ParameterError, match="50 fps; FGIL trains on its control rate, 500 fps"):
        lr.from_lerobot(exported, tmp_path / "y")
    assert lr.main(["export", str(dataset), str(tmp_path / "z"), "--fps", "3"]) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_a_hostile_lerobot_dataset_is_an_error_not_a_traceback(exported: Path, tmp_path: Path) -> None:
    import shutil

    def edited(name: str, edit) -> Path:
        root = tmp_path / name
        shutil.copytree(exported, root)
        info = json.loads((root / "meta/info.json").read_text())
        (root / "meta/info.json").write_text(json.dumps(edit(info)))
        return root

    full = {**json.loads((exported / "meta/info.json").read_text()), "fps": 500}
    cases = {
        "list": (lambda i: [i], fgil.LogError, "not an object"),
        "names": (lambda i: {**full, "features": {**i["features"], "observation.state": {"names": {"motors": []}}}}, fgil.ParameterError, "same values"),
        "splits": (lambda i: {**full, "splits": {"validation": "x:y"}}, fgil.LogError, "start:end"),
        "empty": (lambda i: {**full, "splits": {"train": "0:0", "validation": "0:70"}}, fgil.ParameterError, "0 training and 70 validation"),
    }
    for name, (edit, kind, said) in cases.items():
        with pytest.raises(kind, match=said):
            lr.from_lerobot(edited(name, edit), tmp_path / f"{name}-out")
        assert not (tmp_path / f"{name}-out").exists()
    assert lr.main(["import", str(tmp_path / "list"), str(tmp_path / "cli-out")]) == 2
