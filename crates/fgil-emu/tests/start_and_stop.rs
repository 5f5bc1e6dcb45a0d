#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! Starting and stopping the arm as its makers do (issue 23, item 1), on the emulated bus with
//! the simulated arm behind it: the servos' own position control moves the arm to a run's
//! start and holds it at every stop, pen lifted, and keeps holding it when the host has gone.

mod common;
use common::*;

use fgil_emu::emulator::{Emulator, Faults};
use fgil_emu::sim_servos::SimServos;
use fgil_hw::plant::{MoveLimits, OnStop};
use fgil_hw::run::HwOutcome;
use fgil_hw::table::{addr, POSITION_MODE};
use fgil_log::record::UpperRecord;
use serialport::TTYPort;
use std::path::Path;
use std::time::Duration;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

/// The host's silence after a run, while the emulated arm goes on.
const SILENCE: Duration = Duration::from_millis(1500);
/// The last stretch of it that is judged [emulated periods of 2 ms]: 0.5 s.
const JUDGED: usize = 250;

/// A playback of `upper` over the bus, the emulated arm standing at the start of `placed`,
/// the driver stopping with `on_stop`; then the host falls silent for [`SILENCE`] while the
/// arm goes on, held or not: the outcome, the emulator as it ended, and the log.
fn playback(
    dir: &Path,
    placed: &Path,
    upper: &Path,
    on_stop: OnStop,
) -> (
    Result<HwOutcome, String>,
    Emulator<TTYPort, SimServos>,
    fgil_log::read::Trial,
) {
    let record = UpperRecord::read(upper, x7()).unwrap();
    let log_path = dir.join(format!("{on_stop:?}.mcap"));
    let after = After {
        on_stop: Some(on_stop),
        silence: SILENCE,
    };
    let (out, emu, closed) = run_record_on(
        x7(),
        (placed, &record),
        None,
        Faults::default(),
        &log_path,
        after,
    );
    closed.unwrap();
    let trial = fgil_log::read::read_trial(&log_path, Default::default()).unwrap();
    (out, emu, trial)
}

/// The nib's height above the board over the last [`JUDGED`] periods: lowest, highest [m].
fn last_heights(emu: &Emulator<TTYPort, SimServos>) -> (f64, f64) {
    let h = &emu.backend().nib_above_board_m;
    let last = &h[h.len().saturating_sub(JUDGED)..];
    let lo = last.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = last.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// The default stop lifts the pen off the board and leaves the arm to the servos' position
/// control, torque on and Bus Watchdog off: a second after the host has gone, the nib stands
/// still above the board. Asked to go limp, the same stop drops the arm onto the board (the
/// danger the default removes).
#[test]
fn every_stop_lifts_the_pen_and_the_servos_keep_holding_the_arm() {
    let tmp = tempfile::tempdir().unwrap();
    let line = teach(tmp.path());
    let (out, emu, _) = playback(tmp.path(), &line, &line, OnStop::Hold);
    let end = out.unwrap().end;
    assert!(end.fault.is_none() && end.plant_fault.is_none(), "{end:?}");
    let (lo, hi) = last_heights(&emu);
    eprintln!(
        "held: the nib {:.1}…{:.1} mm above the board",
        lo * 1e3,
        hi * 1e3
    );
    assert!(lo > 0.02, "lifted off the board: {lo} m");
    assert!(hi - lo < 1e-3, "held still: {lo}…{hi} m");
    let held = |t: &fgil_emu::emulator::ServoTable| {
        t.torque_on()
            && t.bytes[usize::from(addr::OPERATING_MODE)] == POSITION_MODE
            && t.bytes[usize::from(addr::BUS_WATCHDOG)] == 0
    };
    assert!(emu.servos.iter().all(held));

    let (out, emu, _) = playback(tmp.path(), &line, &line, OnStop::Limp);
    out.unwrap();
    let (lo, hi) = last_heights(&emu);
    eprintln!(
        "limp: the nib {:.1}…{:.1} mm above the board",
        lo * 1e3,
        hi * 1e3
    );
    assert!(lo < 0.005, "a limp arm falls onto the board: {lo} m");
    assert!(emu.servos.iter().all(|t| !t.torque_on()));
}

/// A run starts wherever the arm rests: the servos' position control takes it to the start
/// pose (from above, the pen clear of the board), within the move's speed, and the run writes
/// as it does from its start.
#[test]
fn a_run_starts_from_wherever_the_arm_rests() {
    let tmp = tempfile::tempdir().unwrap();
    let (line, circle) = (teach(tmp.path()), teach_shape(tmp.path(), "circle-1"));
    let (out, emu, trial) = playback(tmp.path(), &line, &circle, OnStop::Hold);
    let end = out.unwrap().end;
    assert!(end.fault.is_none() && end.plant_fault.is_none(), "{end:?}");
    let moved = trial
        .events
        .iter()
        .find(|(_, e)| e.starts_with("moved to the start pose"))
        .map(|(_, e)| e.clone())
        .unwrap();
    eprintln!("{moved}");
    let fastest: f64 = moved
        .split(" rad/s at the fastest")
        .next()
        .and_then(|s| s.rsplit(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap();
    assert!(fastest < MoveLimits::GENTLE.speed_rad_s * 1.5, "{moved}");
    // the same playback with the arm already at its start: the move leaves no mark
    let (out, at_start, _) = playback(tmp.path(), &circle, &circle, OnStop::Hold);
    out.unwrap();
    let record = UpperRecord::read(&circle, x7()).unwrap();
    let iou = |e: &Emulator<TTYPort, SimServos>| {
        fgil_study::metrics::compare(
            &e.backend().drawn_uv_m,
            &record.ink_uv_m,
            record.nib_width_m,
        )
        .iou
    };
    let (moved_in, there) = (iou(&emu), iou(&at_start));
    eprintln!(
        "playback against the teaching: IoU {moved_in:.3} moved in, {there:.3} from its start"
    );
    assert!((moved_in - there).abs() < 0.05, "{moved_in} vs {there}");
}

/// The rest pose is inside every servo's own range as RT sets them, and its nib stands well
/// above the board (the first choice, the forearm folded down, put it below the board's
/// plane: `park` never arrived).
#[test]
fn the_rest_pose_is_inside_the_servos_ranges_and_above_the_board() {
    for ((s, (lo, hi)), q) in fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref())
        .iter()
        .zip(fgil_hw::table::makers_position_limits_pulse(
            fgil_core::robot::Profile::default_ref(),
        ))
        .zip(x7().park_rad())
    {
        let (lo, hi) = s.range_rad(lo, hi);
        assert!(
            q > lo + 0.05 && q < hi - 0.05,
            "servo ID {}: {q} in {lo}…{hi}",
            s.id
        );
    }
    let robot = x7().robot().unwrap();
    let nib = robot.forward_kinematics(&x7().park_rad()).unwrap();
    let board = fgil_sim::board::BoardParams::at_height(&x7().board, 0.0).unwrap();
    let above = nib.translation.vector.z - board.surface_z_m();
    assert!(above > 0.1, "the nib {above} m above the board");
}
