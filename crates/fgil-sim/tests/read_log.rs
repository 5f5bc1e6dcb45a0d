#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The trial reader against what the simulator wrote.

use fgil_log::read::{read_trial, ReadOptions};
use fgil_log::TrialLog;
use fgil_sim::board::BoardParams;
use fgil_sim::operator::{OperatorParams, Variation};
use fgil_sim::plant::PlantParams;
use fgil_sim::scene::{prepare, run_trial, Mode, TrialSpec};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::AtomicBool;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

fn write_trial(path: &Path, mode: Mode) -> fgil_sim::trial_summary::TrialSummary {
    let spec = TrialSpec {
        profile: x7().clone(),
        mode,
        strokes: fgil_font::shape_strokes("line-1").unwrap(),
        board: BoardParams::at_height(&x7().board, 0.0).unwrap(),
        operator: OperatorParams::default(),
        variation: Variation::from_seed(3),
        log_timing: true,
        plant: PlantParams::from_profile(x7()),
    };
    let meta = BTreeMap::from([("board_center_x_m".to_string(), "0.3".to_string())]);
    let mut log = TrialLog::create(path, &meta).unwrap();
    let s = run_trial(
        &spec,
        &prepare(&spec).unwrap(),
        &mut log,
        &AtomicBool::new(false),
    )
    .unwrap();
    log.finish().unwrap();
    s
}

#[test]
fn reads_every_tick_of_a_bilateral_trial() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.mcap");
    let summary = write_trial(&path, Mode::Bilateral);
    let t = read_trial(&path, ReadOptions::default()).unwrap();
    assert!(!t.truncated);
    assert_eq!(t.joint_names.len(), 8);
    assert_eq!(t.metadata["board_center_x_m"], "0.3");
    let time = &t.columns["time_secs"];
    assert_eq!(time.rows() as u64, summary.ticks);
    for w in time.values.windows(2) {
        assert!(
            (w[1] - w[0] - 0.002).abs() < 1e-9,
            "tick spacing {}",
            w[1] - w[0]
        );
    }
    for name in [
        "follower_theta_rad",
        "follower_omega_rad_s",
        "follower_tau_res_nm",
        "follower_tau_ref_nm",
        "leader_theta_rad",
        "leader_tau_ref_nm",
    ] {
        let c = &t.columns[name];
        assert_eq!((c.rows(), c.width), (time.rows(), 8), "{name}");
    }
    assert_eq!(t.columns["nib_orientation_xyzw"].width, 4);
    assert_eq!(t.columns["timing_deadline_missed"].rows(), time.rows());
    let ink = &t.columns["ink_position_m"];
    assert_eq!(ink.rows() as u64, summary.ink_ticks);
    assert_eq!(t.columns["ink_time_secs"].rows(), ink.rows());
    let peak_fz = t.columns["nib_force_n"]
        .values
        .chunks_exact(3)
        .map(|f| f[2])
        .fold(0.0, f64::max);
    assert!((peak_fz - summary.peak_normal_n).abs() < 0.05 * summary.peak_normal_n);
}

#[test]
fn direct_teaching_has_no_leader_columns() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.mcap");
    write_trial(&path, Mode::DirectTeaching);
    let t = read_trial(&path, ReadOptions::default()).unwrap();
    assert!(t.columns.contains_key("follower_theta_rad"));
    assert!(!t.columns.contains_key("leader_theta_rad"));
}

#[test]
fn a_truncated_file_is_refused_or_read_up_to_its_last_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("b.mcap");
    write_trial(&path, Mode::Bilateral);
    let full = read_trial(&path, ReadOptions::default()).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let e = read_trial(&cut, ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("cut.mcap") && e.contains("truncated"), "{e}");
    let part = read_trial(
        &cut,
        ReadOptions {
            allow_truncated: true,
        },
    )
    .unwrap();
    assert!(part.truncated);
    let rows = part.columns["time_secs"].rows();
    assert!(
        rows > 0 && rows < full.columns["time_secs"].rows(),
        "{rows} rows"
    );
    let n = rows * 8;
    assert_eq!(
        part.columns["follower_theta_rad"].values,
        full.columns["follower_theta_rad"].values[..n]
    );
}

#[test]
fn garbage_is_not_an_mcap_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mcap");
    std::fs::write(&path, b"hello, not a log").unwrap();
    let e = read_trial(&path, ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.mcap"), "{e}");
    let e = read_trial(&dir.path().join("missing.mcap"), ReadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing.mcap") && e.contains("cannot read"),
        "{e}"
    );
}

/// Fuzz-style (issue 13): random edits of a real log — bytes overwritten, runs inserted or
/// deleted, the file truncated — for a bounded time (`FGIL_FUZZ_SECS`, default 10 s). The
/// reader must return a trial or an error for every one, strict and `allow_truncated`, and
/// never panic; the seed of a failing case is printed.
#[test]
fn mutated_logs_are_an_error_or_a_trial_never_a_panic() {
    use rand::{Rng, SeedableRng};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("base.mcap");
    write_trial(&path, Mode::DirectTeaching);
    let base = std::fs::read(&path).unwrap();
    let secs: f64 = std::env::var("FGIL_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10.0);
    let start = std::time::Instant::now();
    let case = dir.path().join("case.mcap");
    let mut n = 0u64;
    while start.elapsed().as_secs_f64() < secs {
        let mut rng = rand::rngs::StdRng::seed_from_u64(n);
        let mut v = base.clone();
        for _ in 0..rng.random_range(1..4) {
            let at = rng.random_range(0..v.len().max(1));
            match rng.random_range(0..4) {
                0 => (0..rng.random_range(1..16)).for_each(|i| {
                    if let Some(b) = v.get_mut(at + i) {
                        *b = rng.random();
                    }
                }),
                1 => {
                    let junk: Vec<u8> =
                        (0..rng.random_range(1..64)).map(|_| rng.random()).collect();
                    v.splice(at..at, junk);
                }
                2 => {
                    let end = (at + rng.random_range(1..4096)).min(v.len());
                    v.drain(at..end);
                }
                _ => v.truncate(at),
            }
        }
        std::fs::write(&case, &v).unwrap();
        for options in [
            ReadOptions::default(),
            ReadOptions {
                allow_truncated: true,
            },
        ] {
            let r = std::panic::catch_unwind(|| read_trial(&case, options));
            assert!(r.is_ok(), "read_trial panicked on mutation seed {n}");
        }
        n += 1;
    }
    assert!(n > 20, "only {n} cases in {secs} s");
    eprintln!("{n} mutated logs read without a panic in {secs} s");
}
