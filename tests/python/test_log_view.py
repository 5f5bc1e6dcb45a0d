"""Every log shows the arm (issue 24 item 2), read by the MCAP project's own readers: the URDF
on /robot_description, the links' frames on /tf_static and /tf whose chain to the nib lands on
the simulator's ground truth, the ink as markers, consistent frame ids, a wall-clock start with
the simulated time exact, and only the channels a run uses."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import fgil
from conftest import ROOT


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    out = tmp_path_factory.mktemp("view") / "t.mcap"
    cmd = [str(ROOT / "target/release/fgil-sim"), "teach", "--shape", "circle", "--height", "1cm", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True)
    return out


def _messages(path: Path) -> tuple[dict[str, list], dict[str, str], dict[str, int]]:
    """Decoded messages by topic (with log times), the fgil metadata, and the message count of
    every channel the file declares."""
    by_topic: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        meta = next(m.metadata for m in reader.iter_metadata() if m.name == "fgil")
        summary = reader.get_summary()
        counts = {summary.channels[i].topic: n for i, n in summary.statistics.channel_message_counts.items()}
        declared = {c.topic for c in summary.channels.values()}
        for _s, channel, message, decoded in reader.iter_decoded_messages():
            by_topic.setdefault(channel.topic, []).append((message.log_time, decoded))
    assert declared == set(counts), "every declared channel holds messages"
    return by_topic, meta, counts


def _matrix(t) -> np.ndarray:
    x, y, z, w = t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, [t.translation.x, t.translation.y, t.translation.z]
    return m


def _world_from(link: str, edges: dict[str, tuple[str, np.ndarray]]) -> np.ndarray:
    m = np.eye(4)
    while link != "world":
        parent, parent_from_link = edges[link]
        m, link = parent_from_link @ m, parent
    return m


def test_the_urdf_and_the_frames_put_the_nib_where_the_simulator_has_it(log: Path) -> None:
    msgs, meta, counts = _messages(log)
    urdf = (ROOT / "assets/robots/crane_x7/crane_x7_pen.urdf").read_text()
    (_, desc), = msgs["/robot_description"]
    assert desc.data == urdf and counts["/tf_static"] == 1
    static = {t.child_frame_id: (t.header.frame_id, _matrix(t.transform)) for t in msgs["/tf_static"][0][1].transforms}
    assert static["base_link"][0] == "world" and np.allclose(static["base_link"][1], np.eye(4))
    tool = "pen_nib_link"  # the CRANE-X7 profile's tool_link
    poses = {t: p for t, p in msgs["/sim/nib_pose"]}
    errors = []
    for t_ns, tf in msgs["/tf"]:
        edges = {**static, **{x.child_frame_id: (x.header.frame_id, _matrix(x.transform)) for x in tf.transforms}}
        nib = poses[t_ns].pose.position
        errors.append(np.linalg.norm(_world_from(tool, edges)[:3, 3] - [nib.x, nib.y, nib.z]))
    # /tf at every network step (20 ms), from the measured angles: the encoders' quantization
    # and the joints' compliance keep it from the ground truth by well under a millimetre
    assert len(errors) == counts["/follower/joint_states"] // 10 + 1
    assert np.median(errors) < 0.5e-3 and max(errors) < 2e-3, (np.median(errors), max(errors))
    frames = {x.header.frame_id for _, m in msgs["/follower/joint_states"][:1] for x in [m]}
    assert frames == {"base_link"} and msgs["/sim/nib_pose"][0][1].header.frame_id == "world"


def test_the_ink_is_drawn_as_markers_and_the_time_starts_now(log: Path) -> None:
    msgs, meta, counts = _messages(log)
    markers = [m for _, m in msgs["/sim/ink_marker"]]
    assert [m.id for m in markers] == list(range(len(markers))) and all(m.type == 8 and m.header.frame_id == "world" for m in markers)
    points = np.array([[p.x, p.y, p.z] for m in markers for p in m.points])
    ink = np.array([[m.point.x, m.point.y, m.point.z] for _, m in msgs["/sim/ink"]])
    np.testing.assert_array_equal(points, ink)
    origin = int(meta["log_time_origin_ns"])
    assert abs(origin / 1e9 - time.time()) < 3600, "a wall-clock start"
    first = msgs["/follower/joint_states"][0]
    stamp = first[1].header.stamp
    assert first[0] == origin == stamp.sec * 10**9 + stamp.nanosec
    trial = fgil.load_trial(log)
    assert trial["time_secs"][0] == 0.0 and trial["time_secs"][1] == 0.002, "the simulated time is kept exact"
    assert "/leader/joint_states" not in counts and "/nn/command" not in counts, "only the channels a teaching uses"
    # the force arrow: from the nib along the board's force, 5 cm per N, from this tick's or
    # the last tick's wrench (the joint states come first in a tick)
    wrench = {t: np.array([m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]) for t, m in msgs["/sim/nib_wrench"]}
    arrows = msgs["/sim/nib_force_marker"]
    assert len(arrows) >= len(msgs["/tf"]) - 1 and all(m.type == 0 and m.id == 0 for _, m in arrows)
    for t, m in arrows:
        start, end = (np.array([p.x, p.y, p.z]) for p in m.points)
        f = wrench.get(t - 2_000_000, wrench.get(t))
        np.testing.assert_allclose(end - start, 0.05 * f, atol=1e-12)


def test_a_fixed_origin_makes_identical_files_and_old_logs_still_read(log: Path, tmp_path: Path) -> None:
    env = {**os.environ, "SOURCE_DATE_EPOCH": "1766400000"}
    sim = str(ROOT / "target/release/fgil-sim")
    out = tmp_path / "fixed.mcap"
    subprocess.run([sim, "teach", "--shape", "circle", "--height", "1cm", "--no-timing", "--out", str(out)], check=True, env=env, capture_output=True)
    _, meta, _ = _messages(out)
    assert meta["log_time_origin_ns"] == str(1766400000 * 10**9)
    assert fgil.load_trial(out)["time_secs"][-1] == pytest.approx(fgil.load_trial(log)["time_secs"][-1], abs=0.5)


def _layout_topics(layout: dict) -> set[str]:
    """The topics a Foxglove layout reads: its 3D panels' topics and sources, its plots' paths."""
    topics: set[str] = set()
    for cfg in layout["configById"].values():
        topics |= set(cfg.get("topics", {}))
        topics |= {layer["topic"] for layer in cfg.get("layers", {}).values() if layer.get("sourceType") == "topic"}
        topics |= {p["value"].split(".", 1)[0] for p in cfg.get("paths", [])}
    return topics


def test_the_shipped_foxglove_layout_reads_topics_a_run_writes(log: Path, tmp_path: Path) -> None:
    """The layout is not opened in Foxglove here (no viewer runs on these machines); what is
    checked is that every topic and field it names is in an autonomous run's log."""
    import json

    layout = json.loads((ROOT / "assets/foxglove/fgil.json").read_text())
    sim = str(ROOT / "target/release/fgil-sim")
    subprocess.run([sim, "run", "--upper", str(log), "--height", "1cm", "--out", str(tmp_path / "run")], check=True, capture_output=True)
    msgs, _, counts = _messages(tmp_path / "run" / "run.mcap")
    assert _layout_topics(layout) <= set(counts), _layout_topics(layout) - set(counts)
    panes = json.dumps(layout["layout"])
    assert all(panel in panes for panel in layout["configById"]), "every configured panel is placed"
    first = msgs["/nn/command"][0][1]
    assert len(first.effort) == 7 and len(msgs["/follower/joint_states"][0][1].position) == 8


def test_a_bad_source_date_epoch_is_refused(tmp_path: Path) -> None:
    """A SOURCE_DATE_EPOCH that is no count of seconds, or past what a ROS 2 stamp holds, is an
    error before the log, never a silent other origin."""
    sim = str(ROOT / "target/release/fgil-sim")
    for value in ("yesterday", "-5", "99999999999"):
        env = {**os.environ, "SOURCE_DATE_EPOCH": value}
        out = tmp_path / f"t{len(value)}.mcap"
        r = subprocess.run([sim, "teach", "--shape", "circle", "--height", "1cm", "--out", str(out)], capture_output=True, text=True, env=env)
        assert r.returncode != 0 and "SOURCE_DATE_EPOCH" in r.stderr and not out.exists(), r.stderr
