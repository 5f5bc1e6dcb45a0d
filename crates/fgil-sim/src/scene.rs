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

use crate::board::{nib_contact, BoardParams, NibContact};
use crate::error::{SimError, SimResult};
use crate::font::Stroke;
use crate::operator::{OperatorParams, Plan, Variation};
use crate::plant::{physics_world, ArmBodies, PlantParams};
use crate::sim_plant::{Hand, SimArmPlant};
use crate::teach_sink::TeachSink;
use fgil_core::blocks::controller::{ArmParams, BilateralController};
use fgil_core::control_loop::{ControlLoop, Drive, SafetyLimits, FOLLOWER, LEADER};
use fgil_core::robot::{crane_x7, Robot};
use fgil_core::schedule::{Rates, SimClock};
use fgil_core::session::RunSettings;
use fgil_core::tick::{ArmObserver, ObserverParams};
use fgil_log::TrialLog;
use nalgebra::{Isometry3, Matrix3, Rotation3, Vector3};
use rapier3d_f64::prelude::PhysicsWorld;
use std::sync::atomic::AtomicBool;

/// Control period [s].
pub const DT_SECS: f64 = fgil_core::schedule::CONTROL_PERIOD_SECS;
/// Gripper angle holding the pen [rad].
pub const GRIP_RAD: f64 = crane_x7::GRIP_PEN_RAD;
const GRIPPER: usize = crane_x7::GRIPPER_AXIS;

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

/// What a trial did.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct TrialSummary {
    /// Simulated duration [s].
    pub secs: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks with ink.
    pub ink_ticks: u64,
    /// Largest nib normal force [N].
    pub peak_normal_n: f64,
    /// Largest |θ_l − θ_f| over the learned axes while the pen was up [rad] (teleoperation).
    pub max_free_tracking_rad: f64,
    /// Steady contact (nib speed < 2 mm/s, N > 0.5 N): mean of the RFOB's normal force mapped
    /// to the nib, `F̂ = −(Jᵀ)⁺ τ̂^res` over the arm axes, and of the true N [N].
    pub steady_rfob_normal_n: f64,
    /// Mean true normal force over the same ticks [N].
    pub steady_true_normal_n: f64,
    /// Ticks counted as steady contact.
    pub steady_ticks: u64,
    /// Teleoperation in contact: mean |τ^res_l + τ^res_f| / mean |τ^res_f| over the learned
    /// axes (0 = perfect action–reaction).
    pub action_reaction_residual: f64,
    /// Whether SIGINT stopped the run early.
    pub interrupted: bool,
    /// Why the safety supervisor stopped the demonstration, if it did.
    pub fault: Option<String>,
}

/// The pen-down orientation of the nib frame: tool z along world −z.
pub fn pen_down() -> Rotation3<f64> {
    Rotation3::from_matrix_unchecked(Matrix3::new(-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0))
}

/// Board (u, v, height above the board) → world.
pub fn board_to_world(b: &BoardParams, uvz: [f64; 3]) -> Vector3<f64> {
    Vector3::new(
        b.center_xy_m[0] + uvz[1],
        b.center_xy_m[1] - uvz[0],
        b.surface_z_m() + uvz[2],
    )
}

/// World → board (u, v).
pub fn world_to_board(b: &BoardParams, p: &Vector3<f64>) -> [f64; 2] {
    [b.center_xy_m[1] - p.y, p.x - b.center_xy_m[0]]
}

/// Start angles with the nib at `p` pen-down: fgil-core's QP IK (joint limits as bounds, the
/// twist joint locked) iterated from the profile's seed to 0.1 nm and 1 nrad; the planner
/// starts its plans from the same pose.
pub fn start_angles(robot: &Robot, p: &Vector3<f64>) -> SimResult<Vec<f64>> {
    use fgil_core::robot::ik::{DiffIk, IkParams, NibGoal, Orientation};
    let ik = DiffIk::new(robot, IkParams::for_nib(crane_x7::NIB_AXES.to_vec(), 0.2))?;
    let goal = NibGoal {
        position_world_m: *p,
        orientation: Orientation::Full(pen_down()),
    };
    Ok(ik.solve(robot, &crane_x7::IK_SEED_RAD, &goal, 1e-10, 1e-9, 400)?)
}

/// One simulated arm at its start pose, with its observers primed there.
pub(crate) struct Arm {
    pub(crate) bodies: ArmBodies,
    pub(crate) observer: ArmObserver,
}

impl Arm {
    pub(crate) fn new(
        world: &mut PhysicsWorld,
        robot: &Robot,
        plant: &PlantParams,
        q0: &[f64],
    ) -> SimResult<Self> {
        Self::with_urdf(world, robot, crane_x7::PEN_URDF, plant, q0)
    }

    /// [`Arm::new`] whose bodies are `urdf`'s (an arm that is not the nominal one).
    pub(crate) fn with_urdf(
        world: &mut PhysicsWorld,
        robot: &Robot,
        urdf: &str,
        plant: &PlantParams,
        q0: &[f64],
    ) -> SimResult<Self> {
        let mut bodies = ArmBodies::build(
            world,
            urdf,
            &crane_x7::AXES,
            plant.clone(),
            &Isometry3::identity(),
        )?;
        bodies.set_angles(world, q0)?;
        let mut observer = ArmObserver::new(robot.clone(), &ObserverParams::crane_x7())?;
        let mut theta = vec![0.0; q0.len()];
        bodies.encoder_angles(world, &mut theta)?;
        // Start the filters at rest at the first reading with gravity held.
        observer.update(&theta)?;
        let g = observer.gravity_nm().to_vec();
        observer.commit(&g);
        Ok(Self { bodies, observer })
    }
}

/// The nib this tick: pose, position and velocity (world), and the board's contact.
pub(crate) struct Nib {
    pub(crate) pose: Isometry3<f64>,
    pub(crate) p: Vector3<f64>,
    pub(crate) v: Vector3<f64>,
    pub(crate) contact: NibContact,
}

/// Computes the nib's contact with the board and applies its force to the arm.
pub(crate) fn nib_step(
    world: &mut PhysicsWorld,
    bodies: &ArmBodies,
    board: &BoardParams,
) -> SimResult<Nib> {
    let pose = bodies.link_pose(world, crane_x7::TOOL_LINK)?;
    let p = pose.translation.vector;
    let v = bodies.point_velocity(world, crane_x7::TOOL_LINK, &p);
    let axis = pose.rotation * Vector3::z();
    let contact = nib_contact(board, &p, &v, &axis);
    bodies.add_force_at(world, crane_x7::TOOL_LINK, &contact.force_world_n, &p);
    Ok(Nib {
        pose,
        p,
        v,
        contact,
    })
}

/// A trial checked and planned, ready to run: everything that can fail on bad input has.
pub struct Prepared {
    robot: Robot,
    plan: Plan,
    q0: Vec<f64>,
}

/// Plans the operator's motion and solves the start pose; errors here mean bad input.
pub fn prepare(spec: &TrialSpec) -> SimResult<Prepared> {
    let robot = Robot::crane_x7_with_pen()?;
    let plan = Plan::new(&spec.strokes, &spec.operator, &spec.variation, DT_SECS);
    let first = plan
        .targets
        .first()
        .ok_or_else(|| SimError::Config("nothing to write".into()))?;
    let q0 = start_angles(&robot, &board_to_world(&spec.board, first.uvz_m))?;
    for t in &plan.targets {
        let p = board_to_world(&spec.board, t.uvz_m);
        if (p.x * p.x + p.y * p.y).sqrt() > 0.5 {
            return Err(SimError::Config(format!(
                "the drawing reaches ({:.3}, {:.3}) m, beyond the arm's 0.5 m writing reach",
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
    let params = ArmParams::crane_x7();
    let bilateral = BilateralController::new(params.clone(), params.clone())?;
    let friction = ObserverParams::crane_x7().friction;
    let held = [
        (crane_x7::LOCKED_AXIS, crane_x7::LOCKED_ANGLE_RAD),
        (GRIPPER, GRIP_RAD),
    ];
    let safety = SafetyLimits::crane_x7(follower.joint_limits_rad());
    let (mut drive, mut looped) = match leader {
        Some(l) => (
            Drive::Bilateral {
                controller: &bilateral,
                leader_hold: Some((GRIPPER, GRIP_RAD, &params)),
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
    let mut sink = TeachSink::new(log, spec.log_timing, robot, &plan.targets);
    let ticks = plan.targets.len() as u64;
    let end = looped.run(
        &mut plant,
        &mut drive,
        &mut sink,
        &mut SimClock::default(),
        ticks,
        // a supervisor's fault brakes as in every other mode (and as on the arm)
        RunSettings::ticks_of(RunSettings::BRAKE_SECS, DT_SECS),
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
    let mut world = physics_world(DT_SECS, 1);
    let follower = Arm::new(&mut world, robot, &spec.plant, q0)?;
    let leader = match spec.mode {
        Mode::Bilateral => Some(Arm::new(&mut world, robot, &spec.plant, q0)?),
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
    let mut world = physics_world(DT_SECS, 1);
    let arm = Arm::new(&mut world, robot, &spec.plant, q0)?;
    let mut plant = SimArmPlant::new(world, vec![arm.bodies], spec.board.clone());
    if leader {
        plant.board_contact = false;
        plant.hand = Some(Hand {
            operator: spec.operator.clone(),
            variation: spec.variation,
            targets: plan.targets.clone(),
            arm: FOLLOWER, // the only arm of its world
        });
    }
    Ok(plant)
}

impl Prepared {
    /// How long the operator's plan lasts [s]: a demonstration's length.
    pub fn plan_secs(&self) -> f64 {
        self.plan.targets.len() as f64 * DT_SECS
    }
}

/// The board's normal force on the nib seen by the RFOB: `F̂ = −(J_vᵀ)⁺ τ̂^res` over the arm
/// axes before the gripper (the reaction torque opposes the load, hence the sign), z component.
pub fn rfob_normal(robot: &Robot, theta: &[f64], tau_res: &[f64]) -> SimResult<f64> {
    let arm = crane_x7::GRIPPER_AXIS;
    if tau_res.len() < arm || theta.len() != crane_x7::N_AXES {
        return Err(SimError::Config(format!(
            "rfob_normal needs {} angles and {arm} torques, got {} and {}",
            crane_x7::N_AXES,
            theta.len(),
            tau_res.len()
        )));
    }
    let j = robot.jacobian(theta)?;
    let jv_t = nalgebra::DMatrix::from_fn(arm, 3, |r, c| j[(c, r)]);
    let tau = nalgebra::DVector::from_iterator(arm, tau_res[..arm].iter().copied());
    let f = jv_t
        .svd(true, true)
        .solve(&tau, 1e-9)
        .map_err(|e| SimError::Config(format!("RFOB mapping: {e}")))?;
    Ok(-f[2])
}
