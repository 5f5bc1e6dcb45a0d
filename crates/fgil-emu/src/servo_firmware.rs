//! What an emulated servo drives each period: the goal current in Current Control Mode (0),
//! its own position controller in Position Control Mode (3), nothing with the torque off.
//!
//! Position Control Mode, as the e-Manual describes it (control table, "Position PID Gain
//! (80, 82, 84)" and "Profile Velocity (112)"): Goal Position (116) is followed through a
//! trapezoidal velocity profile (Profile Acceleration (108) [214.577 rev/min²], Profile
//! Velocity (112) [0.229 rpm], 0: unbounded) from where the servo stood when its torque came
//! on; a PID on the error `e` [pulse] between that desired trajectory and Present Position
//! gives a PWM,
//!
//! ```text
//! pwm_k = KPP·e_k + KPI·Σe + KPD·(e_k − e_{k−1}),   KPP = P/128, KPI = I/65 536, KPD = D/16
//! ```
//!
//! limited by Goal PWM (100) (885 = 100 % duty). The motor is driven by that duty of the
//! supply: at the output, `τ = τ_stall·(pwm/885 − ω/ω_no-load)` with the datasheet's stall
//! torque and no-load speed at 12 V (a voltage-driven DC motor; its back-EMF is the term in
//! `ω`). Three choices where the manual is silent, each documented in docs/hardware.md: the
//! error is in pulses (every position register is); the controller runs once per emulated
//! period (2 ms; a real servo's loop is faster and its rate unpublished); a tripped Bus
//! Watchdog in this mode freezes the desired trajectory where it is (the servo "stops" and
//! holds), the torque staying on. Other modes (velocity, extended position, current-based
//! position, PWM) are not emulated: such a servo drives nothing.

use crate::servo_table::ServoTable;
use fgil_hw::table::{
    addr, CURRENT_MODE, POSITION_MODE, PROFILE_ACCELERATION_UNIT_REV_MIN2, PULSES_PER_REV, PWM_FULL,
};
// Profile Velocity's unit is Present Velocity's
use fgil_core::robot::servo_model::VELOCITY_LSB_RPM;
use std::f64::consts::TAU;

/// One servo's controller state: its desired trajectory and its PID's memory.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Firmware {
    /// Whether the position controller runs (the torque came on in a position mode).
    active: bool,
    /// The desired trajectory's position [pulse] and velocity [pulse/s].
    desired_pulse: f64,
    desired_pulse_s: f64,
    /// The PID's integral [pulse·periods] and last error [pulse].
    error_sum: f64,
    last_error: f64,
}

impl Firmware {
    /// The joint torque servo `t` drives for the next `dt_secs` [N·m]: the state advances one
    /// period.
    pub fn drive_nm(&mut self, t: &ServoTable, dt_secs: f64) -> f64 {
        let mode = t.bytes[usize::from(addr::OPERATING_MODE)];
        if !t.torque_on() || t.shut_down() || mode != POSITION_MODE {
            self.active = false;
        }
        match (t.torque_on() && !t.shut_down(), mode) {
            (true, CURRENT_MODE) => t.servo.torque_nm(t.i16_at(addr::GOAL_CURRENT)),
            (true, POSITION_MODE) => self.position_drive_nm(t, dt_secs),
            _ => 0.0,
        }
    }

    fn position_drive_nm(&mut self, t: &ServoTable, dt_secs: f64) -> f64 {
        let present = f64::from(t.i32_at(addr::PRESENT_POSITION));
        if !self.active {
            *self = Self {
                active: true,
                desired_pulse: present,
                ..Self::default()
            };
        }
        if !t.watchdog_tripped() {
            self.follow_profile(t, dt_secs);
        }
        let gain = |a: u16, div: f64| f64::from(t.u16_at(a)) / div;
        let e = self.desired_pulse - present;
        let limit = f64::from(t.u16_at(addr::GOAL_PWM)).min(PWM_FULL);
        let ki = gain(addr::POSITION_I_GAIN, 65_536.0);
        // anti-windup: the integral alone never asks for more than the limit
        self.error_sum = match ki > 0.0 {
            true => (self.error_sum + e).clamp(-limit / ki, limit / ki),
            false => 0.0,
        };
        let pwm = gain(addr::POSITION_P_GAIN, 128.0) * e
            + ki * self.error_sum
            + gain(addr::POSITION_D_GAIN, 16.0) * (e - self.last_error);
        self.last_error = e;
        let duty = pwm.clamp(-limit, limit) / PWM_FULL;
        let rpm_lsb = VELOCITY_LSB_RPM * TAU / 60.0;
        let omega_rad_s = f64::from(t.i32_at(addr::PRESENT_VELOCITY)) * rpm_lsb;
        let m = t.servo.model;
        let tau = m.stall_torque_nm() * (duty - omega_rad_s / m.no_load_speed_rad_s());
        t.servo.joint_torque_nm(tau)
    }

    /// One period of the trapezoidal profile toward Goal Position.
    fn follow_profile(&mut self, t: &ServoTable, dt_secs: f64) {
        let goal = f64::from(t.i32_at(addr::GOAL_POSITION));
        let per_s = |raw: u32, unit_per_s: f64| match raw {
            0 => f64::INFINITY,
            r => f64::from(r) * unit_per_s * PULSES_PER_REV,
        };
        let v_max = per_s(t.u32_at(addr::PROFILE_VELOCITY), VELOCITY_LSB_RPM / 60.0);
        let a_max = per_s(
            t.u32_at(addr::PROFILE_ACCELERATION),
            PROFILE_ACCELERATION_UNIT_REV_MIN2 / 3600.0,
        );
        let to_go = goal - self.desired_pulse;
        if v_max.is_infinite() {
            // Profile Velocity 0: a step to the goal, whatever the acceleration (e-Manual)
            self.desired_pulse = goal;
            self.desired_pulse_s = 0.0;
            return;
        }
        // the fastest speed from which the goal can still be reached at a_max
        let v_stop = (2.0 * a_max * to_go.abs()).sqrt();
        let v_target = to_go.signum() * v_max.min(v_stop);
        let dv = a_max * dt_secs;
        self.desired_pulse_s += (v_target - self.desired_pulse_s).clamp(-dv, dv);
        let next = self.desired_pulse + self.desired_pulse_s * dt_secs;
        if (goal - next).signum() != to_go.signum() || to_go == 0.0 {
            self.desired_pulse = goal; // arrived (or would pass it)
            self.desired_pulse_s = 0.0;
        } else {
            self.desired_pulse = next;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn servo_at(pulse: i32) -> ServoTable {
        let mut t =
            ServoTable::new(fgil_hw::table::servo_map(fgil_core::robot::Profile::default_ref())[0]);
        t.put(addr::PRESENT_POSITION, &pulse.to_le_bytes());
        t.put(addr::GOAL_POSITION, &pulse.to_le_bytes());
        t.put(addr::TORQUE_ENABLE, &[1]);
        t
    }

    /// The static stiffness is the e-Manual's chain: (P/128)/885 of the stall torque per pulse.
    #[test]
    fn a_held_servo_pushes_back_with_the_documented_stiffness() {
        let mut t = servo_at(2048);
        let mut f = Firmware::default();
        assert_eq!(f.drive_nm(&t, 0.002), 0.0, "at its goal, at rest");
        t.put(addr::PRESENT_POSITION, &2058i32.to_le_bytes()); // pushed 10 pulses away
        let tau = f.drive_nm(&t, 0.002);
        let p = f64::from(t.u16_at(addr::POSITION_P_GAIN));
        let want = -(p / 128.0) * 10.0 / PWM_FULL * t.servo.model.stall_torque_nm();
        assert!((tau - want).abs() < 1e-12, "{tau} vs {want}");
    }

    /// The profile never asks for more than Profile Velocity, and gets to the goal.
    #[test]
    fn the_profile_bounds_the_speed_and_arrives() {
        let mut t = servo_at(2048);
        t.put(addr::PROFILE_VELOCITY, &20u32.to_le_bytes()); // 4.58 rpm
        t.put(addr::PROFILE_ACCELERATION, &5u32.to_le_bytes());
        t.put(addr::GOAL_POSITION, &2548i32.to_le_bytes());
        let mut f = Firmware::default();
        let v_max = 20.0 * 0.229 / 60.0 * 4096.0;
        let mut fastest = 0.0f64;
        for _ in 0..5000 {
            f.drive_nm(&t, 0.002);
            fastest = fastest.max(f.desired_pulse_s.abs());
        }
        assert!(
            fastest <= v_max + 1e-9 && fastest > 0.9 * v_max,
            "{fastest} vs {v_max}"
        );
        assert_eq!(f.desired_pulse, 2548.0);
    }

    /// Torque off, or a current-mode servo: the goal current, or nothing.
    #[test]
    fn current_mode_drives_the_goal_current_and_torque_off_nothing() {
        let mut t = servo_at(2048);
        t.put(addr::OPERATING_MODE, &[CURRENT_MODE]);
        t.put(addr::GOAL_CURRENT, &100i16.to_le_bytes());
        let mut f = Firmware::default();
        assert_eq!(f.drive_nm(&t, 0.002), t.servo.torque_nm(100));
        t.put(addr::TORQUE_ENABLE, &[0]);
        assert_eq!(f.drive_nm(&t, 0.002), 0.0);
    }
}
