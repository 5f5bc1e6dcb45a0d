//! A Protocol 2.0 bus master over a serial port: ping, read, write, sync read, sync write.
//!
//! Every buffer is sized at construction; `sync_read` and `sync_write` (the per-tick calls)
//! do not allocate. Each call sends one instruction packet and, unless it is a sync write,
//! waits for the status packets it asks for, at most `timeout` for each.

use crate::packet::{encode, instruction, PacketError, Parser, ALERT_BIT, MAX_PACKET_BYTES};
use std::io::{ErrorKind, Read, Write};
use std::time::{Duration, Instant};

/// A byte pipe to the servos: a serial port, a pseudo-terminal.
pub trait Port {
    /// Writes all of `bytes`.
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()>;
    /// Reads what arrives within `timeout` into `buf`; `Ok(0)` when nothing did.
    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize>;
    /// Drops what was received and not read yet (late answers to an earlier packet).
    fn discard_input(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// How long a write to the port may block.
const WRITE_TIMEOUT: Duration = Duration::from_millis(20);

/// How long [`Bus::patiently`] waits for an answer: a servo answers within its Return Delay
/// (0 here) plus the packet's time on the wire (< 1 ms at 1 Mbps); 250 ms is a host that was
/// busy elsewhere, and a missing servo costs no more than that.
pub const PATIENT_TIMEOUT: Duration = Duration::from_millis(250);

impl Port for serialport::TTYPort {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        use serialport::SerialPort;
        self.set_timeout(WRITE_TIMEOUT)
            .map_err(std::io::Error::other)?;
        self.write_all(bytes)?;
        self.flush()
    }

    fn recv(&mut self, buf: &mut [u8], timeout: Duration) -> std::io::Result<usize> {
        use serialport::SerialPort;
        self.set_timeout(timeout.max(Duration::from_micros(1)))
            .map_err(std::io::Error::other)?;
        match self.read(buf) {
            Ok(n) => Ok(n),
            Err(e)
                if matches!(
                    e.kind(),
                    ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                ) =>
            {
                Ok(0)
            }
            Err(e) => Err(e),
        }
    }

    fn discard_input(&mut self) -> std::io::Result<()> {
        use serialport::SerialPort;
        self.clear(serialport::ClearBuffer::Input)
            .map_err(std::io::Error::other)
    }
}

/// What went wrong on the bus (copyable: the tick path does not allocate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// The port failed.
    #[error("the serial port failed: {0:?}")]
    Io(ErrorKind),
    /// A servo did not answer in time.
    #[error("servo {id} did not answer")]
    Timeout {
        /// Servo ID.
        id: u8,
    },
    /// Bytes that are not a valid packet.
    #[error("servo {id}: {error}")]
    Packet {
        /// The servo expected.
        id: u8,
        /// What was wrong.
        error: PacketError,
    },
    /// A servo answered with an error.
    #[error("servo {id} reports error {code:#04x}{}", if *.alert { " (hardware alert)" } else { "" })]
    Servo {
        /// Servo ID.
        id: u8,
        /// The status packet's error code (low 7 bits).
        code: u8,
        /// The hardware-alert bit: read Hardware Error Status.
        alert: bool,
    },
    /// A status packet of the wrong size.
    #[error("servo {id} answered {got} bytes, {want} expected")]
    Length {
        /// Servo ID.
        id: u8,
        /// Parameter bytes received.
        got: usize,
        /// Expected.
        want: usize,
    },
    /// More data than the buffers take.
    #[error("a packet of more than {MAX_PACKET_BYTES} bytes")]
    TooLong,
    /// A sync call's buffer is not one range per servo.
    #[error("{got} bytes of data for {servos} servos of {len} bytes each")]
    DataLength {
        /// Bytes given.
        got: usize,
        /// Servos.
        servos: usize,
        /// Bytes per servo.
        len: usize,
    },
}

impl From<std::io::Error> for BusError {
    fn from(e: std::io::Error) -> Self {
        BusError::Io(e.kind())
    }
}

/// Counters of the bus since it opened.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BusStats {
    /// Instruction packets sent.
    pub sent: u64,
    /// Status packets that timed out.
    pub timeouts: u64,
    /// Corrupt packets received.
    pub corrupt: u64,
}

/// The bus master.
#[derive(Debug)]
pub struct Bus<P: Port> {
    port: P,
    tx: Vec<u8>,
    params: Vec<u8>,
    rx: Vec<u8>,
    parser: Parser,
    timeout: Duration,
    stats: BusStats,
}

impl<P: Port> Bus<P> {
    /// A bus on `port`; each status packet is waited for at most `timeout`.
    pub fn new(port: P, timeout: Duration) -> Self {
        Self {
            port,
            tx: Vec::with_capacity(MAX_PACKET_BYTES),
            params: Vec::with_capacity(MAX_PACKET_BYTES),
            rx: vec![0; MAX_PACKET_BYTES],
            parser: Parser::default(),
            timeout,
            stats: BusStats::default(),
        }
    }

    /// Runs `f` with each answer waited for at least [`PATIENT_TIMEOUT`]: set-up, checks and
    /// the confirmation of a stop are not real time, so a slow answer (a loaded host, an
    /// adapter's latency) is waited for instead of being taken for a servo that is not there.
    /// The loop's own timeout is back when `f` returns.
    pub fn patiently<R>(&mut self, f: impl FnOnce(&mut Self) -> R) -> R {
        let fast = self.timeout;
        self.timeout = fast.max(PATIENT_TIMEOUT);
        let r = f(self);
        self.timeout = fast;
        r
    }

    /// Reads and drops what arrives until the line has been quiet for `quiet` (at most
    /// `4 × quiet + 100 ms` in all): after a failed exchange, the rest of an earlier answer
    /// (the statuses of a sync read the driver stopped listening to) must not meet the next
    /// packet's answer. Not for the loop: it waits.
    pub fn drain(&mut self, quiet: Duration) -> Result<(), BusError> {
        let deadline = Instant::now() + 4 * quiet + Duration::from_millis(100);
        while Instant::now() < deadline {
            if self.port.recv(&mut self.rx, quiet)? == 0 {
                break;
            }
        }
        self.parser.clear();
        Ok(())
    }

    /// Counters.
    pub fn stats(&self) -> BusStats {
        self.stats
    }

    /// The bytes of the last instruction packet sent.
    pub fn last_sent(&self) -> &[u8] {
        &self.tx
    }

    /// Pings `id`: its model number and firmware version.
    pub fn ping(&mut self, id: u8) -> Result<(u16, u8), BusError> {
        let (m, alert) = self.ping_alerted(id)?;
        no_alert(id, alert).map(|()| m)
    }

    /// [`Self::ping`] that also takes the answer of a servo whose status carries the alert bit
    /// (it shut down): its model and firmware, and whether the alert was set.
    pub fn ping_alerted(&mut self, id: u8) -> Result<((u16, u8), bool), BusError> {
        self.params.clear();
        self.send(id, instruction::PING)?;
        let (p, alert) = self.status_alerted(id, 3)?;
        Ok(((u16::from_le_bytes([p[0], p[1]]), p[2]), alert))
    }

    /// Reboots `id` and waits for its acknowledgement (sent before it restarts; a shut-down
    /// servo's carries the alert bit).
    pub fn reboot(&mut self, id: u8) -> Result<(), BusError> {
        self.params.clear();
        self.send(id, instruction::REBOOT)?;
        self.status_alerted(id, 0).map(|_| ())
    }

    /// Reads `out.len()` bytes of `id` at `address`.
    pub fn read(&mut self, id: u8, address: u16, out: &mut [u8]) -> Result<(), BusError> {
        let alert = self.read_alerted(id, address, out)?;
        no_alert(id, alert)
    }

    /// [`Self::read`] that also takes the data of a status packet whose only error is the
    /// alert bit (a servo that shut down still answers reads: its Torque Enable, its Hardware
    /// Error Status); whether the alert was set.
    pub fn read_alerted(&mut self, id: u8, address: u16, out: &mut [u8]) -> Result<bool, BusError> {
        self.params.clear();
        self.params.extend_from_slice(&address.to_le_bytes());
        self.params
            .extend_from_slice(&(out.len() as u16).to_le_bytes());
        self.send(id, instruction::READ)?;
        let (data, alert) = self.status_alerted(id, out.len())?;
        out.copy_from_slice(data);
        Ok(alert)
    }

    /// `id`'s Hardware Error Status (why it shut down, when its answers carry the alert bit).
    pub fn read_hardware_error(&mut self, id: u8) -> Result<u8, BusError> {
        let mut b = [0u8; 1];
        self.read_alerted(id, crate::table::addr::HARDWARE_ERROR_STATUS, &mut b)?;
        Ok(b[0])
    }

    /// Writes `data` to `id` at `address` and waits for its acknowledgement.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), BusError> {
        self.params.clear();
        self.params.extend_from_slice(&address.to_le_bytes());
        self.params.extend_from_slice(data);
        self.send(id, instruction::WRITE)?;
        self.status(id, 0).map(|_| ())
    }

    /// Reads `len` bytes at `address` of every servo of `ids` into `out` (`ids.len() × len`,
    /// in the order of `ids`). A servo that does not answer ends the call with its error.
    pub fn sync_read(
        &mut self,
        ids: &[u8],
        address: u16,
        len: u16,
        out: &mut [u8],
    ) -> Result<(), BusError> {
        self.sync_read_with(ids, address, len, out, false)
            .map(|_| ())
    }

    /// [`Self::sync_read`] that also takes the data of servos whose status carries the alert
    /// bit (shut down, still answering): whether one did. A stop holds the others.
    pub fn sync_read_alerted(
        &mut self,
        ids: &[u8],
        address: u16,
        len: u16,
        out: &mut [u8],
    ) -> Result<bool, BusError> {
        self.sync_read_with(ids, address, len, out, true)
    }

    fn sync_read_with(
        &mut self,
        ids: &[u8],
        address: u16,
        len: u16,
        out: &mut [u8],
        alerts_too: bool,
    ) -> Result<bool, BusError> {
        let len_us = usize::from(len);
        if out.len() != ids.len() * len_us {
            return Err(BusError::Length {
                id: 0,
                got: out.len(),
                want: ids.len() * len_us,
            });
        }
        self.params.clear();
        self.params.extend_from_slice(&address.to_le_bytes());
        self.params.extend_from_slice(&len.to_le_bytes());
        self.params.extend_from_slice(ids);
        self.send(crate::packet::BROADCAST_ID, instruction::SYNC_READ)?;
        let mut alerted = false;
        for (k, &id) in ids.iter().enumerate() {
            let p = match alerts_too {
                true => {
                    let (p, alert) = self.status_alerted(id, len_us)?;
                    alerted |= alert;
                    p
                }
                false => self.status(id, len_us)?,
            };
            out[k * len_us..(k + 1) * len_us].copy_from_slice(p);
        }
        Ok(alerted)
    }

    /// Writes `len` bytes at `address` of every servo of `ids` from `data` (`ids.len() × len`).
    pub fn sync_write(
        &mut self,
        ids: &[u8],
        address: u16,
        len: u16,
        data: &[u8],
    ) -> Result<(), BusError> {
        let len_us = usize::from(len);
        if data.len() != ids.len() * len_us {
            return Err(BusError::Length {
                id: 0,
                got: data.len(),
                want: ids.len() * len_us,
            });
        }
        self.params.clear();
        self.params.extend_from_slice(&address.to_le_bytes());
        self.params.extend_from_slice(&len.to_le_bytes());
        for (k, &id) in ids.iter().enumerate() {
            self.params.push(id);
            self.params
                .extend_from_slice(&data[k * len_us..(k + 1) * len_us]);
        }
        self.send(crate::packet::BROADCAST_ID, instruction::SYNC_WRITE)
    }

    fn send(&mut self, id: u8, instr: u8) -> Result<(), BusError> {
        if self.params.len() + 12 > MAX_PACKET_BYTES {
            return Err(BusError::TooLong);
        }
        encode(&mut self.tx, id, instr, &self.params).map_err(|_| BusError::TooLong)?;
        // a late answer to an earlier packet is not this one's: neither what the parser holds
        // nor what waits in the port
        self.parser.clear();
        self.port.discard_input()?;
        self.port.send(&self.tx)?;
        self.stats.sent += 1;
        Ok(())
    }

    /// Waits for the status packet of `id` with `want` parameter bytes after the error byte;
    /// the alert bit is an error.
    fn status(&mut self, id: u8, want: usize) -> Result<&[u8], BusError> {
        let (data, alert) = self.status_alerted(id, want)?;
        no_alert(id, alert).map(|()| data)
    }

    /// [`Self::status`], its data and whether the alert bit was set (other errors are errors).
    fn status_alerted(&mut self, id: u8, want: usize) -> Result<(&[u8], bool), BusError> {
        let deadline = Instant::now() + self.timeout;
        loop {
            match self.parser.next_frame() {
                Some(Ok(f)) if f.instruction == instruction::STATUS && f.id == id => {
                    return self.check_status(id, want);
                }
                Some(Ok(_)) => continue, // an echo of our own packet, or another servo's
                Some(Err(error)) => {
                    self.stats.corrupt += 1;
                    return Err(BusError::Packet { id, error });
                }
                None => {}
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.stats.timeouts += 1;
                return Err(BusError::Timeout { id });
            }
            let n = self.port.recv(&mut self.rx, left)?;
            self.parser.push(&self.rx[..n]);
        }
    }

    fn check_status(&self, id: u8, want: usize) -> Result<(&[u8], bool), BusError> {
        let p = self.parser.params();
        let Some((&err, data)) = p.split_first() else {
            return Err(BusError::Length {
                id,
                got: 0,
                want: want + 1,
            });
        };
        if err & !ALERT_BIT != 0 {
            return Err(BusError::Servo {
                id,
                code: err & !ALERT_BIT,
                alert: err & ALERT_BIT != 0,
            });
        }
        if data.len() != want {
            return Err(BusError::Length {
                id,
                got: data.len(),
                want,
            });
        }
        Ok((data, err & ALERT_BIT != 0))
    }
}

/// The alert bit as the error of a call that does not take it.
fn no_alert(id: u8, alert: bool) -> Result<(), BusError> {
    match alert {
        true => Err(BusError::Servo {
            id,
            code: 0,
            alert: true,
        }),
        false => Ok(()),
    }
}

/// A port that keeps what is sent and never answers: the bytes a call puts on the wire, for
/// comparing the driver with another implementation (`fgil-hw encode`).
#[derive(Debug, Default)]
pub struct CapturePort {
    /// Every byte sent.
    pub sent: Vec<u8>,
}

impl Port for CapturePort {
    fn send(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        self.sent.extend_from_slice(bytes);
        Ok(())
    }

    fn recv(&mut self, _buf: &mut [u8], _timeout: Duration) -> std::io::Result<usize> {
        Ok(0)
    }
}
