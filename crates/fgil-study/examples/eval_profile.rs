//! Scratch: 32 batched evaluation rollouts of the circle, for a profiler.
use fgil_study::evaluate::{evaluate, BatchOptions, Rollout};
use std::sync::atomic::AtomicBool;
fn main() {
    let upper = std::path::PathBuf::from(std::env::args().nth(1).unwrap());
    let model = std::path::PathBuf::from(std::env::args().nth(2).unwrap());
    let n: u64 = std::env::args().nth(3).unwrap().parse().unwrap();
    let batch: usize = std::env::args().nth(4).unwrap().parse().unwrap();
    let rollouts: Vec<Rollout> = (0..n)
        .map(|s| Rollout::paper(upper.clone(), 0.0, s))
        .collect();
    let t0 = std::time::Instant::now();
    let out = evaluate(
        &model,
        &rollouts,
        BatchOptions { batch, threads: 1 },
        &AtomicBool::new(false),
    )
    .unwrap();
    let secs: f64 = out.iter().map(|o| o.as_ref().unwrap().run.secs).sum();
    eprintln!(
        "{} rollouts {:.3} s wall, RTF {:.0}",
        n,
        t0.elapsed().as_secs_f64(),
        secs / t0.elapsed().as_secs_f64()
    );
}
