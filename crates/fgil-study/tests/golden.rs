#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! Golden logs (issue 10): the control loop is being moved into fgil-core, and every mode must
//! log exactly what it logged before. Each case runs one mode without the wall-clock timing
//! topic and digests every message (topic, log time, bytes) of its log — not the metadata,
//! which holds file paths. A digest that changes means the simulation changed: if that is
//! intended, replace the digest and say why in the commit.
//!
//! Digests hold for x86_64 Linux with this toolchain (rapier and libm are not bit-portable).

use fgil_core::runtime::UpperHold;
use fgil_core::session::RunSettings;
use fgil_sim::scene::Mode;
use fgil_study::runs::{run, DriverSpec, RunRequest};
use fgil_study::session::{run_job, Drawing, TrialJob};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

/// The shipped networks: runs that complete (a fixture's random weights command angles the
/// supervisor's tracking guard stops at the first tick, which would leave little to compare).
const MODELS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/models");

/// Logs start at the Unix epoch, as they did when the digests were taken: their time origin
/// is `SOURCE_DATE_EPOCH` when it is set (else the wall clock). Set once, before any test of
/// this binary makes a log (every test passes through here first).
fn epoch_origin() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| std::env::set_var("SOURCE_DATE_EPOCH", "0"));
}

fn digest(log: &Path) -> String {
    let bytes = std::fs::read(log).unwrap();
    let view: Vec<&str> = fgil_log::Topic::VIEW.iter().map(|t| t.name()).collect();
    let mut h = Sha256::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        // The arm for viewers (URDF, frames, ink markers) is computed from the messages
        // digested here: it adds nothing the simulation could change.
        if view.contains(&m.channel.topic.as_str()) {
            continue;
        }
        h.update(m.channel.topic.as_bytes());
        h.update(m.log_time.to_le_bytes());
        h.update(&m.data);
    }
    format!("{:x}", h.finalize())
}

fn trial(dir: &Path, name: &str, mode: Mode, shape: &str, height_m: f64, seed: u64) -> PathBuf {
    epoch_origin();
    let out = dir.join(name);
    let job = TrialJob {
        profile: x7().clone(),
        mode,
        drawing: Drawing::Shape(shape.to_string()),
        height_m,
        seed,
        out: out.clone(),
        log_timing: false,
    };
    run_job(&job, &AtomicBool::new(false)).unwrap();
    out
}

fn autonomous(dir: &Path, name: &str, upper: &Path, (driver, settings): Driving) -> PathBuf {
    epoch_origin();
    let req = RunRequest {
        profile: x7().clone(),
        upper: upper.to_path_buf(),
        height_m: 0.01,
        driver,
        settings,
        weights: Default::default(),
        seed: 2,
        out_dir: dir.join(name),
        log_timing: false,
    };
    run(&req, None, &AtomicBool::new(false)).unwrap().mcap
}

type Driving = (DriverSpec, RunSettings);

fn network(file: &str, hold: UpperHold) -> Driving {
    let model = Path::new(MODELS).join(file);
    let settings = RunSettings {
        hold,
        ..RunSettings::paper()
    };
    (DriverSpec::Network { model }, settings)
}

#[test]
fn every_mode_logs_what_it_logged_before() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let teach = trial(d, "teach.mcap", Mode::DirectTeaching, "circle-1", 0.01, 3);
    let cases = [
        ("direct teaching", teach.clone()),
        (
            "bilateral",
            trial(d, "bilateral.mcap", Mode::Bilateral, "line-2", 0.02, 1),
        ),
        (
            "playback",
            autonomous(
                d,
                "playback",
                &teach,
                (DriverSpec::Playback, RunSettings::paper()),
            ),
        ),
        (
            "MLP + PID, hold",
            autonomous(
                d,
                "mlp",
                &teach,
                network("mlp/mlp.safetensors", UpperHold::ChunkEnd),
            ),
        ),
        (
            "LSTM + PID, sliding",
            autonomous(
                d,
                "lstm",
                &teach,
                network("lstm/lstm.safetensors", UpperHold::Sliding),
            ),
        ),
    ];
    let got: Vec<(&str, String)> = cases.iter().map(|(n, p)| (*n, digest(p))).collect();
    let want: Vec<(&str, String)> = GOLDEN.iter().map(|(n, h)| (*n, h.to_string())).collect();
    for (name, hash) in &got {
        eprintln!("(\"{name}\", \"{hash}\"),");
    }
    assert_eq!(got, want, "a mode's log changed (digests printed above)");
}

/// Recorded before the loop moved (after commit 43da477).
const GOLDEN: [(&str, &str); 5] = [
    // Changed on purpose (issue 12): the start pose of teaching and teleoperation is solved by
    // the QP IK (fgil_core::robot::ik) instead of damped least squares; the first angles differ
    // in their last digits, the study's tables are identical at their precision. And (issue 24)
    // the joint states name their frame, the URDF's root `base_link`, where it was empty: with
    // the frame id emptied again every digest was the previous one (checked).
    (
        "direct teaching",
        "e0e89faa61c2e932c4f337521b2b79d0f44acab1aa52875e5a607da366822208",
    ),
    (
        "bilateral",
        "80cbb26cfdbf6e2cc00d883c5269d405247cf8f1d55f2e0cdd65d1741a9cdc97",
    ),
    (
        "playback",
        "5da96a3e6a47610c4004d4cee09eb99b5e40c1e12d4df97e5d820b9097f62b7f",
    ),
    (
        "MLP + PID, hold",
        "f547a21976593cb91b42c193fa3617a3ab2b5f3ce7a46bae27a5cc698e907a1f",
    ),
    (
        "LSTM + PID, sliding",
        "ad32c78a126a204bf7d6d70efef3dbbbc1a731282169ff0b578ac05c69f85695",
    ),
];
