//! The simulated arm behind the emulated servos: goal currents in, present position, velocity
//! and current out, one simulator step per sync write of the currents.
//!
//! The simulator's tick (the clock of a simulated operator's plan, [`fgil_sim::scene::
//! bus_demonstration_arm`]) counts the periods the servos drove current, the host's run: the
//! operator takes the leader's handle when the run starts, not while the host moves the arm
//! to its start under the servos' position control, and lets go when the run ends.

use crate::emulator::{Backend, ServoTable};
use fgil_core::control_loop::{Plant, Tick, FOLLOWER};
use fgil_hw::table::addr;
use fgil_sim::sim_plant::SimArmPlant;

/// The simulator as the servos' backend; it also keeps the ink the nib laid.
pub struct SimServos {
    plant: SimArmPlant,
    /// Periods the servos drove current (the run's tick).
    k: u64,
    theta: Vec<f64>,
    omega: Vec<f64>,
    tau: Vec<f64>,
    /// Ink laid, board (u, v) [m], one point per inking step.
    pub drawn_uv_m: Vec<[f64; 2]>,
    /// The same ink in the world frame [m], with the time of its step [ns] since the first.
    pub ink_world_m: Vec<(u64, [f64; 3])>,
    /// When set, the arm's true angles, velocities [rad, rad/s] and applied torques [N·m]
    /// of every step, with its time [ns] (64 kB a second): the emulator's ground truth log.
    pub truth: Option<Vec<(u64, [Vec<f64>; 3])>>,
    /// Periods stepped, whoever drove.
    steps: u64,
    /// The nib's height above the board, one per step [m]: the ground truth of a stop.
    pub nib_above_board_m: Vec<f64>,
    /// Each servo's true torque per ampere over the nominal one the driver assumes: an arm
    /// that is not the nominal one (1: nominal).
    pub torque_scale: Vec<f64>,
}

impl SimServos {
    /// The board the arm writes on.
    pub fn board(&self) -> &fgil_sim::board::BoardParams {
        self.plant.board()
    }

    /// The servos of `plant`'s follower (at rest where it stands); `servos` gets its present
    /// values.
    pub fn new(plant: SimArmPlant, servos: &mut [ServoTable]) -> Result<Self, String> {
        let n = servos.len();
        let mut s = Self {
            plant,
            k: 0,
            theta: vec![0.0; n],
            omega: vec![0.0; n],
            tau: vec![0.0; n],
            drawn_uv_m: Vec::new(),
            ink_world_m: Vec::new(),
            truth: None,
            steps: 0,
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
        for (i, t) in servos.iter_mut().enumerate() {
            let s = t.servo;
            let pos = s.pulse(self.theta[i]);
            let vel = s.velocity_raw(self.omega[i]);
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
        let period_ns = (fgil_core::schedule::CONTROL_PERIOD_SECS * 1e9).round() as u64;
        let tick = Tick {
            k: self.k,
            t_ns: self.k * period_ns,
            t_secs: self.k as f64 * fgil_core::schedule::CONTROL_PERIOD_SECS,
        };
        self.plant
            .write(FOLLOWER, tick, &self.tau)
            .map_err(|e| e.to_string())?;
        let run = servos.iter().any(ServoTable::drives_current);
        self.plant.set_hand_on(run);
        self.plant.advance(tick).map_err(|e| e.to_string())?;
        if run {
            self.k += 1;
        }
        let t_ns = self.steps * period_ns; // of the state this step began from, 0 first
        self.steps += 1;
        if let (Some(uv), Some(p)) = (self.plant.ink_uv(), self.plant.ink_world_m()) {
            self.drawn_uv_m.push(uv);
            self.ink_world_m.push((t_ns, [p.x, p.y, p.z]));
        }
        self.nib_above_board_m
            .extend(self.plant.nib_above_board_m());
        self.present(servos)?;
        if let Some(truth) = self.truth.as_mut() {
            let s = [
                self.theta.clone(),
                self.omega.clone(),
                self.plant.applied_torques().to_vec(),
            ];
            truth.push((t_ns, s));
        }
        Ok(())
    }
}
