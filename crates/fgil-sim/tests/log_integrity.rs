#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! A damaged log is refused, never read as a different run (issue 25): a bit flipped in a
//! compressed chunk, a chunk emptied, deleted, duplicated or swapped with its neighbour —
//! with the file's checksums intact or zeroed (an editor that recomputes nothing, or one
//! that clears them), the reader refuses each.

use fgil_log::read::{read_trial, ReadOptions};
use fgil_log::TrialLog;
use fgil_sim::board::BoardParams;
use fgil_sim::operator::{OperatorParams, Variation};
use fgil_sim::plant::PlantParams;
use fgil_sim::scene::{prepare, run_trial, Mode, TrialSpec};
use std::ops::Range;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

const CHUNK: u8 = 0x06;
const DATA_END: u8 = 0x0F;

/// A short direct-teaching trial (a few chunks: one per second of log).
fn trial_bytes(dir: &Path) -> Vec<u8> {
    let spec = TrialSpec {
        profile: x7().clone(),
        mode: Mode::DirectTeaching,
        strokes: fgil_font::shape_strokes("line-1").unwrap(),
        board: BoardParams::at_height(&x7().board, 0.0).unwrap(),
        operator: OperatorParams::default(),
        variation: Variation::from_seed(1),
        log_timing: false,
        plant: PlantParams::from_profile(x7()),
    };
    let path = dir.join("t.mcap");
    let mut log = TrialLog::create(&path, &Default::default()).unwrap();
    let stop = AtomicBool::new(false);
    run_trial(&spec, &prepare(&spec).unwrap(), &mut log, &stop).unwrap();
    log.finish().unwrap();
    std::fs::read(&path).unwrap()
}

/// The records of the data section: (opcode, whole record's byte range).
fn records(bytes: &[u8]) -> Vec<(u8, Range<usize>)> {
    let mut out = Vec::new();
    let mut at = 8; // the magic
    while at + 9 <= bytes.len() {
        let op = bytes[at];
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((op, at..at + 9 + len));
        if op == DATA_END {
            break;
        }
        at += 9 + len;
    }
    out
}

fn chunks(bytes: &[u8]) -> Vec<Range<usize>> {
    records(bytes)
        .into_iter()
        .filter(|(op, _)| *op == CHUNK)
        .map(|(_, r)| r)
        .collect()
}

/// `bytes` with its DataEnd CRC set to 0 ("not computed"), so that only the chunk CRCs and
/// the reader's own checks stand.
fn without_data_crc(mut bytes: Vec<u8>) -> Vec<u8> {
    let (_, end) = records(&bytes)
        .into_iter()
        .find(|(op, _)| *op == DATA_END)
        .unwrap();
    bytes[end.start + 9..end.start + 13].fill(0);
    bytes
}

fn splice(bytes: &[u8], cut: Range<usize>, insert: &[u8]) -> Vec<u8> {
    [&bytes[..cut.start], insert, &bytes[cut.end..]].concat()
}

/// Every damaged variant: (what, bytes).
fn damaged(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    let c = chunks(bytes);
    assert!(c.len() >= 3, "{} chunks", c.len());
    let (a, b) = (c[1].clone(), c[2].clone());
    let last = c[c.len() - 1].clone();
    let mut v = vec![
        ("chunk 1 deleted".into(), splice(bytes, a.clone(), &[])),
        ("the last chunk deleted".into(), splice(bytes, last, &[])),
        (
            "chunk 1 duplicated".into(),
            splice(bytes, a.end..a.end, &bytes[a.clone()]),
        ),
        (
            "chunks 1 and 2 swapped".into(),
            [
                &bytes[..a.start],
                &bytes[b.clone()],
                &bytes[a.clone()],
                &bytes[b.end..],
            ]
            .concat(),
        ),
    ];
    let mut empty = bytes.to_vec();
    empty[a.start + 9 + 16..a.start + 9 + 24].fill(0); // uncompressed_size
    v.push(("chunk 1 claims 0 uncompressed bytes".into(), empty));
    for (what, b) in v.clone() {
        v.push((format!("{what}, data CRC zeroed"), without_data_crc(b)));
    }
    v
}

fn read(dir: &Path, bytes: &[u8]) -> Result<fgil_log::read::Trial, String> {
    let p = dir.join("damaged.mcap");
    std::fs::write(&p, bytes).unwrap();
    read_trial(&p, ReadOptions::default()).map_err(|e| e.to_string())
}

#[test]
fn a_deleted_duplicated_swapped_or_emptied_chunk_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = trial_bytes(dir.path());
    read(dir.path(), &bytes).unwrap();
    for (what, b) in damaged(&bytes) {
        let e = read(dir.path(), &b).err();
        assert!(e.is_some(), "{what}: read as a trial");
        let e = e.unwrap();
        assert!(e.contains("damaged.mcap"), "{what}: {e}");
    }
}

/// Single bit flips in the compressed bytes of every chunk (spread over each chunk): with the
/// file's checksums, each is refused (before: some decoded into a different run, no error);
/// with the data section's CRC cleared, each is refused by its chunk's CRC or decodes into
/// the very same run (a flip the decompressor never reads).
#[test]
fn a_flipped_bit_in_a_compressed_chunk_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = trial_bytes(dir.path());
    let clean = read(dir.path(), &bytes).unwrap();
    let mut flips = 0;
    for chunk in chunks(&bytes) {
        // the compressed records are the chunk's last bytes; step through its second half
        let span = chunk.len() / 2;
        for k in 0..25 {
            let at = chunk.end - 1 - k * span / 25;
            let mut b = bytes.clone();
            b[at] ^= 1 << (k % 8);
            flips += 1;
            assert!(
                read(dir.path(), &b).is_err(),
                "a flip at byte {at} read without an error"
            );
            if let Ok(t) = read(dir.path(), &without_data_crc(b)) {
                assert!(
                    t.columns == clean.columns,
                    "a flip at byte {at} read as a different run"
                );
            }
        }
    }
    assert!(flips >= 75, "{flips}");
}

/// A complete file (it ends in the magic) with damage inside is refused even when truncation
/// is allowed: `allow_truncated` read a damaged chunk header as the end of a shorter run.
#[test]
fn allow_truncated_does_not_excuse_damage_in_a_complete_file() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = trial_bytes(dir.path());
    let allow = ReadOptions {
        allow_truncated: true,
    };
    for (what, b) in damaged(&bytes) {
        let p = dir.path().join("damaged.mcap");
        std::fs::write(&p, &b).unwrap();
        assert!(
            read_trial(&p, allow).is_err(),
            "{what}: read with allow_truncated"
        );
    }
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    assert!(
        read_trial(&cut, allow).unwrap().truncated,
        "a cut file is still read"
    );
}
