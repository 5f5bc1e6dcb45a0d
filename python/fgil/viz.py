"""A run in Rerun: the arm in 3D with its ink and the pen's force, and the joints over time.

``fgil.viz.to_rerun("run.mcap", out="run.rrd")`` saves a recording (``rerun run.rrd`` opens
it); ``spawn=True`` streams it to a Rerun viewer instead. On the command line:
``python -m fgil.viz LOG [--out FILE.rrd]`` (or ``fgil view LOG``).

Everything comes from the log itself, read by the MCAP project's readers: the URDF it carries
on ``/robot_description`` is loaded by Rerun's own URDF loader, and the links are placed by the
log's ``/tf_static`` and ``/tf`` (named frames, as Rerun ≥ 0.28 takes them); the ink
(``/sim/ink``), the nib and the force of the board on it (``/sim/nib_pose``,
``/sim/nib_wrench``), and the follower's angles and torques are logged on the timeline
``sim_time`` (seconds since the run's first tick). Needs the ``viz`` extra:
``pip install 'fgil[viz]'`` (rerun-sdk, mcap, mcap-ros2-support).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

from fgil._fgil import LogError, ParameterError

#: Newtons drawn per metre of arrow (a 1 N press: a 5 cm arrow).
FORCE_M_PER_N = 0.05
#: The ink is re-logged whole this often [s] (each logging replaces the last: an animation of
#: the writing without one entity per point).
INK_EVERY_SECS = 0.2


def _imports():
    try:
        import rerun as rr
        from mcap.reader import make_reader
        from mcap_ros2.decoder import DecoderFactory
    except ModuleNotFoundError as e:  # pragma: no cover - depends on the install
        raise ModuleNotFoundError(f"fgil.viz needs the viz extra: pip install 'fgil[viz]' ({e.name} is missing)") from None
    if tuple(int(x) for x in rr.__version__.split(".")[:2]) < (0, 28):
        raise ModuleNotFoundError(f"fgil.viz needs rerun-sdk >= 0.28 (named frames), this is {rr.__version__}: pip install -U 'rerun-sdk>=0.28' (CPython >= 3.10)")
    return rr, make_reader, DecoderFactory


def _read(path: Path) -> tuple[dict[str, list], int]:
    """Decoded messages by topic as (log time [ns], message), and the log's time origin."""
    _, make_reader, DecoderFactory = _imports()
    if not path.is_file():
        raise ParameterError(f"{path}: no such log")
    by_topic: dict[str, list] = {}
    try:
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            meta = next((m.metadata for m in reader.iter_metadata() if m.name == "fgil"), None)
            if meta is None:
                raise LogError(f"{path}: not an FGIL log (no fgil metadata)")
            for _s, channel, message, decoded in reader.iter_decoded_messages():
                by_topic.setdefault(channel.topic, []).append((message.log_time, decoded))
    except LogError:
        raise
    except Exception as e:  # the mcap readers' own errors: a damaged or foreign file
        raise LogError(f"{path}: cannot read it as an MCAP log ({type(e).__name__}: {str(e)[:200]})") from None
    if "/robot_description" not in by_topic:
        raise LogError(f"{path}: carries no /robot_description (a log written before FGIL logged the arm: run it again)")
    try:
        origin_ns = int(meta.get("log_time_origin_ns", "0"))
    except ValueError:
        raise LogError(f"{path}: metadata log_time_origin_ns = {meta.get('log_time_origin_ns')!r} is not a time in ns") from None
    return by_topic, origin_ns


def _transform(rr, t):
    tr, q = t.transform.translation, t.transform.rotation
    return rr.Transform3D(
        translation=[tr.x, tr.y, tr.z],
        quaternion=rr.Quaternion(xyzw=[q.x, q.y, q.z, q.w]),
        parent_frame=t.header.frame_id,
        child_frame=t.child_frame_id,
    )


def _log_arm(rr, rec, msgs: dict[str, list], origin_ns: int) -> None:
    """The URDF (Rerun's loader, from a temporary file: it loads paths) and the frames."""
    urdf = msgs["/robot_description"][0][1].data
    with tempfile.TemporaryDirectory() as d:
        path = Path(d, "robot.urdf")
        path.write_text(urdf, encoding="utf-8")
        rec.log_file_from_path(path, static=True)
        rec.flush()
    # The URDF loader logs every joint's origin itself (statically): of /tf_static only what the
    # URDF does not hold, world -> its root, is logged again (a second static transform of one
    # frame is an error in Rerun).
    for _, m in msgs.get("/tf_static", []):
        for t in m.transforms:
            if t.header.frame_id == "world":
                rec.log(f"transforms/{t.child_frame_id}", _transform(rr, t), static=True)
    for t_ns, m in msgs.get("/tf", []):
        rec.set_time("sim_time", duration=(t_ns - origin_ns) * 1e-9)
        for t in m.transforms:
            rec.log(f"transforms/{t.child_frame_id}", _transform(rr, t))


def _log_pen(rr, rec, msgs: dict[str, list], origin_ns: int) -> None:
    """The ink so far (every INK_EVERY_SECS), the nib and the board's force on it (every NN
    step's tick), the follower's angles and torques (every tick)."""
    ink, shown, every_ns = [], 0, int(INK_EVERY_SECS * 1e9)
    ink_msgs = msgs.get("/sim/ink", [])
    for i, (t_ns, m) in enumerate(ink_msgs):
        ink.append([m.point.x, m.point.y, m.point.z])
        if t_ns - origin_ns >= shown + every_ns or i == len(ink_msgs) - 1:
            shown = t_ns - origin_ns
            rec.set_time("sim_time", duration=shown * 1e-9)
            rec.log("world/ink", rr.Points3D(ink, radii=0.001, colors=[20, 30, 150]))
    poses = dict(msgs.get("/sim/nib_pose", []))
    for i, (t_ns, w) in enumerate(msgs.get("/sim/nib_wrench", [])):
        if i % 10:
            continue
        if t_ns not in poses:  # a wrench without its tick's pose (a log of another writer)
            continue
        p, f = poses[t_ns].pose.position, w.wrench.force
        rec.set_time("sim_time", duration=(t_ns - origin_ns) * 1e-9)
        rec.log("world/nib_force", rr.Arrows3D(origins=[[p.x, p.y, p.z]], vectors=[[f.x * FORCE_M_PER_N, f.y * FORCE_M_PER_N, f.z * FORCE_M_PER_N]]))
        rec.log("plots/nib_force_z_n", rr.Scalars(f.z))
    for topic, field, what in (("/follower/joint_states", "position", "theta_rad"), ("/follower/torque_reference", "effort", "tau_ref_nm")):
        rows = msgs.get(topic, [])[::10]
        if rows:  # one plot per signal, a line per axis
            rec.log(f"plots/{what}", rr.SeriesLines(names=list(rows[0][1].name)), static=True)
        for t_ns, m in rows:
            rec.set_time("sim_time", duration=(t_ns - origin_ns) * 1e-9)
            rec.log(f"plots/{what}", rr.Scalars(list(getattr(m, field))))


def _blueprint():
    """The arm in 3D beside the joints, the torques and the pen's force over time."""
    import rerun.blueprint as rrb

    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin="plots/theta_rad", name="follower angles [rad]"),
        rrb.TimeSeriesView(origin="plots/tau_ref_nm", name="torque references [N·m]"),
        rrb.TimeSeriesView(origin="plots/nib_force_z_n", name="board on nib, normal [N]"),
    )
    return rrb.Blueprint(rrb.Horizontal(rrb.Spatial3DView(origin="/", name="arm, ink, force"), plots, column_shares=[3, 2]), collapse_panels=True)


def to_rerun(log: str | os.PathLike[str], *, out: str | os.PathLike[str] | None = None, spawn: bool = False) -> Path | None:
    """Logs the run in ``log`` to Rerun: saved to ``out`` (``.rrd``, written under a
    temporary name, then renamed) or, with ``spawn``, streamed to a viewer it starts.
    Returns the recording's path (None when spawned)."""
    rr, _, _ = _imports()
    if (out is None) == (not spawn):
        raise ParameterError("to_rerun: give out= (a .rrd file) or spawn=True, one of the two")
    if out is not None and Path(out).suffix != ".rrd":
        raise ParameterError(f"out = {out}: must end in .rrd")
    log = Path(log)
    if out is not None and not Path(out).parent.is_dir():
        raise ParameterError(f"out = {out}: its folder {Path(out).parent} does not exist")
    msgs, origin_ns = _read(log)
    rec = rr.RecordingStream("fgil")  # a fresh recording id: two runs never merge in a viewer
    tmp = None if out is None else Path(out).with_name(f".{Path(out).name}.{os.getpid()}.tmp")
    try:
        if tmp is None:
            rec.spawn()
        else:
            rec.save(tmp)
        rec.send_blueprint(_blueprint())
        _log_arm(rr, rec, msgs, origin_ns)
        _log_pen(rr, rec, msgs, origin_ns)
        rec.flush()
        rec.disconnect()
        if tmp is not None:
            tmp.replace(out)
    finally:
        if tmp is not None:
            tmp.unlink(missing_ok=True)
    return None if out is None else Path(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m fgil.viz", description="Shows an FGIL log in Rerun: the arm in 3D, its ink and the pen's force.")
    p.add_argument("log", type=Path, help="an FGIL log (.mcap)")
    p.add_argument("--out", type=Path, help="save a recording (.rrd) instead of starting a viewer")
    args = p.parse_args(argv)
    try:
        done = to_rerun(args.log, out=args.out, spawn=args.out is None)
    except (ParameterError, LogError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if done is not None:
        print(f"{done} (open it with: rerun {done})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
