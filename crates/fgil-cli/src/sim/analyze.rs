//! `analyze`: the stability map of the learned loop, and the sweep that checks it.

use crate::args::AnalyzeArgs;
use crate::models::{shipped_model, Shipped};
use crate::signals::stop_flag;
use anyhow::{bail, Context, Result};
use fgil_core::robot::Profile;
use fgil_sim::units::parse_length;
use fgil_stability::analyze::{analyze as run_analysis, AnalyzeRequest};
use fgil_stability::report::Report;
use fgil_stability::sweep::SweepSetup;

/// Most values one gain axis takes.
const MAX_AXIS_VALUES: usize = 200;

/// `start:stop:step` (stop included, within rounding) or `a,b,c`.
pub fn parse_values(option: &str, text: &str) -> Result<Vec<f64>> {
    let num = |s: &str| -> Result<f64> {
        s.trim()
            .parse::<f64>()
            .with_context(|| format!("{option}: {s:?} is not a number"))
    };
    let values = if let [a, b, c] = text.split(':').collect::<Vec<_>>()[..] {
        let (start, stop, step) = (num(a)?, num(b)?, num(c)?);
        if !(step.is_finite() && step > 0.0 && stop >= start) {
            bail!("{option}: {text:?} needs start ≤ stop and a step > 0");
        }
        let n = ((stop - start) / step + 1e-9).floor();
        if n >= MAX_AXIS_VALUES as f64 {
            bail!("{option}: {text:?} has more than {MAX_AXIS_VALUES} values");
        }
        (0..=n as usize).map(|i| start + step * i as f64).collect()
    } else {
        text.split(',').map(num).collect::<Result<Vec<_>>>()?
    };
    if values.is_empty() || values.len() > MAX_AXIS_VALUES {
        bail!(
            "{option}: between 1 and {MAX_AXIS_VALUES} values, not {}",
            values.len()
        );
    }
    Ok(values)
}

/// Runs `analyze` and prints what it found.
pub fn analyze(p: &Profile, a: AnalyzeArgs) -> Result<()> {
    let model = match a.model {
        Some(m) => m,
        None => shipped_model(p, Shipped::Mlp, "--model")?,
    };
    let height_m = match &a.height {
        Some(h) => parse_length(h)?,
        None => fgil_log::record::UpperRecord::read(&a.upper, p)?.height_m,
    };
    let base = a.preset.settings();
    let preset_gains = base.pid.unwrap_or(fgil_core::blocks::pid::PAPER_PID_GAINS);
    let req = AnalyzeRequest {
        setup: SweepSetup {
            profile: p.clone(),
            model,
            upper: a.upper,
            height_m,
            seed: a.seed,
            settings: fgil_core::session::RunSettings {
                pid_feedback: a.pid_feedback.map_or(base.pid_feedback, |f| f.feedback()),
                ..base
            },
        },
        out_dir: a.out,
        nominal: a.gains.over(preset_gains),
        kp: parse_values("--map-kp", &a.map_kp)?,
        kd: parse_values("--map-kd", &a.map_kd)?,
        ki: parse_values("--map-ki", &a.map_ki)?,
        lines: AnalyzeRequest::paper_lines(),
        sweep: !a.no_sweep,
        every: a.every,
    };
    let stop = stop_flag()?;
    let report = run_analysis(&req, &stop)?;
    print_report(&report, &req);
    Ok(())
}

fn print_report(r: &Report, req: &AnalyzeRequest) {
    let [kp, ki, kd] = r.nominal_gains;
    let c = r.trace.cell();
    say!(
        "linearized at {} NN steps ({:.0} % with the nib on the board); at Kp {kp}, Ki {ki}, Kd {kd}: median ρ {:.3}, max {:.3}, unstable at {:.0} % of the steps; the network alone: median ρ {:.3}",
        r.trace.rho.len(),
        100.0 * r.in_contact_share,
        c.rho_median,
        c.rho_max,
        100.0 * c.unstable_share,
        r.trace_network_alone.cell().rho_median
    );
    match &r.proposed {
        Some(p) => say!(
            "proposed: Kp {:.2}, Ki {:.2}, Kd {:.2} (the map's largest Kp whose median ρ along the run is ≤ {:.2}): median ρ {:.3}, unstable at {:.0} % of the steps",
            p.kp, p.ki, p.kd, 1.0 - fgil_stability::report::PROPOSAL_MARGIN, p.rho_median, 100.0 * p.unstable_share
        ),
        None => say!(
            "proposed: none (no cell of the map keeps the median ρ along the run ≤ {:.2})",
            1.0 - fgil_stability::report::PROPOSAL_MARGIN
        ),
    }
    let opt = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.2}"));
    for l in &r.lines {
        say!(
            "{} line: oscillation predicted from {} (median ρ > 1 along the run), measured in simulation from {}",
            l.varied.name(),
            opt(l.predicted_onset),
            opt(l.measured_onset)
        );
    }
    let out = &req.out_dir;
    let maps: Vec<String> = req
        .ki
        .iter()
        .enumerate()
        .map(|(i, &ki)| {
            out.join(fgil_stability::analyze::map_file(i, ki))
                .display()
                .to_string()
        })
        .collect();
    say!(
        "{} {} {}",
        out.join("stability.json").display(),
        maps.join(" "),
        out.join("stability_lines.png").display()
    );
}

#[cfg(test)]
mod tests {
    use super::parse_values;

    #[test]
    fn ranges_and_lists() {
        assert_eq!(parse_values("--x", "0:1:0.5").unwrap(), vec![0.0, 0.5, 1.0]);
        assert_eq!(parse_values("--x", "0:1.2:0.4").unwrap().len(), 4);
        assert_eq!(parse_values("--x", "2, 3").unwrap(), vec![2.0, 3.0]);
        for bad in ["", "a", "1:0:1", "0:1:0", "0:1e6:1", "0:1:-1", "nan:1:1"] {
            let e = parse_values("--x", bad).unwrap_err().to_string();
            assert!(e.starts_with("--x"), "{bad}: {e}");
        }
    }
}
