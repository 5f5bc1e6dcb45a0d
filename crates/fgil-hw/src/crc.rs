//! The CRC of Protocol 2.0: CRC-16 with polynomial 0x8005, initial value 0, no reflection and
//! no final XOR (the e-Manual's `update_crc`), over every byte of a packet before the CRC.

/// The table of the polynomial, built at compile time.
const TABLE: [u16; 256] = build_table();

const fn build_table() -> [u16; 256] {
    let mut table = [0u16; 256];
    let mut i = 0;
    while i < 256 {
        let mut crc = (i as u16) << 8;
        let mut bit = 0;
        while bit < 8 {
            crc = if crc & 0x8000 != 0 {
                (crc << 1) ^ 0x8005
            } else {
                crc << 1
            };
            bit += 1;
        }
        table[i] = crc;
        i += 1;
    }
    table
}

/// The CRC of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    bytes.iter().fold(0u16, |crc, &b| {
        (crc << 8) ^ TABLE[usize::from(((crc >> 8) as u8) ^ b)]
    })
}

#[cfg(test)]
mod tests {
    use super::crc16;

    #[test]
    fn the_e_manuals_ping_packet() {
        // Protocol 2.0's ping of ID 1: FF FF FD 00 01 03 00 01, CRC 0x4E19 (low byte first)
        assert_eq!(
            crc16(&[0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01]),
            0x4E19
        );
    }
}
