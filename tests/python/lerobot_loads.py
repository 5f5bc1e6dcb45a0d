"""Run by LeRobot's own Python (its environment: scripts/lerobot_env.sh), not by pytest: loads
the dataset at argv[1] with LeRobot's loader, offline, and prints what it read as JSON."""

import json
import os
import sys

os.environ["HF_HUB_OFFLINE"] = "1"

from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: E402

ds = LeRobotDataset(repo_id="local/fgil", root=sys.argv[1])
first, last = ds[0], ds[len(ds) - 1]
chunked = LeRobotDataset(repo_id="local/fgil", root=sys.argv[1], delta_timestamps={"action": [0.0, 1.0 / ds.fps, 2.0 / ds.fps]})
print(
    json.dumps(
        {
            "frames": len(ds),
            "episodes": ds.num_episodes,
            "fps": ds.fps,
            "state_shape": list(first["observation.state"].shape),
            "state0": first["observation.state"].tolist(),
            "action_last": last["action"].tolist(),
            "task0": first["task"],
            "episode_last": int(last["episode_index"]),
            "chunk_shape": list(chunked[0]["action"].shape),
            "stats_keys": sorted(ds.meta.stats) if ds.meta.stats else [],
        }
    )
)
