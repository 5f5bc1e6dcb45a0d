//! An emulated bus of Dynamixel servos: control tables at the real addresses, answering
//! Protocol 2.0 on a port (a pseudo-terminal), backed by a model of the arm.
//!
//! Ping, read, write, sync read, sync write and reboot are served; EEPROM addresses (below Torque
//! Enable) refuse writes while the torque is on (access error), as the servos do. As the
//! e-Manual has them: the factory table of each model (Current Limit, Velocity Limit, position
//! limits, Shutdown), a Goal Current beyond the Current Limit refused (data range error, the
//! old goal kept), and a change of Operating Mode setting Goal Current to the Current Limit. A sync write
//! of Goal Current is one control period: the backend advances the arm with the currents of
//! the servos whose torque is on and updates the present values. Faults can be injected: a
//! servo that stops answering, corrupted CRCs, dropped answers, a slow bus, a servo that shuts
//! down (its Hardware Error Status set, its torque off, the alert bit in its status packets).
//!
//! The Bus Watchdog (address 98) is emulated as ROBOTIS's e-Manual describes it: a servo whose
//! torque is on and whose watchdog is set (1–127, × 20 ms) and that hears no instruction packet
//! for longer stops, its watchdog reads −1 and its goal values refuse writes (Data Range
//! Error) until 0 is written to the watchdog. Two choices where the manual is silent: a packet
//! is heard by the servo it names and, when broadcast (sync read and write), by every servo;
//! and in current control (the CRANE-X7's mode) "stops" is a goal current of 0, no drive.

use crate::bus::Port;
use crate::packet::{encode, instruction, Parser, ALERT_BIT, BROADCAST_ID, MAX_PACKET_BYTES};
use crate::table::{addr, Servo, BUS_WATCHDOG_SETTINGS, CRANE_X7, CRANE_X7_POSITION_LIMITS_PULSE};
use std::ops::Range;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The goal values a tripped Bus Watchdog locks: Goal PWM, Current and Velocity (100..108) and
/// Goal Position (116..120); the profile between them (108..116) stays writable.
const GOAL_VALUES: [Range<usize>; 2] = [100..108, 116..120];
/// The Bus Watchdog's value once it tripped (−1).
const WATCHDOG_TRIPPED: u8 = 0xFF;
/// The Bus Watchdog's unit.
const WATCHDOG_UNIT: Duration = Duration::from_millis(20);
/// Protocol 2.0 status errors.
const RESULT_FAIL: u8 = 0x01;
const DATA_RANGE_ERROR: u8 = 0x04;
const ACCESS_ERROR: u8 = 0x07;

/// One emulated servo: which it is and its control table.
#[derive(Debug, Clone)]
pub struct ServoTable {
    /// The servo.
    pub servo: Servo,
    /// Its control table.
    pub bytes: [u8; addr::TABLE_BYTES],
}

/// Firmware version the emulated servos report.
pub const FIRMWARE_VERSION: u8 = 48;

/// Baud Rate (8) register value of 3 Mbps (e-Manual), the CRANE-X7's speed.
const BAUD_3M: u8 = 5;

impl ServoTable {
    /// A servo as it leaves the factory but for its ID, as it powers up: position mode, torque
    /// off, the e-Manual's limits (Current Limit and Velocity Limit of its model, positions
    /// 0–4095, Shutdown 52), 12 V, 35 °C.
    pub fn new(servo: Servo) -> Self {
        let mut t = Self {
            servo,
            bytes: [0; addr::TABLE_BYTES],
        };
        let m = servo.model;
        t.put(addr::MODEL_NUMBER, &m.number().to_le_bytes());
        t.put(addr::FIRMWARE_VERSION, &[FIRMWARE_VERSION]);
        t.put(addr::ID, &[servo.id]);
        t.put(addr::BAUD_RATE, &[BAUD_3M]);
        t.put(addr::OPERATING_MODE, &[3]);
        t.put(
            addr::CURRENT_LIMIT,
            &m.default_current_limit_raw().to_le_bytes(),
        );
        t.put(
            addr::VELOCITY_LIMIT,
            &m.default_velocity_limit_raw().to_le_bytes(),
        );
        t.put(addr::MAX_POSITION_LIMIT, &4095i32.to_le_bytes());
        t.put(addr::MIN_POSITION_LIMIT, &0i32.to_le_bytes());
        t.put(addr::SHUTDOWN, &[52]); // overload, electrical shock, overheating
        t.put(addr::STATUS_RETURN_LEVEL, &[2]); // as the CRANE-X7 is set up (Return Delay 0)
        t.put(addr::PRESENT_POSITION, &servo.zero_pulse.to_le_bytes()); // at joint angle 0
        t.put(addr::PRESENT_INPUT_VOLTAGE, &120u16.to_le_bytes());
        t.put(addr::PRESENT_TEMPERATURE, &[35]);
        t
    }

    /// The CRANE-X7's servos as RT ships the arm: [`ServoTable::new`] with RT's Min and Max
    /// Position Limits ([`CRANE_X7_POSITION_LIMITS_PULSE`]).
    pub fn crane_x7() -> Vec<Self> {
        CRANE_X7
            .iter()
            .zip(CRANE_X7_POSITION_LIMITS_PULSE)
            .map(|(&servo, (min, max))| {
                let mut t = ServoTable::new(servo);
                t.put(addr::MIN_POSITION_LIMIT, &min.to_le_bytes());
                t.put(addr::MAX_POSITION_LIMIT, &max.to_le_bytes());
                t
            })
            .collect()
    }

    /// Writes `data` at `address`.
    pub fn put(&mut self, address: u16, data: &[u8]) {
        let a = usize::from(address);
        self.bytes[a..a + data.len()].copy_from_slice(data);
    }

    /// A little-endian i16 at `address`.
    pub fn i16_at(&self, address: u16) -> i16 {
        let a = usize::from(address);
        i16::from_le_bytes([self.bytes[a], self.bytes[a + 1]])
    }

    /// A little-endian u16 at `address`.
    pub fn u16_at(&self, address: u16) -> u16 {
        let a = usize::from(address);
        u16::from_le_bytes([self.bytes[a], self.bytes[a + 1]])
    }

    /// Whether the torque is on.
    pub fn torque_on(&self) -> bool {
        self.bytes[usize::from(addr::TORQUE_ENABLE)] != 0
    }

    /// What a REBOOT does: the RAM area (Torque Enable on) back to power-up values, the
    /// hardware errors and the Bus Watchdog cleared, the EEPROM kept; the present values (what
    /// the sensors read) stay as they are.
    pub fn reboot(&mut self) {
        let fresh = ServoTable::new(self.servo);
        let present =
            usize::from(addr::PRESENT_CURRENT)..usize::from(addr::PRESENT_TEMPERATURE) + 1;
        for a in usize::from(addr::TORQUE_ENABLE)..addr::TABLE_BYTES {
            if !present.contains(&a) {
                self.bytes[a] = fresh.bytes[a];
            }
        }
    }

    /// Whether it shut down (its Hardware Error Status is not 0) and has not been rebooted.
    pub fn shut_down(&self) -> bool {
        self.bytes[usize::from(addr::HARDWARE_ERROR_STATUS)] != 0
    }

    /// Whether its Bus Watchdog tripped (and has not been cleared).
    pub fn watchdog_tripped(&self) -> bool {
        self.bytes[usize::from(addr::BUS_WATCHDOG)] == WATCHDOG_TRIPPED
    }

    /// Why a write of `data` to `range` is refused, if it is: a goal value locked by a tripped
    /// Bus Watchdog, a Bus Watchdog value outside 0–127 or, tripped, other than 0 (which
    /// clears it) — data range errors; the torque back on after a shutdown, which needs a
    /// reboot — a result fail (the emulator's choice: the e-Manual names no error for it).
    fn refuses(&self, range: Range<usize>, data: &[u8]) -> Option<u8> {
        let at = |a: u16| {
            range
                .contains(&usize::from(a))
                .then(|| data[usize::from(a) - range.start])
        };
        let locked = GOAL_VALUES
            .iter()
            .any(|g| range.start < g.end && range.end > g.start);
        if locked && self.watchdog_tripped() {
            return Some(DATA_RANGE_ERROR);
        }
        // Goal Current's range is ±Current Limit (e-Manual): beyond it, refused; the old goal
        // stays (a sync write gets no status, so its sender never hears of it)
        let goal = usize::from(addr::GOAL_CURRENT);
        if range.start <= goal && goal + 2 <= range.end {
            let g = &data[goal - range.start..goal - range.start + 2];
            let limit = self.u16_at(addr::CURRENT_LIMIT);
            if i16::from_le_bytes([g[0], g[1]]).unsigned_abs() > limit {
                return Some(DATA_RANGE_ERROR);
            }
        }
        if let Some(v) = at(addr::BUS_WATCHDOG) {
            let valid = v == 0 || BUS_WATCHDOG_SETTINGS.contains(&v);
            if !valid || (self.watchdog_tripped() && v != 0) {
                return Some(DATA_RANGE_ERROR);
            }
        }
        if self.shut_down() && at(addr::TORQUE_ENABLE).is_some_and(|v| v != 0) {
            return Some(RESULT_FAIL);
        }
        None
    }

    /// Trips the Bus Watchdog if it is armed and `silence` is longer than it allows.
    fn watch(&mut self, silence: Duration) {
        let set = self.bytes[usize::from(addr::BUS_WATCHDOG)];
        let armed = BUS_WATCHDOG_SETTINGS.contains(&set);
        if self.torque_on() && armed && silence > WATCHDOG_UNIT * set.into() {
            self.put(addr::BUS_WATCHDOG, &[WATCHDOG_TRIPPED]);
            self.put(addr::GOAL_CURRENT, &0i16.to_le_bytes());
        }
    }
}

/// What stands behind the servos.
pub trait Backend {
    /// One control period with the goal currents in `servos`; writes their present values.
    fn step(&mut self, servos: &mut [ServoTable]) -> Result<(), String>;
}

/// Faults to inject (all off by default), from control period `from_step` on (a sync write of
/// Goal Current is one period; 0: from the first packet).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// The period from which the faults act.
    pub from_step: u64,
    /// This servo stops answering.
    pub silent: Option<u8>,
    /// Every n-th status packet has a corrupted CRC (0: never).
    pub corrupt_every: u64,
    /// Every n-th status packet is not sent (0: never).
    pub drop_every: u64,
    /// Each answer is delayed this long (a slow bus).
    pub delay: Duration,
    /// This servo (ID) shuts down with these Hardware Error Status bits (e.g. 0x20, overload),
    /// whatever its Shutdown mask (63) says: its torque goes off and stays off, and its status
    /// packets carry the alert bit from then on.
    pub shutdown: Option<(u8, u8)>,
}

/// The bus of servos on `port`.
pub struct Emulator<P: Port, B: Backend> {
    port: P,
    /// The servos, in bus order.
    pub servos: Vec<ServoTable>,
    backend: B,
    faults: Faults,
    parser: Parser,
    rx: Vec<u8>,
    tx: Vec<u8>,
    out: Vec<u8>,
    statuses: u64,
    steps: u64,
    /// When each servo last heard an instruction packet.
    heard: Vec<Instant>,
    /// [`Faults::shutdown`] happened (once: a reboot clears it for good).
    shut_down: bool,
}

impl<P: Port, B: Backend> Emulator<P, B> {
    /// `servos` answering on `port`, backed by `backend`, with `faults`.
    pub fn new(port: P, servos: &[Servo], backend: B, faults: Faults) -> Self {
        Self {
            port,
            servos: servos.iter().copied().map(ServoTable::new).collect(),
            backend,
            faults,
            parser: Parser::default(),
            rx: vec![0; MAX_PACKET_BYTES],
            tx: Vec::with_capacity(MAX_PACKET_BYTES),
            out: Vec::with_capacity(MAX_PACKET_BYTES),
            statuses: 0,
            steps: 0,
            heard: vec![Instant::now(); servos.len()],
            shut_down: false,
        }
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Serves until `stop` is set or the port fails; returns the backend's error if it fails.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), String> {
        while !stop.load(Ordering::Relaxed) {
            // a client that hung up (its end of the pty closed) is no error: the next one may
            // open it again
            let n = match self.port.recv(&mut self.rx, Duration::from_millis(5)) {
                Ok(n) => n,
                Err(_) => {
                    std::thread::sleep(Duration::from_millis(5));
                    0
                }
            };
            self.parser.push(&self.rx[..n]);
            while let Some(frame) = self.parser.next_frame() {
                let Ok(f) = frame else { continue }; // a corrupt instruction gets no answer
                self.hear(f.id);
                let params = self.parser.params().to_vec();
                self.serve(f.id, f.instruction, &params)?;
            }
            let now = Instant::now();
            for (t, heard) in self.servos.iter_mut().zip(&self.heard) {
                t.watch(now.duration_since(*heard));
            }
        }
        Ok(())
    }

    /// An instruction packet for `id` (every servo for a broadcast) reached the bus.
    fn hear(&mut self, id: u8) {
        let now = Instant::now();
        for (t, heard) in self.servos.iter().zip(&mut self.heard) {
            if id == BROADCAST_ID || t.servo.id == id {
                *heard = now;
            }
        }
    }

    fn index(&self, id: u8) -> Option<usize> {
        self.servos.iter().position(|s| s.servo.id == id)
    }

    fn serve(&mut self, id: u8, instr: u8, p: &[u8]) -> Result<(), String> {
        let word = |i: usize| p.get(i..i + 2).map(|b| u16::from_le_bytes([b[0], b[1]]));
        match instr {
            instruction::PING => {
                let ids: Vec<u8> = if id == BROADCAST_ID {
                    self.servos.iter().map(|s| s.servo.id).collect()
                } else {
                    vec![id]
                };
                for id in ids {
                    if let Some(i) = self.index(id) {
                        let t = &self.servos[i].bytes;
                        let data = [t[0], t[1], t[usize::from(addr::FIRMWARE_VERSION)]];
                        self.status(id, 0, &data)?;
                    }
                }
            }
            instruction::READ => {
                let (Some(a), Some(n), Some(i)) = (word(0), word(2), self.index(id)) else {
                    return Ok(());
                };
                let data = self.range(i, a, n);
                self.status(
                    id,
                    if data.is_some() { 0 } else { ACCESS_ERROR },
                    &data.unwrap_or_default(),
                )?;
            }
            instruction::WRITE => {
                let (Some(a), Some(i)) = (word(0), self.index(id)) else {
                    return Ok(());
                };
                let code = self.write_table(i, a, &p[2..]);
                self.status(id, code, &[])?;
            }
            instruction::SYNC_READ => {
                let (Some(a), Some(n)) = (word(0), word(2)) else {
                    return Ok(());
                };
                for &id in p.get(4..).unwrap_or_default() {
                    if let Some(i) = self.index(id) {
                        let data = self.range(i, a, n).unwrap_or_default();
                        self.status(id, 0, &data)?;
                    }
                }
            }
            instruction::REBOOT => {
                if let Some(i) = self.index(id) {
                    self.status(id, 0, &[])?; // acknowledged before the restart
                    self.servos[i].reboot();
                }
            }
            instruction::SYNC_WRITE => self.sync_write(p)?,
            _ => {}
        }
        Ok(())
    }

    fn sync_write(&mut self, p: &[u8]) -> Result<(), String> {
        let (Some(a), Some(n)) = (p.get(0..2), p.get(2..4)) else {
            return Ok(());
        };
        let a = u16::from_le_bytes([a[0], a[1]]);
        let n = usize::from(u16::from_le_bytes([n[0], n[1]]));
        for chunk in p[4..].chunks_exact(n + 1) {
            if let Some(i) = self.index(chunk[0]) {
                self.write_table(i, a, &chunk[1..]);
            }
        }
        if a == addr::GOAL_CURRENT {
            self.backend.step(&mut self.servos)?;
            self.steps += 1;
            self.inject_shutdown();
        }
        Ok(())
    }

    /// [`Faults::shutdown`], once its period has come: what a servo does on a shutdown.
    fn inject_shutdown(&mut self) {
        let Some((id, bits)) = self.faults.shutdown else {
            return;
        };
        let due = self.steps >= self.faults.from_step && !self.shut_down;
        if let (true, Some(i)) = (due, self.index(id)) {
            let t = &mut self.servos[i];
            t.put(addr::HARDWARE_ERROR_STATUS, &[bits]);
            t.put(addr::TORQUE_ENABLE, &[0]);
            self.shut_down = true;
        }
    }

    fn range(&self, i: usize, a: u16, n: u16) -> Option<Vec<u8>> {
        let (a, n) = (usize::from(a), usize::from(n));
        self.servos[i].bytes.get(a..a + n).map(<[u8]>::to_vec)
    }

    /// Writes into servo `i`'s table; the status error code (0; an access error for EEPROM
    /// with the torque on or past the table; else what [`ServoTable::refuses`] says).
    fn write_table(&mut self, i: usize, a: u16, data: &[u8]) -> u8 {
        let t = &mut self.servos[i];
        let end = usize::from(a) + data.len();
        let eeprom = a < addr::TORQUE_ENABLE;
        if end > addr::TABLE_BYTES || (eeprom && t.torque_on()) {
            return ACCESS_ERROR;
        }
        if let Some(code) = t.refuses(usize::from(a)..end, data) {
            return code;
        }
        let mode = usize::from(addr::OPERATING_MODE);
        let switched =
            (usize::from(a)..end).contains(&mode) && data[mode - usize::from(a)] != t.bytes[mode];
        t.put(a, data);
        if switched {
            // e-Manual, Operating Mode (11): a change sets Goal Current to the Current Limit
            let limit = t.u16_at(addr::CURRENT_LIMIT);
            t.put(addr::GOAL_CURRENT, &limit.to_le_bytes());
        }
        0
    }

    fn status(&mut self, id: u8, error: u8, data: &[u8]) -> Result<(), String> {
        self.statuses += 1;
        let f = self.faults;
        let on = self.steps >= f.from_step;
        if on && f.silent == Some(id) {
            return Ok(());
        }
        if on && f.drop_every > 0 && self.statuses % f.drop_every == 0 {
            return Ok(());
        }
        let alert = self.index(id).is_some_and(|i| self.servos[i].shut_down());
        self.out.clear();
        self.out.push(if alert { error | ALERT_BIT } else { error });
        self.out.extend_from_slice(data);
        encode(&mut self.tx, id, instruction::STATUS, &self.out).map_err(|e| e.to_string())?;
        if on && f.corrupt_every > 0 && self.statuses % f.corrupt_every == 0 {
            let last = self.tx.len() - 1;
            self.tx[last] ^= 0x5A;
        }
        if on && !f.delay.is_zero() {
            std::thread::sleep(f.delay);
        }
        // A client that stopped reading, or hung up, loses its answer, as on a real bus: a
        // failed write is never the emulator's end. Which error a hang-up gives depends on
        // when it comes (a timeout, a broken pipe, or the drain of a pty whose other end
        // just closed: "flush failed"), so none is told apart; a port that stays broken
        // shows as a client that gets no answers.
        let _lost = self.port.send(&self.tx);
        Ok(())
    }
}
