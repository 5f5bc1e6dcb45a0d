//! `plan` and `write`: text without a teaching.

use crate::args::{PlanArgs, TextArgs, WriteArgs};
use crate::models::{shipped_model, Shipped};
use crate::signals::stop_flag;
use crate::sim::print::print_run;
use anyhow::{Context, Result};
use fgil_core::robot::Profile;
use fgil_plan::{check_plan_output, plan_text, write_plan, PlanParams, Spin, TextPlan};
use fgil_sim::units::parse_length;
use fgil_study::runs::{DriverSpec, RunRequest};

fn planned(p: &Profile, a: &TextArgs) -> Result<TextPlan> {
    let mut params = PlanParams::default();
    if a.free_spin {
        params.spin = Spin::Free;
    }
    if let Some(v) = a.speed {
        anyhow::ensure!(
            v.is_finite() && (0.005..=0.2).contains(&v),
            "--speed {v} m/s is outside 0.005..0.2 m/s"
        );
        params.speed_m_s = v;
    }
    let t0 = std::time::Instant::now();
    let plan = plan_text(
        p,
        &a.text,
        parse_length(&a.char_height)?,
        parse_length(&a.height)?,
        &params,
    )?;
    say!(
        "planned {:?}: {:.1} s of writing, {} ticks, IK within {:.1} µm, in {:.1} ms",
        a.text,
        plan.path.points.len() as f64 * plan.path.dt_secs,
        plan.path.points.len(),
        plan.joints.max_ik_error_m * 1e6,
        t0.elapsed().as_secs_f64() * 1e3
    );
    Ok(plan)
}

/// `fgil-sim plan`.
pub fn plan(p: &Profile, a: PlanArgs) -> Result<()> {
    // Signals first: an interrupt waits for the plan's file to be complete, never cuts it.
    let _stop = stop_flag()?;
    check_plan_output(&a.out)?;
    let plan = planned(p, &a.text)?;
    say!("{}", write_plan(&plan, p, &a.out)?.display());
    Ok(())
}

/// `fgil-sim write`: the plan, then the run on it.
pub fn write(p: &Profile, a: WriteArgs) -> Result<()> {
    let stop = stop_flag()?;
    let model = match a.model {
        Some(m) => m,
        None => shipped_model(p, Shipped::Mlp, "--model")?,
    };
    // Everything that can be refused is refused before any output: the model, the gains, the
    // output directory and each of its four files (not a directory, not the model).
    fgil_study::runs::load_lower(p, &model)?;
    let settings = a.settings.settings()?;
    check_write_outputs(&a.out, &model)?;
    let plan = planned(p, &a.text)?;
    anyhow::ensure!(
        !stop.load(std::sync::atomic::Ordering::Relaxed),
        "interrupted while planning: nothing written"
    );
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("cannot create the output directory {}", a.out.display()))?;
    let previous = PreviousPlan::keep(&a.out.join("plan.mcap"))?;
    let upper = match write_plan(&plan, p, &a.out.join("plan.mcap")) {
        Ok(upper) => upper,
        Err(e) => {
            previous.discard(); // the plan is staged: the previous one is still in place
            return Err(e.into());
        }
    };
    let req = RunRequest {
        profile: p.clone(),
        upper,
        height_m: plan.board.height_m,
        driver: DriverSpec::Network { model },
        settings,
        weights: Default::default(),
        seed: a.seed,
        out_dir: a.out.clone(),
        log_timing: !a.no_timing,
    };
    let out = match fgil_study::runs::run(&req, None, &stop) {
        Ok(out) => out,
        Err(e) => {
            // the run's own outputs are staged and untouched: put the plan back beside them
            previous.restore()?;
            return Err(e.into());
        }
    };
    previous.discard();
    print_run(&out);
    match &out.summary.run.fault {
        Some(f) => anyhow::bail!("the run stopped on a fault: {f}"),
        None => Ok(()),
    }
}

/// The previous `plan.mcap` of a `write`, kept (hard-linked) under a temporary name while
/// the new plan is run: a run that fails puts it back, so that the directory keeps the
/// previous plan beside the previous run's outputs (they were replaced as a pair before).
struct PreviousPlan {
    plan: std::path::PathBuf,
    kept: Option<std::path::PathBuf>,
}

impl PreviousPlan {
    fn keep(plan: &std::path::Path) -> Result<Self> {
        let kept = plan.with_extension(format!("previous-{}.mcap", std::process::id()));
        let kept = match std::fs::hard_link(plan, &kept) {
            Ok(()) => Some(kept),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => return Err(e).with_context(|| format!("keeping {}", plan.display())),
        };
        Ok(Self {
            plan: plan.to_path_buf(),
            kept,
        })
    }

    fn restore(self) -> Result<()> {
        match &self.kept {
            Some(k) => std::fs::rename(k, &self.plan)
                .with_context(|| format!("restoring {} from {}", self.plan.display(), k.display())),
            None => std::fs::remove_file(&self.plan)
                .with_context(|| format!("removing the new {}", self.plan.display())),
        }
    }

    fn discard(self) {
        if let Some(k) = &self.kept {
            let _ = std::fs::remove_file(k);
        }
    }
}

/// `write`'s outputs, before any work: `out` a directory (or absent), its files of their kind,
/// none a directory, none the model.
fn check_write_outputs(out: &std::path::Path, model: &std::path::Path) -> Result<()> {
    anyhow::ensure!(
        !out.exists() || out.is_dir(),
        "output directory {} is an existing file",
        out.display()
    );
    for (name, ext) in [
        ("plan.mcap", "mcap"),
        ("run.mcap", "mcap"),
        ("overlay.png", "png"),
        ("summary.json", "json"),
    ] {
        fgil_log::staged::check_destination(&out.join(name), ext, &[model])?;
    }
    Ok(())
}
