#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The real-time paths allocate nothing: a counting global allocator watches them.

use fgil_core::blocks::controller::{ArmState, BilateralController};
use fgil_core::blocks::{ArmParams, Discretization, NnPid};
use fgil_core::nn::{KernelOptions, Lstm, Mlp, WeightFile};
use fgil_core::schedule::{Rates, SimClock};
use fgil_core::testing::{allocations, CountingAlloc};
use std::path::PathBuf;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn bilateral_and_pid_steps_do_not_allocate() {
    let c = BilateralController::new(ArmParams::from_profile(x7()), ArmParams::from_profile(x7()))
        .unwrap();
    let mut pid = NnPid::new(
        7,
        fgil_core::blocks::pid::PAPER_PID_GAINS,
        0.02,
        0.3,
        Discretization::Tustin,
    )
    .unwrap();
    let z = [0.0; 8];
    let (mut tl, mut tf) = ([0.0; 8], [0.0; 8]);
    let n = allocations(|| {
        for k in 0..1000 {
            let th = [k as f64 * 1e-3; 8];
            let l = ArmState {
                theta_rad: &th,
                omega_rad_s: &z,
                tau_res_nm: &z,
                tau_dis_nm: &z,
            };
            let f = ArmState {
                theta_rad: &z,
                omega_rad_s: &z,
                tau_res_nm: &z,
                tau_dis_nm: &z,
            };
            c.step(l, f, &mut tl, &mut tf).unwrap();
            pid.step(&th[..7], &z[..7], &z[..7], &th[..7]).unwrap();
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn network_batch_one_does_not_allocate() {
    let mut mlp = Mlp::from_file(
        WeightFile::read(fixture("nn_mlp.safetensors")).unwrap(),
        KernelOptions::default(),
    )
    .unwrap();
    let mut lstm = Lstm::from_file(
        WeightFile::read(fixture("nn_lstm.safetensors")).unwrap(),
        KernelOptions::default(),
    )
    .unwrap();
    let (x, mut y) = ([0.2f32; 35], [0.0f32; 42]);
    let n = allocations(|| {
        for _ in 0..200 {
            mlp.forward(&x, &mut y).unwrap();
            mlp.forward_normalized(&x, &mut y).unwrap();
            lstm.step(&x, &mut y).unwrap();
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the test itself: an allocation inside `allocations` must be counted.
    let n = allocations(|| drop(std::hint::black_box(vec![1u8; 64])));
    assert!(n >= 1);
}

fn runtime_with(model: &str, pid: bool) -> fgil_core::runtime::NnRuntime {
    use fgil_core::nn::PolicySpec;
    use fgil_core::runtime::{LowerLayer, NnRuntime, RuntimeParams};
    let lower = LowerLayer::load(
        fixture(model),
        &PolicySpec::from_profile(x7()),
        KernelOptions::default(),
    )
    .unwrap();
    let mut params = RuntimeParams::from_profile(x7(), vec![(-3.0, 3.0); 8]);
    if !pid {
        params.pid = None;
    }
    NnRuntime::new(params, lower, 8).unwrap()
}

/// An arm at rest at `theta`.
fn at_rest<'a>(theta: &'a [f64], zero: &'a [f64]) -> ArmState<'a> {
    ArmState {
        theta_rad: theta,
        omega_rad_s: zero,
        tau_res_nm: zero,
        tau_dis_nm: zero,
    }
}

fn recorded_upper() -> fgil_core::runtime::RecordedUpper {
    let theta: Vec<f64> = (0..400).map(|i| 0.001 * f64::from(i % 8 + i / 8)).collect();
    fgil_core::runtime::RecordedUpper::new(8, theta, vec![0.01; 400]).unwrap()
}

#[test]
fn the_nn_step_of_the_runtime_does_not_allocate() {
    for model in ["nn_mlp.safetensors", "nn_lstm.safetensors"] {
        let mut rt = runtime_with(model, true);
        let mut upper = recorded_upper();
        let (theta, zero) = ([0.1; 8], [0.0; 8]);
        let state = at_rest(&theta, &zero);
        rt.nn_step(0, state, &mut upper).unwrap(); // first step outside the count
        let n = allocations(|| {
            for k in 1..40 {
                rt.nn_step(k, state, &mut upper).unwrap();
            }
        });
        assert_eq!(n, 0, "{model}: {n} allocations in 39 NN steps");
        assert!(rt.fault().is_none());
    }
}

#[test]
fn the_lstm_carries_its_state_across_nn_steps_and_the_mlp_does_not() {
    let (theta, zero) = ([0.1; 8], [0.0; 8]);
    let state = at_rest(&theta, &zero);
    // A constant upper layer and a constant state: only internal memory can change the output.
    let mut upper =
        fgil_core::runtime::RecordedUpper::new(8, vec![0.2; 80], vec![0.0; 80]).unwrap();
    for (model, stateful) in [("nn_mlp.safetensors", false), ("nn_lstm.safetensors", true)] {
        let mut rt = runtime_with(model, false);
        let mut outs = Vec::new();
        for k in 0..5 {
            rt.nn_step(k, state, &mut upper).unwrap();
            outs.push(rt.command().tau_nm.to_vec());
        }
        let changed = outs.windows(2).skip(1).any(|w| w[0] != w[1]);
        assert_eq!(changed, stateful, "{model}: outputs {outs:?}");
    }
}

/// The arm's observers primed at `theta` (gravity compensated on the first tick).
fn primed_observer(theta: &[f64]) -> fgil_core::tick::ArmObserver {
    use fgil_core::tick::{ArmObserver, ObserverParams};
    let mut observer =
        ArmObserver::new(x7().robot().unwrap(), &ObserverParams::from_profile(x7())).unwrap();
    observer.update(theta).unwrap();
    let g = observer.gravity_nm().to_vec();
    observer.commit(&g);
    observer
}

fn inertia_plant(arms: usize) -> fgil_core::control_loop::InertiaPlant {
    fgil_core::control_loop::InertiaPlant::new(
        arms,
        &x7().ik_seed_rad(),
        &x7().per_axis(|a| a.nominal_inertia_kgm2),
        fgil_core::schedule::CONTROL_PERIOD_SECS,
    )
}

/// Limits no run of these model plants reaches: a model arm without gravity drifts under the
/// force-free law, and the fixture networks command anything; these tests count allocations
/// over whole runs. (The supervisor's own trip and brake: the test after them.)
fn unbounded() -> fgil_core::control_loop::SafetyLimits {
    fgil_core::control_loop::SafetyLimits {
        joint_limits_rad: vec![(-1e3, 1e3); 8],
        velocity_limit_rad_s: vec![1e6; 8],
        tracking_error_rad: vec![1e6; 8],
        command_tracking_error_rad: vec![1e6; 8],
        max_saturated_secs: 1.0, // more than every tick of the window: never
        saturation_window_secs: 1.0,
    }
}

/// Runs `looped` for 2000 ticks of `drive` on `plant`, counting allocations; the sink's
/// ticks and NN steps.
fn count_loop(
    looped: &mut fgil_core::control_loop::ControlLoop,
    plant: &mut fgil_core::control_loop::InertiaPlant,
    drive: &mut fgil_core::control_loop::Drive<'_>,
) -> (usize, fgil_core::control_loop::NullSink) {
    let mut sink = fgil_core::control_loop::NullSink::default();
    let (mut clock, stop) = (
        SimClock::default(),
        std::sync::atomic::AtomicBool::new(false),
    );
    let mut end = None;
    let n = allocations(|| {
        end = Some(
            looped
                .run(plant, drive, &mut sink, &mut clock, 2000, 250, &stop)
                .unwrap(),
        );
    });
    let end = end.unwrap();
    assert_eq!(end.ticks, 2000, "{:?}", end.fault.map(|f| f.to_string()));
    (n, sink)
}

/// A constant reference for playback.
struct Hold(Vec<f64>);

impl fgil_core::control_loop::TickReference for Hold {
    fn reference(&self, _k: u64, theta_rad: &mut [f64], omega_rad_s: &mut [f64]) {
        theta_rad.copy_from_slice(&self.0);
        omega_rad_s.fill(0.0);
    }
}

#[test]
fn playback_force_free_and_bilateral_loops_do_not_allocate() {
    use fgil_core::control_loop::{ControlLoop, Drive};
    use fgil_core::tick::ObserverParams;
    let q0 = x7().ik_seed_rad();
    let params = ArmParams::from_profile(x7());
    let hold = Hold(q0.clone());
    let friction = ObserverParams::from_profile(x7()).friction;
    let held = [
        (x7().locked()[0].0, 0.0),
        (x7().gripper_axis(), x7().grip_position()),
    ];
    let bilateral = BilateralController::new(params.clone(), params.clone()).unwrap();
    let drives = [
        Drive::Playback {
            reference: &hold,
            params: &params,
        },
        Drive::ForceFree {
            params: &params,
            friction: &friction,
            held: &held,
        },
        Drive::Bilateral {
            controller: &bilateral,
            leader_hold: Some((x7().gripper_axis(), x7().grip_position(), &params)),
        },
    ];
    for (i, mut drive) in drives.into_iter().enumerate() {
        let bilateral = i == 2;
        let mut looped = if bilateral {
            ControlLoop::with_leader(
                Rates::default(),
                primed_observer(&q0),
                primed_observer(&q0),
                unbounded(),
            )
        } else {
            ControlLoop::new(Rates::default(), primed_observer(&q0), unbounded())
        }
        .unwrap();
        let mut plant = inertia_plant(if bilateral { 2 } else { 1 });
        let (n, _) = count_loop(&mut looped, &mut plant, &mut drive);
        assert_eq!(n, 0, "mode {i}: the loop allocated {n} times in 2000 ticks");
    }
}

#[test]
fn the_whole_control_loop_does_not_allocate() {
    use fgil_core::blocks::controller::HybridController;
    use fgil_core::control_loop::{ControlLoop, Drive};
    let mut plant = inertia_plant(1);
    let mut looped = ControlLoop::new(
        Rates::default(),
        primed_observer(&x7().ik_seed_rad()),
        unbounded(),
    )
    .unwrap();
    let (mut rt, mut upper) = (runtime_with("nn_mlp.safetensors", true), recorded_upper());
    let controller = HybridController::new(ArmParams::from_profile(x7())).unwrap();
    let mut drive = Drive::Autonomous {
        runtime: &mut rt,
        upper: &mut upper,
        controller: &controller,
    };
    let (n, sink) = count_loop(&mut looped, &mut plant, &mut drive);
    assert_eq!(n, 0, "the loop allocated {n} times in 2000 ticks");
    assert_eq!((sink.ticks, sink.nn_steps), (2000, 200));
    assert_eq!(looped.stats().ticks, 2000);
}

#[test]
fn a_supervisor_fault_and_its_brake_do_not_allocate() {
    use fgil_core::control_loop::{ControlLoop, Drive, NullSink, SafetyLimits};
    use fgil_core::runtime::Fault;
    let q0 = x7().ik_seed_rad();
    let observer = primed_observer(&q0);
    let safety = SafetyLimits::from_profile(x7(), observer.joint_limits_rad());
    let mut looped = ControlLoop::new(Rates::default(), observer, safety).unwrap();
    let mut far = q0.clone();
    far[3] += 0.3; // 0.3 rad from where the arm stands: past the 0.1 rad tracking bound
    let (params, hold) = (ArmParams::from_profile(x7()), Hold(far));
    let mut drive = Drive::Playback {
        reference: &hold,
        params: &params,
    };
    let mut plant = inertia_plant(1);
    let (mut sink, mut clock) = (NullSink::default(), SimClock::default());
    let stop = std::sync::atomic::AtomicBool::new(false);
    let mut end = None;
    let n = allocations(|| {
        let r = looped.run(
            &mut plant, &mut drive, &mut sink, &mut clock, 2000, 250, &stop,
        );
        end = Some(r.unwrap());
    });
    assert_eq!(n, 0, "the trip and the brake allocated {n} times");
    let end = end.unwrap();
    assert!(
        matches!(
            end.fault,
            Some(Fault::Tracking {
                tick: 0,
                axis: 3,
                ..
            })
        ),
        "{:?}",
        end.fault
    );
    assert!(end.faulted && end.ticks == 250, "{end:?}");
}
