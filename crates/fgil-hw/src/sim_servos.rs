//! The simulated arm behind the emulated servos: goal currents in, present position, velocity
//! and current out, one simulator step per sync write of the currents.

use crate::emulator::{Backend, ServoTable};
use crate::table::addr;
use fgil_core::control_loop::{Plant, Tick, FOLLOWER};
use fgil_core::robot::crane_x7;
use fgil_sim::sim_plant::SimArmPlant;

/// The simulator as the servos' backend; it also keeps the ink the nib laid.
pub struct SimServos {
    plant: SimArmPlant,
    k: u64,
    theta: Vec<f64>,
    omega: Vec<f64>,
    tau: Vec<f64>,
    /// Ink laid, board (u, v) [m], one point per inking step.
    pub drawn_uv_m: Vec<[f64; 2]>,
    /// The nib's height above the board, one per step [m]: the ground truth of a stop.
    pub nib_above_board_m: Vec<f64>,
    /// Each servo's true torque per ampere over the nominal one the driver assumes: an arm
    /// that is not the nominal one (1: nominal).
    pub torque_scale: Vec<f64>,
}

impl SimServos {
    /// The servos of `plant`'s follower (at rest where it stands); `servos` gets its present
    /// values.
    pub fn new(plant: SimArmPlant, servos: &mut [ServoTable]) -> Result<Self, String> {
        let n = crane_x7::N_AXES;
        let mut s = Self {
            plant,
            k: 0,
            theta: vec![0.0; n],
            omega: vec![0.0; n],
            tau: vec![0.0; n],
            drawn_uv_m: Vec::new(),
            nib_above_board_m: Vec::new(),
            torque_scale: vec![1.0; n],
        };
        s.present(servos)?;
        Ok(s)
    }

    /// Writes the present position, velocity and current of every servo.
    fn present(&mut self, servos: &mut [ServoTable]) -> Result<(), String> {
        self.plant
            .true_state(&mut self.theta, &mut self.omega)
            .map_err(|e| e.to_string())?;
        let applied = self.plant.applied_torques();
        let rpm_lsb = crane_x7::VELOCITY_LSB_RPM * std::f64::consts::TAU / 60.0;
        for (i, t) in servos.iter_mut().enumerate() {
            let s = t.servo;
            let pos = s.pulse(self.theta[i]);
            let vel = (s.direction * self.omega[i] / rpm_lsb).round() as i32;
            // the current that flows for the torque applied, at the servo's true constant
            let tau = applied.get(i).copied().unwrap_or(0.0) / self.torque_scale[i];
            let cur = s.current_raw(tau, f64::INFINITY);
            t.put(addr::PRESENT_POSITION, &pos.to_le_bytes());
            t.put(addr::PRESENT_VELOCITY, &vel.to_le_bytes());
            t.put(addr::PRESENT_CURRENT, &cur.to_le_bytes());
        }
        Ok(())
    }
}

impl Backend for SimServos {
    fn step(&mut self, servos: &mut [ServoTable], drive_nm: &[f64]) -> Result<(), String> {
        for ((t, d), k) in self.tau.iter_mut().zip(drive_nm).zip(&self.torque_scale) {
            *t = d * k;
        }
        let period_ns = (crane_x7::CONTROL_PERIOD_SECS * 1e9).round() as u64;
        let tick = Tick {
            k: self.k,
            t_ns: self.k * period_ns,
            t_secs: self.k as f64 * crane_x7::CONTROL_PERIOD_SECS,
        };
        self.plant
            .write(FOLLOWER, tick, &self.tau)
            .map_err(|e| e.to_string())?;
        self.plant.advance(tick).map_err(|e| e.to_string())?;
        self.k += 1;
        if let Some(uv) = self.plant.ink_uv() {
            self.drawn_uv_m.push(uv);
        }
        self.nib_above_board_m
            .extend(self.plant.nib_above_board_m());
        self.present(servos)
    }
}
