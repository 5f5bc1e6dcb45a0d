//! `fgil-sim analyze`: run, linearize along the run, map, sweep, compare, write.

use crate::figure::{lines_png, map_png};
use crate::lifted::LiftedStep;
use crate::linearizer::Linearizer;
use crate::map::{grid, trace};
use crate::operating::{operating_points, LogLayout, OperatingPoint};
use crate::report::{LinePoint, LineReport, Report};
use crate::sweep::{run_at, GainLine, SweepSetup, Varied};
use fgil_core::blocks::NnPidGains;
use fgil_core::nn::{Architecture, PolicySpec, WeightFile};
use fgil_core::robot::{crane_x7, Robot};
use fgil_core::runtime::RuntimeParams;
use fgil_sim::autonomous::{RunVariation, UpperRecord};
use fgil_sim::board::BoardParams;
use fgil_sim::{SimError, SimResult};
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// Largest grid (cells × Ki values) an analysis takes.
pub const MAX_CELLS: usize = 2_000;

/// One analysis to do.
#[derive(Debug, Clone)]
pub struct AnalyzeRequest {
    /// Weight file (an MLP) and the upper layer's record, height and seed of the runs.
    pub setup: SweepSetup,
    /// Output directory.
    pub out_dir: PathBuf,
    /// The gains of the run linearized around.
    pub nominal: NnPidGains,
    /// The map's Kp values [rad/rad].
    pub kp: Vec<f64>,
    /// Its Kd values [s].
    pub kd: Vec<f64>,
    /// Its Ki values [1/s] (one map each).
    pub ki: Vec<f64>,
    /// The lines, predicted along the same run and swept in simulation.
    pub lines: Vec<GainLine>,
    /// Simulate the lines (else they are only predicted).
    pub sweep: bool,
    /// Linearize every how many NN steps.
    pub every: usize,
}

impl AnalyzeRequest {
    /// The paper's three lines, extended past its range: Kp 0–4 (Kd = Ki = 0), Kd 0–1.2 at
    /// Kp 1.6, Ki 0–20 at Kp 1.6, Kd 0.2.
    pub fn paper_lines() -> Vec<GainLine> {
        let range = |step: f64, n: usize| (0..=n).map(|i| step * i as f64).collect::<Vec<_>>();
        vec![
            GainLine::new(Varied::Kp, NnPidGains::new(0.0, 0.0, 0.0), &range(0.4, 10)),
            GainLine::new(Varied::Kd, NnPidGains::new(1.6, 0.0, 0.0), &range(0.1, 12)),
            GainLine::new(Varied::Ki, NnPidGains::new(1.6, 0.0, 0.2), &range(2.0, 10)),
        ]
    }

    /// Refuses what cannot run, naming it, before any work.
    pub fn validate(&self) -> SimResult<()> {
        let bad = |what: &str, why: String| Err(SimError::Config(format!("{what}: {why}")));
        for (what, v) in [("--kp", &self.kp), ("--kd", &self.kd), ("--ki", &self.ki)] {
            if v.is_empty() {
                return bad(what, "no values".into());
            }
            if let Some(x) = v.iter().find(|x| !(x.is_finite() && **x >= 0.0)) {
                return bad(what, format!("{x} is not a finite gain ≥ 0"));
            }
        }
        let cells = self.kp.len() * self.kd.len() * self.ki.len();
        if cells > MAX_CELLS {
            return bad("the map", format!("{cells} cells, at most {MAX_CELLS}"));
        }
        if self.every == 0 {
            return bad("--every", "must be ≥ 1".into());
        }
        self.nominal.validate()?;
        for l in &self.lines {
            l.gains.iter().try_for_each(|g| g.validate())?;
        }
        BoardParams::at_height(self.setup.height_m)?;
        let w = WeightFile::read(&self.setup.model)?;
        w.check(&PolicySpec::crane_x7(), None)?;
        if w.meta.architecture != Architecture::Mlp {
            return bad(
                &self.setup.model.display().to_string(),
                "an LSTM; the linearization is of the memoryless MLP (an LSTM's state would be part of the loop's)".into(),
            );
        }
        UpperRecord::read(&self.setup.upper)?;
        if self.out_dir.is_file() {
            return bad(
                &self.out_dir.display().to_string(),
                "is a file, not a directory".into(),
            );
        }
        Ok(())
    }
}

/// Runs the analysis; writes `stability.json`, `stability_map*.png`, `stability_lines.png`,
/// the nominal run and the sweep's runs under `out_dir`.
pub fn analyze(req: &AnalyzeRequest, stop: &AtomicBool) -> SimResult<Report> {
    req.validate()?;
    let nominal = run_at(&req.setup, req.nominal, &req.out_dir.join("nominal"), stop)?;
    let weights = WeightFile::read(&req.setup.model)?;
    let trial = fgil_log::read::read_trial(&nominal.dir.join("run.mcap"), Default::default())?;
    let board = run_board(&req.setup)?;
    let limits: Vec<(f64, f64)> = Robot::crane_x7_with_pen()?
        .joints()
        .iter()
        .map(|j| (j.lower, j.upper))
        .collect();
    let lin = Linearizer::crane_x7(&weights, board.clone(), RuntimeParams::crane_x7(limits))?;
    let layout = LogLayout {
        learned: &crane_x7::LEARNED_AXES,
        tau_max_nm: &crane_x7::TAU_MAX_NM,
        surface_z_m: board.surface_z_m(),
        ticks_per_step: crane_x7::NN_EVERY_TICKS as usize,
    };
    let ops = operating_points(&trial, &layout, req.every)?;
    if ops.is_empty() {
        return Err(SimError::Config("the run is too short to linearize".into()));
    }
    let steps: Vec<LiftedStep> = ops
        .par_iter()
        .map(|o| lin.step(o))
        .collect::<SimResult<_>>()?;
    let dt = lin.nn_period_secs();
    let form = |g: NnPidGains| lin.pid(g);
    let map = grid(&req.kp, &req.ki, &req.kd)
        .into_iter()
        .map(|g| Ok(trace(&steps, Some(&form(g)?), dt).cell()))
        .collect::<SimResult<Vec<_>>>()?;
    let cut: Vec<LiftedStep> = steps.iter().map(LiftedStep::prediction_loop_only).collect();
    let lines = req
        .lines
        .iter()
        .map(|l| line_report(req, l, &steps, &cut, &lin, stop))
        .collect::<SimResult<Vec<_>>>()?;
    let report = Report {
        model: req.setup.model.clone(),
        upper: req.setup.upper.clone(),
        height_m: req.setup.height_m,
        seed: req.setup.seed,
        nominal_gains: gains_array(&req.nominal),
        nominal_run: nominal,
        nn_period_secs: dt,
        every: req.every,
        trace_t_secs: ops.iter().map(|o| o.t_secs).collect(),
        in_contact_share: contact_share(&ops),
        trace: trace(&steps, Some(&form(req.nominal)?), dt),
        trace_network_alone: trace(&steps, None, dt),
        map,
        lines,
    };
    write_outputs(req, &report)?;
    Ok(report)
}

fn gains_array(g: &NnPidGains) -> [f64; 3] {
    [g.kp_rad_per_rad, g.ki_per_s, g.kd_secs]
}

/// The board of the run as the simulator placed it (the seed's height offset included).
fn run_board(setup: &SweepSetup) -> SimResult<BoardParams> {
    let max_h = BoardParams::at_height(0.0)?.max_height_m;
    let offset = RunVariation::from_seed(setup.seed).board_offset_m;
    BoardParams::at_height((setup.height_m + offset).clamp(0.0, max_h))
}

fn contact_share(ops: &[OperatingPoint]) -> f64 {
    ops.iter().filter(|o| o.normal_n > 0.0).count() as f64 / ops.len().max(1) as f64
}

fn line_report(
    req: &AnalyzeRequest,
    line: &GainLine,
    steps: &[LiftedStep],
    cut: &[LiftedStep],
    lin: &Linearizer,
    stop: &AtomicBool,
) -> SimResult<LineReport> {
    let dt = lin.nn_period_secs();
    let measured: Vec<Option<crate::sweep::SweepRun>> = if req.sweep {
        line.gains
            .par_iter()
            .map(|g| {
                let dir = sweep_dir(&req.out_dir, line.varied, line.varied.of(g));
                run_at(&req.setup, *g, &dir, stop).map(Some)
            })
            .collect::<SimResult<_>>()?
    } else {
        vec![None; line.gains.len()]
    };
    let points = line
        .gains
        .iter()
        .zip(measured)
        .map(|(g, m)| {
            let f = lin.pid(*g)?;
            Ok(LinePoint {
                gain: line.varied.of(g),
                predicted: trace(steps, Some(&f), dt).cell(),
                prediction_loop_rho_median: trace(cut, Some(&f), dt).cell().rho_median,
                measured: m,
                index_ratio: None,
            })
        })
        .collect::<SimResult<Vec<_>>>()?;
    let base = line.gains.first().map(gains_array).unwrap_or_default();
    Ok(LineReport {
        varied: line.varied,
        base,
        points,
        predicted_onset: None,
        measured_onset: None,
        index_threshold: None,
    }
    .with_onsets())
}

fn sweep_dir(out: &Path, varied: Varied, value: f64) -> PathBuf {
    out.join("sweep")
        .join(format!("{}_{value:.2}", varied.name()))
}

fn write_outputs(req: &AnalyzeRequest, report: &Report) -> SimResult<()> {
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| SimError::Config(format!("stability.json: {e}")))?;
    fgil_log::staged::write_file(&req.out_dir.join("stability.json"), json.as_bytes())?;
    for (i, &ki) in req.ki.iter().enumerate() {
        let name = if i == 0 {
            "stability_map.png".to_string()
        } else {
            format!("stability_map_ki{ki}.png")
        };
        map_png(&req.out_dir.join(name), report, ki)?;
    }
    lines_png(&req.out_dir.join("stability_lines.png"), report)
}
