//! What the driver reads of each servo's settings at connect: the settings it refuses to run
//! with, and the servo's own limits (the control table's layout: [`crate::table`]).

use crate::bus::{Bus, Port};
use crate::error::HwError;
use crate::table::*;

/// Refuses a servo whose settings would make the driver's numbers wrong or its stop unsafe: a
/// reversed direction (Drive Mode bit 0: the angles would be flipped), Torque On by Goal
/// Update (Drive Mode bit 3), a Return Delay Time (8 servos × the default 0.5 ms do not fit a
/// 2 ms period), a Status Return Level that does not answer writes.
pub fn check_settings<P: Port>(bus: &mut Bus<P>, s: &Servo) -> Result<(), HwError> {
    let setup = |what: String| {
        Err(HwError::Setup(format!("servo ID {}: {what} (set it with ROBOTIS's Dynamixel Wizard, torque off; see docs/hardware.md)", s.id)))
    };
    let mut b = [0u8; 4];
    bus.read(s.id, addr::STATUS_RETURN_LEVEL, &mut b[..1])?;
    if b[0] != 2 {
        return setup(format!(
            "Status Return Level {} — it must be 2 (answer every instruction)",
            b[0]
        ));
    }
    bus.read(s.id, addr::RETURN_DELAY_TIME, &mut b[..1])?;
    if b[0] != 0 {
        return setup(format!(
            "Return Delay Time {} × 2 µs — it must be 0 for 500 Hz",
            b[0]
        ));
    }
    bus.read(s.id, addr::DRIVE_MODE, &mut b[..1])?;
    if b[0] & 1 != 0 {
        return setup("Drive Mode reverses the direction — the driver expects bit 0 clear".into());
    }
    if b[0] & TIME_BASED_PROFILE != 0 {
        return setup(
            "Drive Mode bit 2 (time-based profile) is set — Profile Velocity would be read as \
             a time in ms and a gentle move become a jerk; clear it"
                .into(),
        );
    }
    if b[0] & TORQUE_ON_BY_GOAL_UPDATE != 0 {
        return setup(
            "Drive Mode bit 3 (Torque On by Goal Update) is set — a goal written would turn \
             the torque on by itself, past the driver's torque-off; clear it"
                .into(),
        );
    }
    // A Homing Offset is accepted: Present Position includes it, and the driver's zero is
    // where Present Position reads 2048, as RT's packages read it; `check` shows it.
    Ok(())
}

/// Reads servo `s`'s own limits (Current, Velocity, Max and Min Position Limit).
pub fn read_limits<P: Port>(bus: &mut Bus<P>, s: &Servo) -> Result<ServoLimits, HwError> {
    let mut b = [0u8; 4];
    bus.read(s.id, addr::CURRENT_LIMIT, &mut b[..2])?;
    let current_limit_raw = u16::from_le_bytes([b[0], b[1]]);
    bus.read(s.id, addr::VELOCITY_LIMIT, &mut b)?;
    let velocity_raw = i32::from_le_bytes(b);
    bus.read(s.id, addr::MAX_POSITION_LIMIT, &mut b)?;
    let max_pulse = i32::from_le_bytes(b);
    bus.read(s.id, addr::MIN_POSITION_LIMIT, &mut b)?;
    let min_pulse = i32::from_le_bytes(b);
    bus.read(s.id, addr::PWM_LIMIT, &mut b[..2])?;
    let pwm_limit_raw = u16::from_le_bytes([b[0], b[1]]);
    Ok(ServoLimits {
        pwm_limit_raw,
        range_rad: s.range_rad(min_pulse, max_pulse),
        current_limit_raw,
        current_limit_nm: s.current_limit_nm(current_limit_raw),
        velocity_limit_rad_s: s.velocity_rad_s(velocity_raw).abs(),
    })
}
