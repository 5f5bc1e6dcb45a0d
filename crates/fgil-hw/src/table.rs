//! The servos' control table, an arm's servo map (from its profile) and the unit conversions.
//!
//! Addresses and units: ROBOTIS e-Manual, XM430-W350 and XM540-W270 control tables (the same
//! layout for both; `shared/crane_x7/NOTES.md` §1.4). Model numbers: ROBOTIS's model table
//! (dynamixel-workbench): XM430-W350 = 1020, XM540-W270 = 1120. IDs, models and the angle
//! convention `q = (raw − 2048)·2π/4096` with no sign flip: RT's CRANE-X7 ROS packages
//! (`shared/crane_x7/NOTES.md` §1.4), now in `assets/robots/crane_x7/profile.toml`. Torque
//! constants: fgil-core's servo models (`robot/servo_model.rs`).

use fgil_core::robot::Profile;

/// Control-table addresses (RAM area unless noted) and their sizes [bytes].
pub mod addr {
    /// Model Number (EEPROM, 2).
    pub const MODEL_NUMBER: u16 = 0;
    /// Firmware Version (EEPROM, 1).
    pub const FIRMWARE_VERSION: u16 = 6;
    /// ID (EEPROM, 1).
    pub const ID: u16 = 7;
    /// Baud Rate (EEPROM, 1).
    pub const BAUD_RATE: u16 = 8;
    /// Return Delay Time (EEPROM, 1) [2 µs].
    pub const RETURN_DELAY_TIME: u16 = 9;
    /// Operating Mode (EEPROM, 1): 0 current, 3 position.
    pub const OPERATING_MODE: u16 = 11;
    /// Drive Mode (EEPROM, 1): bit 0 reverses the direction.
    pub const DRIVE_MODE: u16 = 10;
    /// Homing Offset (EEPROM, 4, signed) [pulse].
    pub const HOMING_OFFSET: u16 = 20;
    /// PWM Limit (EEPROM, 2) [0.113 %]: Goal PWM's range is ±this (885: 100 %).
    pub const PWM_LIMIT: u16 = 36;
    /// Current Limit (EEPROM, 2) [2.69 mA]: Goal Current's range is ±this.
    pub const CURRENT_LIMIT: u16 = 38;
    /// Velocity Limit (EEPROM, 4) [0.229 rpm].
    pub const VELOCITY_LIMIT: u16 = 44;
    /// Max Position Limit (EEPROM, 4) [pulse]; in position modes only.
    pub const MAX_POSITION_LIMIT: u16 = 48;
    /// Min Position Limit (EEPROM, 4) [pulse]; in position modes only.
    pub const MIN_POSITION_LIMIT: u16 = 52;
    /// Shutdown (EEPROM, 1): the Hardware Error Status bits that shut the servo down.
    pub const SHUTDOWN: u16 = 63;
    /// Torque Enable (1).
    pub const TORQUE_ENABLE: u16 = 64;
    /// Status Return Level (1): 2 answers every instruction.
    pub const STATUS_RETURN_LEVEL: u16 = 68;
    /// Hardware Error Status (1).
    pub const HARDWARE_ERROR_STATUS: u16 = 70;
    /// Bus Watchdog (1) [20 ms]: 0 off; a servo that hears nothing for longer stops driving.
    pub const BUS_WATCHDOG: u16 = 98;
    /// Position D Gain (2); I (82) and P (84) follow: the position controller's PID.
    pub const POSITION_D_GAIN: u16 = 80;
    /// Position I Gain (2).
    pub const POSITION_I_GAIN: u16 = 82;
    /// Position P Gain (2).
    pub const POSITION_P_GAIN: u16 = 84;
    /// Goal PWM (2, signed) [0.113 %]: in Position Control Mode the limit of the PID's output.
    pub const GOAL_PWM: u16 = 100;
    /// Goal Current (2, signed) [2.69 mA].
    pub const GOAL_CURRENT: u16 = 102;
    /// Profile Acceleration (4) [214.577 rev/min²]; 0: unbounded.
    pub const PROFILE_ACCELERATION: u16 = 108;
    /// Profile Velocity (4) [0.229 rpm]; 0: unbounded.
    pub const PROFILE_VELOCITY: u16 = 112;
    /// Goal Position (4, signed) [pulse]: in Position Control Mode, within Min/Max Position
    /// Limit.
    pub const GOAL_POSITION: u16 = 116;
    /// Present Current (2, signed) [2.69 mA]; Present Velocity (4) follows at 128 and Present
    /// Position (4) at 132, so one sync read of 10 bytes from here gets all three.
    pub const PRESENT_CURRENT: u16 = 126;
    /// Present Velocity (4, signed) [0.229 rpm].
    pub const PRESENT_VELOCITY: u16 = 128;
    /// Present Position (4, signed) [pulse, 4096 per turn].
    pub const PRESENT_POSITION: u16 = 132;
    /// Present Input Voltage (2) [0.1 V].
    pub const PRESENT_INPUT_VOLTAGE: u16 = 144;
    /// Present Temperature (1) [°C].
    pub const PRESENT_TEMPERATURE: u16 = 146;
    /// Size of the emulated table (past Present Temperature).
    pub const TABLE_BYTES: usize = 256;
    /// Bytes read each tick from [`PRESENT_CURRENT`]: current, velocity, position.
    pub const STATE_BYTES: u16 = 10;
}

/// Goal PWM and PWM Limit at 100 % duty (e-Manual: 885 = 100 %).
pub const PWM_FULL: f64 = 885.0;

/// Operating Mode value of current control.
pub const CURRENT_MODE: u8 = 0;
/// Operating Mode value of position control (the servo's own PID, its profile, its position
/// limits).
pub const POSITION_MODE: u8 = 3;

/// A servo model (its datasheet facts and units live with the models, in fgil-core).
pub use fgil_core::robot::servo_model::ServoModel as Model;
pub use fgil_core::robot::servo_model::{CURRENT_LSB_A, VELOCITY_LSB_RPM};

/// The oldest firmware the driver runs on: the Bus Watchdog (98) and Drive Mode (10) need
/// v38 (e-Manual).
pub const MIN_FIRMWARE: u8 = 38;

/// Drive Mode (10) bit 2, the time-based profile (e-Manual): Profile Velocity and
/// Acceleration read as times [ms] instead of a speed and an acceleration.
pub const TIME_BASED_PROFILE: u8 = 0x04;

/// Drive Mode (10) bit 3, "Torque On by Goal Update" (e-Manual): a goal written would turn the
/// torque on by itself.
pub const TORQUE_ON_BY_GOAL_UPDATE: u8 = 0x08;

/// The Bus Watchdog's armed settings (× [`BUS_WATCHDOG_UNIT_SECS`]); 0 disarms it, −1 (0xFF)
/// reads as tripped.
pub const BUS_WATCHDOG_SETTINGS: std::ops::RangeInclusive<u8> = 1..=127;

/// The unit of Profile Acceleration (108) [rev/min²] (e-Manual); Profile Velocity (112) is
/// in Present Velocity's unit, [`VELOCITY_LSB_RPM`].
pub const PROFILE_ACCELERATION_UNIT_REV_MIN2: f64 = 214.577;

/// The Bus Watchdog's unit (ROBOTIS e-Manual, "Bus Watchdog (98)": 20 ms) [s].
pub const BUS_WATCHDOG_UNIT_SECS: f64 = 0.020;

/// The X series' Hardware Error Status bits (ROBOTIS e-Manual, "Shutdown (63)"), each a
/// shutdown: the servo clears its Torque Enable and needs a reboot.
pub const HARDWARE_ERRORS: [(u8, &str); 5] = [
    (0x01, "input voltage"),
    (0x04, "overheating"),
    (0x08, "motor encoder"),
    (0x10, "electrical shock"),
    (0x20, "overload"),
];

/// The errors named by a Hardware Error Status byte, e.g. "overload, overheating"; unknown
/// bits as hex; "cause unknown" for none.
pub fn hardware_error_names(bits: u8) -> String {
    let mut names: Vec<String> = HARDWARE_ERRORS
        .iter()
        .filter(|(b, _)| bits & b != 0)
        .map(|(_, n)| (*n).to_string())
        .collect();
    let known = HARDWARE_ERRORS.iter().fold(0, |a, (b, _)| a | b);
    if bits & !known != 0 {
        names.push(format!("bits {:#04x}", bits & !known));
    }
    match names.is_empty() {
        true => "cause unknown".into(), // a shutdown whose register reads 0 or could not be read
        false => names.join(", "),
    }
}

/// One axis's servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servo {
    /// Bus ID.
    pub id: u8,
    /// Model.
    pub model: Model,
    /// +1 or −1: the joint angle's sign against the servo's.
    pub direction: f64,
    /// The servo's raw position at joint angle 0 [pulse].
    pub zero_pulse: i32,
    /// Position D, I and P Gain (80, 82, 84) of RT's packages. The driver holds and moves the
    /// arm with the D and the P; it writes I 0 (its goal already carries the sag's
    /// correction: an integrator would add it twice), so the I here is the makers', for
    /// reference.
    pub position_gains: [u16; 3],
    /// Torque per ampere as the controller uses it [N·m/A] (the model's datasheet constant
    /// times the profile's `torque_constant_scale`).
    pub torque_constant_nm_per_a: f64,
    /// Joint units per radian of the servo: 1 on a revolute joint it drives directly, the
    /// linkage's m/rad on a prismatic one (the OpenMANIPULATOR-X's gripper). Every method
    /// below is in joint units: rad and N·m, or m and N through the linkage.
    pub joint_per_servo_rad: f64,
}

/// The servo map of an arm's profile, in the order of its axes: IDs, models, directions,
/// zeros and the position gains its makers set, with the profile's torque-constant scale.
pub fn servo_map(profile: &Profile) -> Vec<Servo> {
    profile
        .axes
        .iter()
        .map(|a| {
            let s = &a.servo;
            let [p, i, d] = s.position_gains_pid;
            Servo {
                id: s.id,
                model: s.model,
                direction: f64::from(s.direction),
                zero_pulse: s.zero_pulse,
                position_gains: [d, i, p],
                torque_constant_nm_per_a: profile.torque_constant_nm_per_a(a),
                joint_per_servo_rad: s.joint_per_servo_rad(),
            }
        })
        .collect()
}

/// Min and Max Position Limit (52, 48) of an arm's servos as its makers configure them, in
/// the order of its axes [pulse]: the emulated arm has them; the driver reads the real arm's
/// own.
pub fn makers_position_limits_pulse(profile: &Profile) -> Vec<(i32, i32)> {
    profile
        .axes
        .iter()
        .map(|a| {
            (
                a.servo.position_limits_pulse[0],
                a.servo.position_limits_pulse[1],
            )
        })
        .collect()
}

/// Pulses per turn of the position register.
pub const PULSES_PER_REV: f64 = fgil_core::robot::servo_model::PULSES_PER_REV as f64;

impl Servo {
    /// Joint angle of a raw position [rad, or m on a linkage].
    pub fn angle_rad(&self, raw: i32) -> f64 {
        self.direction
            * self.joint_per_servo_rad
            * f64::from(raw - self.zero_pulse)
            * std::f64::consts::TAU
            / PULSES_PER_REV
    }

    /// Raw position of a joint angle [pulse].
    pub fn pulse(&self, angle_rad: f64) -> i32 {
        let servo_rad = self.direction * angle_rad / self.joint_per_servo_rad;
        (servo_rad * PULSES_PER_REV / std::f64::consts::TAU).round() as i32 + self.zero_pulse
    }

    /// The joint range of the servo's Min and Max Position Limit [rad], lower first.
    pub fn range_rad(&self, min_pulse: i32, max_pulse: i32) -> (f64, f64) {
        let (a, b) = (self.angle_rad(min_pulse), self.angle_rad(max_pulse));
        (a.min(b), a.max(b))
    }

    /// The torque of a Current Limit [N·m] (its magnitude).
    pub fn current_limit_nm(&self, raw: u16) -> f64 {
        f64::from(raw) * CURRENT_LSB_A * self.torque_constant_nm_per_a / self.joint_per_servo_rad
    }

    /// The joint torque of a torque at the servo's horn [N·m, or N on a linkage].
    pub fn joint_torque_nm(&self, servo_nm: f64) -> f64 {
        self.direction * servo_nm / self.joint_per_servo_rad
    }

    /// The static stiffness of its position control at its [`Servo::position_gains`]
    /// [N·m/rad]: the e-Manual's chain, P/128 of PWM per pulse of error, 885 of PWM the
    /// stall torque at 12 V (see `servo_firmware`). What a held joint sags under a load.
    pub fn position_stiffness_nm_per_rad(&self) -> f64 {
        let p = f64::from(self.position_gains[2]);
        let servo = p / 128.0 / PWM_FULL * self.model.stall_torque_nm() * PULSES_PER_REV
            / std::f64::consts::TAU;
        servo / (self.joint_per_servo_rad * self.joint_per_servo_rad)
    }

    /// Joint velocity of a raw velocity [rad/s].
    pub fn velocity_rad_s(&self, raw: i32) -> f64 {
        self.direction
            * self.joint_per_servo_rad
            * f64::from(raw)
            * VELOCITY_LSB_RPM
            * std::f64::consts::TAU
            / 60.0
    }

    /// Raw velocity of a joint velocity [0.229 rpm], rounded.
    pub fn velocity_raw(&self, omega_rad_s: f64) -> i32 {
        let servo_rad_s = self.direction * omega_rad_s / self.joint_per_servo_rad;
        (servo_rad_s * 60.0 / (VELOCITY_LSB_RPM * std::f64::consts::TAU)).round() as i32
    }

    /// Joint torque of a raw current [N·m].
    pub fn torque_nm(&self, raw: i16) -> f64 {
        self.joint_torque_nm(f64::from(raw) * CURRENT_LSB_A * self.torque_constant_nm_per_a)
    }

    /// Raw goal current of a joint torque, rounded and clamped to `±limit_nm` first (a
    /// non-finite torque or limit gives 0).
    pub fn current_raw(&self, tau_nm: f64, limit_nm: f64) -> i16 {
        if !(limit_nm >= 0.0 && tau_nm.is_finite()) {
            return 0; // a NaN or negative limit would make `clamp` panic
        }
        let tau = (self.direction * tau_nm).clamp(-limit_nm, limit_nm);
        let servo_nm = tau * self.joint_per_servo_rad;
        let raw = servo_nm / (CURRENT_LSB_A * self.torque_constant_nm_per_a);
        raw.round().clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
    }
}

/// What one servo's EEPROM allows, in joint units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoLimits {
    /// Min/Max Position Limit (52/48) as a joint range [rad], lower first.
    pub range_rad: (f64, f64),
    /// Current Limit (38) [2.69 mA].
    pub current_limit_raw: u16,
    /// Current Limit as a torque [N·m].
    pub current_limit_nm: f64,
    /// Velocity Limit (44) [rad/s].
    pub velocity_limit_rad_s: f64,
    /// PWM Limit (36) [0.113 %]: Goal PWM's range in position control.
    pub pwm_limit_raw: u16,
}

#[cfg(test)]
mod tests {
    use super::{hardware_error_names, servo_map};

    /// A prismatic gripper behind its linkage: every conversion is the inverse of its pair,
    /// power is the same on both sides of the linkage (τ·ω of the servo = F·v of the joint),
    /// and the zero and direction reproduce ROBOTIS's humble mapping (servo −1.52 rad →
    /// 0.019 m open, 0.92 rad → −0.010 m).
    #[test]
    fn a_linkage_converts_both_ways_and_keeps_the_power() {
        #[allow(clippy::unwrap_used)]
        let omx = fgil_core::robot::Profile::builtin("open_manipulator_x").unwrap();
        let g = servo_map(&omx)[4];
        let pulse_of_servo_rad =
            |r: f64| 2048 + (r * 4096.0 / std::f64::consts::TAU).round() as i32;
        assert!((g.angle_rad(pulse_of_servo_rad(-1.52)) - 0.019).abs() < 5e-5);
        assert!((g.angle_rad(pulse_of_servo_rad(0.92)) + 0.010).abs() < 5e-5);
        for raw in [1057, 2099, 2264, 2648] {
            assert_eq!(g.pulse(g.angle_rad(raw)), raw);
        }
        assert_eq!(g.velocity_raw(g.velocity_rad_s(37)), 37);
        let f_n = 12.5;
        let raw = g.current_raw(f_n, f64::INFINITY);
        assert!((g.torque_nm(raw) - f_n).abs() < 0.5 * g.torque_nm(1).abs());
        // 1 N·m at the horn through 0.011885 m/rad is 84.1 N on the fingers, and one raw
        // velocity unit (0.229 rpm) 0.285 mm/s: the same 0.024 W both ways
        let (tau_servo, omega_servo) = (1.0, 0.229 * std::f64::consts::TAU / 60.0);
        let (f, v) = (g.joint_torque_nm(tau_servo), g.velocity_rad_s(1));
        assert!((f * v - g.direction * g.direction * tau_servo * omega_servo).abs() < 1e-12);
        assert!((f.abs() - 1.0 / 0.011885).abs() < 1e-9);
    }

    #[test]
    fn hardware_error_bits_are_named() {
        assert_eq!(hardware_error_names(0x24), "overheating, overload");
        assert_eq!(
            hardware_error_names(0x11),
            "input voltage, electrical shock"
        );
        assert_eq!(hardware_error_names(0x42), "bits 0x42");
        assert_eq!(hardware_error_names(0), "cause unknown");
    }
}
