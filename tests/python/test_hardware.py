"""The hardware driver against ROBOTIS's official Python SDK (dynamixel-sdk), the independent
check of Protocol 2.0: as a client the SDK pings, reads and writes the emulated servos
(`fgil-hw emulate`, so the emulator speaks the protocol), and for the same operations the
bytes the SDK puts on the wire equal the bytes our driver puts there (`fgil-hw encode` runs
the driver's own bus calls on a port that records them)."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import time
from pathlib import Path

import pytest

from conftest import wait_for_file

dxl = pytest.importorskip("dynamixel_sdk")

ROOT = Path(__file__).resolve().parents[2]
BAUD = 1_000_000
# The emulated arm and the driver share a test machine that is not real time: the commands'
# plumbing is tested here with a laxer stall limit and a longer wait for each answer (the
# emulator is a process of its own: with every core busy it answers a 5 ms wait late three
# times in a row, and identify stopped on "the link to the hardware failed"); the watchdog
# and the link's faults themselves: crates/fgil-emu/tests.
LAX = ["--max-gap-ms", "500", "--timeout-ms", "20"]


@pytest.fixture(scope="module")
def exes() -> tuple[Path, Path]:
    subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "fgil-hw", "--bin", "fgil-sim"], cwd=ROOT, check=True)
    return ROOT / "target" / "release" / "fgil-hw", ROOT / "target" / "release" / "fgil-sim"


def start_emulator(hw: Path, sim: Path, d: Path) -> tuple[subprocess.Popen, Path, Path]:
    """`fgil-hw emulate` of an arm at the start of a taught line, in `d`: (process, link, teaching).
    A child started from a script may inherit SIGINT ignored: it gets the default handlers."""
    teach = d / "t.mcap"
    subprocess.run([sim, "teach", "--shape", "line-1", "--height", "0cm", "--out", teach], check=True, capture_output=True)
    link = d / "ttyDXL"
    proc = subprocess.Popen(
        [hw, "emulate", "--link", link, "--upper", teach],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    for _ in range(200):
        if link.exists() or proc.poll() is not None:
            break
        time.sleep(0.05)
    assert link.exists(), proc.stderr.read().decode() if proc.poll() is not None else "no link"
    return proc, link, teach


def stop_emulator(proc: subprocess.Popen, link: Path) -> None:
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=10)  # waits and closes the pipes
    assert proc.returncode == 128 + signal.SIGTERM
    assert not link.exists(), "the emulator removes its link"


@pytest.fixture(scope="module")
def emulated(exes, tmp_path_factory) -> Path:
    proc, link, _ = start_emulator(*exes, tmp_path_factory.mktemp("hw"))
    yield link
    stop_emulator(proc, link)


def sdk(port_name: Path):
    port = dxl.PortHandler(str(port_name))
    assert port.openPort() and port.setBaudRate(BAUD)
    return port, dxl.PacketHandler(2.0)


def test_the_sdk_talks_to_the_emulated_servos(emulated):
    port, ph = sdk(emulated)
    try:
        model, res, err = ph.ping(port, 3)
        assert (res, err, model) == (dxl.COMM_SUCCESS, 0, 1120), "J2 is the XM540-W270"
        model, res, _ = ph.ping(port, 2)
        assert (res, model) == (dxl.COMM_SUCCESS, 1020)
        pos, res, err = ph.read4ByteTxRx(port, 2, 132)
        assert res == dxl.COMM_SUCCESS and err == 0 and abs(pos - 2048) < 1024
        res, err = ph.write1ByteTxRx(port, 4, 64, 1)
        assert (res, err) == (dxl.COMM_SUCCESS, 0)
        res, err = ph.write1ByteTxRx(port, 4, 11, 0)
        assert res == dxl.COMM_SUCCESS and err == 7, "EEPROM refuses writes while the torque is on"
        sync = dxl.GroupSyncRead(port, ph, 126, 10)
        for i in (2, 3, 4):
            assert sync.addParam(i)
        assert sync.txRxPacket() == dxl.COMM_SUCCESS
        assert all(sync.isAvailable(i, 132, 4) for i in (2, 3, 4))
        write = dxl.GroupSyncWrite(port, ph, 102, 2)
        assert write.addParam(5, [0x10, 0x00]) and write.addParam(6, [0xF0, 0xFF])
        assert write.txPacket() == dxl.COMM_SUCCESS
        cur, res, _ = ph.read2ByteTxRx(port, 6, 102)
        assert (res, cur) == (dxl.COMM_SUCCESS, 0xFFF0)
        ph.write1ByteTxRx(port, 4, 64, 0)
    finally:
        port.closePort()


def test_the_sdk_bulk_reads_and_maps_indirect_addresses(emulated):
    """The SDK's GroupBulkRead (instruction 0x92: each servo its own address and length) and
    indirect addresses (RT's ROS 2 driver maps its goals and present values so): Indirect
    Address 1–4 of servo 2 pointed at Present Position, Indirect Data 1–4 read it."""
    port, ph = sdk(emulated)
    try:
        bulk = dxl.GroupBulkRead(port, ph)
        assert bulk.addParam(2, 132, 4) and bulk.addParam(3, 7, 1)
        assert bulk.txRxPacket() == dxl.COMM_SUCCESS
        pos = bulk.getData(2, 132, 4)
        assert bulk.getData(3, 7, 1) == 3, "servo 3's ID"
        for k in range(4):
            assert ph.write2ByteTxRx(port, 2, 168 + 2 * k, 132 + k) == (dxl.COMM_SUCCESS, 0)
        mapped, res, err = ph.read4ByteTxRx(port, 2, 224)
        assert (res, err) == (dxl.COMM_SUCCESS, 0) and mapped == pos, (mapped, pos)
        _, res, err = ph.read1ByteTxRx(port, 2, 634)
        assert res == dxl.COMM_SUCCESS and err == 7, "the second block lies past the emulated table"
        for k in range(4):  # back to their own data, as they power up
            ph.write2ByteTxRx(port, 2, 168 + 2 * k, 224 + k)
    finally:
        port.closePort()


def captured(op) -> bytes:
    """The bytes the SDK writes for `op(port, ph)`, read off the other end of a pty."""
    master, slave = os.openpty()
    port, ph = sdk(Path(os.ttyname(slave)))
    try:
        op(port, ph)
        out = b""
        while select.select([master], [], [], 0.2)[0]:
            out += os.read(master, 4096)
        return out
    finally:
        port.closePort()
        os.close(master)
        os.close(slave)


def ours(exes, *op: str) -> bytes:
    out = subprocess.run([exes[0], "encode", *op], check=True, capture_output=True, text=True).stdout
    return bytes.fromhex(out)


def test_our_bytes_are_the_sdks(exes):
    def sync_read(port, ph):
        g = dxl.GroupSyncRead(port, ph, 126, 10)
        for i in range(2, 10):
            g.addParam(i)
        g.txPacket()

    def sync_write(port, ph):
        g = dxl.GroupSyncWrite(port, ph, 102, 2)
        g.addParam(2, [0x01, 0x02])
        g.addParam(3, [0xFF, 0xFF])
        g.addParam(9, [0xFD, 0x00])
        g.txPacket()

    cases = [
        (lambda port, ph: ph.ping(port, 2), ["ping", "2"]),
        (lambda port, ph: ph.readTx(port, 5, 132, 4), ["read", "5", "132", "4"]),
        (lambda port, ph: ph.write1ByteTxOnly(port, 3, 64, 1), ["write", "3", "64", "1"]),
        (sync_read, ["sync-read", "126", "10", *[str(i) for i in range(2, 10)]]),
        (sync_write, ["sync-write", "102", "2", "2:0102", "3:FFFF", "9:FD00"]),
        (lambda port, ph: ph.reboot(port, 4), ["reboot", "4"]),
    ]
    for op, args in cases:
        theirs = captured(op)
        assert theirs, args
        assert ours(exes, *args) == theirs, f"{args}: ours {ours(exes, *args).hex(' ')} vs the SDK's {theirs.hex(' ')}"


def test_no_hardware_is_a_clear_error(exes, tmp_path):
    r = subprocess.run([exes[0], "check", "--port", tmp_path / "ttyUSB9"], capture_output=True, text=True, env={**os.environ, "RUST_BACKTRACE": "0"})
    assert r.returncode != 0
    assert "cannot open the bus" in r.stderr and "dialout" in r.stderr
    assert "panicked" not in r.stderr


@pytest.fixture()
def emulator(exes, tmp_path):
    """A fresh emulated arm standing at the start of a taught line (function scope: a run
    moves it)."""
    proc, link, teach = start_emulator(*exes, tmp_path)
    yield link, teach
    stop_emulator(proc, link)


def torque_flags(link: Path) -> list[int]:
    port, ph = sdk(link)
    try:
        return [ph.read1ByteTxRx(port, i, 64)[0] for i in range(2, 10)]
    finally:
        port.closePort()


def held(link: Path) -> bool:
    """Whether every servo holds the arm by its own position control: torque on, Operating
    Mode 3, Bus Watchdog off (so that it keeps holding without a host)."""
    port, ph = sdk(link)
    try:
        read = [(ph.read1ByteTxRx(port, i, 64)[0], ph.read1ByteTxRx(port, i, 11)[0], ph.read1ByteTxRx(port, i, 98)[0]) for i in range(2, 10)]
    finally:
        port.closePort()
    return read == [(1, 3, 0)] * 8


def hw_run(exes, link: Path, teach: Path, out: Path, *extra: str) -> subprocess.Popen:
    """`fgil-hw run` of `teach` on the emulated arm at `link` into `out`, its pipes captured, with
    SIGINT at its default whatever the test runner left (a child of a script may inherit it
    ignored)."""
    return subprocess.Popen(
        [exes[0], "run", "--port", link, *LAX, "--baud", str(BAUD), "--upper", teach, "--out", out, *extra],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "RUST_BACKTRACE": "0"},
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def test_ctrl_c_brakes_holds_the_arm_and_closes_the_log(exes, emulator, tmp_path):
    from fgil.trial import load_trial

    link, teach = emulator
    out = tmp_path / "run"
    env = {**os.environ, "RUST_BACKTRACE": "0"}
    proc = subprocess.Popen(
        [exes[0], "run", "--port", link, *LAX, "--baud", str(BAUD), "--upper", teach, "--out", out],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    wait_for_file(out, "run.partial-*.mcap", proc)  # among the ticks, torque on
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=20)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    assert "interrupted" in stdout and "panicked" not in stderr
    assert held(link), "the servos hold the arm"
    t = load_trial(out / "run.mcap")
    assert len(t["time_secs"]) > 100 and len(t["nn_cmd_theta_rad"]) > 10


def test_a_file_size_limit_brakes_and_holds_the_arm(exes, emulator, tmp_path):
    """Under `ulimit -f` the log's write crosses the limit mid-run: SIGXFSZ at its default
    action killed the driver with the torque on (exit 153, no message); caught, the write fails
    with "File too large" and the run ends as any failed run does: brake, hold, exit 1."""
    import resource

    link, teach = emulator

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_DFL)
        resource.setrlimit(resource.RLIMIT_FSIZE, (32 * 1024, 32 * 1024))

    r = subprocess.run(
        [exes[0], "run", "--port", link, *LAX, "--baud", str(BAUD), "--upper", teach, "--out", tmp_path / "run"],
        capture_output=True,
        text=True,
        env={**os.environ, "RUST_BACKTRACE": "0"},
        preexec_fn=limited,
        timeout=60,
    )
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert "File too large" in r.stderr and "panicked" not in r.stderr, r.stderr
    assert held(link), "the servos hold the arm"


def test_a_run_whose_bus_dies_keeps_and_prints_its_log(exes, tmp_path):
    """The emulated arm dies mid-run (SIGKILL: no answers, its pty gone): the driver faults,
    can neither hold the arm nor confirm the torque off, and says so (exit 1). Its log is the record of what the arm
    did: it used to stay under its partial name, unprinted; now it is closed, kept under its
    name and printed."""
    from fgil.trial import load_trial

    proc, link, teach = start_emulator(*exes, tmp_path)
    out = tmp_path / "run"
    try:
        run = subprocess.Popen(
            [exes[0], "run", "--port", link, *LAX, "--baud", str(BAUD), "--upper", teach, "--out", out],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env={**os.environ, "RUST_BACKTRACE": "0"},
        )
        wait_for_file(out, "run.partial-*.mcap", run)  # among the ticks
        proc.kill()
        stdout, stderr = run.communicate(timeout=60)
    finally:
        proc.kill()
        proc.communicate(timeout=10)  # waits and closes its pipe
        link.unlink(missing_ok=True)
    assert run.returncode == 1 and "panicked" not in stderr, (run.returncode, stderr)
    assert str(out / "run.mcap") in stdout, stdout
    assert not list(out.glob("*.partial-*")), "the log is under its name"
    assert len(load_trial(out / "run.mcap")["time_secs"]) > 100


def test_a_second_ctrl_c_still_brakes_and_holds_the_arm(exes, emulator, tmp_path):
    """Ctrl-C pressed twice: the second used to end the process at once, the torque on (the
    servos' watchdog the only stop). On the arm a second signal waits for the stop to finish."""
    link, teach = emulator
    out = tmp_path / "run"
    proc = hw_run(exes, link, teach, out)
    wait_for_file(out, "run.partial-*.mcap", proc)  # among the ticks, torque on
    proc.send_signal(signal.SIGINT)
    time.sleep(0.003)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=20)
    assert proc.returncode == 128 + signal.SIGINT, stderr
    assert held(link), "the servos hold the arm"
    assert str(out / "run.mcap") in stdout, stdout


def test_a_killed_run_is_stopped_by_the_servos_watchdog(exes, emulator, tmp_path):
    """SIGKILL mid-run (no brake, no torque off from the driver): the Bus Watchdog the driver
    armed stops every emulated servo: it reads -1 (255), its goal current is 0. (100 ms by
    default; one unit beyond `--max-gap-ms 500` here: 520 ms.)"""
    link, teach = emulator
    proc = subprocess.Popen(
        [exes[0], "run", "--port", link, *LAX, "--baud", str(BAUD), "--upper", teach, "--out", tmp_path / "run"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    wait_for_file(tmp_path / "run", "run.partial-*.mcap", proc)  # among the ticks, torque on
    proc.kill()
    proc.wait(timeout=10)
    time.sleep(1.5)  # three times the watchdog: an emulator starved by a busy machine still watches
    port, ph = sdk(link)
    try:
        dogs = [ph.read1ByteTxRx(port, i, 98)[0] for i in range(2, 10)]
        goals = [ph.read2ByteTxRx(port, i, 102)[0] for i in range(2, 10)]
    finally:
        port.closePort()
    assert dogs == [255] * 8, dogs
    assert goals == [0] * 8, goals


def test_a_real_time_run_is_entered_or_refused_before_the_torque(exes, emulator, tmp_path):
    """`--rt-priority`: where the machine allows SCHED_FIFO (root, or the limits) the run goes
    as any (here interrupted); where it does not, it is refused before the bus is opened."""
    link, teach = emulator
    proc = hw_run(exes, link, teach, tmp_path / "run", "--rt-priority", "10")
    wait_for_file(tmp_path / "run", "run.partial-*.mcap", proc)  # among the ticks, torque on
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=20)
    if "refused" in stderr:
        assert proc.returncode == 1 and "ulimit" in stderr, stderr
        assert not list((tmp_path / "run").glob("*.mcap")), "refused before any log"
        assert torque_flags(link) == [0] * 8, "refused before the torque came on"
    else:
        assert proc.returncode == 128 + signal.SIGINT and "interrupted" in stdout, stderr
        assert held(link), "held after the run"


def test_reboot_restarts_the_servos_asked_and_only_those_that_shut_down(exes, emulator):
    link, _ = emulator
    env = {**os.environ, "RUST_BACKTRACE": "0"}
    hw = [exes[0], "reboot", "--port", link, "--baud", str(BAUD)]
    r = subprocess.run(hw, capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "nothing to reboot" in r.stdout, r.stderr
    port, ph = sdk(link)
    try:
        assert ph.write1ByteTxRx(port, 5, 64, 1) == (dxl.COMM_SUCCESS, 0)  # torque on
    finally:
        port.closePort()
    r = subprocess.run([*hw, "--id", "5"], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "servo ID 5: restarted, torque off, no error" in r.stdout, r.stderr
    assert torque_flags(link) == [0] * 8, "the reboot turned servo 5's torque off"
    r = subprocess.run([*hw, "--id", "42"], capture_output=True, text=True, env=env)
    assert r.returncode == 1 and "not one of the arm's servos" in r.stderr, r.stderr


def test_a_run_moves_the_arm_to_its_start_and_park_and_limp_do_what_they_say(exes, emulator, tmp_path):
    """The emulated arm stands at the start of one line; a playback of another moves it there
    first under the servos' position control (the log says how), then `park` takes it to the
    rest pose and leaves it held, and only `limp` turns the torque off."""
    from mcap.reader import make_reader

    link, _ = emulator
    other = tmp_path / "other.mcap"
    subprocess.run([exes[1], "teach", "--shape", "line-5", "--height", "0cm", "--out", other], check=True, capture_output=True)
    env = {**os.environ, "RUST_BACKTRACE": "0"}
    hw = [exes[0], "playback", "--port", link, *LAX, "--baud", str(BAUD), "--upper", other, "--out", tmp_path / "run"]
    r = subprocess.run([*hw, "--start-tolerance", "0.2"], capture_output=True, text=True, env=env)
    assert r.returncode == 1 and "--start-tolerance" in r.stderr, r.stderr
    r = subprocess.run(hw, capture_output=True, text=True, env=env)
    assert r.returncode == 0, r.stderr
    with open(tmp_path / "run" / "run.mcap", "rb") as f:
        events = [m.data for _, _, m in make_reader(f).iter_messages(topics=["/runtime/event"])]
    assert any(b"moved to the start pose under the servos' position control" in e for e in events), events
    assert held(link)
    bus = ["--port", link, "--baud", str(BAUD)]
    r = subprocess.run([exes[0], "park", *bus], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "parked in" in r.stdout, r.stderr
    assert held(link), "parked and held"
    r = subprocess.run([exes[0], "limp", *bus], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and "torque off" in r.stdout, r.stderr
    assert torque_flags(link) == [0] * 8


def test_teach_playback_and_collect_on_the_emulated_arms(exes, emulator, tmp_path):
    """Direct teaching (nobody guides the emulated arm: force-free control holds it), playback
    of a record, and teleoperation between two emulated arms; a teaching from the "real" arm
    is an upper layer the simulator's `run` takes."""
    from fgil.trial import load_trial

    hw, sim = exes
    link, teach = emulator
    env = {**os.environ, "RUST_BACKTRACE": "0"}
    taught = tmp_path / "hw_teach.mcap"
    leader = tmp_path / "ttyLeader"
    proc = subprocess.Popen([hw, "emulate", "--link", leader, "--upper", teach], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(200):
            if leader.exists():
                break
            time.sleep(0.05)
        bil = tmp_path / "bil.mcap"
        collect = [hw, "collect", "--port", link, *LAX, "--leader-port", leader, "--height", "0cm", "--secs", "1", "--out", bil]
        # both arms stand at the teaching's start
        r = subprocess.run(collect, capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        b = load_trial(bil)
        assert "leader_theta_rad" in b and len(b["leader_theta_rad"]) == 500
        # (each arm's stop lifted its pen: the follower is taught from there)
        subprocess.run([hw, "teach", "--port", link, *LAX, "--height", "0cm", "--secs", "1", "--out", taught], check=True, capture_output=True, env=env)
        t = load_trial(taught)
        assert len(t["time_secs"]) == 500 and "nib_position_m" in t
        assert abs(t["follower_theta_rad"] - t["follower_theta_rad"][0]).max() < 0.05, "force-free holds a still arm"
        r = subprocess.run([sim, "run", "--model", ROOT / "assets/models/mlp/mlp.safetensors", "--upper", taught, "--height", "0cm", "--out", tmp_path / "sim"], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stderr
        r = subprocess.run([hw, "playback", "--port", link, *LAX, "--upper", teach, "--out", tmp_path / "pb"], capture_output=True, text=True, env=env)
        assert r.returncode == 0, r.stdout + r.stderr
        assert len(load_trial(tmp_path / "pb" / "run.mcap")["time_secs"]) > 100
        # now the follower stands where playback left it, the leader where collect did: the
        # 4-channel law would pull them together at once; refused before the loop starts
        r = subprocess.run(collect, capture_output=True, text=True, env=env)
        assert r.returncode == 1 and "apart on axis" in r.stderr, r.stderr
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=10)


def test_identify_writes_a_calibration_that_check_reports_and_runs_load(exes, emulator, tmp_path):
    """`identify` on the emulated arm (the nominal one: every taken constant within 5 % of 1),
    its file reported by `check`; a file that is not a calibration is refused before the bus
    is opened, naming the key."""
    import json

    link, _ = emulator
    env = {**os.environ, "RUST_BACKTRACE": "0"}
    cal = tmp_path / "cal.json"
    bus = ["--port", link, "--baud", str(BAUD)]
    r = subprocess.run([exes[0], "identify", *bus, *LAX, "--out", cal], capture_output=True, text=True, env=env, timeout=180)
    assert r.returncode == 0 and str(cal) in r.stdout, r.stderr
    c = json.loads(cal.read_text())
    assert c["format"] == "fgil-calibration/1" and all(abs(s - 1.0) < 0.05 for s in c["torque_scale"]), c["torque_scale"]
    assert held(link), "identify ends as every stop does"
    r = subprocess.run([exes[0], "check", *bus, "--calibration", cal], capture_output=True, text=True, env=env)
    assert r.returncode == 0 and f"calibration {cal}" in r.stdout, r.stdout + r.stderr
    c["torque_scale"][1] = 9.0
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(c))
    r = subprocess.run([exes[0], "check", "--port", tmp_path / "no-such-port", "--calibration", bad], capture_output=True, text=True, env=env)
    assert r.returncode == 1 and "'torque_scale'" in r.stderr, r.stderr
