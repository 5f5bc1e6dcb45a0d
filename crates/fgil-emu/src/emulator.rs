//! An emulated bus of Dynamixel servos: control tables at the real addresses, answering
//! Protocol 2.0 on a port (a pseudo-terminal), backed by a model of the arm.
//!
//! Ping, read, write, sync read, sync write and reboot are served; EEPROM addresses (below Torque
//! Enable) refuse writes while the torque is on (access error), as the servos do. As the
//! e-Manual has them: the factory table of each model (Current Limit, Velocity Limit, position
//! limits, Shutdown), a Goal Current beyond the Current Limit refused (data range error, the
//! old goal kept), and a change of Operating Mode resetting the gains, the profile, Goal PWM
//! and Goal Current ([`ServoTable::mode_switched`]). A sync write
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

use crate::servo_firmware::Firmware;
pub use crate::servo_table::{ServoTable, FIRMWARE_VERSION};
use crate::servo_table::{ACCESS_ERROR, DATA_RANGE_ERROR, GOAL_VALUES};
use fgil_core::schedule::CONTROL_PERIOD_SECS;
use fgil_hw::bus::Port;
use fgil_hw::packet::{encode, instruction, Parser, ALERT_BIT, BROADCAST_ID, MAX_PACKET_BYTES};
use fgil_hw::table::{addr, Servo};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The most periods the free-running arm steps at once to catch up with the wall clock
/// (100 ms: a scheduler's late wake-up on a busy machine, not a stall).
const MAX_CATCH_UP_PERIODS: u32 = 50;

/// What stands behind the servos.
pub trait Backend {
    /// One control period with each servo driving the joint torque `drive_nm` (what its mode
    /// makes of its goals: [`Firmware::drive_nm`]); writes their present values.
    fn step(&mut self, servos: &mut [ServoTable], drive_nm: &[f64]) -> Result<(), String>;
}

/// Faults to inject (all off by default), from the host's `from_step`-th period on (its sync
/// writes of Goal Current, the periods of a run, counted; the arm's periods under the servos'
/// own control are not; 0: from the first packet).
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
    /// This servo (ID) refuses every write to its goal values (Data Range Error), as one whose
    /// goals a tripped Bus Watchdog locks does, from the first packet on.
    pub locked_goals: Option<u8>,
    /// The USB adapter's latency timer: the answers to each instruction reach the host this
    /// long after the servos sent them (an FTDI adapter's default is 16 ms; the udev rule of
    /// docs/hardware.md sets 1 ms). Acts from the first packet on.
    pub usb_latency: Duration,
    /// The servos' current loop: the torque that drives the arm follows what the servo asks
    /// for as a first-order lag of this time constant (zero: at once).
    pub current_lag: Duration,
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
    /// Each servo's controller.
    firmware: Vec<Firmware>,
    /// What each servo drives this period [N·m].
    drive_nm: Vec<f64>,
    /// The world runs: a torque has come on (before, the arm rests where it was placed).
    started: bool,
    /// When the arm last advanced a period.
    last_step: Instant,
    /// The torque each servo's current loop delivers [N·m] ([`Faults::current_lag`]).
    flowing_nm: Vec<f64>,
    /// The latency of this instruction's answers is paid ([`Faults::usb_latency`]).
    latency_paid: bool,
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
            firmware: vec![Firmware::default(); servos.len()],
            drive_nm: vec![0.0; servos.len()],
            started: false,
            last_step: Instant::now(),
            flowing_nm: vec![0.0; servos.len()],
            latency_paid: false,
        }
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// Serves until `stop` is set or the port fails; returns the backend's error if it fails.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), String> {
        while !stop.load(Ordering::Relaxed) {
            let wait = match self.host_clocked() {
                true => Duration::from_millis(5),
                false => Duration::from_micros(500), // the world's own clock ticks
            };
            // a client that hung up (its end of the pty closed) is no error: the next one may
            // open it again
            let n = match self.port.recv(&mut self.rx, wait) {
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
                self.latency_paid = false;
                let params = self.parser.params().to_vec();
                self.serve(f.id, f.instruction, &params)?;
            }
            let now = Instant::now();
            for (t, heard) in self.servos.iter_mut().zip(&self.heard) {
                t.watch(now.duration_since(*heard));
            }
            self.run_free()?;
        }
        Ok(())
    }

    /// Whether the host is the clock: a servo drives its goal current (current mode, torque
    /// on, watchdog not tripped), and the host's sync write of Goal Current is each period.
    /// That keeps a closed-loop run over the bus deterministic on a loaded machine; the one
    /// thing it cannot show is a servo running on its last goal current while the host is
    /// late (the Bus Watchdog's trip, by the wall clock, is shown).
    fn host_clocked(&self) -> bool {
        self.servos.iter().any(ServoTable::drives_current)
    }

    /// Otherwise, once the world runs, the arm advances with the wall clock: held by the
    /// servos' own position control, or limp and falling. It catches up to
    /// [`MAX_CATCH_UP_PERIODS`] at once: on a loaded machine the emulator is woken late, and
    /// with 5 (10 ms) it fell behind the wall clock — a move to the start ran at a third of
    /// its speed and timed out — while a stall longer than that still does not jump.
    fn run_free(&mut self) -> Result<(), String> {
        if !self.started || self.host_clocked() {
            self.last_step = Instant::now();
            return Ok(());
        }
        let period = Duration::from_secs_f64(CONTROL_PERIOD_SECS);
        for _ in 0..MAX_CATCH_UP_PERIODS {
            if self.last_step.elapsed() < period {
                break;
            }
            self.step_world()?;
            self.last_step += period;
        }
        if self.last_step.elapsed() > period {
            self.last_step = Instant::now();
        }
        Ok(())
    }

    /// One period of the arm: what each servo drives, then the backend.
    fn step_world(&mut self) -> Result<(), String> {
        let lag = self.faults.current_lag.as_secs_f64();
        let follow = match lag > 0.0 {
            true => 1.0 - (-CONTROL_PERIOD_SECS / lag).exp(),
            false => 1.0,
        };
        let servos = self.firmware.iter_mut().zip(&self.servos);
        let out = self.drive_nm.iter_mut().zip(&mut self.flowing_nm);
        for ((f, t), (d, flowing)) in servos.zip(out) {
            *flowing += follow * (f.drive_nm(t, CONTROL_PERIOD_SECS) - *flowing);
            *d = *flowing;
        }
        self.backend.step(&mut self.servos, &self.drive_nm)?;
        self.inject_shutdown();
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
            instruction::BULK_READ => {
                // (ID, address, length) five bytes each; answered in the order asked
                for item in p.chunks_exact(5) {
                    let a = u16::from_le_bytes([item[1], item[2]]);
                    let n = u16::from_le_bytes([item[3], item[4]]);
                    if let Some(i) = self.index(item[0]) {
                        let data = self.range(i, a, n).unwrap_or_default();
                        self.status(item[0], 0, &data)?;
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
        if a == addr::GOAL_CURRENT && self.host_clocked() {
            self.steps += 1;
            self.step_world()?;
            self.last_step = Instant::now();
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
        self.servos[i].read_range(a..a + n)
    }

    /// Writes into servo `i`'s table, Indirect Data where its addresses point; the status
    /// error code of the first part refused (0 if none).
    fn write_table(&mut self, i: usize, a: u16, data: &[u8]) -> u8 {
        let runs = self.servos[i].write_runs(usize::from(a), data);
        let mut code = 0;
        for (to, bytes) in runs {
            let c = match u16::try_from(to) {
                Ok(to) => self.write_direct(i, to, &bytes),
                Err(_) => ACCESS_ERROR,
            };
            if code == 0 {
                code = c;
            }
        }
        code
    }

    /// Writes into servo `i`'s table at `a`; the status error code (0; an access error for
    /// EEPROM with the torque on or past the table; else what [`ServoTable::refuses`] says).
    fn write_direct(&mut self, i: usize, a: u16, data: &[u8]) -> u8 {
        let t = &mut self.servos[i];
        let end = usize::from(a) + data.len();
        let eeprom = a < addr::TORQUE_ENABLE;
        if end > addr::TABLE_BYTES || (eeprom && t.torque_on()) {
            return ACCESS_ERROR;
        }
        if let Some(code) = t.refuses(usize::from(a)..end, data) {
            return code;
        }
        let goals = GOAL_VALUES
            .iter()
            .any(|g| usize::from(a) < g.end && end > g.start);
        if goals && self.faults.locked_goals == Some(t.servo.id) {
            return DATA_RANGE_ERROR;
        }
        let mode = usize::from(addr::OPERATING_MODE);
        let switched =
            (usize::from(a)..end).contains(&mode) && data[mode - usize::from(a)] != t.bytes[mode];
        let torque = usize::from(addr::TORQUE_ENABLE);
        self.started |=
            (usize::from(a)..end).contains(&torque) && data[torque - usize::from(a)] != 0;
        t.put(a, data);
        if switched {
            t.mode_switched();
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
        if !self.latency_paid && !f.usb_latency.is_zero() {
            std::thread::sleep(f.usb_latency); // once per instruction: its answers come together
            self.latency_paid = true;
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
