#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The second arm, the OpenMANIPULATOR-X, driven over the emulated bus through its profile's
//! servo map alone: IDs 11–15, a prismatic gripper behind its linkage (metres and newtons on
//! the joint side, pulses and mA on the bus), the same driver and loop as the CRANE-X7's.

use fgil_core::robot::Profile;
use fgil_emu::emulator::Faults;
use fgil_hw::bus::Bus;
use fgil_hw::table::{addr, POSITION_MODE};
use fgil_log::record::UpperRecord;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

mod common;
use common::*;

fn omx() -> Profile {
    Profile::builtin("open_manipulator_x").unwrap()
}

/// Every servo of the map answers with its model; the gripper's present position, read
/// through the linkage, is the opening the simulated arm stands at (m, not rad).
#[test]
fn the_driver_finds_the_second_arm_s_servos_and_reads_the_gripper_in_metres() {
    let _one = serial();
    let tmp = tempfile::tempdir().unwrap();
    let line = teach_shape_on(&omx(), tmp.path(), "line-1");
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve_on(
        omx(),
        sim_backend_on(omx(), &line),
        Faults::default(),
        stop.clone(),
    );
    let mut bus = Bus::new(port, TIMEOUT);
    let map = fgil_hw::table::servo_map(&omx());
    assert_eq!(
        map.iter().map(|s| s.id).collect::<Vec<_>>(),
        [11, 12, 13, 14, 15]
    );
    for s in &map {
        assert_eq!(bus.ping(s.id).unwrap().0, s.model.number(), "ID {}", s.id);
    }
    let mut raw = [0u8; 4];
    bus.read(15, addr::PRESENT_POSITION, &mut raw).unwrap();
    let raw = i32::from_le_bytes(raw);
    // the grip, 3 mm closed, by ROBOTIS's humble mapping (servo -1.52 rad at 0.019 m, 0.92
    // rad at -0.010 m): servo (0.019 + 0.003) / 0.011885 - 1.52 = 0.3311 rad, pulse 2264
    assert!((raw - 2264).abs() <= 1, "raw {raw}");
    let opening_m = map[4].angle_rad(raw);
    assert!(
        (opening_m - omx().grip_position()).abs() < 5e-5,
        "{opening_m} m"
    );
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// A playback of the second arm's teaching over the bus writes what the teaching wrote; its
/// stop leaves the arm to the servos' position control, and a second after the host has gone
/// the nib stands still above the board.
#[test]
fn a_playback_over_the_bus_writes_on_the_second_arm_and_its_stop_holds_it() {
    let tmp = tempfile::tempdir().unwrap();
    let line = teach_shape_on(&omx(), tmp.path(), "line-1");
    let record = UpperRecord::read(&line, &omx()).unwrap();
    let after = After {
        on_stop: None,                        // the profile's default stop
        silence: Duration::from_millis(1500), // the host silent, the arm on its servos
    };
    let log_path = tmp.path().join("omx.mcap");
    let run = run_record_on(
        &omx(),
        (&line, &record),
        None,
        Faults::default(),
        &log_path,
        after,
    );
    let (out, emu, closed) = run;
    closed.unwrap();
    let end = out.unwrap().end;
    assert!(
        end.fault.is_none() && end.plant_fault.is_none() && !end.faulted,
        "{end:?}"
    );
    let drawn = &emu.backend().drawn_uv_m;
    let m = fgil_study::metrics::compare(drawn, &record.ink_uv_m, record.nib_width_m);
    let h = &emu.backend().nib_above_board_m;
    let last = &h[h.len().saturating_sub(250)..]; // the last 0.5 s
    let (lo, hi) = last
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &z| {
            (lo.min(z), hi.max(z))
        });
    eprintln!(
        "second arm over the bus: IoU {:.3}, Chamfer {:.3} mm against its teaching, {} ink steps; held {:.1}..{:.1} mm above the board",
        m.iou,
        m.chamfer_mm.unwrap_or(f64::NAN),
        drawn.len(),
        lo * 1e3,
        hi * 1e3
    );
    assert!(m.iou > 0.3, "IoU {}", m.iou);
    let held = |t: &fgil_emu::emulator::ServoTable| {
        t.torque_on() && t.bytes[usize::from(addr::OPERATING_MODE)] == POSITION_MODE
    };
    assert!(emu.servos.iter().all(held));
    assert!(lo > 0.005, "lifted off the board: {lo} m");
    assert!(hi - lo < 1e-3, "held still: {lo}..{hi} m");
}
