"""The simulator's MCAP logs, read by the official `mcap` reader + `mcap-ros2-support` and by
`rosbags`; determinism; bad input; interruption."""

from __future__ import annotations

import hashlib
import os
import resource
import signal
import subprocess
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import ROOT, wait_for_file

JOINTS = "/follower/joint_states"


@pytest.fixture(scope="session")
def fgil_sim() -> Path:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "fgil-sim"


def teach(sim: Path, out: Path, *extra: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    cmd = [str(sim), "teach", "--shape", "circle", "--height", "1cm", "--out", str(out), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, env=None if env is None else {**os.environ, **env})


#: Byte-identical logs need a fixed time origin (the reproducible-builds convention).
FIXED = {"SOURCE_DATE_EPOCH": "1766400000"}


def test_official_reader_decodes_every_topic(fgil_sim: Path, tmp_path: Path) -> None:
    log = tmp_path / "c.mcap"
    assert teach(fgil_sim, log).returncode == 0
    counts: dict[str, int] = {}
    with log.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes, "chunk indexes missing"
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            if channel.topic == JOINTS and counts[JOINTS] == 1:
                assert len(decoded.name) == 8 and len(decoded.position) == 8 and len(decoded.effort) == 8
                assert decoded.header.stamp.sec > 1_700_000_000, "the log starts at the wall clock, not at 1970"
            if channel.topic == "/sim/nib_wrench":
                assert decoded.wrench.force.z >= 0.0
    assert counts[JOINTS] == counts["/sim/nib_pose"] == counts["/timing"] > 1000
    assert counts["/sim/ink"] > 1000


def test_rosbags_reads_the_log(fgil_sim: Path, tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    log = tmp_path / "c.mcap"
    assert teach(fgil_sim, log).returncode == 0
    with AnyReader([log], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        conns = [c for c in reader.connections if c.topic == JOINTS]
        msgs = [reader.deserialize(raw, c.msgtype) for c, _t, raw in reader.messages(connections=conns)]
    assert len(msgs) > 1000
    assert abs(msgs[-1].position[7] - 0.2) < 0.05  # the gripper holds the pen


def test_same_seed_gives_identical_bytes(fgil_sim: Path, tmp_path: Path) -> None:
    digests = []
    for i in range(2):
        out = tmp_path / f"r{i}.mcap"
        assert teach(fgil_sim, out, "--seed", "7", "--no-timing", env=FIXED).returncode == 0
        digests.append(hashlib.sha256(out.read_bytes()).hexdigest())
    assert digests[0] == digests[1]
    other = tmp_path / "other.mcap"
    assert teach(fgil_sim, other, "--seed", "8", "--no-timing", env=FIXED).returncode == 0
    assert hashlib.sha256(other.read_bytes()).hexdigest() != digests[0]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--text", "AB?"], "no glyph for '?'"),
        (["--shape", "triangle"], "unknown shape"),
        (["--shape", "circle", "--height", "9cm"], "outside the stand's range"),
        (["--shape", "circle", "--height", "1"], "needs a unit"),
        (["--text", "A", "--char-height=-3cm"], "character height -0.03 m: must be within [0.005, 0.2] m"),
        (["--text", "A", "--char-height", "0cm"], "must be within [0.005, 0.2] m"),
    ],
)
def test_bad_input_fails_before_any_file(fgil_sim: Path, tmp_path: Path, args: list[str], message: str) -> None:
    out = tmp_path / "x.mcap"
    cmd = [str(fgil_sim), "teach", *args, "--out", str(out)]
    if "--height" not in args:
        cmd += ["--height", "1cm"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode != 0 and message in r.stderr, r.stderr
    assert not out.exists()


def test_unwritable_output_is_a_clear_error(fgil_sim: Path, tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    r = teach(fgil_sim, blocker / "x.mcap")
    assert r.returncode != 0 and "cannot create the output directory" in r.stderr, r.stderr


def test_sigint_keeps_a_readable_log(fgil_sim: Path, tmp_path: Path) -> None:
    out = tmp_path / "long.mcap"
    cmd = [str(fgil_sim), "teach", "--text", "ABCDABCDABCD", "--char-height", "2cm", "--height", "0cm", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_file(tmp_path, "long.partial-*.mcap", proc)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr  # 128 + SIGINT: interrupted, log closed
    assert "interrupted" in stdout
    with out.open("rb") as f:
        n = sum(1 for _ in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[JOINTS]))
    assert n > 0


def test_a_killed_run_keeps_its_flushed_chunks(fgil_sim: Path, tmp_path: Path) -> None:
    from mcap.stream_reader import StreamReader
    from mcap.records import Message

    out = tmp_path / "killed.mcap"
    cmd = [str(fgil_sim), "teach", "--text", "ABCDABCDABCD", "--char-height", "2cm", "--height", "0cm", "--out", str(out)]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_file(tmp_path, "killed.partial-*.mcap", proc, min_bytes=512 * 1024)  # a whole chunk
    proc.kill()
    proc.communicate(timeout=60)
    # Issue 13 item 4: nothing under the final name; the partial log keeps the extension.
    assert not out.exists()
    (partial,) = tmp_path.glob("killed.partial-*.mcap")
    n = 0
    with partial.open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                n += isinstance(record, Message)
        except Exception:  # the unfinished tail after the last flushed chunk
            pass
    assert n > 500, f"only {n} messages survived"


def test_an_output_never_destroys_an_input(fgil_sim: Path, tmp_path: Path) -> None:
    """Issue 13 item 3: `teach --out x.png` wrote the PNG over the MCAP; `render L --out L`
    replaced the log with a picture."""
    r = teach(fgil_sim, tmp_path / "x.png")
    assert r.returncode != 0 and "must end in .mcap" in r.stderr, r.stderr
    assert not (tmp_path / "x.png").exists()
    log = tmp_path / "l.mcap"
    assert teach(fgil_sim, log, "--no-timing").returncode == 0
    before = log.read_bytes()
    for out, message in ((log, "must end in .png"), (tmp_path / "l.PNG", None)):
        r = subprocess.run([str(fgil_sim), "render", str(log), "--out", str(out)], capture_output=True, text=True)
        if message:
            assert r.returncode != 0 and message in r.stderr, r.stderr
        else:
            assert r.returncode == 0, r.stderr
    link = tmp_path / "link.png"
    link.symlink_to(log)
    r = subprocess.run([str(fgil_sim), "render", str(log), "--out", str(link)], capture_output=True, text=True)
    assert r.returncode != 0 and "refusing to overwrite an input" in r.stderr, r.stderr
    assert log.read_bytes() == before


def test_an_interrupted_collect_lists_only_complete_trials_and_resumes(fgil_sim: Path, tmp_path: Path) -> None:
    """Issue 13 item 2: Ctrl-C during collect left 64 empty MCAPs, a manifest of all 70 and exit 0."""
    import json

    import fgil
    from fgil.dataset import read_manifest

    out = tmp_path / "data"
    proc = subprocess.Popen([str(fgil_sim), "collect", "--out", str(out), "--jobs", "1"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_file(out, "*_t[0-9].mcap", proc, min_bytes=1)  # a trial complete, under its name
    wait_for_file(out, "*.partial-*.mcap", proc)  # and the next one among its ticks
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr
    m = json.loads((out / "manifest.json").read_text())
    assert m["complete"] is False and 0 < len(m["trials"]) < 70, stdout
    assert sorted(p.name for p in out.glob("*.mcap")) == sorted(t["file"] for t in m["trials"])
    for t in m["trials"]:
        assert not fgil.load_trial_with_info(out / t["file"])[1].truncated
    with pytest.raises(fgil.ParameterError, match="incomplete"):
        read_manifest(out)
    first = {t["file"]: (out / t["file"]).stat().st_mtime_ns for t in m["trials"]}
    r = subprocess.run([str(fgil_sim), "collect", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and "70 of 70 trials" in r.stdout, r.stderr
    m = json.loads((out / "manifest.json").read_text())
    assert m["complete"] is True and len(m["train"]) == 56 and len(m["validation"]) == 14
    assert all((out / f).stat().st_mtime_ns == t for f, t in first.items()), "kept, not recorded again"


def _file_size_limit(limit_bytes: int):
    def apply() -> None:
        # As a shell's `ulimit -f` leaves it: SIGXFSZ at its default action, which kills the
        # process (exit 153) unless it catches the signal; the commands do (issue 25), so the
        # write fails with EFBIG and takes the error path.
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return apply


def test_a_failed_write_is_named_and_clobbers_nothing(fgil_sim: Path, tmp_path: Path) -> None:
    """Issue 13 item 8: the error said "I/O error from writing" without the cause (a full disk:
    "No space left on device"; here the same write path fails with "File too large", which a
    test can cause without a full file system). Item 4: the previous log stays intact."""
    out = tmp_path / "c.mcap"
    assert teach(fgil_sim, out).returncode == 0
    before = out.read_bytes()
    cmd = [str(fgil_sim), "teach", "--shape", "circle", "--height", "1cm", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=_file_size_limit(64 * 1024))
    assert r.returncode != 0 and "File too large" in r.stderr, r.stderr
    assert out.read_bytes() == before


def test_a_sigkill_loses_at_most_one_second_of_log(fgil_sim: Path, tmp_path: Path) -> None:
    """What a SIGKILL loses is the chunk being filled: every chunk of a log spans ≤ 1 s of log
    time (TrialLog closes one at least every simulated second), so a kill loses ≤ 1 s."""
    log = tmp_path / "c.mcap"
    assert teach(fgil_sim, log).returncode == 0
    with log.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    spans = [(c.message_end_time - c.message_start_time) * 1e-9 for c in chunks]
    assert len(chunks) > 3 and max(spans) <= 1.0, spans


def test_two_writers_of_one_path_leave_one_complete_log(tmp_path: Path) -> None:
    """Issue 13 item 12: two threads teaching to the same path both failed and left a corrupt
    file. Each now writes its own staged file; both succeed and the last rename wins."""
    import threading

    import fgil

    out = tmp_path / "same.mcap"
    errors: list[BaseException] = []

    def teach_once(seed: int) -> None:
        try:
            fgil.sim.teach(out, height_m=0.0, shape="line-1", seed=seed, log_timing=False)
        except BaseException as e:  # noqa: BLE001 - collected for the assertion below
            errors.append(e)

    threads = [threading.Thread(target=teach_once, args=(s,)) for s in (1, 2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert not errors, errors
    cols, info = fgil.load_trial_with_info(out)
    assert not info.truncated and info.metadata["seed"] in ("1", "2") and len(cols["time_secs"]) > 500
    assert not list(tmp_path.glob("same.partial-*")), "no staged file is left behind"


def test_collect_stops_at_a_failure_and_lists_what_completed(fgil_sim: Path, tmp_path: Path) -> None:
    """A file-size limit that some trials exceed: `collect` used to start every queued trial
    after the first "File too large" (each leaving a partial) and wrote no manifest. It stops
    starting trials and lists the ones that completed, so the same command resumes."""
    import json

    out = tmp_path / "d"
    cmd = [str(fgil_sim), "collect", "--jobs", "1", "--out", str(out)]
    r = subprocess.run(cmd, capture_output=True, text=True, preexec_fn=_file_size_limit(1 << 20), timeout=600)
    assert r.returncode == 1 and "File too large" in r.stderr, r.stderr
    partials = list(out.glob("*.partial-*"))
    assert len(partials) <= 1, partials  # the one that failed; nothing started after it
    manifest = json.loads((out / "manifest.json").read_text())
    complete = {p.name for p in out.glob("*.mcap")} - {p.name for p in partials}
    listed = set(manifest["train"]) | set(manifest["validation"])
    assert manifest["complete"] is False and listed == complete, (listed, complete)
