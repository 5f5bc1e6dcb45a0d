//! A trial: the follower (and, in teleoperation, the leader) under their controllers at 2 ms,
//! the operator's hand, the board, logged tick by tick.
//!
//! Per tick `k` (`t_k = k·dt`):
//! 1. encoders → [`ArmObserver::update`] (θ, θ̇, τ^res, τ̂^dis) for each arm;
//! 2. controller: 4-channel bilateral (teleoperation) or force-free control (direct teaching:
//!    `τ = ĝ(θ) + D θ̇`, locked twist joint and gripper held by position loops;
//!    `fgil_core::blocks::controller::force_free_law`, run by fgil-core's control loop);
//! 3. the plant applies saturated torques, the hand's wrench, the nib's contact force; rapier
//!    steps; 4. the log gets the tick.
//!
//! The loop is fgil-core's (`control_loop::ControlLoop`); this module configures it: the
//! simulated arms as a `SimArmPlant`, the mode as a `Drive`, the log as a `TeachSink`.

use crate::arm::Arm;
use crate::board::BoardParams;
use crate::error::{SimError, SimResult};
use crate::frames::{board_to_world, start_angles};
use crate::operator::{OperatorParams, Plan, Variation};
use crate::plant::{physics_world, ArmBodies, PlantParams};
use crate::sim_plant::{Hand, SimArmPlant};
use crate::teach_sink::TeachSink;
use crate::trial_summary::TrialSummary;
use fgil_core::blocks::controller::{ArmParams, BilateralController};
use fgil_core::control_loop::{ControlLoop, Drive, SafetyLimits, FOLLOWER, LEADER};
use fgil_core::robot::{Profile, Robot};
use fgil_core::schedule::CONTROL_PERIOD_SECS;
use fgil_core::schedule::{Rates, SimClock};
use fgil_core::session::RunSettings;
use fgil_core::tick::{ArmObserver, ObserverParams};
use fgil_font::Stroke;
use fgil_log::TrialLog;
use std::sync::atomic::AtomicBool;

/// How the demonstration is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Operator on the leader, 4-channel control to the follower with the pen.
    Bilateral,
    /// Operator on the follower itself, under force-free control.
    DirectTeaching,
}

/// Everything a trial needs.
#[derive(Debug, Clone)]
pub struct TrialSpec {
    /// The arm (both arms of a teleoperation are the same arm).
    pub profile: Profile,
    /// Mode.
    pub mode: Mode,
    /// Strokes in board coordinates (u right, v away from the robot) [m].
    pub strokes: Vec<Stroke>,
    /// Board.
    pub board: BoardParams,
    /// Operator.
    pub operator: OperatorParams,
    /// Human variation.
    pub variation: Variation,
    /// Log the wall-clock tick timing (makes the file differ run to run).
    pub log_timing: bool,
    /// The simulated arm(s).
    pub plant: PlantParams,
}

/// A trial checked and planned, ready to run: everything that can fail on bad input has.
pub struct Prepared {
    robot: Robot,
    plan: Plan,
    q0: Vec<f64>,
}

/// Plans the operator's motion and solves the start pose; errors here mean bad input.
pub fn prepare(spec: &TrialSpec) -> SimResult<Prepared> {
    let robot = spec.profile.robot()?;
    let plan = Plan::new(
        &spec.strokes,
        &spec.operator,
        &spec.variation,
        CONTROL_PERIOD_SECS,
    );
    let first = plan
        .targets
        .first()
        .ok_or_else(|| SimError::Config("nothing to write".into()))?;
    let q0 = start_angles(
        &spec.profile,
        &robot,
        &board_to_world(&spec.board, first.uvz_m),
    )?;
    let reach_m = spec.profile.board.reach_m;
    for t in &plan.targets {
        let p = board_to_world(&spec.board, t.uvz_m);
        if (p.x * p.x + p.y * p.y).sqrt() > reach_m {
            return Err(SimError::Config(format!(
                "the drawing reaches ({:.3}, {:.3}) m, beyond the arm's {reach_m} m writing reach",
                p.x, p.y
            )));
        }
    }
    Ok(Prepared { robot, plan, q0 })
}

/// Runs one prepared trial on fgil-core's control loop, logging to `log`; stops early (and
/// says so) when `stop` is set. Bilateral teleoperation: the operator's hand on the leader,
/// the 4-channel law between the arms, the operator's fingers holding the leader's gripper;
/// direct teaching: the hand on the follower under force-free control (the twist joint and
/// the gripper held).
pub fn run_trial(
    spec: &TrialSpec,
    prepared: &Prepared,
    log: &mut TrialLog,
    stop: &AtomicBool,
) -> SimResult<TrialSummary> {
    let Prepared { robot, plan, .. } = prepared;
    let (mut plant, follower, leader) = demonstration_plant(spec, prepared)?;
    let profile = &spec.profile;
    let params = ArmParams::from_profile(profile);
    let bilateral = BilateralController::new(params.clone(), params.clone())?;
    let friction = ObserverParams::from_profile(profile).friction;
    let (gripper, grip_rad) = (profile.gripper_axis(), profile.grip_position());
    let mut held = profile.locked();
    held.push((gripper, grip_rad));
    let safety = SafetyLimits::from_profile(profile, follower.joint_limits_rad());
    let (mut drive, mut looped) = match leader {
        Some(l) => (
            Drive::Bilateral {
                controller: &bilateral,
                leader_hold: Some((gripper, grip_rad, &params)),
            },
            ControlLoop::with_leader(Rates::default(), follower, l, safety)?,
        ),
        None => (
            Drive::ForceFree {
                params: &params,
                friction: &friction,
                held: &held,
            },
            ControlLoop::new(Rates::default(), follower, safety)?,
        ),
    };
    let mut sink = TeachSink::new(log, spec.log_timing, (profile, robot), &plan.targets);
    let ticks = plan.targets.len() as u64;
    let end = looped.run(
        &mut plant,
        &mut drive,
        &mut sink,
        &mut SimClock::default(),
        ticks,
        // a supervisor's fault brakes as in every other mode (and as on the arm)
        RunSettings::ticks_of(RunSettings::BRAKE_SECS, CONTROL_PERIOD_SECS),
        stop,
    )?;
    Ok(sink.finish(end))
}

/// The demonstration's arms at the start pose (the leader only in teleoperation), the
/// operator's hand on the one they move, and the arms' primed observers.
fn demonstration_plant(
    spec: &TrialSpec,
    prepared: &Prepared,
) -> SimResult<(SimArmPlant, ArmObserver, Option<ArmObserver>)> {
    let Prepared { robot, plan, q0 } = prepared;
    let mut world = physics_world(CONTROL_PERIOD_SECS, 1);
    let follower = Arm::new(&mut world, &spec.profile, robot, &spec.plant, q0)?;
    let leader = match spec.mode {
        Mode::Bilateral => Some(Arm::new(&mut world, &spec.profile, robot, &spec.plant, q0)?),
        Mode::DirectTeaching => None,
    };
    let (leader_bodies, leader_observer) = match leader {
        Some(l) => (Some(l.bodies), Some(l.observer)),
        None => (None, None),
    };
    let hand_arm = if leader_bodies.is_some() {
        LEADER
    } else {
        FOLLOWER
    };
    let arms: Vec<ArmBodies> = std::iter::once(follower.bodies)
        .chain(leader_bodies)
        .collect();
    let mut plant = SimArmPlant::new(world, arms, spec.board.clone());
    plant.hand = Some(Hand {
        operator: spec.operator.clone(),
        variation: spec.variation,
        targets: plan.targets.clone(),
        arm: hand_arm,
        pen_hold: spec.profile.pen_hold,
    });
    Ok((plant, follower.observer, leader_observer))
}

/// One arm of a bilateral demonstration alone in its own world at the start pose, for an
/// emulated bus (`fgil-hw emulate`): the follower over the board, or (`leader`) the leader
/// with the operator's hand on it and no board — the two arms of [`run_trial`]'s
/// teleoperation, each behind its own servos, the 4-channel law between them run by the host.
pub fn bus_demonstration_arm(
    spec: &TrialSpec,
    prepared: &Prepared,
    leader: bool,
) -> SimResult<SimArmPlant> {
    let Prepared { robot, plan, q0 } = prepared;
    let mut world = physics_world(CONTROL_PERIOD_SECS, 1);
    let arm = Arm::new(&mut world, &spec.profile, robot, &spec.plant, q0)?;
    let mut plant = SimArmPlant::new(world, vec![arm.bodies], spec.board.clone());
    if leader {
        plant.board_contact = false;
        plant.hand = Some(Hand {
            operator: spec.operator.clone(),
            variation: spec.variation,
            targets: plan.targets.clone(),
            arm: FOLLOWER, // the only arm of its world
            pen_hold: spec.profile.pen_hold,
        });
    }
    Ok(plant)
}

impl Prepared {
    /// How long the operator's plan lasts [s]: a demonstration's length.
    pub fn plan_secs(&self) -> f64 {
        self.plan.targets.len() as f64 * CONTROL_PERIOD_SECS
    }
}
