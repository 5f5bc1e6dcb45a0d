#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The driver against the emulated servos over a pseudo-terminal pair: bus operations, a whole
//! autonomous writing run at 500 Hz against the direct simulation, and injected faults.

use fgil_core::control_loop::{Plant, PlantFault};
use fgil_core::session::RunSettings;
use fgil_emu::emulator::{Backend, Faults, ServoTable};
use fgil_hw::bus::{Bus, BusError};
use fgil_hw::plant::{DriverParams, DxlPlant, OnStop};
use fgil_hw::table::addr;
use fgil_log::record::UpperRecord;
use serialport::TTYPort;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

mod common;
use common::*;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

#[test]
fn the_driver_speaks_to_the_emulated_servos() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(|_| Still, Faults::default(), stop.clone());
    let mut bus = Bus::new(port, TIMEOUT);
    for s in fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref()) {
        assert_eq!(bus.ping(s.id).unwrap().0, s.model.number(), "ID {}", s.id);
    }
    assert!(matches!(bus.ping(42), Err(BusError::Timeout { id: 42 })));
    bus.write(3, addr::TORQUE_ENABLE, &[1]).unwrap();
    let err = bus.write(3, addr::OPERATING_MODE, &[0]).unwrap_err();
    assert!(
        matches!(err, BusError::Servo { id: 3, code: 7, .. }),
        "EEPROM with torque on: {err}"
    );
    let ids = [2, 3, 4];
    bus.sync_write(&ids, addr::GOAL_CURRENT, 2, &[1, 0, 2, 0, 0xFF, 0xFF])
        .unwrap();
    let mut out = [0u8; 6];
    bus.sync_read(&ids, addr::GOAL_CURRENT, 2, &mut out)
        .unwrap();
    assert_eq!(out, [1, 0, 2, 0, 0xFF, 0xFF]);
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// The servos' Bus Watchdog, as the e-Manual has it: armed with the torque on, a servo that
/// hears nothing for longer stops (goal current 0), reads −1 there and refuses goal values
/// until 0 is written; a servo still spoken to, or with its torque off, does not trip.
#[test]
fn the_bus_watchdog_stops_a_servo_that_hears_nothing() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(|_| Still, Faults::default(), stop.clone());
    let mut bus = Bus::new(port, TIMEOUT);
    // armed last, so that no stall of this machine between the writes trips it early: 2 and 4
    // at 20 ms, 4 with its torque off; 3 at 100 ms, spoken to every 5 ms
    for (id, torque, dog) in [(2, 1, 1), (3, 1, 5), (4, 0, 1)] {
        bus.write(id, addr::GOAL_CURRENT, &[9, 0]).unwrap();
        bus.write(id, addr::TORQUE_ENABLE, &[torque]).unwrap();
        bus.write(id, addr::BUS_WATCHDOG, &[dog]).unwrap();
    }
    for _ in 0..20 {
        bus.write(3, addr::GOAL_CURRENT, &[9, 0]).unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let dog = |bus: &mut Bus<TTYPort>, id| {
        let mut b = [0u8; 1];
        bus.read(id, addr::BUS_WATCHDOG, &mut b).unwrap();
        b[0]
    };
    assert_eq!(dog(&mut bus, 2), 0xFF, "tripped");
    assert_eq!(
        (dog(&mut bus, 3), dog(&mut bus, 4)),
        (5, 1),
        "spoken to; torque off"
    );
    let mut goal = [0u8; 2];
    bus.read(2, addr::GOAL_CURRENT, &mut goal).unwrap();
    assert_eq!(goal, [0, 0], "stopped: no current");
    let err = bus.write(2, addr::GOAL_CURRENT, &[9, 0]).unwrap_err();
    assert!(
        matches!(err, BusError::Servo { id: 2, code: 4, .. }),
        "a locked goal value: {err}"
    );
    bus.write(2, 112, &[0; 4]).unwrap(); // Profile Velocity: not a goal value
    let refused = bus.write(2, addr::BUS_WATCHDOG, &[5]).unwrap_err(); // only 0 clears it
    assert!(
        matches!(refused, BusError::Servo { code: 4, .. }),
        "{refused}"
    );
    bus.write(2, addr::BUS_WATCHDOG, &[0]).unwrap();
    bus.write(2, addr::GOAL_CURRENT, &[9, 0]).unwrap();
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// A servo that shut down still answers, with the alert bit: `check` reads why, and a REBOOT
/// clears it (torque off, the error gone), after which the arm connects.
#[test]
fn a_shut_down_servo_is_reported_and_a_reboot_clears_it() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let shut = |tables: &mut [ServoTable]| {
        tables[3].put(addr::HARDWARE_ERROR_STATUS, &[0x24]); // overheating and overload
        at_seed(tables)
    };
    let (port, emu) = serve(shut, Faults::default(), stop.clone());
    let mut bus = Bus::new(port, TIMEOUT);
    let reports = fgil_hw::plant::check(
        &mut bus,
        &fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref()),
    );
    let errors: Vec<Option<u8>> = reports.iter().map(|r| r.hardware_error).collect();
    assert_eq!(errors[3], Some(0x24));
    assert!(errors
        .iter()
        .enumerate()
        .all(|(i, e)| i == 3 || e.is_none()));
    assert!(reports.iter().all(|r| r.ok() && r.temperature_c.is_some()));
    bus.reboot(5).unwrap();
    let again = fgil_hw::plant::check(
        &mut bus,
        &fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref()),
    );
    assert!(again.iter().all(|r| r.hardware_error.is_none()));
    let robot = x7().robot().unwrap();
    let params = DriverParams::from_profile(x7(), &robot);
    DxlPlant::connect(bus, params, robot).unwrap();
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// A driver that falls silent with the torque on (a killed process): the Bus Watchdog the
/// driver armed at enable (100 ms) stops every servo.
#[test]
fn a_driver_that_falls_silent_is_stopped_by_the_servos() {
    let _one = serial();
    let robot = x7().robot().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(at_seed, Faults::default(), stop.clone());
    let params = DriverParams::from_profile(x7(), &robot);
    let silence = Duration::from_millis(20 * u64::from(params.bus_watchdog_20ms) + 150);
    let mut plant = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap();
    plant.enable().unwrap();
    // through the torque ramp: the goal currents are well off zero when it falls silent
    write_ticks(&mut plant, 100, 0.5);
    std::thread::sleep(silence);
    stop.store(true, Ordering::Relaxed);
    let emu = emu.join().unwrap();
    assert!(emu
        .servos
        .iter()
        .all(|t| t.torque_on() && t.watchdog_tripped()));
    assert!(
        emu.servos.iter().all(|t| t.i16_at(addr::GOAL_CURRENT) == 0),
        "no drive"
    );
    drop(plant); // to a bus nobody serves: best effort, as on a real one
}

#[test]
fn a_run_over_the_bus_draws_what_the_simulation_draws() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let (out, drawn, log) = hw_run(tmp.path(), &upper, Faults::default());
    let out = out.unwrap();
    assert!(
        out.end.plant_fault.is_none() && !out.end.faulted,
        "{:?}",
        out.end
    );
    // the direct simulation of the same run
    let req = fgil_study::runs::RunRequest {
        profile: x7().clone(),
        upper: upper.clone(),
        height_m: 0.0,
        driver: fgil_study::runs::DriverSpec::Network {
            model: Path::new(ROOT).join("assets/models/mlp/mlp.safetensors"),
        },
        settings: RunSettings::paper(),
        weights: Default::default(),
        seed: 0,
        out_dir: tmp.path().join("direct"),
        log_timing: false,
    };
    let direct = fgil_study::runs::run(&req, None, &AtomicBool::new(false)).unwrap();
    let direct_ink = fgil_log::read::read_ink(&direct.mcap).unwrap();
    let direct_uv = direct_ink.board_points().unwrap();
    let m = fgil_study::metrics::compare(&drawn, &direct_uv, fgil_sim::board::NIB_WIDTH_M);
    let (mean, std) = out.stats.period_mean_std_secs().unwrap();
    eprintln!(
        "over the bus vs direct: IoU {:.3}, Chamfer {:.3} mm; period {:.3} ± {:.3} ms, max {:.3} ms, {} of {} missed",
        m.iou,
        m.chamfer_mm.unwrap_or(f64::NAN),
        mean * 1e3,
        std * 1e3,
        out.stats.max_period_secs * 1e3,
        out.stats.missed,
        out.stats.ticks
    );
    // Scored as the simulator scores a run, against the teaching: the two runs differ by the
    // hardware's torque ramp and its start — the arm lowered to the start pose by its servos'
    // position control, from above, where the simulator starts it there at rest (a period
    // more or less before the first tick moved the pixel-for-pixel IoU between them by 0.13)
    // — not by how well they write: the bus run must overlap the direct one and write no
    // worse than its margins (it once wrote better, IoU 0.239 / Chamfer 1.48 mm against
    // 0.175 / 1.92; measured at 199a9cf on an idle machine it writes worse, IoU 0.12 /
    // Chamfer 2.11-2.18 mm, within 0.04-0.11 mm of the bound: unexplained, not widened).
    let record = UpperRecord::read(&upper, x7()).unwrap();
    let hw = fgil_study::metrics::compare(&drawn, &record.ink_uv_m, record.nib_width_m);
    let sim = &direct.summary.drawing;
    eprintln!(
        "against the teaching: over the bus IoU {:.3}, Chamfer {:.3} mm; direct IoU {:.3}, Chamfer {:.3} mm",
        hw.iou,
        hw.chamfer_mm.unwrap_or(f64::NAN),
        sim.iou,
        sim.chamfer_mm.unwrap_or(f64::NAN)
    );
    // (no pixel overlap asserted: the start runs on the wall clock, and under load it moved
    // the overlap with the direct run from 0.41 to 0.26 while the bus run wrote better)
    // How well the bus run writes depends on the loop keeping its 2 ms period: with both
    // cores busy it missed 145 of 1836 periods once and its Chamfer rose from 1.48 to 2.19 mm.
    // A run that missed more than 2 % of its periods measures the machine, not the driver:
    // its writing is not compared (the rest is still checked).
    let missed_share = out.stats.missed as f64 / out.stats.ticks.max(1) as f64;
    if missed_share <= 0.02 {
        assert!(hw.iou > sim.iou - 0.1, "IoU {} vs {}", hw.iou, sim.iou);
        let (c_hw, c_sim) = (hw.chamfer_mm.unwrap(), sim.chamfer_mm.unwrap());
        assert!(c_hw < c_sim + 0.3, "Chamfer {c_hw} vs {c_sim} mm");
    } else {
        eprintln!(
            "the loop missed {:.1} % of its periods: the writing is not compared",
            100.0 * missed_share
        );
    }
    let t = fgil_log::read::read_trial(&log, Default::default()).unwrap();
    assert!(
        t.columns["nn_cmd_theta_rad"].rows() > 10,
        "the NN steps are logged"
    );
}

#[test]
fn a_servo_that_stops_answering_trips_the_watchdog() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let faults = Faults {
        silent: Some(5),
        from_step: 300,
        ..Default::default()
    };
    let (out, _, log) = hw_run(tmp.path(), &upper, faults);
    // the others' torque goes off; the silent one cannot confirm it, and the error says so
    let e = out.unwrap_err();
    assert!(
        e.contains("NOT confirmed by servo IDs [5]")
            && e.contains("axis 3: the link to the hardware failed"),
        "{e}"
    );
    fgil_log::read::read_trial(&log, Default::default()).unwrap();
}

/// A servo that shuts down (overload) mid-run: the run stops on an actuator fault whose code
/// is the servo's Hardware Error Status, read back over the bus, and the log names it.
#[test]
fn a_servo_that_shuts_down_is_named_with_its_hardware_error() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let faults = Faults {
        shutdown: Some((5, 0x20)),
        from_step: 300,
        ..Default::default()
    };
    let (out, _, log) = hw_run(tmp.path(), &upper, faults);
    let fault = out.unwrap().end.plant_fault.unwrap();
    assert_eq!(
        fault,
        PlantFault::Actuator {
            axis: 3,
            code: 0x20
        }
    );
    let said = fgil_hw::plant::describe_fault(&fault);
    assert!(said.ends_with("(overload)"), "{said}");
    let t = fgil_log::read::read_trial(&log, Default::default()).unwrap();
    assert!(t.events.iter().any(|(_, e)| e == &said), "{:?}", t.events);
}

#[test]
fn corrupted_answers_trip_it_and_a_dropped_one_does_not() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let (out, _, _) = hw_run(
        tmp.path(),
        &upper,
        Faults {
            corrupt_every: 2,
            from_step: 300,
            ..Default::default()
        },
    );
    // a bus that loses every other answer cannot hand the arm to the servos' position
    // control: the torque goes off, and the error says after what
    let e = out.unwrap_err();
    assert!(
        e.contains("could not be held by its servos after axis 1: the link to the hardware failed")
            && e.ends_with("its torque is off"),
        "{e}"
    );
    let (out, _, log) = hw_run(
        tmp.path(),
        &upper,
        Faults {
            drop_every: 997,
            from_step: 1,
            ..Default::default()
        },
    );
    let end = out.unwrap().end;
    assert!(end.plant_fault.is_none(), "{end:?}");
    fgil_log::read::read_trial(&log, Default::default()).unwrap();
}

#[test]
fn a_slow_bus_misses_deadlines_and_stops() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let (out, _, _) = hw_run(
        tmp.path(),
        &upper,
        Faults {
            delay: Duration::from_micros(900),
            from_step: 300,
            ..Default::default()
        },
    );
    let end = out.unwrap().end;
    assert!(
        matches!(end.plant_fault, Some(PlantFault::Deadline { .. })),
        "{end:?}"
    );
}

/// A servo set up otherwise than the driver's numbers assume is refused at connect; a driver
/// dropped with the torque on (an error, a panic) turns it off.
#[test]
fn a_misconfigured_servo_is_refused_and_a_dropped_driver_holds_the_arm() {
    let _one = serial();
    let robot = x7().robot().unwrap();
    for (address, value, want) in [
        (addr::DRIVE_MODE, 1u8, "reverses the direction"),
        (addr::DRIVE_MODE, 0x08, "Torque On by Goal Update"),
        (addr::DRIVE_MODE, 0x04, "time-based profile"),
        (addr::FIRMWARE_VERSION, 37, "firmware v37"),
        (addr::RETURN_DELAY_TIME, 250, "Return Delay Time 250"),
        (
            addr::HARDWARE_ERROR_STATUS,
            0x20,
            "shut down: overload; reboot it",
        ),
    ] {
        let stop = Arc::new(AtomicBool::new(false));
        let (port, emu) = serve(
            move |tables: &mut [ServoTable]| {
                tables[3].put(address, &[value]);
                Still
            },
            Faults::default(),
            stop.clone(),
        );
        let bus = Bus::new(port, TIMEOUT);
        let e = DxlPlant::connect(bus, DriverParams::from_profile(x7(), &robot), robot.clone())
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("servo ID 5") && e.contains(want), "{e}");
        stop.store(true, Ordering::Relaxed);
        emu.join().unwrap();
    }
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(at_seed, Faults::default(), stop.clone());
    let mut plant = DxlPlant::connect(
        Bus::new(port, TIMEOUT),
        DriverParams::from_profile(x7(), &robot),
        robot.clone(),
    )
    .unwrap();
    plant.enable().unwrap();
    drop(plant); // an error, a panic: the servos' position control holds the arm
    stop.store(true, Ordering::Relaxed);
    let emu = emu.join().unwrap();
    let held = |t: &ServoTable| {
        t.torque_on() && t.bytes[usize::from(addr::OPERATING_MODE)] == fgil_hw::table::POSITION_MODE
    };
    assert!(emu.servos.iter().all(held), "held after the drop");
    assert!(
        emu.servos
            .iter()
            .all(|t| t.bytes[usize::from(addr::BUS_WATCHDOG)] == 0),
        "watchdog off: the servos hold without the host"
    );
    // limp only when asked
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(at_seed, Faults::default(), stop.clone());
    let params = DriverParams {
        on_stop: OnStop::Limp,
        ..DriverParams::from_profile(x7(), &robot)
    };
    let mut plant = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap();
    plant.enable().unwrap();
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    assert!(
        emu.join().unwrap().servos.iter().all(|t| !t.torque_on()),
        "limp"
    );
}

/// The safety supervisor on the arm (issue 23): a record whose J4 ramps 0.3 rad in 20 ms
/// (within a record's per-tick bound) is more than the arm follows; the tracking guard stops
/// the playback at the ramp, names the axis, the arm brakes for the brake time and the log
/// says why.
#[test]
fn a_playback_the_arm_cannot_follow_is_stopped_by_the_tracking_guard() {
    use fgil_core::runtime::Fault;
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let mut record = UpperRecord::read(&upper, x7()).unwrap();
    let (n, axis, from) = (x7().n_axes(), 3, 300);
    for k in from..record.ticks() {
        record.theta_rad[k * n + axis] += 0.3 * ((k - from) as f64 / 10.0).min(1.0);
    }
    let log_path = tmp.path().join("runaway.mcap");
    let (out, _, closed) = run_record_into(&upper, &record, None, Faults::default(), &log_path);
    closed.unwrap();
    let end = out.unwrap().end;
    let Some(Fault::Tracking { tick, axis: 3, .. }) = end.fault else {
        panic!("{:?}", end.fault);
    };
    assert!(
        (from as u64..from as u64 + 10).contains(&tick),
        "tick {tick}"
    );
    let brake = RunSettings::ticks_of(RunSettings::BRAKE_SECS, 0.002);
    assert!(end.faulted && end.ticks == tick + brake, "{end:?}");
    let events = fgil_log::read::read_trial(&log_path, Default::default())
        .unwrap()
        .events;
    assert!(
        events.iter().any(|(_, e)| e.contains("tracking guard")),
        "{events:?}"
    );
}

/// Issue 23: the driver trusted the URDF's limits, wider than the arm's own (J1 ±170° where
/// RT's servos are set to ±157°, J4 2.4° past its 0° stop) and never read the Current Limit.
/// It reads each servo's Min/Max Position Limit, Current Limit and Velocity Limit at connect,
/// takes the tighter, and no goal exceeds the Current Limit.
#[test]
fn the_servos_own_limits_bound_the_driver_and_every_goal() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let lowered = |t: &mut [ServoTable]| {
        t[4].put(addr::CURRENT_LIMIT, &300u16.to_le_bytes()); // J5: 0.81 A
        at_seed(t);
        LargestGoals(vec![0; t.len()])
    };
    let (port, emu) = serve(lowered, Faults::default(), stop.clone());
    let robot = x7().robot().unwrap();
    let urdf_j1 = robot.joints()[0].upper;
    let params = DriverParams {
        on_stop: OnStop::Limp, // an arm that cannot move (this backend) cannot be lifted
        ..DriverParams::from_profile(x7(), &robot)
    };
    let mut plant = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap();
    let l = plant.limits();
    let deg = |d: f64| d.to_radians();
    assert!(
        urdf_j1 > deg(160.0),
        "the URDF's J1 is the wider one: {urdf_j1}"
    );
    assert!(
        (l.joint_limits_rad[0].1 - deg(157.0)).abs() < 2e-3,
        "{:?}",
        l.joint_limits_rad[0]
    );
    assert!(
        l.joint_limits_rad[3].1 <= 1e-12,
        "J4 stops at 0: {:?}",
        l.joint_limits_rad[3]
    );
    let j5_nm = 300.0 * 2.69e-3 * 1.783 * 1.3;
    assert!(
        (l.tau_max_nm[4] - j5_nm).abs() < 1e-9,
        "{}",
        l.tau_max_nm[4]
    );
    let j2_rad_s = 128.0 * 0.229 * std::f64::consts::TAU / 60.0;
    assert!((l.velocity_limit_rad_s[1] - j2_rad_s).abs() < 1e-9);
    plant.enable().unwrap();
    // past the 0.5 s torque ramp: the clamp, not the ramp, bounds the goals
    write_ticks(&mut plant, 400, 10.0);
    plant.halt().unwrap();
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    let largest = emu.join().unwrap().backend().0.clone();
    assert_eq!(
        largest[4], 300,
        "J5 at its Current Limit, not beyond: {largest:?}"
    );
    assert_eq!(
        largest[0], 526,
        "J1 at the lab's clamp (below its 1193): {largest:?}"
    );
}

/// A backend that stands still and keeps each servo's largest |Goal Current| of any period.
struct LargestGoals(Vec<u16>);

impl Backend for LargestGoals {
    fn step(&mut self, servos: &mut [ServoTable], _drive_nm: &[f64]) -> Result<(), String> {
        for (m, t) in self.0.iter_mut().zip(servos.iter()) {
            // a goal current drives in current mode only (a mode switch sets it to the limit)
            let mode = t.bytes[usize::from(addr::OPERATING_MODE)];
            if t.torque_on() && mode == fgil_hw::table::CURRENT_MODE {
                *m = (*m).max(t.i16_at(addr::GOAL_CURRENT).unsigned_abs());
            }
        }
        Ok(())
    }
}

/// The emulated servos are the e-Manual's: their factory limits (with RT's position limits on
/// the CRANE-X7), Baud Rate 3 Mbps, Shutdown 52; a Goal Current beyond the Current Limit is
/// refused with a data range error and the old goal stays.
#[test]
fn the_emulated_servos_have_the_e_manual_s_table_and_refuse_goals_beyond_the_current_limit() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(|_| Still, Faults::default(), stop.clone());
    let mut bus = Bus::new(port, TIMEOUT);
    let read = |bus: &mut Bus<TTYPort>, id: u8, a: u16, n: usize| {
        let mut b = [0u8; 4];
        bus.read(id, a, &mut b[..n]).unwrap();
        i32::from_le_bytes(b)
    };
    assert_eq!(read(&mut bus, 2, addr::CURRENT_LIMIT, 2), 1193); // XM430-W350
    assert_eq!(read(&mut bus, 3, addr::CURRENT_LIMIT, 2), 2047); // XM540-W270
    assert_eq!(read(&mut bus, 2, addr::VELOCITY_LIMIT, 4), 350);
    assert_eq!(read(&mut bus, 3, addr::VELOCITY_LIMIT, 4), 128);
    assert_eq!(read(&mut bus, 5, addr::MIN_POSITION_LIMIT, 4), 228); // J4, RT's
    assert_eq!(read(&mut bus, 5, addr::MAX_POSITION_LIMIT, 4), 2048);
    assert_eq!(read(&mut bus, 2, addr::BAUD_RATE, 1), 5);
    assert_eq!(read(&mut bus, 2, addr::SHUTDOWN, 1), 52);
    bus.write(2, addr::GOAL_CURRENT, &100i16.to_le_bytes())
        .unwrap();
    let err = bus
        .write(2, addr::GOAL_CURRENT, &(-1194i16).to_le_bytes())
        .unwrap_err();
    assert!(
        matches!(err, BusError::Servo { id: 2, code: 4, .. }),
        "{err}"
    );
    assert_eq!(
        read(&mut bus, 2, addr::GOAL_CURRENT, 2),
        100,
        "the old goal stays"
    );
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// A servo whose own position limits leave nothing of the driver's range is refused, named.
#[test]
fn a_servo_whose_own_range_leaves_nothing_is_refused() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let shut = |t: &mut [ServoTable]| {
        t[6].put(addr::MIN_POSITION_LIMIT, &2048i32.to_le_bytes()); // J7: 0 … 0
        t[6].put(addr::MAX_POSITION_LIMIT, &2048i32.to_le_bytes());
        at_seed(t)
    };
    let (port, emu) = serve(shut, Faults::default(), stop.clone());
    let robot = x7().robot().unwrap();
    let e = DxlPlant::connect(
        Bus::new(port, TIMEOUT),
        DriverParams::from_profile(x7(), &robot),
        robot,
    )
    .err()
    .map(|e| e.to_string())
    .unwrap_or_default();
    assert!(e.contains("servo ID 8") && e.contains("own limits"), "{e}");
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// Issue 23: a change of Operating Mode sets Goal Current to the Current Limit (e-Manual), and
/// the driver zeroed it with one unanswered sync write before the torque came on. Now each
/// servo's zero is acknowledged and read back: a servo that refuses it (here, its goal values
/// locked, as a tripped Bus Watchdog locks them) stops the start with the torque off, where
/// it would have driven its Current Limit.
#[test]
fn goals_are_zeroed_and_confirmed_before_the_torque_comes_on() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let locked = Faults {
        locked_goals: Some(4), // J3
        ..Faults::default()
    };
    let (port, emu) = serve(at_seed, locked, stop.clone());
    let robot = x7().robot().unwrap();
    let mut plant = DxlPlant::connect(
        Bus::new(port, TIMEOUT),
        DriverParams::from_profile(x7(), &robot),
        robot,
    )
    .unwrap();
    let e = plant
        .enable()
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    assert!(e.contains("servo ID 4"), "{e}");
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    let emu = emu.join().unwrap();
    assert!(
        emu.servos.iter().all(|t| !t.torque_on()),
        "the torque never came on"
    );
    let limit = emu.servos[2].i16_at(addr::CURRENT_LIMIT);
    assert_eq!(
        emu.servos[2].i16_at(addr::GOAL_CURRENT),
        limit,
        "the mode switch's goal"
    );
    // and where every servo takes it: the first goal a period runs is the gravity torque
    // where the arm stands (written at once after the torque came on, so that the arm does
    // not hang on nothing until the loop's first write), never the mode switch's
    let stop = Arc::new(AtomicBool::new(false));
    let (port, emu) = serve(
        |t| {
            at_seed(t);
            LargestGoals(vec![0; t.len()])
        },
        Faults::default(),
        stop.clone(),
    );
    let robot = x7().robot().unwrap();
    let g = robot.gravity_torques(&x7().ik_seed_rad()).unwrap();
    let params = DriverParams::from_profile(x7(), &robot);
    let want: Vec<u16> = (fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref())
        .iter()
        .zip(&g)
        .zip(&params.tau_max_nm))
    .map(|((s, g), t)| s.current_raw(*g, *t).unsigned_abs())
    .collect();
    let mut plant = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap();
    plant.enable().unwrap();
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    let largest = emu.join().unwrap().backend().0.clone();
    assert_eq!(largest, want, "the gravity torque, not the Current Limit");
}

/// A Homing Offset is a calibration, not a fault: Present Position includes it, and the
/// driver's zero is where Present Position reads 2048 (issue 23: refusing it with "set it to
/// 0" would have moved a calibrated joint's zero).
#[test]
fn a_homing_offset_is_accepted() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let offset = |t: &mut [ServoTable]| {
        t[3].put(addr::HOMING_OFFSET, &(-37i32).to_le_bytes());
        at_seed(t)
    };
    let (port, emu) = serve(offset, Faults::default(), stop.clone());
    let robot = x7().robot().unwrap();
    let plant = DxlPlant::connect(
        Bus::new(port, TIMEOUT),
        DriverParams::from_profile(x7(), &robot),
        robot,
    );
    assert!(plant.is_ok(), "{:?}", plant.err().map(|e| e.to_string()));
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    emu.join().unwrap();
}

/// An FTDI adapter's default latency timer (16 ms: every answer that late) cannot carry a
/// 500 Hz loop and would leave the arm limp for tens of milliseconds at every mode switch:
/// refused at connect, the udev rule named (it sets 1 ms, which passes).
#[test]
fn the_usb_adapter_s_default_latency_is_refused_at_connect() {
    let _one = serial();
    let robot = x7().robot().unwrap();
    for (ms, refused) in [(16, true), (1, false)] {
        let stop = Arc::new(AtomicBool::new(false));
        let faults = Faults {
            usb_latency: Duration::from_millis(ms),
            ..Default::default()
        };
        let (port, emu) = serve(at_seed, faults, stop.clone());
        let params = DriverParams::from_profile(x7(), &robot);
        let got = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot.clone());
        stop.store(true, Ordering::Relaxed);
        let said = got.err().map(|e| e.to_string()).unwrap_or_default();
        assert_eq!(said.contains("latency timer"), refused, "{ms} ms: {said}");
        emu.join().unwrap();
    }
}

/// A backend that stands still and keeps what J1's servo drives, period by period.
struct Driven(Vec<f64>);

impl Backend for Driven {
    fn step(&mut self, _servos: &mut [ServoTable], drive_nm: &[f64]) -> Result<(), String> {
        self.0.push(drive_nm[0]);
        Ok(())
    }
}

/// The emulated current loop as a first-order lag: a torque asked for at once flows as
/// 1 − e^(−t/τ) of it (τ = 10 ms: 63 % after five 2 ms periods).
#[test]
fn the_servos_current_loop_lags_as_a_first_order_loop() {
    let _one = serial();
    let stop = Arc::new(AtomicBool::new(false));
    let faults = Faults {
        current_lag: Duration::from_millis(10),
        ..Default::default()
    };
    let standing = |t: &mut [ServoTable]| {
        at_seed(t);
        Driven(Vec::new())
    };
    let (port, emu) = serve(standing, faults, stop.clone());
    let robot = x7().robot().unwrap();
    let params = DriverParams {
        on_stop: OnStop::Limp,
        ramp_secs: 0.0,
        ..DriverParams::from_profile(x7(), &robot)
    };
    let mut plant = DxlPlant::connect(Bus::new(port, TIMEOUT), params, robot).unwrap();
    plant.enable().unwrap();
    write_ticks(&mut plant, 20, 0.5);
    plant.halt().unwrap();
    drop(plant);
    stop.store(true, Ordering::Relaxed);
    let driven = emu.join().unwrap().backend().0.clone();
    let first = driven.iter().position(|&d| d > 0.0).unwrap();
    let asked = fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref())[0].torque_nm(
        fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref())[0]
            .current_raw(0.5, f64::INFINITY),
    );
    let share = |k: usize| driven[first + k] / asked;
    let want = |k: usize| 1.0 - (-(k as f64 + 1.0) * 0.002 / 0.010).exp();
    for k in [0, 4, 14] {
        assert!(
            (share(k) - want(k)).abs() < 1e-9,
            "period {k}: {} vs {}",
            share(k),
            want(k)
        );
    }
}
