//! Protocol 2.0 packets: encoding with byte stuffing, and a stream parser for both directions.
//!
//! ```text
//! FF FF FD 00 | ID | LEN_L LEN_H | INSTR | PARAMS … | CRC_L CRC_H
//! ```
//!
//! `LEN` counts the instruction, the (stuffed) parameters and the CRC. Stuffing: wherever the
//! header's `FF FF FD` would appear in the instruction and parameters, a `FD` is inserted after
//! it. A status packet is instruction `0x55` with an error byte first among its parameters
//! (ROBOTIS e-Manual, "DYNAMIXEL Protocol 2.0"). Buffers are sized at construction: encoding
//! and parsing do not allocate once a packet fits.

use crate::crc::crc16;

/// The packet header.
pub const HEADER: [u8; 4] = [0xFF, 0xFF, 0xFD, 0x00];
/// The ID every servo obeys (and none answers, except to sync read).
pub const BROADCAST_ID: u8 = 0xFE;

/// The status packet error byte's alert bit: the servo's Hardware Error Status is not 0 (it
/// shut down); the low 7 bits are the instruction's own error.
pub const ALERT_BIT: u8 = 0x80;
/// Largest packet the bus and the emulator handle [bytes] (a sync read of 9 servos × 10 bytes
/// is 38; a status of 10 bytes is 21).
pub const MAX_PACKET_BYTES: usize = 512;

/// Instruction codes.
pub mod instruction {
    /// Ping: the servo answers its model number and firmware version.
    pub const PING: u8 = 0x01;
    /// Read `len` bytes at `address`.
    pub const READ: u8 = 0x02;
    /// Write bytes at `address`.
    pub const WRITE: u8 = 0x03;
    /// Reboot: the servo restarts, its RAM (torque, errors, goals) back to power-up values.
    pub const REBOOT: u8 = 0x08;
    /// Read the same range of several servos; each answers in the order asked.
    pub const SYNC_READ: u8 = 0x82;
    /// Write the same range of several servos in one packet; none answers.
    pub const SYNC_WRITE: u8 = 0x83;
    /// Bulk read (each servo its own address and length; the emulator answers it).
    pub const BULK_READ: u8 = 0x92;
    /// A servo's answer.
    pub const STATUS: u8 = 0x55;
}

/// What is wrong with bytes on the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PacketError {
    /// The CRC does not match the packet.
    #[error("CRC mismatch (got {got:#06x}, computed {want:#06x})")]
    Crc {
        /// In the packet.
        got: u16,
        /// Over its bytes.
        want: u16,
    },
    /// A length field too small or too large.
    #[error("bad length field {0}")]
    Length(usize),
    /// A packet larger than the buffers.
    #[error("packet of {0} bytes exceeds the {MAX_PACKET_BYTES}-byte buffer")]
    TooLong(usize),
}

/// Writes one instruction packet into `out` (cleared first).
pub fn encode(out: &mut Vec<u8>, id: u8, instr: u8, params: &[u8]) -> Result<(), PacketError> {
    out.clear();
    out.extend_from_slice(&HEADER);
    out.extend_from_slice(&[id, 0, 0]);
    let body_start = out.len();
    for &b in std::iter::once(&instr).chain(params) {
        out.push(b);
        let n = out.len();
        // stuffing: after FF FF FD inside the body (not the header), add FD
        if n - body_start >= 3 && out[n - 3..] == [0xFF, 0xFF, 0xFD] {
            out.push(0xFD);
        }
    }
    let len = out.len() - body_start + 2;
    if out.len() + 2 > MAX_PACKET_BYTES {
        return Err(PacketError::TooLong(out.len() + 2));
    }
    out[5] = (len & 0xFF) as u8;
    out[6] = (len >> 8) as u8;
    let crc = crc16(out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(())
}

/// One packet parsed: its ID, instruction and (unstuffed) parameters in [`Parser::params`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Servo ID.
    pub id: u8,
    /// Instruction (0x55 for a status).
    pub instruction: u8,
}

/// Finds packets in a byte stream (either direction).
#[derive(Debug, Clone)]
pub struct Parser {
    raw: Vec<u8>,
    params: Vec<u8>,
}

impl Default for Parser {
    fn default() -> Self {
        Self {
            raw: Vec::with_capacity(4 * MAX_PACKET_BYTES),
            params: Vec::with_capacity(MAX_PACKET_BYTES),
        }
    }
}

impl Parser {
    /// Appends bytes read from the bus (older bytes beyond the buffer are dropped).
    pub fn push(&mut self, bytes: &[u8]) {
        let room = self.raw.capacity() - self.raw.len();
        if bytes.len() > room {
            let drop = (bytes.len() - room).min(self.raw.len());
            self.raw.drain(..drop);
        }
        let take = bytes.len().min(self.raw.capacity() - self.raw.len());
        self.raw.extend_from_slice(&bytes[bytes.len() - take..]);
    }

    /// Clears what was received.
    pub fn clear(&mut self) {
        self.raw.clear();
        self.params.clear();
    }

    /// The parameters of the last frame returned (unstuffed).
    pub fn params(&self) -> &[u8] {
        &self.params
    }

    /// The next complete packet, if any: `Some(Err)` for a corrupt one (its bytes dropped).
    pub fn next_frame(&mut self) -> Option<Result<Frame, PacketError>> {
        let start = self.raw.windows(4).position(|w| w == HEADER)?;
        self.raw.drain(..start);
        if self.raw.len() < 7 {
            return None;
        }
        let len = usize::from(self.raw[5]) | usize::from(self.raw[6]) << 8;
        if !(3..=MAX_PACKET_BYTES - 7).contains(&len) {
            self.raw.drain(..4);
            return Some(Err(PacketError::Length(len)));
        }
        let total = 7 + len;
        if self.raw.len() < total {
            return None;
        }
        let want = crc16(&self.raw[..total - 2]);
        let got = u16::from_le_bytes([self.raw[total - 2], self.raw[total - 1]]);
        if want != got {
            // only the header goes: the length may be the corrupted byte, and a good packet
            // may follow inside what it claimed
            self.raw.drain(..4);
            return Some(Err(PacketError::Crc { got, want }));
        }
        let frame = Frame {
            id: self.raw[4],
            instruction: self.raw[7],
        };
        self.params.clear();
        let mut just_dropped = false;
        for &b in &self.raw[8..total - 2] {
            let n = self.params.len();
            // unstuffing: drop the one FD that follows FF FF FD
            let stuffed =
                !just_dropped && b == 0xFD && n >= 3 && self.params[n - 3..] == [0xFF, 0xFF, 0xFD];
            just_dropped = stuffed;
            if !stuffed {
                self.params.push(b);
            }
        }
        self.raw.drain(..total);
        Some(Ok(frame))
    }
}

#[cfg(test)]
mod tests;
