#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! `analyze` end to end on a short teaching with the shipped MLP: its outputs, what it predicts
//! at the two ends of the Kp line against what the simulation does there, and its refusals.

use fgil_core::blocks::NnPidGains;
use fgil_sim::scene::Mode;
use fgil_stability::analyze::{analyze, AnalyzeRequest};
use fgil_stability::sweep::{GainLine, SweepSetup, Varied};
use fgil_study::session::{run_job, Drawing, TrialJob};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

const ROOT: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn teach(dir: &Path) -> PathBuf {
    let out = dir.join("teach.mcap");
    let job = TrialJob {
        mode: Mode::DirectTeaching,
        drawing: Drawing::Shape("line-1".into()),
        height_m: 0.0,
        seed: 1,
        out: out.clone(),
        log_timing: false,
    };
    run_job(&job, &AtomicBool::new(false)).unwrap();
    out
}

fn request(dir: &Path, upper: PathBuf, model: PathBuf) -> AnalyzeRequest {
    AnalyzeRequest {
        setup: SweepSetup {
            model,
            upper,
            height_m: 0.0,
            seed: 0,
        },
        out_dir: dir.join("an"),
        nominal: NnPidGains::PAPER,
        kp: vec![0.0, 4.0],
        kd: vec![0.0, 0.6],
        ki: vec![0.0],
        lines: vec![GainLine::new(
            Varied::Kp,
            NnPidGains::new(0.0, 0.0, 0.0),
            &[0.0, 4.0],
        )],
        sweep: true,
        every: 3,
    }
}

fn mlp() -> PathBuf {
    Path::new(ROOT).join("assets/models/mlp/mlp.safetensors")
}

#[test]
fn the_map_predicts_what_the_sweep_shows() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = teach(tmp.path());
    let req = request(tmp.path(), upper, mlp());
    let r = analyze(&req, &AtomicBool::new(false)).unwrap();
    for f in [
        "stability.json",
        "stability_map.png",
        "stability_lines.png",
        "nominal/run.mcap",
    ] {
        assert!(req.out_dir.join(f).is_file(), "{f}");
    }
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(req.out_dir.join("stability.json")).unwrap())
            .unwrap();
    assert_eq!(json["map"].as_array().unwrap().len(), 4);
    assert_eq!(r.trace.rho.len(), r.trace_t_secs.len());
    let line = &r.lines[0];
    let (low, high) = (&line.points[0], &line.points[1]);
    // the shipped MLP: stable without P, its prediction loop flips at Kp 4 …
    assert!(
        low.predicted.rho_median < 1.0,
        "Kp 0: ρ {}",
        low.predicted.rho_median
    );
    assert!(
        high.predicted.rho_median > 1.2,
        "Kp 4: ρ {}",
        high.predicted.rho_median
    );
    assert!(
        (high.predicted.freq_hz - 25.0).abs() < 1.0,
        "a flip every NN step"
    );
    // … and the simulation's command alternates there, by an order of magnitude more
    let (m_low, m_high) = (
        low.measured.as_ref().unwrap(),
        high.measured.as_ref().unwrap(),
    );
    assert!(
        m_high.index_command > 10.0 * m_low.index_command,
        "{} vs {}",
        m_high.index_command,
        m_low.index_command
    );
    assert!(
        m_high.alternation_command > 0.9,
        "alternation {}",
        m_high.alternation_command
    );
}

#[test]
fn bad_requests_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let upper = tmp.path().join("missing.mcap");
    let lstm = Path::new(ROOT).join("assets/models/lstm/lstm.safetensors");
    let stop = AtomicBool::new(false);
    let cases: Vec<(AnalyzeRequest, &str)> = vec![
        (request(tmp.path(), upper.clone(), lstm), "LSTM"),
        (request(tmp.path(), upper.clone(), mlp()), "missing.mcap"),
        (
            {
                let mut r = request(tmp.path(), upper.clone(), mlp());
                r.kp = vec![0.0, -1.0];
                r
            },
            "--kp",
        ),
        (
            {
                let mut r = request(tmp.path(), upper.clone(), mlp());
                r.every = 0;
                r
            },
            "--every",
        ),
        (
            {
                let mut r = request(tmp.path(), upper.clone(), mlp());
                r.kd = vec![0.1; 200];
                r.kp = vec![0.1; 200];
                r
            },
            "cells",
        ),
    ];
    for (req, want) in cases {
        let e = analyze(&req, &stop).unwrap_err().to_string();
        assert!(e.contains(want), "{want}: {e}");
        assert!(
            !req.out_dir.exists(),
            "{want}: output written before the refusal"
        );
    }
}
