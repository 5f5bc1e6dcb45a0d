//! The arm under the servos' own position control (Operating Mode 3): held where it stands,
//! moved to a pose through the servos' own velocity profile, and handed to current control.
//!
//! This is how RT's drivers and the lab's code start and stop the CRANE-X7: a servo in
//! position mode holds its goal by itself, so an arm parked this way keeps holding if the
//! computer dies, is unplugged or is killed (the Bus Watchdog is disarmed while holding; in
//! current mode it is armed, and a silent host means no drive). Changing Operating Mode is an
//! EEPROM write and needs the torque off: every switch is a few packets with the arm limp,
//! measured and kept in [`DxlPlant::limp_secs`].

use super::{DxlPlant, HwError, Mode};
use crate::bus::Port;
use crate::table::{addr, CURRENT_MODE, POSITION_MODE};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The farthest an axis may stand from where a run starts [rad], by default: half the default
/// arm's position-tracking bound (0.1 rad), which the supervisor checks from the first tick
/// (the record's start in playback; the leader in teleoperation). A run also refuses more
/// than half its own profile's bound.
pub const MAX_START_TOLERANCE_RAD: f64 = 0.05;

/// How a move under the servos' position control may go.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveLimits {
    /// The speed of the axis with the farthest to go [rad/s]; the others are slower, so
    /// that every axis arrives together (a straight line in joint space).
    pub speed_rad_s: f64,
    /// Its acceleration [rad/s²].
    pub accel_rad_s2: f64,
    /// Goal PWM as a fraction of full duty (0, 1]: at a stall, this fraction of the stall
    /// torque is all a servo pushes with.
    pub drive_fraction: f64,
    /// A move has arrived when every axis is this close to its goal [rad].
    pub tolerance_rad: f64,
}

impl MoveLimits {
    /// A move of 1 rad in about 4 s (RT's ROS 1 driver moves to its home pose over 5 s), at
    /// most 60 % of the servos' drive.
    pub const GENTLE: Self = Self {
        speed_rad_s: 0.3,
        accel_rad_s2: 0.5,
        drive_fraction: 0.6,
        tolerance_rad: 0.03,
    };

    /// Refuses limits that are not finite and positive, or a drive beyond full duty.
    pub fn validate(&self) -> Result<(), HwError> {
        let pos = |x: f64| x.is_finite() && x > 0.0;
        let ok = pos(self.speed_rad_s)
            && self.speed_rad_s <= 2.0
            && pos(self.accel_rad_s2)
            && pos(self.tolerance_rad)
            && pos(self.drive_fraction)
            && self.drive_fraction <= 1.0;
        match ok {
            true => Ok(()),
            false => Err(HwError::Setup(format!(
                "move limits {self:?}: speed within 0–2 rad/s, acceleration and tolerance > 0, drive within 0–1"
            ))),
        }
    }
}

/// What a move did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveReport {
    /// How long it took [s].
    pub secs: f64,
    /// The largest distance of an axis from its goal at the end [rad].
    pub error_rad: f64,
    /// The fastest an axis moved [rad/s].
    pub fastest_rad_s: f64,
}

/// The unit of Profile Velocity [rad/s] (0.229 rpm).
const PROFILE_VELOCITY_RAD_S: f64 =
    fgil_core::robot::servo_model::VELOCITY_LSB_RPM * std::f64::consts::TAU / 60.0;
/// The unit of Profile Acceleration [rad/s²] (214.577 rev/min²).
const PROFILE_ACCEL_RAD_S2: f64 =
    crate::table::PROFILE_ACCELERATION_UNIT_REV_MIN2 * std::f64::consts::TAU / 3600.0;
/// The largest sag a goal is corrected for [rad]: beyond it the stiffness model is not
/// trusted (a servo whose gains are not the driver's).
const MAX_SAG_RAD: f64 = 0.1;
/// Slower than this, an axis is at rest [rad/s]: two pulses of the encoder (1.5 mrad each)
/// in a watch, so that a servo dithering by one pulse at its goal has arrived.
const AT_REST_RAD_S: f64 = 2.0 * std::f64::consts::TAU / 4096.0 / 0.02;
/// The longest a hand-over is waited for to settle [s].
const SETTLE_SECS: f64 = 1.0;
/// How far a move's nib may dip below both its ends [m].
const DIP_M: f64 = 0.01;
/// How often a move is watched.
const WATCH_EVERY: Duration = Duration::from_millis(20);

impl<P: Port> DxlPlant<P> {
    /// The servos' own position control holds the arm where it stands (torque on, Bus
    /// Watchdog off): goals, gains and profile written and read back first, then the mode
    /// switch with the arm limp for as long as its packets take.
    pub fn hold_here(&mut self, limits: &MoveLimits) -> Result<(), HwError> {
        self.take_hold_retrying(limits)?;
        self.settle()
    }

    /// [`Self::take_hold`] up to three times, the line drained quiet before each: the answers
    /// of the loop's or the brake's last reads may still be arriving (a loaded host stopped
    /// waiting for them), and one of them taken for the hold's own failed it, and the torque
    /// went off. Each step is safe to repeat.
    pub(super) fn take_hold_retrying(&mut self, limits: &MoveLimits) -> Result<(), HwError> {
        let mut last = Ok(());
        for _ in 0..3 {
            let _ = self.bus.drain(super::CONFIRM_QUIET);
            last = self.take_hold(limits);
            if last.is_ok() {
                break;
            }
        }
        last
    }

    /// [`Self::hold_here`] but for the wait to settle: a few packets.
    pub(super) fn take_hold(&mut self, limits: &MoveLimits) -> Result<(), HwError> {
        limits.validate()?;
        self.clear_tripped_watchdog()?; // a tripped one locks the goals
        self.sync_state_patiently()?;
        let goal: Vec<f64> = self.theta.clone();
        if self.mode == Mode::Holding {
            self.write_position_goals(&goal, None, limits)?;
            return self.set_watchdog_confirmed(0);
        }
        // the switch resets the gains, the profile and Goal PWM (e-Manual, Operating Mode):
        // the goals are written after it, the arm limp meanwhile
        let switched = Instant::now();
        let held = self
            .switch_mode(POSITION_MODE)
            .and_then(|()| self.write_position_goals(&goal, None, limits))
            .and_then(|()| self.torque_on_confirmed());
        self.limp_secs = switched.elapsed().as_secs_f64();
        held?;
        self.mode = Mode::Holding;
        self.set_watchdog_confirmed(0)
    }

    /// Torque Enable 1 written and read back from every servo, up to three times (a sync
    /// write has no answer: a lost one would leave the arm limp while the driver believed
    /// it held); a servo that shut down is let be (it cannot, until rebooted).
    pub(super) fn torque_on_confirmed(&mut self) -> Result<(), HwError> {
        self.torque_on = true;
        let n = self.ids.len();
        let (mut on, mut err) = (vec![0u8; n], vec![0u8; n]);
        for _ in 0..3 {
            self.set_torque(true)?;
            let (bus, ids) = (&mut self.bus, &self.ids);
            bus.patiently(|bus| -> Result<(), HwError> {
                bus.sync_read_alerted(ids, addr::TORQUE_ENABLE, 1, &mut on)?;
                bus.sync_read_alerted(ids, addr::HARDWARE_ERROR_STATUS, 1, &mut err)?;
                Ok(())
            })?;
            if (0..n).all(|i| on[i] == 1 || err[i] != 0) {
                return Ok(());
            }
        }
        let i = (0..n).find(|&i| on[i] != 1 && err[i] == 0).unwrap_or(0);
        Err(HwError::Setup(format!(
            "servo ID {}: Torque Enable reads {} after three writes of 1",
            self.ids[i], on[i]
        )))
    }

    /// A Bus Watchdog tripped by an earlier silence cleared (0 written, read back), before
    /// goals are written: while tripped it refuses them.
    fn clear_tripped_watchdog(&mut self) -> Result<(), HwError> {
        let n = self.ids.len();
        let mut got = vec![0u8; n];
        let (bus, ids) = (&mut self.bus, &self.ids);
        bus.patiently(|bus| bus.sync_read_alerted(ids, addr::BUS_WATCHDOG, 1, &mut got))?;
        match got.contains(&0xFF) {
            true => self.set_watchdog_confirmed(0),
            false => Ok(()),
        }
    }

    /// Waits until the held arm is at rest (every axis slower than [`AT_REST_RAD_S`] at three
    /// watches in a row), at most [`SETTLE_SECS`]: a move that began while the hand-over
    /// still rang would start from where the arm swung to.
    pub(super) fn settle(&mut self) -> Result<(), HwError> {
        let began = Instant::now();
        let (mut prev, mut prev_t, mut calm) = (self.theta.clone(), began, 0);
        while calm < 3 && began.elapsed().as_secs_f64() < SETTLE_SECS {
            std::thread::sleep(WATCH_EVERY);
            self.sync_state_patiently()?;
            let dt = prev_t.elapsed().as_secs_f64();
            let resting = (0..self.theta.len())
                .all(|i| self.servo_rad(i, self.theta[i] - prev[i]) / dt < AT_REST_RAD_S);
            calm = if resting { calm + 1 } else { 0 };
            prev.copy_from_slice(&self.theta);
            prev_t = Instant::now();
        }
        Ok(())
    }

    /// Moves the held arm to `target_rad` through the servos' profiles (every axis arriving
    /// together), watching it: an axis faster than its velocity limit, or a move that has not
    /// arrived in twice its planned time and 3 s, stops it where it stands, still held.
    pub fn move_to(
        &mut self,
        target_rad: &[f64],
        limits: &MoveLimits,
    ) -> Result<MoveReport, HwError> {
        self.move_until(target_rad, limits, &AtomicBool::new(false))
    }

    /// [`Self::move_to`] that `stop` (Ctrl-C) ends where the arm stands, still held.
    fn move_until(
        &mut self,
        target_rad: &[f64],
        limits: &MoveLimits,
        stop: &AtomicBool,
    ) -> Result<MoveReport, HwError> {
        if self.mode != Mode::Holding {
            return Err(HwError::Setup(
                "a move needs the arm held (hold_here)".into(),
            ));
        }
        self.inside_limits(target_rad)?;
        self.sync_state_patiently()?;
        let far = self
            .theta
            .iter()
            .zip(target_rad)
            .map(|(t, g)| (t - g).abs())
            .fold(0.0, f64::max);
        let planned = far / limits.speed_rad_s + limits.speed_rad_s / limits.accel_rad_s2;
        let start: Vec<f64> = self.theta.clone();
        self.no_dip(&start, target_rad)?;
        self.write_position_goals(target_rad, Some(&start), limits)?;
        self.watch_move(target_rad, limits, 2.0 * planned + 3.0, stop)
    }

    /// Holds the arm, moves it to `pose_rad` — from above: first to the pose
    /// [`LIFT_M`](super::LIFT_M) back along the pen from it, so that the pen does not drag
    /// across the board on the way — and refuses to go on unless every axis stands within
    /// `tolerance_rad` of it: where a run starts. `stop` (Ctrl-C) ends the move where the arm
    /// stands, still held.
    pub fn start_at(
        &mut self,
        pose_rad: &[f64],
        tolerance_rad: f64,
        stop: &AtomicBool,
    ) -> Result<MoveReport, HwError> {
        if !(tolerance_rad.is_finite() && tolerance_rad > 0.0) {
            return Err(HwError::Setup(format!(
                "a start tolerance of {tolerance_rad} rad: finite and > 0"
            )));
        }
        // a move arrives within the start's tolerance when that is the tighter
        let moves = MoveLimits {
            tolerance_rad: self.params.moves.tolerance_rad.min(tolerance_rad),
            ..self.params.moves
        };
        self.hold_here(&moves)?;
        // up where it stands, across above the start, down to it (a leg with no pose within
        // the limits is left out)
        let legs = [self.lifted_pose(), self.lifted_from(pose_rad)];
        let mut moved = MoveReport {
            secs: 0.0,
            error_rad: 0.0,
            fastest_rad_s: 0.0,
        };
        for q in legs.into_iter().flatten().chain([pose_rad.to_vec()]) {
            let m = self.move_until(&q, &moves, stop)?;
            moved.secs += m.secs;
            moved.fastest_rad_s = moved.fastest_rad_s.max(m.fastest_rad_s);
            moved.error_rad = m.error_rad;
        }
        self.check_start_pose(pose_rad, tolerance_rad)?;
        Ok(moved)
    }

    /// Refuses a straight move in joint space that would take the nib more than [`DIP_M`]
    /// below both its ends (through the board, most likely), checked at 40 points.
    fn no_dip(&self, from_rad: &[f64], to_rad: &[f64]) -> Result<(), HwError> {
        let z = |q: &[f64]| -> Result<f64, HwError> {
            Ok(self.robot.forward_kinematics(q)?.translation.vector.z)
        };
        let floor = z(from_rad)?.min(z(to_rad)?) - DIP_M;
        let mut q = from_rad.to_vec();
        for k in 1..40 {
            let s = f64::from(k) / 40.0;
            for (i, v) in q.iter_mut().enumerate() {
                *v = from_rad[i] + s * (to_rad[i] - from_rad[i]);
            }
            let below = floor - z(&q)?;
            if below > 0.0 {
                return Err(HwError::Setup(format!(
                    "the straight move would take the nib {:.0} mm below both its ends (through the board?); refused, the arm held where it stands: move it higher first (`fgil-hw park`)",
                    (below + DIP_M) * 1e3
                )));
            }
        }
        Ok(())
    }

    fn watch_move(
        &mut self,
        target_rad: &[f64],
        limits: &MoveLimits,
        timeout_secs: f64,
        stop: &AtomicBool,
    ) -> Result<MoveReport, HwError> {
        let began = Instant::now();
        let (mut fastest, mut prev, mut prev_t) = (0.0f64, self.theta.clone(), began);
        loop {
            std::thread::sleep(WATCH_EVERY);
            self.sync_state_patiently()?;
            let now = Instant::now();
            let dt = now.duration_since(prev_t).as_secs_f64();
            // speeds and errors of the servos' own angles: a linkage's axis moves in metres
            let speed = |i: usize| self.servo_rad(i, self.theta[i] - prev[i]) / dt;
            let over = (0..self.theta.len()).find(|&i| speed(i) > self.move_speed_limit(i, limits));
            fastest = (0..self.theta.len()).map(speed).fold(fastest, f64::max);
            let error_rad = (0..self.theta.len())
                .map(|i| self.servo_rad(i, self.theta[i] - target_rad[i]))
                .fold(0.0, f64::max);
            let secs = now.duration_since(began).as_secs_f64();
            if let Some(axis) = over {
                let at = speed(axis);
                self.stop_where_it_stands(limits)?;
                return Err(self.axis_error(axis, &format!("moved at {at:.2} rad/s, over its limit of {:.2}; stopped and held where it stands", self.move_speed_limit(axis, limits))));
            }
            // arrived: close, and at rest (a servo's profile may still be braking)
            let resting = (0..self.theta.len())
                .all(|i| self.servo_rad(i, self.theta[i] - prev[i]) / dt < AT_REST_RAD_S);
            if error_rad < limits.tolerance_rad && resting {
                return Ok(MoveReport {
                    secs,
                    error_rad,
                    fastest_rad_s: fastest,
                });
            }
            if stop.load(Ordering::Relaxed) {
                self.stop_where_it_stands(limits)?;
                return Err(HwError::Setup(
                    "interrupted during the move: the servos hold the arm where it stands".into(),
                ));
            }
            if secs > timeout_secs {
                let axis = farthest(&self.theta, target_rad);
                let at = (self.theta[axis], target_rad[axis]);
                self.stop_where_it_stands(limits)?;
                let what = format!(
                    "the move did not arrive within {timeout_secs:.1} s: it stands at {:.3} rad, {error_rad:.3} from its goal {:.3} (blocked, or too heavy for {:.0} % drive?); held where it stands",
                    at.0, at.1, limits.drive_fraction * 100.0
                );
                return Err(self.axis_error(axis, &what));
            }
            prev.copy_from_slice(&self.theta);
            prev_t = now;
        }
    }

    /// `joint_delta` of axis `axis` [rad, or m on a linkage] as its servo turns it [rad],
    /// unsigned: what the moves' speeds, tolerances and profiles are in.
    pub(super) fn servo_rad(&self, axis: usize, joint_delta: f64) -> f64 {
        let per = self
            .params
            .servos
            .get(axis)
            .map_or(1.0, |s| s.joint_per_servo_rad);
        (joint_delta / per).abs()
    }

    /// The move's speed guard [rad/s of the servo]: the tightest of the servo's own Velocity
    /// Limit, the lab's, and twice the planned speed (a servo set to a time-based profile, or
    /// running away).
    fn move_speed_limit(&self, axis: usize, limits: &MoveLimits) -> f64 {
        let own = self.own.get(axis).map_or(f64::INFINITY, |l| {
            self.servo_rad(axis, l.velocity_limit_rad_s)
        });
        let lab = self
            .params
            .profile
            .axes
            .get(axis)
            .map_or(f64::INFINITY, |a| {
                self.servo_rad(axis, a.velocity_limit_rad_s)
            });
        // twice the planned speed and two encoder pulses a watch
        own.min(lab).min(2.0 * limits.speed_rad_s + AT_REST_RAD_S)
    }

    fn stop_where_it_stands(&mut self, limits: &MoveLimits) -> Result<(), HwError> {
        self.sync_state_patiently()?;
        let here = self.theta.clone();
        self.write_position_goals(&here, None, limits)
    }

    /// Refuses a target outside the limits the driver enforces, naming the axis.
    fn inside_limits(&self, target_rad: &[f64]) -> Result<(), HwError> {
        if target_rad.len() != self.theta.len() {
            return Err(HwError::Setup(format!(
                "a pose of {} angles for an arm of {} axes",
                target_rad.len(),
                self.theta.len()
            )));
        }
        let out = (target_rad.iter().zip(&self.params.joint_limits_rad))
            .position(|(t, (lo, hi))| !(lo..=hi).contains(&t));
        match out {
            Some(axis) => {
                let (lo, hi) = self.params.joint_limits_rad[axis];
                Err(self.axis_error(
                    axis,
                    &format!(
                        "goal {:.3} rad is outside its limits [{lo:.3}, {hi:.3}]",
                        target_rad[axis]
                    ),
                ))
            }
            None => Ok(()),
        }
    }

    /// Goal PWM, profile and goal positions (clamped into each servo's own range), then read
    /// back: a sync write has no answer, and a lost one would leave an old goal. With `from`,
    /// each axis's profile is scaled by its share of the move so that all arrive together.
    fn write_position_goals(
        &mut self,
        goal_rad: &[f64],
        from: Option<&[f64]>,
        limits: &MoveLimits,
    ) -> Result<(), HwError> {
        let n = self.ids.len();
        // in the servos' angles: Profile Velocity and Acceleration are the servo's
        let far = from.map_or(0.0, |f| {
            (0..n)
                .map(|i| self.servo_rad(i, f[i] - goal_rad[i]))
                .fold(0.0, f64::max)
        });
        let sag = self.sag_rad(goal_rad)?;
        let mut block = vec![0u8; n * 20]; // 100..120: Goal PWM … Goal Position
        for (i, s) in self.params.servos.iter().enumerate() {
            let share = match (from, far > 0.0) {
                (Some(f), true) => self.servo_rad(i, f[i] - goal_rad[i]) / far,
                _ => 1.0,
            };
            let (lo, hi) = self.own_range_pulse(i);
            // a hold where the arm stands takes its goal at once (Profile 0: unbounded), so
            // that the sag's correction is there from the first period; a hold that must
            // first bring an axis back inside its own range, and every move, go gently
            let snap = from.is_none() && (lo..=hi).contains(&s.pulse(goal_rad[i]));
            let units = |x: f64, unit: f64| match snap {
                true => 0,
                // the nearest unit (0.5 rad/s² is 1.3 units: up would be 50 % more)
                false => ((x * share / unit).round() as u32).max(1),
            };
            let pwm_limit = self.own.get(i).map_or(885, |l| l.pwm_limit_raw);
            let pwm = (f64::from(pwm_limit) * limits.drive_fraction).round() as i16;
            let b = &mut block[i * 20..i * 20 + 20];
            b[0..2].copy_from_slice(&pwm.to_le_bytes());
            b[8..12]
                .copy_from_slice(&units(limits.accel_rad_s2, PROFILE_ACCEL_RAD_S2).to_le_bytes());
            b[12..16]
                .copy_from_slice(&units(limits.speed_rad_s, PROFILE_VELOCITY_RAD_S).to_le_bytes());
            let goal = s.pulse(goal_rad[i] + sag[i]).clamp(lo, hi);
            b[16..20].copy_from_slice(&goal.to_le_bytes());
        }
        self.write_verified(addr::GOAL_PWM, 20, &block, Some(2..8))?;
        // RT's P and D; no I: with the sag in the goal an integrator would add it twice
        let gains: Vec<u8> = (self.params.servos.iter())
            .flat_map(|s| [s.position_gains[0], 0, s.position_gains[2]])
            .flat_map(u16::to_le_bytes)
            .collect();
        self.write_verified(addr::POSITION_D_GAIN, 6, &gains, None)
    }

    /// How far each joint held at `pose_rad` would sag under gravity [rad]: the gravity torque
    /// over the servo's stiffness, at most [`MAX_SAG_RAD`]. Added to the goal, the arm stands
    /// at the pose instead of below it, and a hand-over to position control does not drop
    /// it by that much (it did: J4 at 0.45 rad/s for 60 ms).
    fn sag_rad(&mut self, pose_rad: &[f64]) -> Result<Vec<f64>, HwError> {
        let mut g = vec![0.0; pose_rad.len()];
        self.robot
            .gravity_torques_into(pose_rad, &mut self.workspace, &mut g)?;
        Ok((g.iter().zip(&self.params.servos))
            .map(|(t, s)| {
                let max = MAX_SAG_RAD * s.joint_per_servo_rad; // the servo's 0.1 rad
                (t / s.position_stiffness_nm_per_rad()).clamp(-max, max)
            })
            .collect())
    }

    /// A sync write of `len` bytes a servo at `address`, read back; the bytes `keep` of each
    /// servo's block are written as they read (Goal Current and Velocity, not ours).
    fn write_verified(
        &mut self,
        address: u16,
        len: u16,
        data: &[u8],
        keep: Option<std::ops::Range<usize>>,
    ) -> Result<(), HwError> {
        let n = usize::from(len);
        let mut got = vec![0u8; data.len()];
        let ids = self.ids.clone();
        let mut data = data.to_vec();
        self.bus.patiently(|bus| -> Result<(), HwError> {
            if let Some(r) = &keep {
                // what is not ours to write stays as it is: read it first
                bus.sync_read_alerted(&ids, address, len, &mut got)?;
                for (d, g) in data.chunks_exact_mut(n).zip(got.chunks_exact(n)) {
                    d[r.clone()].copy_from_slice(&g[r.clone()]);
                }
            }
            bus.sync_write(&ids, address, len, &data)?;
            bus.sync_read_alerted(&ids, address, len, &mut got)?;
            Ok(())
        })?;
        let bad = (data.chunks_exact(n).zip(got.chunks_exact(n))).position(|(d, g)| d != g);
        match bad {
            Some(i) => Err(HwError::Setup(format!(
                "servo ID {}: {len} bytes at address {address} read back other than written (a Goal Position outside its own limits is refused)",
                ids[i]
            ))),
            None => Ok(()),
        }
    }

    /// Torque off, Operating Mode `mode` written and read back. The torque stays off.
    pub(super) fn switch_mode(&mut self, mode: u8) -> Result<(), HwError> {
        self.set_torque(false)?;
        self.torque_on = false;
        let n = self.ids.len();
        let (bus, ids) = (&mut self.bus, &self.ids);
        let mut got = vec![0u8; n];
        bus.patiently(|bus| -> Result<(), HwError> {
            bus.sync_write(ids, addr::OPERATING_MODE, 1, &vec![mode; n])?;
            bus.sync_read_alerted(ids, addr::OPERATING_MODE, 1, &mut got)?;
            Ok(())
        })?;
        match got.iter().position(|&m| m != mode) {
            Some(i) => Err(HwError::Setup(format!(
                "servo ID {}: Operating Mode reads {} after {mode} was written; the torque stays off",
                ids[i], got[i]
            ))),
            None => {
                self.mode = match mode {
                    CURRENT_MODE => Mode::Current,
                    _ => Mode::Limp,
                };
                Ok(())
            }
        }
    }

    /// The servo's own position range [pulse], lower first.
    fn own_range_pulse(&self, axis: usize) -> (i32, i32) {
        let s = &self.params.servos[axis];
        let (lo, hi) = self.own.get(axis).map_or((-1e9, 1e9), |l| l.range_rad);
        let (a, b) = (s.pulse(lo), s.pulse(hi));
        (a.min(b), a.max(b))
    }

    fn axis_error(&self, axis: usize, what: &str) -> HwError {
        let name = self
            .params
            .profile
            .axes
            .get(axis)
            .map_or("?", |a| a.joint.as_str());
        HwError::Setup(format!("axis {axis} ({name}): {what}"))
    }
}

/// The axis farthest from its goal.
fn farthest(theta_rad: &[f64], goal_rad: &[f64]) -> usize {
    let off = |i: usize| (theta_rad[i] - goal_rad[i]).abs();
    (0..theta_rad.len()).fold(0, |m, i| if off(i) > off(m) { i } else { m })
}
