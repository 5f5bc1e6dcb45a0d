"""`fgil.load_trial` (Rust decoding) against the official mcap + mcap-ros2-support reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

import fgil


def official(path: Path) -> dict[str, list]:
    out: dict[str, list] = {}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, d in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append(d)
    return out


def test_equals_the_official_reader(dataset: Path) -> None:
    path = dataset / "circle-1_h20mm_t2.mcap"
    ours, info = fgil.load_trial_with_info(path)
    ref = official(path)
    js = ref["/follower/joint_states"]
    assert info.joint_names == list(js[0].name)
    assert info.metadata["mode"] == "bilateral" and not info.truncated
    origin = int(info.metadata["log_time_origin_ns"])

    def since_origin(stamp) -> float:
        """A stamp as seconds after the log's origin, as ROS readers compute seconds."""
        rel = stamp.sec * 10**9 + stamp.nanosec - origin
        return rel // 10**9 + 1e-9 * (rel % 10**9)

    stamps = np.array([since_origin(m.header.stamp) for m in js])
    np.testing.assert_array_equal(ours["time_secs"], stamps)
    for side in ("follower", "leader"):
        msgs = ref[f"/{side}/joint_states"]
        np.testing.assert_array_equal(ours[f"{side}_theta_rad"], np.array([m.position for m in msgs]))
        np.testing.assert_array_equal(ours[f"{side}_omega_rad_s"], np.array([m.velocity for m in msgs]))
        np.testing.assert_array_equal(ours[f"{side}_tau_res_nm"], np.array([m.effort for m in msgs]))
        tau = ref[f"/{side}/torque_reference"]
        np.testing.assert_array_equal(ours[f"{side}_tau_ref_nm"], np.array([m.effort for m in tau]))
    w = ref["/sim/nib_wrench"]
    np.testing.assert_array_equal(ours["nib_force_n"], np.array([[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z] for m in w]))
    p = ref["/sim/nib_pose"]
    np.testing.assert_array_equal(ours["nib_position_m"], np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in p]))
    q = [[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w] for m in p]
    np.testing.assert_array_equal(ours["nib_orientation_xyzw"], np.array(q))
    ink = ref["/sim/ink"]
    np.testing.assert_array_equal(ours["ink_position_m"], np.array([[m.point.x, m.point.y, m.point.z] for m in ink]))
    np.testing.assert_array_equal(ours["ink_time_secs"], [since_origin(m.header.stamp) for m in ink])
    t = ref["/timing"]
    np.testing.assert_array_equal(ours["timing_compute_secs"], [m.compute_secs for m in t])
    assert ours["timing_deadline_missed"].dtype == np.bool_
    np.testing.assert_array_equal(ours["timing_deadline_missed"], [m.deadline_missed for m in t])


def test_reads_all_70_trials(dataset: Path) -> None:
    files = sorted(dataset.glob("*.mcap"))
    assert len(files) == 70
    rows = [len(fgil.load_trial(f)["time_secs"]) for f in files]
    assert min(rows) > 500


def test_truncated_file_is_an_error_naming_it_or_read_to_its_last_chunk(dataset: Path, tmp_path: Path) -> None:
    data = (dataset / "circle-2_h0mm_t0.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 3 // 4])
    with pytest.raises(fgil.LogError, match="cut.mcap.*truncated"):
        fgil.load_trial(cut)
    part, info = fgil.load_trial_with_info(cut, allow_truncated=True)
    full = fgil.load_trial(dataset / "circle-2_h0mm_t0.mcap")
    n = len(part["time_secs"])
    assert info.truncated and 0 < n < len(full["time_secs"])
    np.testing.assert_array_equal(part["follower_theta_rad"], full["follower_theta_rad"][:n])


@pytest.mark.parametrize("content", [b"", b"not an mcap file at all"])
def test_corrupt_or_missing_file_is_a_log_error(tmp_path: Path, content: bytes) -> None:
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(content)
    with pytest.raises(fgil.LogError, match="bad.mcap"):
        fgil.load_trial(bad)
    with pytest.raises(fgil.LogError, match="missing.mcap"):
        fgil.load_trial(tmp_path / "missing.mcap")


def test_nn_pairs_sliding_and_hold() -> None:
    from fgil.dataset import nn_pairs

    t = 25
    s = np.arange(t, dtype=float)[:, None].repeat(21, axis=1)
    a = -s
    x, y = nn_pairs(s, a, 10, "sliding")
    assert x.shape == (t, 35) and y.shape == (t, 42)
    assert x[3, 21] == 13 and x[20, 21] == 24  # k+10, then the last value repeated
    assert y[3, 0] == 4 and y[3, 21] == -4 and y[-1, 0] == 24
    x, _ = nn_pairs(s, a, 10, "hold")
    assert x[0, 21] == x[9, 21] == 10 and x[10, 21] == 20 and x[24, 21] == 24
