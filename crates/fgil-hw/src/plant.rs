//! The real arm as a [`Plant`] of fgil-core's control loop.
//!
//! Per tick: `read` is one sync read of present current, velocity and position (10 bytes a
//! servo) and `write` one sync write of goal current; both use buffers sized at construction.
//! The driver enforces its own limits: torques are clamped to the profile's limits, an angle
//! outside the joint limits is a fault. A watchdog turns `max_comm_errors` failed reads or
//! writes in a row, or `max_late_ticks` late writes in a row, into a [`PlantFault`]; the loop
//! then calls [`Plant::halt`]: a braking hold where the arm is (position loop plus gravity),
//! then what [`OnStop`] says — by default the servos' own position control holds the arm
//! with the pen lifted, torque on ([`posture`]). When a run starts the controller's torque is ramped in over `ramp_secs`
//! from the gravity-holding torque of the robot model, `τ = g(θ) + s·(τ^ref − g(θ))`, `s`
//! from 0 to 1: the arm neither sags (a limp arm ramped from zero falls while the ramp lasts)
//! nor gets the controller's full correction at once.

mod brake;
mod params;
mod posture;
mod rest;

pub use brake::Braking;
pub use params::DriverParams;
pub use posture::{MoveLimits, MoveReport, MAX_START_TOLERANCE_RAD};
pub use rest::{OnStop, LIFT_M};

use crate::bus::{Bus, BusError, Port};
pub(crate) use crate::error::HwError;
use crate::servo_settings::{check_settings, read_limits};
use crate::table::{addr, Model, Servo, ServoLimits, CURRENT_MODE};
use fgil_core::control_loop::{Plant, PlantFault, Tick};
use fgil_core::robot::Robot;
use std::time::{Duration, Instant};

/// The arm on its bus.
pub struct DxlPlant<P: Port> {
    bus: Bus<P>,
    params: DriverParams,
    robot: Robot,
    ids: Vec<u8>,
    state: Vec<u8>,
    goal: Vec<u8>,
    theta: Vec<f64>,
    gravity: Vec<f64>,
    workspace: fgil_core::robot::Workspace,
    read_errors: u32,
    write_errors: u32,
    torque_on: bool,
    late: u32,
    last_write: Option<Instant>,
    writes: u64,
    fault: Option<PlantFault>,
    /// Each servo's own limits, read at connect.
    own: Vec<ServoLimits>,
    /// Who drives the arm.
    mode: Mode,
    /// How long the last mode switch left the arm limp [s].
    limp_secs: f64,
}

/// Who drives the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Mode {
    /// Torque off.
    Limp,
    /// The servos' own position control, torque on.
    Holding,
    /// The driver's goal currents, torque on.
    Current,
}

/// The slowest answer to a sync read of the state a bus may give at connect [ms].
pub const MAX_ANSWER_MS: f64 = 10.0;

/// The limits of an arm on its bus, per axis.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmLimits {
    /// (lower, upper) [rad]: the tighter of the URDF's and the servo's position limits.
    pub joint_limits_rad: Vec<(f64, f64)>,
    /// |τ| [N·m]: the tighter of the controller's and the servo's Current Limit.
    pub tau_max_nm: Vec<f64>,
    /// The servos' Velocity Limits [rad/s].
    pub velocity_limit_rad_s: Vec<f64>,
}

/// What [`DxlPlant::check`] found of one servo.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServoReport {
    /// The servo expected.
    pub servo: Servo,
    /// Its model number and firmware, if it answered.
    pub answer: Option<(u16, u8)>,
    /// Present temperature [°C] and input voltage [V].
    pub temperature_c: Option<u8>,
    /// Input voltage [V].
    pub voltage_v: Option<f64>,
    /// Its Hardware Error Status when its answers carry the alert bit (it shut down); 0 if
    /// the register could not be read.
    pub hardware_error: Option<u8>,
}

impl ServoReport {
    /// Refused, naming the servo, unless it answered with the model expected and has not shut
    /// down.
    pub fn usable(&self) -> Result<(), HwError> {
        let s = self.servo;
        let refused = match (self.answer, self.hardware_error) {
            (None, _) => format!("servo ID {} ({}) does not answer", s.id, s.model.name()),
            (Some((m, _)), _) if m != s.model.number() => {
                let found =
                    Model::of_number(m).map_or(format!("model {m}"), |x| x.name().to_string());
                format!("servo ID {} is a {found}, expected a {}", s.id, s.model.name())
            }
            (Some(_), Some(bits)) => format!(
                "servo ID {} ({}) shut down: {}; reboot it (`fgil-hw reboot --port …`) or power-cycle the arm",
                s.id,
                s.model.name(),
                crate::table::hardware_error_names(bits)
            ),
            (Some((_, fw)), None) if fw < crate::table::MIN_FIRMWARE => format!(
                "servo ID {} ({}) runs firmware v{fw}: its Bus Watchdog, which stops it when the computer falls silent, needs v{} or later; update it with ROBOTIS's Dynamixel Wizard",
                s.id,
                s.model.name(),
                crate::table::MIN_FIRMWARE
            ),
            (Some(_), None) => return Ok(()),
        };
        Err(HwError::Setup(refused))
    }

    /// Whether the servo answered with the model expected and a firmware the driver can use.
    pub fn ok(&self) -> bool {
        self.answer.is_some_and(|(m, fw)| {
            m == self.servo.model.number() && fw >= crate::table::MIN_FIRMWARE
        })
    }
}

/// Pings every servo of `servos` and reads its temperature and voltage, and its Hardware
/// Error Status if it shut down (a shut-down servo still answers, with the alert bit).
pub fn check<P: Port>(bus: &mut Bus<P>, servos: &[Servo]) -> Vec<ServoReport> {
    bus.patiently(|bus| check_each(bus, servos))
}

fn check_each<P: Port>(bus: &mut Bus<P>, servos: &[Servo]) -> Vec<ServoReport> {
    servos
        .iter()
        .map(|&servo| {
            let pinged = bus.ping_alerted(servo.id).ok();
            let answer = pinged.map(|(a, _)| a);
            let mut t = [0u8; 1];
            let mut v = [0u8; 2];
            let temperature_c = answer
                .and_then(|_| {
                    bus.read_alerted(servo.id, addr::PRESENT_TEMPERATURE, &mut t)
                        .ok()
                })
                .map(|_| t[0]);
            let voltage_v = answer
                .and_then(|_| {
                    bus.read_alerted(servo.id, addr::PRESENT_INPUT_VOLTAGE, &mut v)
                        .ok()
                })
                .map(|_| f64::from(u16::from_le_bytes(v)) / 10.0);
            let hardware_error = match pinged {
                // alerted: shut down, even if why cannot be read (0: cause unknown)
                Some((_, true)) => Some(bus.read_hardware_error(servo.id).unwrap_or(0)),
                _ => None,
            };
            ServoReport {
                servo,
                answer,
                temperature_c,
                voltage_v,
                hardware_error,
            }
        })
        .collect()
}

impl<P: Port> DxlPlant<P> {
    /// Checks every servo (it answers, with the model expected, settings the driver can use)
    /// and reads its own limits, without dropping the arm: an arm held by the servos' position
    /// control stays held, one left driving in current control (a program that died) is held
    /// where it stands at once, a limp one stays limp until [`DxlPlant::hold_here`] or
    /// [`DxlPlant::enable`].
    pub fn connect(mut bus: Bus<P>, params: DriverParams, robot: Robot) -> Result<Self, HwError> {
        params.validate()?;
        for r in check(&mut bus, &params.servos) {
            r.usable()?;
        }
        let n = params.servos.len();
        let ids: Vec<u8> = params.servos.iter().map(|s| s.id).collect();
        let workspace = robot.workspace();
        let mut plant = Self {
            bus,
            robot,
            state: vec![0; n * usize::from(addr::STATE_BYTES)],
            goal: vec![0; n * 2],
            theta: vec![0.0; n],
            gravity: vec![0.0; n],
            workspace,
            ids,
            params,
            read_errors: 0,
            write_errors: 0,
            torque_on: false,
            late: 0,
            last_write: None,
            writes: 0,
            fault: None,
            own: Vec::with_capacity(n),
            mode: Mode::Limp,
            limp_secs: 0.0,
        };
        let servos = plant.params.servos.clone();
        plant.bus.patiently(|bus| -> Result<(), HwError> {
            for s in servos {
                check_settings(bus, &s)?;
            }
            Ok(())
        })?;
        plant.adopt_own_limits()?;
        plant.check_latency()?;
        plant.adopt_mode()?;
        Ok(plant)
    }

    /// Refuses a bus whose answers come later than [`MAX_ANSWER_MS`] (the median of five
    /// sync reads of the state): an FTDI adapter at its default latency timer (16 ms) would
    /// leave the arm limp that long at every mode switch and cannot carry a 500 Hz loop.
    fn check_latency(&mut self) -> Result<(), HwError> {
        let mut ms = Vec::with_capacity(5);
        for _ in 0..5 {
            let t0 = Instant::now();
            self.sync_state_patiently()?;
            ms.push(t0.elapsed().as_secs_f64() * 1e3);
        }
        ms.sort_by(f64::total_cmp);
        match ms[2] > MAX_ANSWER_MS {
            true => Err(HwError::Setup(format!(
                "the servos' answers take {:.1} ms (at most {MAX_ANSWER_MS}): the USB adapter's latency timer is probably at its 16 ms default; set it to 1 ms (docs/hardware.md, the udev rule)",
                ms[2]
            ))),
            false => Ok(()),
        }
    }

    /// Takes the arm as it is found (see [`DxlPlant::connect`]); a tripped Bus Watchdog of an
    /// earlier run is cleared (its goals refuse writes until then).
    fn adopt_mode(&mut self) -> Result<(), HwError> {
        let n = self.ids.len();
        let (mut torque, mut mode) = (vec![0u8; n], vec![0u8; n]);
        let (bus, ids) = (&mut self.bus, &self.ids);
        bus.patiently(|bus| -> Result<(), HwError> {
            bus.sync_write(ids, addr::BUS_WATCHDOG, 1, &vec![0; n])?;
            bus.sync_read(ids, addr::TORQUE_ENABLE, 1, &mut torque)?;
            bus.sync_read(ids, addr::OPERATING_MODE, 1, &mut mode)?;
            Ok(())
        })?;
        let held = |i: usize| torque[i] != 0 && mode[i] == crate::table::POSITION_MODE;
        if torque.iter().all(|&t| t == 0) {
            self.mode = Mode::Limp;
        } else if (0..n).all(held) {
            (self.mode, self.torque_on) = (Mode::Holding, true);
        } else {
            (self.mode, self.torque_on) = (Mode::Current, true);
            let moves = self.params.moves;
            self.hold_here(&moves)?;
        }
        Ok(())
    }

    /// How long the last switch of Operating Mode left the arm limp [s] (the packets between
    /// torque off and torque on).
    pub fn limp_secs(&self) -> f64 {
        self.limp_secs
    }

    /// Servo `i`'s goal current for a joint torque: by its calibrated constant, within the
    /// driver's current clamp.
    fn goal_raw(&self, i: usize, s: &crate::table::Servo, tau_nm: f64) -> i16 {
        let scale = self.params.calibration.torque_scale[i];
        s.current_raw(tau_nm / scale, self.params.tau_max_nm[i])
    }

    /// The torques the last goal currents command, by the nominal constants [N·m]: what
    /// calibration regresses (it allocates: not for the loop).
    pub fn commanded_nm(&self) -> Vec<f64> {
        (self.params.servos.iter().enumerate())
            .map(|(i, s)| s.torque_nm(i16::from_le_bytes([self.goal[2 * i], self.goal[2 * i + 1]])))
            .collect()
    }

    /// The calibration the driver runs with.
    pub fn calibration(&self) -> &crate::identify::calibration::Calibration {
        &self.params.calibration
    }

    /// The arm's profile.
    pub fn profile(&self) -> &fgil_core::robot::Profile {
        &self.params.profile
    }

    /// Whether the servos' own position control holds the arm.
    pub fn held(&self) -> bool {
        self.mode == Mode::Holding
    }

    /// Reads every servo's own limits and takes the tighter of them and the driver's: the
    /// joint range of its Min/Max Position Limit (which the servo itself ignores in current
    /// mode), the torque of its Current Limit (a goal beyond it the servo refuses and keeps the
    /// old one). A servo whose range excludes everything the driver allows is refused.
    fn adopt_own_limits(&mut self) -> Result<(), HwError> {
        let servos = self.params.servos.clone();
        let own = self.bus.patiently(|bus| {
            servos
                .iter()
                .map(|s| read_limits(bus, s))
                .collect::<Result<Vec<_>, HwError>>()
        })?;
        for (i, l) in own.iter().enumerate() {
            let (lo, hi) = self.params.joint_limits_rad[i];
            let (own_lo, own_hi) = l.range_rad;
            let tight = (lo.max(own_lo), hi.min(own_hi));
            let tau = self.params.tau_max_nm[i].min(l.current_limit_nm);
            if tight.0 >= tight.1 || tau.is_nan() || tau <= 0.0 {
                return Err(HwError::Setup(format!(
                    "servo ID {}: its own limits (positions {:.3}…{:.3} rad, Current Limit {} × 2.69 mA) leave the driver's ({lo:.3}…{hi:.3} rad) nothing to run in",
                    servos[i].id, own_lo, own_hi, l.current_limit_raw
                )));
            }
            self.params.joint_limits_rad[i] = tight;
            self.params.tau_max_nm[i] = tau;
        }
        self.own = own;
        Ok(())
    }

    /// The limits the driver enforces (the tighter of its settings and the servos' own) and
    /// the servos' Velocity Limits: what the loop's supervisor and laws are given on this arm.
    pub fn limits(&self) -> ArmLimits {
        ArmLimits {
            joint_limits_rad: self.params.joint_limits_rad.clone(),
            // the current clamps, in true torque
            tau_max_nm: (self.params.tau_max_nm.iter())
                .zip(&self.params.calibration.torque_scale)
                .map(|(t, s)| t * s)
                .collect(),
            velocity_limit_rad_s: self.own.iter().map(|l| l.velocity_limit_rad_s).collect(),
        }
    }

    /// The present joint angles [rad].
    pub fn angles(&mut self) -> Result<&[f64], HwError> {
        self.sync_state()?;
        Ok(&self.theta)
    }

    /// Refuses to start unless every axis is within `tolerance_rad` of `expected_rad` (of its
    /// servo's angle: a linkage's axis converts it).
    pub fn check_start_pose(
        &mut self,
        expected_rad: &[f64],
        tolerance_rad: f64,
    ) -> Result<(), HwError> {
        // before the loop: not real time (see Bus::patiently)
        let (bus, ids, state) = (&mut self.bus, &self.ids, &mut self.state);
        bus.patiently(|bus| bus.sync_read(ids, addr::PRESENT_CURRENT, addr::STATE_BYTES, state))?;
        self.decode_angles();
        let far = (self.theta.iter().zip(expected_rad))
            .enumerate()
            .find(|&(i, (t, e))| self.servo_rad(i, t - e) > tolerance_rad);
        if let Some((axis, (t, e))) = far {
            return Err(HwError::Setup(format!(
                "axis {} ({}) is at {t:.3} rad, {:.3} rad from the start pose {e:.3}; move the arm there first",
                axis,
                self.params.profile.axes.get(axis).map_or("?", |a| a.joint.as_str()),
                (t - e).abs()
            )));
        }
        Ok(())
    }

    /// Hands the arm to current control, torque on with zero goal current (the ramp starts
    /// from the gravity torque), its Bus Watchdog armed; refuses if an axis stands outside
    /// its joint limits. From position control, the switch leaves the arm limp for
    /// [`DxlPlant::limp_secs`].
    pub fn enable(&mut self) -> Result<(), HwError> {
        self.enable_unarmed()?;
        self.arm_watchdog()
    }

    /// [`Self::enable`] but the watchdog: for two arms, whose buses one thread serves, each
    /// armed once both are enabled ([`crate::arms::Arms::enable`]).
    pub(crate) fn enable_unarmed(&mut self) -> Result<(), HwError> {
        self.sync_state_patiently()?;
        let out = self
            .theta
            .iter()
            .zip(&self.params.joint_limits_rad)
            .position(|(t, (lo, hi))| !(lo..=hi).contains(&t));
        if let Some(axis) = out {
            let (lo, hi) = self.params.joint_limits_rad[axis];
            return Err(HwError::Setup(format!(
                "axis {axis} ({}) stands at {:.3} rad, outside its limits [{lo:.3}, {hi:.3}]; move it back (it stays as it was: held by its servos, or limp)",
                self.params.profile.axes.get(axis).map_or("?", |a| a.joint.as_str()),
                self.theta[axis]
            )));
        }
        let switched = Instant::now();
        let entered = self.enter_current();
        self.limp_secs = switched.elapsed().as_secs_f64();
        if let Err(e) = entered {
            // the arm may stand limp in current control: back to its servos' position control
            let moves = self.params.moves;
            let _ = self.take_hold_retrying(&moves);
            return Err(e);
        }
        self.writes = 0;
        self.last_write = None;
        Ok(())
    }

    /// The Bus Watchdog armed in current control (on failure the arm goes back to its
    /// servos' position control).
    pub(crate) fn arm_watchdog(&mut self) -> Result<(), HwError> {
        let armed = self.set_watchdog_confirmed(self.params.bus_watchdog_20ms);
        if armed.is_err() {
            let moves = self.params.moves;
            let _ = self.take_hold_retrying(&moves);
        }
        armed
    }

    /// The switch to current control: Goal Current 0 confirmed, the torque on and read
    /// back, at once the gravity torque (the loop's ramp starts from it: until its first
    /// write the arm would otherwise hang on nothing).
    fn enter_current(&mut self) -> Result<(), HwError> {
        if self.mode != Mode::Current {
            self.switch_mode(CURRENT_MODE)?;
        }
        self.zero_goals_confirmed()?;
        self.mode = Mode::Current; // from here on, every way out brakes and rests (halt, Drop)
        self.torque_on_confirmed()?;
        self.robot
            .gravity_torques_into(&self.theta, &mut self.workspace, &mut self.gravity)?;
        for (i, s) in self.params.servos.iter().enumerate() {
            let raw = self.goal_raw(i, s, self.gravity[i]);
            self.goal[2 * i..2 * i + 2].copy_from_slice(&raw.to_le_bytes());
        }
        Ok(self
            .bus
            .sync_write(&self.ids, addr::GOAL_CURRENT, 2, &self.goal)?)
    }

    /// Goal Current 0 on every servo, each write acknowledged and the goals read back, before
    /// the torque comes on: switching Operating Mode set them to the Current Limit (e-Manual),
    /// and a lost packet of an unanswered sync write would be full current for a tick.
    fn zero_goals_confirmed(&mut self) -> Result<(), HwError> {
        self.goal.fill(0);
        let (bus, ids, goal) = (&mut self.bus, &self.ids, &mut self.goal);
        bus.patiently(|bus| -> Result<(), HwError> {
            for &id in ids {
                bus.write(id, addr::GOAL_CURRENT, &0i16.to_le_bytes())
                    .map_err(|e| {
                        HwError::Setup(format!(
                            "servo ID {id}: Goal Current 0 not taken ({e}); the arm goes back to its servos' hold"
                        ))
                    })?;
            }
            bus.sync_read(ids, addr::GOAL_CURRENT, 2, goal)?;
            Ok(())
        })?;
        let held = goal.chunks_exact(2).position(|g| g != [0, 0]);
        if let Some(i) = held {
            let g = i16::from_le_bytes([goal[2 * i], goal[2 * i + 1]]);
            goal.fill(0);
            return Err(HwError::Setup(format!(
                "servo ID {}: Goal Current reads {g} × 2.69 mA after 0 was written; the arm goes back to its servos' hold",
                ids[i]
            )));
        }
        Ok(())
    }

    /// The servos' Bus Watchdog set to `want` and read back: armed in current control (a
    /// servo that does not hold it would go on driving if the computer fell silent), 0 when
    /// the servos hold the arm themselves (a held arm keeps holding when the host falls silent).
    fn set_watchdog_confirmed(&mut self, want: u8) -> Result<(), HwError> {
        let dog = vec![want; self.ids.len()];
        let mut got = vec![!want; self.ids.len()];
        let (bus, ids) = (&mut self.bus, &self.ids);
        bus.patiently(|bus| -> Result<(), HwError> {
            bus.sync_write(ids, addr::BUS_WATCHDOG, 1, &dog)?;
            // a servo that shut down still answers (and still holds a watchdog)
            bus.sync_read_alerted(ids, addr::BUS_WATCHDOG, 1, &mut got)?;
            Ok(())
        })?;
        match got.iter().position(|&g| g != want) {
            Some(i) => Err(HwError::Setup(format!(
                "servo ID {}: Bus Watchdog reads {} after {want} was written",
                ids[i], got[i]
            ))),
            None => Ok(()),
        }
    }

    fn set_torque(&mut self, on: bool) -> Result<(), BusError> {
        let v = vec![u8::from(on); self.ids.len()];
        self.bus.sync_write(&self.ids, addr::TORQUE_ENABLE, 1, &v)
    }

    /// One sync read into `theta`, waited for patiently (not in the loop); a servo that shut
    /// down still gives its angle.
    fn sync_state_patiently(&mut self) -> Result<(), BusError> {
        let (bus, ids, state) = (&mut self.bus, &self.ids, &mut self.state);
        let (at, n) = (addr::PRESENT_CURRENT, addr::STATE_BYTES);
        bus.patiently(|bus| bus.sync_read_alerted(ids, at, n, state))?;
        self.decode_angles();
        Ok(())
    }

    /// One sync read into `theta`.
    fn sync_state(&mut self) -> Result<(), BusError> {
        self.bus.sync_read(
            &self.ids,
            addr::PRESENT_CURRENT,
            addr::STATE_BYTES,
            &mut self.state,
        )?;
        self.decode_angles();
        Ok(())
    }

    /// `theta` from the Present Position bytes of the last state read.
    fn decode_angles(&mut self) {
        let len = usize::from(addr::STATE_BYTES);
        for (i, s) in self.params.servos.iter().enumerate() {
            let b = &self.state[i * len + 6..i * len + 10];
            self.theta[i] = s.angle_rad(i32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        }
    }

    /// The watchdog's fault after `count` failed calls in a row, the last one `e`.
    fn comm_failed(&mut self, count: u32, e: BusError) {
        if count >= self.params.max_comm_errors && self.fault.is_none() {
            let axis = match e {
                BusError::Timeout { id }
                | BusError::Packet { id, .. }
                | BusError::Servo { id, .. } => self.ids.iter().position(|&x| x == id),
                _ => None,
            };
            self.fault = Some(match e {
                // the servo shut down: its Hardware Error Status says why (one read, once, as
                // the run ends); if even that fails, the status packet's own error code
                BusError::Servo {
                    id,
                    code,
                    alert: true,
                } => PlantFault::Actuator {
                    axis: axis.unwrap_or(0),
                    code: self.bus.read_hardware_error(id).unwrap_or(code),
                },
                _ => PlantFault::Communication { axis },
            });
        }
    }

    fn limit_check(&mut self) {
        let out = self
            .theta
            .iter()
            .zip(&self.params.joint_limits_rad)
            .position(|(t, (lo, hi))| !(lo..=hi).contains(&t));
        if let (Some(axis), None) = (out, self.fault) {
            self.fault = Some(PlantFault::JointLimit { axis });
        }
    }

    fn deadline_check(&mut self) {
        let now = Instant::now();
        if let Some(last) = self.last_write {
            let gap = now.duration_since(last).as_secs_f64();
            if gap > self.params.max_gap_secs && self.fault.is_none() {
                self.fault = Some(PlantFault::Deadline {
                    late_ticks: self.late + 1,
                });
            }
            let late = gap > self.params.late_factor * self.params.period_secs;
            self.late = if late { self.late + 1 } else { 0 };
            if self.late >= self.params.max_late_ticks && self.fault.is_none() {
                self.fault = Some(PlantFault::Deadline {
                    late_ticks: self.late,
                });
            }
        }
        self.last_write = Some(now);
    }
}

impl<P: Port> Plant for DxlPlant<P> {
    type Error = HwError;

    fn read(&mut self, _arm: usize, _tick: Tick, theta_rad: &mut [f64]) -> Result<(), HwError> {
        match self.sync_state() {
            Ok(()) => self.read_errors = 0,
            Err(e) => {
                // the last angles stand in until the watchdog trips
                self.read_errors += 1;
                self.comm_failed(self.read_errors, e);
            }
        }
        self.limit_check();
        theta_rad.copy_from_slice(&self.theta);
        Ok(())
    }

    fn write(&mut self, _arm: usize, _tick: Tick, tau_ref_nm: &[f64]) -> Result<(), HwError> {
        self.deadline_check();
        let ramp_ticks = (self.params.ramp_secs / self.params.period_secs).max(1.0);
        let scale = ((self.writes + 1) as f64 / ramp_ticks).min(1.0);
        self.writes += 1;
        if scale < 1.0 {
            self.robot
                .gravity_torques_into(&self.theta, &mut self.workspace, &mut self.gravity)?;
        }
        for (i, s) in self.params.servos.iter().enumerate() {
            let tau = match scale < 1.0 {
                true => self.gravity[i] + scale * (tau_ref_nm[i] - self.gravity[i]),
                false => tau_ref_nm[i],
            };
            let raw = self.goal_raw(i, s, tau);
            self.goal[2 * i..2 * i + 2].copy_from_slice(&raw.to_le_bytes());
        }
        match self
            .bus
            .sync_write(&self.ids, addr::GOAL_CURRENT, 2, &self.goal)
        {
            Ok(()) => self.write_errors = 0,
            Err(e) => {
                self.write_errors += 1;
                self.comm_failed(self.write_errors, e);
            }
        }
        Ok(())
    }

    fn advance(&mut self, _tick: Tick) -> Result<(), HwError> {
        Ok(())
    }

    fn fault(&mut self) -> Option<PlantFault> {
        self.fault
    }

    fn halt(&mut self) -> Result<(), HwError> {
        self.brake();
        self.rest()
    }
}

impl<P: Port> DxlPlant<P> {
    /// Zero goal current, torque off (sent three times: a sync write has no answer), the bus
    /// watchdog cleared, then each servo's Torque Enable read back: an error names the
    /// servos that did not confirm.
    pub fn torque_off(&mut self) -> Result<(), HwError> {
        self.goal.fill(0);
        let _ = self
            .bus
            .sync_write(&self.ids, addr::GOAL_CURRENT, 2, &self.goal);
        for _ in 0..3 {
            let _ = self.set_torque(false);
        }
        let off = vec![0u8; self.ids.len()];
        let _ = self.bus.sync_write(&self.ids, addr::BUS_WATCHDOG, 1, &off);
        let ids = self.ids.clone();
        // waited for patiently: the loop is over, and a loaded host's late answer is not a
        // servo still driving (it used to fail the confirmation under load)
        let unconfirmed: Vec<u8> = self.bus.patiently(|bus| {
            ids.into_iter()
                .filter(|&id| !confirms_off(bus, id))
                .collect()
        });
        if unconfirmed.is_empty() {
            (self.torque_on, self.mode) = (false, Mode::Limp);
            return Ok(());
        }
        let after = self
            .fault
            .map(|f| format!(" (after: {f})"))
            .unwrap_or_default();
        Err(HwError::Setup(format!(
            "torque off NOT confirmed by servo IDs {unconfirmed:?}{after}: cut the arm's 12 V supply"
        )))
    }
}

/// Tries to confirm servo `id`'s torque off: [`CONFIRM_TRIES`] reads of Torque Enable, the
/// line drained quiet between them (a corrupted or stray answer is not a servo still driving;
/// the rest of an earlier sync read's statuses, still arriving, failed all three tries once).
fn confirms_off<P: Port>(bus: &mut Bus<P>, id: u8) -> bool {
    (0..CONFIRM_TRIES).any(|k| {
        if k > 0 && bus.drain(CONFIRM_QUIET).is_err() {
            return false;
        }
        let mut t = [1u8];
        // a servo that shut down answers with the alert bit, its torque off
        let read = bus.read_alerted(id, addr::TORQUE_ENABLE, &mut t);
        read.is_ok() && t[0] == 0
    })
}

/// Reads of a servo's Torque Enable before its torque off is called unconfirmed.
const CONFIRM_TRIES: usize = 5;
/// How long the line must be quiet between two of them: longer than a status packet takes at
/// the slowest baud rate the driver takes (9 600 bps: ~15 ms for a 14-byte status).
const CONFIRM_QUIET: Duration = Duration::from_millis(20);

impl<P: Port> Drop for DxlPlant<P> {
    /// Whatever ended the program's use of the arm (an error, a panic): an arm in current
    /// control is handed to the servos' position control where it stands (or its torque goes
    /// off with [`OnStop::Limp`], or if that fails), best effort; the servos' Bus Watchdog
    /// stops them if even this fails. A held arm stays held.
    fn drop(&mut self) {
        let hold = self.params.on_stop != OnStop::Limp;
        match (self.torque_on, self.mode) {
            (true, Mode::Current) if hold => {
                let moves = self.params.moves;
                if self.hold_here(&moves).is_err() {
                    let _ = self.torque_off();
                }
            }
            (true, Mode::Current | Mode::Limp) => {
                let _ = self.torque_off();
            }
            _ => {}
        }
    }
}

/// `fault` in words, a servo's shutdown with the errors its Hardware Error Status names
/// (e.g. "axis 3: the actuator reports error 0x20 (overload)").
pub fn describe_fault(fault: &PlantFault) -> String {
    match fault {
        PlantFault::Actuator { code, .. } => {
            format!("{fault} ({})", crate::table::hardware_error_names(*code))
        }
        _ => fault.to_string(),
    }
}
