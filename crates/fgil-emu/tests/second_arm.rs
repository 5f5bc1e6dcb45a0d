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
    let opening_m = map[4].angle_rad(i32::from_le_bytes(raw));
    // one pulse of the gripper's servo is 18 µm of opening
    assert!(
        (opening_m - omx().grip_position()).abs() < 5e-5,
        "{opening_m} m"
    );
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// A playback of the second arm's teaching over the bus writes what the teaching wrote, and
/// its stop leaves the arm held by the servos' position control (torque on, the nib still).
#[test]
fn a_playback_over_the_bus_writes_on_the_second_arm_and_its_stop_holds_it() {
    let tmp = tempfile::tempdir().unwrap();
    let line = teach_shape_on(&omx(), tmp.path(), "line-1");
    let record = UpperRecord::read(&line, &omx()).unwrap();
    let log_path = tmp.path().join("omx.mcap");
    let (out, emu, closed) =
        run_record_on(&omx(), (&line, &record), None, Faults::default(), &log_path);
    closed.unwrap();
    let end = out.unwrap().end;
    assert!(
        end.fault.is_none() && end.plant_fault.is_none() && !end.faulted,
        "{end:?}"
    );
    let drawn = &emu.backend().drawn_uv_m;
    let m = fgil_study::metrics::compare(drawn, &record.ink_uv_m, record.nib_width_m);
    eprintln!(
        "second arm over the bus: IoU {:.3}, Chamfer {:.3} mm against its teaching, {} ink steps",
        m.iou,
        m.chamfer_mm.unwrap_or(f64::NAN),
        drawn.len()
    );
    assert!(m.iou > 0.3, "IoU {}", m.iou);
    let held = |t: &fgil_emu::emulator::ServoTable| {
        t.torque_on() && t.bytes[usize::from(addr::OPERATING_MODE)] == POSITION_MODE
    };
    assert!(emu.servos.iter().all(held));
    let h = &emu.backend().nib_above_board_m;
    assert!(
        h.last().is_some_and(|&z| z > 0.005),
        "the pen lifted: {:?}",
        h.last()
    );
}
