//! From an operating point of a run to its lifted NN-step model.

use crate::error::StabilityResult;
use crate::lifted::{LiftedStep, PidForm};
use crate::operating::OperatingPoint;
use crate::plant_model::PlantModel;
use crate::tick_model::{TickModel, TickPoint};
use fgil_core::blocks::{ArmParams, NnPidGains, PseudoDifferentiator};
use fgil_core::nn::jacobian::MlpJacobian;
use fgil_core::nn::WeightFile;
use fgil_core::robot::Profile;
use fgil_core::runtime::RuntimeParams;
use fgil_core::tick::ObserverParams;
use fgil_sim::board::BoardParams;
use fgil_sim::plant::PlantParams;

/// Everything the linearization of the CRANE-X7's autonomous loop needs, built once.
#[derive(Debug, Clone)]
pub struct Linearizer {
    plant: PlantModel,
    obs: ObserverParams,
    arm: ArmParams,
    runtime: RuntimeParams,
    net: MlpJacobian,
}

impl Linearizer {
    /// The simulated arm of `profile` with the MLP of `weights` over `board`, the runtime's
    /// settings (`runtime`: its learned axes, joint limits and margin, NN period, PID cutoff).
    pub fn new(
        profile: &Profile,
        weights: &WeightFile,
        board: BoardParams,
        runtime: RuntimeParams,
    ) -> StabilityResult<Self> {
        let robot = profile.robot()?;
        Ok(Self {
            plant: PlantModel::new(robot, &PlantParams::from_profile(profile), board)?,
            obs: ObserverParams::from_profile(profile),
            arm: ArmParams::from_profile(profile),
            net: MlpJacobian::new(weights)?,
            runtime,
        })
    }

    /// The PID of `gains` in the runtime's discrete form.
    pub fn pid(&self, gains: NnPidGains) -> StabilityResult<PidForm> {
        let r = &self.runtime;
        let derivative = PseudoDifferentiator::from_hz(
            r.derivative_cutoff_hz,
            r.nn_period_secs,
            r.discretization,
        )?
        .section()
        .coeffs();
        Ok(PidForm {
            gains,
            feedback: r.pid_feedback,
            dt_secs: r.nn_period_secs,
            derivative,
        })
    }

    /// NN period [s].
    pub fn nn_period_secs(&self) -> f64 {
        self.runtime.nn_period_secs
    }

    /// The lifted model at `op`.
    pub fn step(&self, op: &OperatingPoint) -> StabilityResult<LiftedStep> {
        let mut plant = self.plant.clone();
        plant.place_board(&op.theta_rad, op.nib_depth_m)?;
        let lin = plant.linearize(&op.theta_rad, &op.omega_rad_s, &op.accel_rad_s2)?;
        let point = TickPoint {
            theta_rad: &op.theta_rad,
            omega_rad_s: &op.omega_rad_s,
            saturated: &op.saturated,
        };
        let tick = TickModel::new(&self.obs, &self.arm, plant.robot(), &lin, &point)?;
        let jac = self.net.jacobian(&op.net_input)?;
        let y = self.net.forward(&op.net_input)?;
        let clamped = self.clamped(&y);
        let ticks = fgil_core::schedule::NN_EVERY_TICKS as usize;
        Ok(LiftedStep::new(
            &tick,
            &self.obs,
            &self.runtime.learned_axes,
            ticks,
            &jac,
            &clamped,
        ))
    }

    /// Learned axes whose angle command `y` the runtime clamps inside the joint limits.
    fn clamped(&self, y: &nalgebra::DVector<f64>) -> Vec<bool> {
        let r = &self.runtime;
        let d = r.learned_axes.len();
        r.learned_axes
            .iter()
            .enumerate()
            .map(|(j, &a)| {
                let (lo, hi) = r.joint_limits_rad[a];
                let m = r.limit_margins.get(a).copied().unwrap_or(0.0);
                let c = y[3 * d + j];
                c < lo + m || c > (hi - m).max(lo + m)
            })
            .collect()
    }
}
