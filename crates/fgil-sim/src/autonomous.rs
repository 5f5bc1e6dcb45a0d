//! Autonomous writing: the follower alone, driven by the hierarchical runtime (an upper layer
//! from a direct-teaching record, the network every 20 ms, the PID, the hybrid controller
//! every 2 ms) or by playback of the record (angles as position commands, no force control).
//!
//! Per tick `k`: encoders → observers; every 10th tick the NN step; the controller with the
//! held command; the plant and the nib contact; the log. The same [`NnRuntime`] and
//! [`HybridController`] run on hardware; only the plant and the clock differ. A fault of the
//! runtime (non-finite network output, joint limit) brakes the arm to a stop, is logged on
//! `/runtime/event`, and ends the run after the settings' brake time. The run is assembled
//! by [`fgil_core::session::Session`], as on hardware.

use crate::board::BoardParams;
use crate::error::{SimError, SimResult};
use crate::plant::{physics_world, PlantParams};
use crate::run_parts::RunParts;
use crate::scene::{Arm, DT_SECS};
use crate::sim_plant::SimArmPlant;
use fgil_core::robot::crane_x7;
use fgil_core::robot::Robot;
use fgil_core::runtime::{LowerLayer, NnRuntime, UpperLayer};
use fgil_core::schedule::SimClock;
use fgil_core::session::RunSettings;
use fgil_core::tick::ArmObserver;
use fgil_log::record::UpperRecord;
use fgil_log::TrialLog;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

use std::sync::atomic::AtomicBool;

/// What drives the follower.
#[derive(Debug)]
pub enum Driver {
    /// The hierarchical runtime on a network (loaded and checked before the run).
    Network(Box<LowerLayer>),
    /// The record's angles replayed as position commands at 2 ms, no force control.
    Playback,
}

impl Driver {
    /// The network, if any.
    pub fn lower(&self) -> Option<&LowerLayer> {
        match self {
            Driver::Network(lower) => Some(lower),
            Driver::Playback => None,
        }
    }
}

/// Run-to-run variation of an autonomous run, from its seed: start angles, joint friction and
/// the board's placement differ a little from run to run, as on the real setup.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RunVariation {
    /// Start-angle offset per axis [rad] (std 3 mrad; none on the locked axis and gripper).
    pub start_offset_rad: [f64; crane_x7::N_AXES],
    /// Coulomb friction scale (0.8–1.2, from a clipped half-normal).
    pub coulomb_scale: f64,
    /// Board height offset [m] (std 0.3 mm).
    pub board_offset_m: f64,
}

impl RunVariation {
    /// The variation of run `seed`.
    pub fn from_seed(seed: u64) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xA5A5_0001);
        let mut n = |s: f64| Normal::new(0.0, s).map_or(0.0, |d| d.sample(&mut rng));
        let mut off = [0.0; crane_x7::N_AXES];
        for (i, o) in off.iter_mut().enumerate() {
            let v = n(0.003);
            if crane_x7::NIB_AXES.contains(&i) {
                *o = v;
            }
        }
        let board_offset_m = n(0.0003);
        let coulomb_scale = 0.8 + 0.4 * n(1.0).abs().min(1.0);
        Self {
            start_offset_rad: off,
            coulomb_scale,
            board_offset_m,
        }
    }
}

/// One autonomous run.
#[derive(Debug)]
pub struct AutoSpec {
    /// The upper layer / reference.
    pub upper: UpperRecord,
    /// Board height of this run [m].
    pub height_m: f64,
    /// What drives the arm.
    pub driver: Driver,
    /// The run's settings (PID, hold, guard, brake and settle), checked by the builder.
    pub settings: RunSettings,
    /// Seed of the run-to-run variation.
    pub seed: u64,
    /// Log wall-clock timing (not byte-reproducible).
    pub log_timing: bool,
}

/// Tick timing of the control code (observers, NN step, controller) [µs].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct TickTiming {
    /// Mean.
    pub mean_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// Largest.
    pub max_us: f64,
    /// Ticks over the 2 ms budget.
    pub missed: u64,
}

/// What an autonomous run did (`summary.json`).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct AutoSummary {
    /// Largest |τ^ref| per axis [N·m].
    pub peak_tau_nm: Vec<f64>,
    /// Largest normal force on the nib [N].
    pub peak_normal_n: f64,
    /// Ticks that laid ink.
    pub ink_ticks: u64,
    /// Ticks in which some axis saturated.
    pub saturated_ticks: u64,
    /// Simulated time [s].
    pub secs: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Timing of the control code.
    pub timing: TickTiming,
    /// Wall-clock real-time factor of the whole loop (physics, control, network, logging);
    /// in a batch ([`crate::batch`]), the batch's aggregate.
    pub real_time_factor: f64,
    /// Why the runtime stopped the arm, if it did.
    pub fault: Option<String>,
    /// Stopped by SIGINT/SIGTERM (the log is closed and readable).
    pub interrupted: bool,
    /// The run's variation.
    pub variation: Option<RunVariation>,
    /// What the out-of-distribution guard saw (network runs only).
    pub ood: Option<OodSummary>,
}

/// An autonomous run's account and what it drew, for the caller to score against the record.
#[derive(Debug, Clone)]
pub struct AutoOutcome {
    /// What the run did.
    pub summary: AutoSummary,
    /// Ink laid, board (u, v) [m].
    pub drawn_uv_m: Vec<[f64; 2]>,
    /// The nib's world x every tick [m].
    pub nib_x_m: Vec<f64>,
}

/// The out-of-distribution guard's account of a run (`summary.json`).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct OodSummary {
    /// A channel is out beyond this many training σ.
    pub threshold_sigma: f64,
    /// NN steps checked.
    pub nn_steps: u64,
    /// NN steps with some input out of distribution.
    pub nn_steps_flagged: u64,
    /// The channels that went out, worst first.
    pub channels: Vec<OodChannel>,
}

/// One input channel that left the training range.
#[derive(Debug, Clone, serde::Serialize)]
pub struct OodChannel {
    /// `block[joint]`.
    pub name: String,
    /// NN steps it spent out.
    pub nn_steps: u64,
    /// Largest distance from the training mean [training σ].
    pub max_sigma: f64,
}

impl OodSummary {
    pub(crate) fn of(rt: &NnRuntime) -> Self {
        let g = rt.ood();
        let (nn_steps, nn_steps_flagged) = g.steps();
        let (counts, max) = g.per_channel();
        let meta = &rt.lower().weights().meta;
        let mut channels: Vec<OodChannel> = (0..counts.len())
            .filter(|&i| counts[i] > 0)
            .map(|i| OodChannel {
                name: meta.input_channel_name(i),
                nn_steps: counts[i],
                max_sigma: max[i],
            })
            .collect();
        channels.sort_by(|a, b| b.max_sigma.total_cmp(&a.max_sigma));
        Self {
            threshold_sigma: g.params().threshold_sigma,
            nn_steps,
            nn_steps_flagged,
            channels,
        }
    }
}

/// Runs `spec` into `log` (`None`: an evaluation rollout, no log, the same metrics). The
/// network was loaded and checked by the caller, so a wrong model never starts the run.
///
/// `upper_layer` replaces the record as the source of the chunks (a planner, a Python model);
/// the record still gives the start pose and the reference of the metrics.
pub fn run_autonomous(
    spec: &AutoSpec,
    upper_layer: Option<&mut dyn UpperLayer>,
    mut log: Option<&mut TrialLog>,
    stop: &AtomicBool,
) -> SimResult<AutoOutcome> {
    let mut rollout = RunParts::new(spec)?;
    if let Some(log) = log.as_deref_mut() {
        log.event(
            0,
            &format!("start: {}", driver_label(&spec.driver, &spec.settings)),
        )?;
    }
    let ticks = rollout.total_ticks;
    let upper_layer = upper_layer.map(|u| u as &mut dyn UpperLayer); // a shorter reborrow
    let mut lane = rollout.lane(&spec.upper, upper_layer, log, spec.log_timing);
    let end = lane.looped.run(
        lane.plant,
        &mut lane.drive,
        &mut lane.sink,
        &mut SimClock::default(),
        ticks,
        lane.brake_ticks,
        stop,
    )?;
    let gathered = lane.sink.gathered();
    Ok(rollout.conclude(end, gathered))
}

/// The follower at `upper`'s start pose, varied, over the board at `height_m`, varied, and its
/// primed observers: what [`run_autonomous`] runs on (and what an emulated bus of servos puts
/// behind the bytes).
pub fn setup_plant(
    upper: &UpperRecord,
    height_m: f64,
    var: &RunVariation,
) -> SimResult<(SimArmPlant, ArmObserver)> {
    setup_plant_as(upper, height_m, var, &ArmTruth::nominal())
}

/// An arm that is not the nominal one, as a real arm is not: what calibration has to find.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmTruth {
    /// Every joint's Coulomb and viscous friction times this.
    pub friction_scale: f64,
    /// A pen this much heavier than the URDF's 20 g [kg] (its centre where the URDF has it).
    pub pen_extra_kg: f64,
}

impl ArmTruth {
    /// The nominal arm: the profile's friction, the URDF's pen.
    pub const fn nominal() -> Self {
        Self {
            friction_scale: 1.0,
            pen_extra_kg: 0.0,
        }
    }

    /// The URDF of this arm: the project's with its pen's mass (and inertia) scaled.
    pub fn urdf(&self) -> SimResult<String> {
        let friction = self.friction_scale.is_finite() && self.friction_scale > 0.0;
        let pen = self.pen_extra_kg.is_finite() && self.pen_extra_kg > -0.02;
        if !(friction && pen) {
            return Err(SimError::Config(format!(
                "arm truth {self:?}: friction scale > 0, pen at least as heavy as nothing"
            )));
        }
        if self.pen_extra_kg == 0.0 {
            return Ok(crane_x7::PEN_URDF.to_string());
        }
        Ok(fgil_core::robot::pen_urdf::with_pen_mass(
            crane_x7::PEN_URDF,
            crane_x7::PEN_MASS_KG + self.pen_extra_kg,
        )?)
    }
}

/// [`setup_plant`] of an arm whose friction and pen are `truth`'s.
pub fn setup_plant_as(
    upper: &UpperRecord,
    height_m: f64,
    var: &RunVariation,
    truth: &ArmTruth,
) -> SimResult<(SimArmPlant, ArmObserver)> {
    let max_h = BoardParams::at_height(0.0)?.max_height_m;
    let board = BoardParams::at_height((height_m + var.board_offset_m).clamp(0.0, max_h))?;
    BoardParams::at_height(height_m)?; // the asked height itself must be valid
    let urdf = truth.urdf()?;
    let robot = Robot::from_urdf_str(&urdf, crane_x7::TOOL_LINK)?;
    let mut plant = PlantParams::crane_x7();
    plant
        .coulomb_nm
        .iter_mut()
        .for_each(|c| *c *= var.coulomb_scale * truth.friction_scale);
    plant
        .viscous_nms_per_rad
        .iter_mut()
        .for_each(|v| *v *= truth.friction_scale);
    let n = crane_x7::AXES.len();
    let q0: Vec<f64> = (0..n)
        .map(|i| upper.theta_rad[i] + var.start_offset_rad[i])
        .collect();
    let mut world = physics_world(DT_SECS, 1);
    let arm = Arm::with_urdf(&mut world, &robot, &urdf, &plant, &q0)?;
    Ok((
        SimArmPlant::new(world, vec![arm.bodies], board),
        arm.observer,
    ))
}

/// A short description of the driver with `settings`, for logs and tables.
pub fn driver_label(d: &Driver, settings: &RunSettings) -> String {
    match d {
        Driver::Playback => "playback".into(),
        Driver::Network(lower) => settings.label(lower.architecture().as_str()),
    }
}
