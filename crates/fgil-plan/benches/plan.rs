#![allow(clippy::unwrap_used)] // benchmark code
//! Planning time of a 20-character text (path, QP IK at every network step, interpolation;
//! the MCAP written apart). Run: `cargo bench -p fgil-plan --bench plan`.

use fgil_plan::{plan_text, write_plan, PlanParams};
use std::time::Instant;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

fn main() {
    let text = "HELLO WORLD 12345678";
    assert_eq!(text.chars().count(), 20);
    let params = PlanParams::default();
    let mut walls = Vec::new();
    let mut plan = None;
    for _ in 0..7 {
        let t0 = Instant::now();
        plan = Some(plan_text(x7(), text, 0.01, 0.01, &params).unwrap());
        walls.push(t0.elapsed().as_secs_f64());
    }
    walls.sort_by(f64::total_cmp);
    let plan = plan.unwrap();
    let dir = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    write_plan(&plan, x7(), &dir.path().join("plan.mcap")).unwrap();
    let write = t0.elapsed().as_secs_f64();
    let secs = plan.path.points.len() as f64 * plan.path.dt_secs;
    println!("| text | characters | writing [s] | plan: median of 7 [ms] | max IK error [µm] | write MCAP [ms] |");
    println!("|---|---:|---:|---:|---:|---:|");
    println!(
        "| {text:?} (1 cm) | 20 | {secs:.1} | {:.1} | {:.3} | {:.1} |",
        walls[walls.len() / 2] * 1e3,
        plan.joints.max_ik_error_m * 1e6,
        write * 1e3
    );
}
