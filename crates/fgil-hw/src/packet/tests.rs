#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use super::*;

#[test]
fn the_e_manuals_examples() {
    let mut out = Vec::with_capacity(MAX_PACKET_BYTES);
    encode(&mut out, 1, instruction::PING, &[]).unwrap();
    assert_eq!(
        out,
        [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01, 0x19, 0x4E]
    );
    // read 4 bytes of Present Position (132) of ID 1
    encode(&mut out, 1, instruction::READ, &[0x84, 0x00, 0x04, 0x00]).unwrap();
    assert_eq!(
        out,
        [0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x07, 0x00, 0x02, 0x84, 0x00, 0x04, 0x00, 0x1D, 0x15]
    );
}

#[test]
fn stuffing_round_trips() {
    let mut out = Vec::with_capacity(MAX_PACKET_BYTES);
    let params = [0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD, 0xFD, 0x02];
    encode(&mut out, 7, instruction::WRITE, &params).unwrap();
    assert_eq!(out.len(), 10 + params.len() + 2, "two stuffed bytes");
    let mut p = Parser::default();
    p.push(&[0x00, 0x13]); // noise before the header
    p.push(&out);
    let f = p.next_frame().unwrap().unwrap();
    assert_eq!((f.id, f.instruction), (7, instruction::WRITE));
    assert_eq!(p.params(), &params);
    assert!(p.next_frame().is_none());
}

#[test]
fn a_split_packet_waits_and_a_corrupt_one_is_an_error() {
    let mut out = Vec::with_capacity(MAX_PACKET_BYTES);
    encode(&mut out, 3, instruction::READ, &[0x84, 0x00, 0x04, 0x00]).unwrap();
    let mut p = Parser::default();
    p.push(&out[..5]);
    assert!(p.next_frame().is_none());
    p.push(&out[5..]);
    assert!(p.next_frame().unwrap().is_ok());
    let mut bad = out.clone();
    bad[9] ^= 0x40;
    p.push(&bad);
    assert!(matches!(p.next_frame(), Some(Err(PacketError::Crc { .. }))));
    p.push(&out);
    assert!(
        p.next_frame().unwrap().is_ok(),
        "the next good packet is found"
    );
}
