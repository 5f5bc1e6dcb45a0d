//! The paper's three experiments (SPEC §2), run as the paper ran them:
//!
//! 1. `gains`: the PID gain study on the circle (h = 0) with the MLP — Kp 0 → 2.4 step 0.4
//!    (Kd = Ki = 0); Kd 0 → 1.0 step 0.2 (Kp 1.6, Ki 0); Ki 0 → 10 step 2 (Kp 1.6, Kd 0.2);
//! 2. `compare`: playback, LSTM ± PID, MLP ± PID on circle, "A", "B" (h = 0);
//! 3. `generalize`: "2", "3", "ABCD"×4 (smallest characters) at h = 0, 1, 2 cm, MLP ± PID.
//!
//! Every drawing is taught once by direct teaching on its board (the upper layer, seeded);
//! `compare` and `generalize` repeat each run with seeds 0..5 (the run-to-run variation of
//! [`fgil_sim::autonomous::RunVariation`]). Independent runs go in parallel. Outputs: one
//! directory per run, `results.json` and `results.md` (mean ± std), SVG figures and PNG grids.

use crate::error::{StudyError, StudyResult};
use crate::pool::parallel;
use crate::runs::{run, DriverSpec, RunOutput, RunRequest};
use crate::session::{run_job, Drawing, TrialJob};
use crate::svg::{line_chart, Series};
use fgil_core::blocks::pid::NnPidGains;
use fgil_core::nn::{Architecture, WeightPrecision};
use fgil_core::robot::Profile;
use fgil_core::session::RunSettings;
use fgil_log::read::{read_trial, ReadOptions};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// Which experiment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Which {
    /// PID gain sweeps.
    Gains,
    /// Playback / LSTM ± PID / MLP ± PID.
    Compare,
    /// Unseen characters and heights.
    Generalize,
}

/// Settings of a study.
#[derive(Debug, Clone)]
pub struct StudyConfig {
    /// The arm (its profile).
    pub profile: Profile,
    /// Output directory.
    pub out: PathBuf,
    /// The MLP weight file.
    pub mlp: PathBuf,
    /// The LSTM weight file.
    pub lstm: PathBuf,
    /// Runs per cell (compare and generalize).
    pub runs: u64,
    /// Worker threads.
    pub threads: usize,
    /// The networks' weight storage: f32 (the default, the paper's) or f16 (a named option).
    pub weights: WeightPrecision,
    /// The preset of the networks' runs (`RunSettings::fgil`, the default, or `paper`): its
    /// PID form, and its gains where a table does not sweep them.
    pub settings: RunSettings,
}

/// A drawing of the study.
#[derive(Debug, Clone, Copy)]
struct Item {
    key: &'static str,
    text: Option<&'static str>,
    shape: Option<&'static str>,
    char_height_m: f64,
}

/// A text drawing `key` written as `text`, characters `char_height_m` high.
const fn text(key: &'static str, text: &'static str, char_height_m: f64) -> Item {
    Item {
        key,
        text: Some(text),
        shape: None,
        char_height_m,
    }
}

const CIRCLE: Item = Item {
    key: "circle",
    text: None,
    shape: Some("circle"),
    char_height_m: DEFAULT_CHAR_HEIGHT_M,
};
use fgil_font::DEFAULT_CHAR_HEIGHT_M;
const A: Item = text("A", "A", DEFAULT_CHAR_HEIGHT_M);
const B: Item = text("B", "B", DEFAULT_CHAR_HEIGHT_M);
const TWO: Item = text("2", "2", DEFAULT_CHAR_HEIGHT_M);
const THREE: Item = text("3", "3", DEFAULT_CHAR_HEIGHT_M);
/// "ABCD" four times in a row with the smallest characters.
const ABCD4: Item = text("ABCDx4", "ABCDABCDABCDABCD", 0.015);
const HEIGHTS_MM: [u32; 3] = [0, 10, 20];

/// One planned run and where it belongs in the tables.
#[derive(Debug, Clone)]
struct Planned {
    experiment: &'static str,
    group: String,
    drawing: &'static str,
    height_mm: u32,
    driver_key: String,
    req: RunRequest,
}

/// One finished run, as stored in `results.json` (deterministic: no wall-clock numbers).
#[derive(Debug, Clone, serde::Serialize)]
pub struct ResultRow {
    /// gains / compare / generalize.
    pub experiment: String,
    /// Sweep name (gains) or "".
    pub group: String,
    /// Drawing key.
    pub drawing: String,
    /// Board height [mm].
    pub height_mm: u32,
    /// Driver key (`mlp_pid`, `kp_1.6`, …).
    pub driver: String,
    /// Seed.
    pub seed: u64,
    /// IoU.
    pub iou: f64,
    /// Chamfer [mm].
    pub chamfer_mm: Option<f64>,
    /// x RMSE [mm].
    pub x_rmse_mm: Option<f64>,
    /// Ink coverage.
    pub ink_coverage: f64,
    /// Peak |τ^ref| over the axes [N·m].
    pub peak_tau_nm: f64,
    /// Fault, if any.
    pub fault: Option<String>,
    /// The run's directory.
    pub dir: String,
}

fn upper_path(out: &Path, item: &Item, h_mm: u32) -> PathBuf {
    out.join("upper")
        .join(format!("{}_h{h_mm}mm.mcap", item.key))
}

fn teach(
    cfg: &StudyConfig,
    (item, h_mm): (&Item, u32),
    seed: u64,
    stop: &AtomicBool,
) -> StudyResult<PathBuf> {
    let path = upper_path(&cfg.out, item, h_mm);
    let drawing = match (item.text, item.shape) {
        (Some(t), _) => Drawing::Text {
            text: t.into(),
            char_height_m: item.char_height_m,
        },
        (None, Some(s)) => Drawing::Shape(s.into()),
        (None, None) => return Err(StudyError::Config("a drawing needs text or a shape".into())),
    };
    // taught beside its place and moved there only if complete: an interrupted study keeps
    // the previous teaching beside the previous tables (it was replaced by the cut one)
    let taught = path.with_extension(format!("teaching-{}.mcap", std::process::id()));
    let h_m = f64::from(h_mm) * 1e-3;
    let job = TrialJob::direct_teaching(&cfg.profile, drawing, h_m, seed, taught.clone());
    let summary = run_job(&job, stop)?;
    if summary.interrupted {
        let _ = std::fs::remove_file(&taught);
        return Err(StudyError::Config(format!(
            "{}: interrupted",
            path.display()
        )));
    }
    std::fs::rename(&taught, &path).map_err(|e| StudyError::File {
        path: path.display().to_string(),
        message: format!("cannot move the teaching into place: {e}"),
    })?;
    Ok(path)
}

/// What drives a run of the study, and its settings.
type Driving = (DriverSpec, RunSettings);

/// The network in `model` with the study's preset `base` but the PID `pid`.
fn network(model: &Path, base: RunSettings, pid: Option<NnPidGains>) -> Driving {
    let model = model.to_path_buf();
    let settings = RunSettings { pid, ..base };
    (DriverSpec::Network { model }, settings)
}

/// Playback of the record (the paper's brake and settle).
fn playback() -> Driving {
    (DriverSpec::Playback, RunSettings::paper())
}

/// The runs of the experiments in `which`, in the order of the tables.
fn plan(
    cfg: &StudyConfig,
    which: &[Which],
    uppers: &BTreeMap<(String, u32), PathBuf>,
) -> Vec<Planned> {
    let mut p = Plan {
        cfg,
        uppers,
        runs: Vec::new(),
    };
    if which.contains(&Which::Gains) {
        p.gains();
    }
    if which.contains(&Which::Compare) {
        p.compare();
    }
    if which.contains(&Which::Generalize) {
        p.generalize();
    }
    p.runs
}

/// The runs being planned.
struct Plan<'a> {
    cfg: &'a StudyConfig,
    uppers: &'a BTreeMap<(String, u32), PathBuf>,
    runs: Vec<Planned>,
}

/// Where a run belongs: experiment, sweep group ("" outside `gains`), drawing, height [mm].
type Place<'a> = (&'static str, &'a str, &'a Item, u32);

impl Plan<'_> {
    fn add(
        &mut self,
        (experiment, group, item, h_mm): Place<'_>,
        key: &str,
        (driver, settings): Driving,
        seed: u64,
    ) {
        let sep = if group.is_empty() { "" } else { "_" };
        let dir = self
            .cfg
            .out
            .join(experiment)
            .join(format!("{group}{sep}{}_h{h_mm}mm_s{seed}", item.key))
            .join(key);
        self.runs.push(Planned {
            experiment,
            group: group.to_string(),
            drawing: item.key,
            height_mm: h_mm,
            driver_key: key.to_string(),
            req: RunRequest {
                profile: self.cfg.profile.clone(),
                upper: self.uppers[&(item.key.to_string(), h_mm)].clone(),
                height_m: f64::from(h_mm) * 1e-3,
                driver,
                settings,
                weights: self.cfg.weights,
                seed,
                out_dir: dir,
                log_timing: false,
            },
        });
    }

    /// Kp 0 → 2.4 step 0.4; Kd 0 → 1.0 step 0.2 at Kp 1.6; Ki 0 → 10 step 2 at Kp 1.6, Kd 0.2.
    fn gains(&mut self) {
        let base = self.cfg.settings;
        let mlp = |kp: f64, ki: f64, kd: f64| {
            network(&self.cfg.mlp, base, Some(NnPidGains::new(kp, ki, kd)))
        };
        let mut sweep: Vec<(&str, String, Driving)> = Vec::new();
        for i in 0..=6 {
            let kp = 0.4 * f64::from(i);
            sweep.push(("kp", format!("kp_{kp:.1}"), mlp(kp, 0.0, 0.0)));
        }
        for i in 0..=5 {
            let kd = 0.2 * f64::from(i);
            sweep.push(("kd", format!("kd_{kd:.1}"), mlp(1.6, 0.0, kd)));
        }
        for i in 0..=5 {
            let ki = 2.0 * f64::from(i);
            sweep.push(("ki", format!("ki_{ki:.0}"), mlp(1.6, ki, 0.2)));
        }
        for (group, key, driver) in sweep {
            self.add(("gains", group, &CIRCLE, 0), &key, driver, 0);
        }
    }

    /// Playback, LSTM ± PID, MLP ± PID on circle, "A", "B" at h = 0, every seed.
    fn compare(&mut self) {
        let (base, pid) = (self.cfg.settings, self.cfg.settings.pid);
        for item in [CIRCLE, A, B] {
            for seed in 0..self.cfg.runs {
                let drivers = [
                    ("playback", playback()),
                    ("lstm", network(&self.cfg.lstm, base, None)),
                    ("lstm_pid", network(&self.cfg.lstm, base, pid)),
                    ("mlp", network(&self.cfg.mlp, base, None)),
                    ("mlp_pid", network(&self.cfg.mlp, base, pid)),
                ];
                for (key, driver) in drivers {
                    self.add(("compare", "", &item, 0), key, driver, seed);
                }
            }
        }
    }

    /// MLP ± PID on "2", "3", "ABCD"×4 at every height, every seed.
    fn generalize(&mut self) {
        let (base, pid) = (self.cfg.settings, self.cfg.settings.pid);
        for item in [TWO, THREE, ABCD4] {
            for h in HEIGHTS_MM {
                for seed in 0..self.cfg.runs {
                    let drivers = [
                        ("mlp", network(&self.cfg.mlp, base, None)),
                        ("mlp_pid", network(&self.cfg.mlp, base, pid)),
                    ];
                    for (key, driver) in drivers {
                        self.add(("generalize", "", &item, h), key, driver, seed);
                    }
                }
            }
        }
    }
}

/// The seed of a drawing's direct teaching: fixed per (drawing, height), whichever
/// experiments run, so `experiment generalize` and `experiment all` teach the same records.
fn teach_seed(item: &Item, h_mm: u32) -> u64 {
    let keys = [CIRCLE, A, B, TWO, THREE, ABCD4].map(|i| i.key);
    let i = keys
        .iter()
        .position(|k| *k == item.key)
        .unwrap_or(keys.len()) as u64;
    1000 + 10 * i + u64::from(h_mm / 10)
}

fn uppers_needed(which: &[Which]) -> Vec<(Item, u32)> {
    let mut v = Vec::new();
    if which.contains(&Which::Gains) || which.contains(&Which::Compare) {
        v.push((CIRCLE, 0));
    }
    if which.contains(&Which::Compare) {
        v.extend([(A, 0), (B, 0)]);
    }
    if which.contains(&Which::Generalize) {
        for item in [TWO, THREE, ABCD4] {
            for h in HEIGHTS_MM {
                v.push((item, h));
            }
        }
    }
    v
}

/// Loads `path` (checked against the runtime) and refuses it unless it is a `kind` network.
pub fn expect_kind(
    profile: &Profile,
    path: &Path,
    kind: Architecture,
    flag: &str,
) -> StudyResult<()> {
    let got = crate::runs::load_lower(profile, path)?.architecture();
    if got == kind {
        Ok(())
    } else {
        Err(StudyError::Config(format!(
            "{flag} {}: is an {} network, expected an {}",
            path.display(),
            got.as_str(),
            kind.as_str()
        )))
    }
}

/// Runs the experiments in `which`; returns every row.
pub fn run_study(
    cfg: &StudyConfig,
    which: &[Which],
    stop: &AtomicBool,
) -> StudyResult<Vec<ResultRow>> {
    // Refuse bad models before any work (every experiment runs the MLP), and a model of the
    // other kind: the tables would call an LSTM "MLP" (issue 13).
    cfg.validate()?;
    expect_kind(&cfg.profile, &cfg.mlp, Architecture::Mlp, "--mlp")?;
    if which.contains(&Which::Compare) {
        expect_kind(&cfg.profile, &cfg.lstm, Architecture::Lstm, "--lstm")?;
    }
    std::fs::create_dir_all(cfg.out.join("upper")).map_err(|e| StudyError::File {
        path: cfg.out.display().to_string(),
        message: format!("cannot create the output directory: {e}"),
    })?;
    let uppers = teach_uppers(cfg, which, stop);
    interrupted_before_tables(stop, "the teachings")?;
    let uppers = uppers?;
    let planned = plan(cfg, which, &uppers);
    let outputs = run_planned(cfg, &planned, stop)?;
    interrupted_before_tables(stop, "the runs")?;
    let mut rows = Vec::with_capacity(planned.len());
    let mut timing = Vec::with_capacity(planned.len());
    for (p, o) in planned.iter().zip(outputs) {
        let o: RunOutput = o?;
        timing.push(serde_json::json!({
            "dir": o.mcap.parent().map(|d| d.display().to_string()),
            "timing_us": o.summary.run.timing,
            "real_time_factor": o.summary.run.real_time_factor,
        }));
        rows.push(ResultRow::of(cfg, p, &o));
    }
    write_json(&cfg.out.join("results.json"), &rows)?;
    write_json(&cfg.out.join("timing.json"), &timing)?;
    write_report(cfg, which, &rows)?;
    Ok(rows)
}

/// The most runs per cell: the paper ran 5; a bound on what a typo (`--runs 1e9`) can plan.
pub const MAX_RUNS_PER_CELL: u64 = 1000;

impl StudyConfig {
    /// Refuses counts out of range, naming the option, before any work.
    pub fn validate(&self) -> StudyResult<()> {
        if !(1..=MAX_RUNS_PER_CELL).contains(&self.runs) {
            return Err(StudyError::Config(format!(
                "--runs {}: must be in 1..={MAX_RUNS_PER_CELL}",
                self.runs
            )));
        }
        crate::pool::check_threads(self.threads, "--jobs")
    }
}

/// An interrupted study stops before its tables: the previous complete `results.*` stay as
/// they were (tables of a study cut short would replace them with partial numbers).
fn interrupted_before_tables(stop: &AtomicBool, after: &str) -> StudyResult<()> {
    match stop.load(Ordering::Relaxed) {
        true => Err(StudyError::Config(format!(
            "interrupted during {after}: the runs that ended are kept in their directories; \
             results.json and results.md are not written (the previous ones, if any, stay)"
        ))),
        false => Ok(()),
    }
}

/// Teaches every upper layer `which` needs (in parallel); keyed by (drawing, height [mm]).
fn teach_uppers(
    cfg: &StudyConfig,
    which: &[Which],
    stop: &AtomicBool,
) -> StudyResult<BTreeMap<(String, u32), PathBuf>> {
    let needed = uppers_needed(which);
    let taught = parallel(&needed, cfg.threads, |_, (item, h)| {
        not_started_if_stopped(stop)?;
        teach(cfg, (item, *h), teach_seed(item, *h), stop)
    })?;
    let mut uppers = BTreeMap::new();
    for ((item, h), p) in needed.iter().zip(taught) {
        uppers.insert((item.key.to_string(), *h), p?);
    }
    Ok(uppers)
}

/// A queued job is not started once the study is interrupted (it used to start every queued
/// run, each leaving an empty partial log).
fn not_started_if_stopped(stop: &AtomicBool) -> StudyResult<()> {
    match stop.load(Ordering::Relaxed) {
        true => Err(StudyError::Config("not started: interrupted".into())),
        false => Ok(()),
    }
}

/// Every planned run (in parallel), with a progress line on stderr as each finishes.
fn run_planned(
    cfg: &StudyConfig,
    planned: &[Planned],
    stop: &AtomicBool,
) -> StudyResult<Vec<StudyResult<RunOutput>>> {
    let total = planned.len();
    let done = AtomicUsize::new(0);
    parallel(planned, cfg.threads, |_, p| {
        not_started_if_stopped(stop)?;
        let r = run(&p.req, None, stop);
        let n = done.fetch_add(1, Ordering::Relaxed) + 1;
        // a run cut short by the interrupt is not a result
        if let Some(o) = r.as_ref().ok().filter(|o| !o.summary.run.interrupted) {
            eprintln!(
                "[{n:>3}/{total}] {} {} h{}mm {} seed {}: IoU {:.3}",
                p.experiment,
                p.drawing,
                p.height_mm,
                p.driver_key,
                p.req.seed,
                o.summary.drawing.iou
            );
        }
        r
    })
}

impl ResultRow {
    fn of(cfg: &StudyConfig, p: &Planned, o: &RunOutput) -> Self {
        let s = &o.summary;
        Self {
            experiment: p.experiment.to_string(),
            group: p.group.clone(),
            drawing: p.drawing.to_string(),
            height_mm: p.height_mm,
            driver: p.driver_key.clone(),
            seed: p.req.seed,
            iou: s.drawing.iou,
            chamfer_mm: s.drawing.chamfer_mm,
            x_rmse_mm: s.x_rmse_mm,
            ink_coverage: s.drawing.ink_coverage,
            peak_tau_nm: s.run.peak_tau_nm.iter().copied().fold(0.0, f64::max),
            fault: s.run.fault.clone(),
            dir: p
                .req
                .out_dir
                .strip_prefix(&cfg.out)
                .unwrap_or(&p.req.out_dir)
                .display()
                .to_string(),
        }
    }
}

/// `results.md`: the header and the tables of each experiment run.
fn write_report(cfg: &StudyConfig, which: &[Which], rows: &[ResultRow]) -> StudyResult<()> {
    let mut md = String::new();
    let _ = writeln!(md, "# Study results (`fgil-sim experiment`)\n");
    let _ = writeln!(
        md,
        "Models: MLP `{}`, LSTM `{}`; {} runs per cell (seeds 0..{}). Mean ± std over the runs.\n",
        cfg.mlp.display(),
        cfg.lstm.display(),
        cfg.runs,
        cfg.runs
    );
    if which.contains(&Which::Gains) {
        gains_report(cfg, rows, &mut md)?;
    }
    if which.contains(&Which::Compare) {
        compare_report(cfg, rows, &mut md)?;
    }
    if which.contains(&Which::Generalize) {
        generalize_report(cfg, rows, &mut md)?;
    }
    write_text(&cfg.out.join("results.md"), &md)
}

fn write_text(path: &Path, text: &str) -> StudyResult<()> {
    Ok(fgil_log::staged::write_file(path, text.as_bytes())?)
}

fn write_json(path: &Path, v: &impl serde::Serialize) -> StudyResult<()> {
    let text = serde_json::to_string_pretty(v).map_err(|e| StudyError::Config(e.to_string()))?;
    write_text(path, &text)
}

/// Mean and sample standard deviation.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let s = if v.len() > 1 {
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    } else {
        0.0
    };
    (m, s)
}

fn cell(v: &[f64], digits: usize) -> String {
    let (m, s) = mean_std(v);
    if m.is_nan() {
        "–".into()
    } else {
        format!("{m:.digits$} ± {s:.digits$}")
    }
}

fn select<'a>(
    rows: &'a [ResultRow],
    exp: &str,
    f: impl Fn(&ResultRow) -> bool + 'a,
) -> impl Iterator<Item = &'a ResultRow> + 'a {
    let exp = exp.to_string();
    rows.iter().filter(move |r| r.experiment == exp && f(r))
}

/// Time [s] and the nib's x [mm] of a log.
fn time_and_x(t: &fgil_log::read::Trial) -> (Vec<f64>, Vec<f64>) {
    let time = t
        .columns
        .get("time_secs")
        .map(|c| c.values.clone())
        .unwrap_or_default();
    let x = t
        .columns
        .get("nib_position_m")
        .map(|c| c.values.chunks_exact(3).map(|p| p[0] * 1e3).collect())
        .unwrap_or_default();
    (time, x)
}

/// The time, nib x trace [mm] and base-joint torque reference of a run.
fn traces(dir: &Path) -> StudyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let t = read_trial(&dir.join("run.mcap"), ReadOptions::default())?;
    let (time, x) = time_and_x(&t);
    let tau0 = t
        .columns
        .get("follower_tau_ref_nm")
        .map(|c| {
            c.values
                .chunks_exact(c.width.max(1))
                .map(|r| r[0])
                .collect()
        })
        .unwrap_or_default();
    Ok((time, x, tau0))
}

/// The time and the nib's x [mm] of an upper-layer record.
fn upper_x(path: &Path) -> StudyResult<(Vec<f64>, Vec<f64>)> {
    Ok(time_and_x(&read_trial(path, ReadOptions::default())?))
}

fn gains_report(cfg: &StudyConfig, rows: &[ResultRow], md: &mut String) -> StudyResult<()> {
    let _ = writeln!(md, "## 1. PID gain study (MLP, circle, h = 0)\n");
    let _ = writeln!(md, "| sweep | gain | IoU | Chamfer [mm] | x RMSE [mm] | coverage | peak τ [N·m] |\n|---|---:|---:|---:|---:|---:|---:|");
    let (ut, ux) = upper_x(&upper_path(&cfg.out, &CIRCLE, 0))?;
    for group in ["kp", "kd", "ki"] {
        let mut x_series = vec![Series {
            label: "upper layer".into(),
            xs: ut.clone(),
            ys: ux.clone(),
            dashed: true,
        }];
        let mut tau_series = Vec::new();
        for r in select(rows, "gains", |r| r.group == group) {
            let opt = |v: Option<f64>| v.map_or("–".into(), |v| format!("{v:.2}"));
            let _ = writeln!(
                md,
                "| {group} | {} | {:.3} | {} | {} | {:.2} | {:.2} |",
                &r.driver[3..],
                r.iou,
                opt(r.chamfer_mm),
                opt(r.x_rmse_mm),
                r.ink_coverage,
                r.peak_tau_nm
            );
            let (t, x, tau0) = traces(&cfg.out.join(&r.dir))?;
            let label = r.driver.replace('_', " = ");
            x_series.push(Series {
                label: label.clone(),
                xs: t.clone(),
                ys: x,
                dashed: false,
            });
            tau_series.push(Series {
                label,
                xs: t,
                ys: tau0,
                dashed: false,
            });
        }
        let name = group.to_uppercase();
        line_chart(
            &cfg.out.join(format!("gains_{group}_x.svg")),
            &format!("Pen-nib x vs the upper layer, {name} sweep"),
            "time [s]",
            "x [mm]",
            &x_series,
        )?;
        line_chart(
            &cfg.out.join(format!("gains_{group}_tau0.svg")),
            &format!("Base-joint torque reference, {name} sweep"),
            "time [s]",
            "τ^ref_0 [N·m]",
            &tau_series,
        )?;
        let _ = writeln!(
            md,
            "|  |  | ![x](gains_{group}_x.svg) |  |  |  | ![τ0](gains_{group}_tau0.svg) |"
        );
    }
    let _ = writeln!(md);
    Ok(())
}

const COMPARE_DRIVERS: [(&str, &str); 5] = [
    ("playback", "Playback"),
    ("lstm", "LSTM"),
    ("lstm_pid", "LSTM + PID"),
    ("mlp", "MLP"),
    ("mlp_pid", "MLP + PID"),
];

fn compare_report(cfg: &StudyConfig, rows: &[ResultRow], md: &mut String) -> StudyResult<()> {
    let _ = writeln!(md, "## 2. Comparison (h = 0)\n");
    for (metric, digits) in [("IoU", 3usize), ("Chamfer [mm]", 2), ("x RMSE [mm]", 2)] {
        let _ = writeln!(
            md,
            "{metric}:\n\n| drawing | {} |\n|---|{}",
            COMPARE_DRIVERS.map(|d| d.1).join(" | "),
            "---:|".repeat(5)
        );
        for item in ["circle", "A", "B"] {
            let cells: Vec<String> = COMPARE_DRIVERS
                .iter()
                .map(|(k, _)| {
                    let v: Vec<f64> =
                        select(rows, "compare", |r| r.drawing == item && r.driver == *k)
                            .filter_map(|r| match metric {
                                "IoU" => Some(r.iou),
                                "Chamfer [mm]" => r.chamfer_mm,
                                _ => r.x_rmse_mm,
                            })
                            .collect();
                    cell(&v, digits)
                })
                .collect();
            let _ = writeln!(md, "| {item} | {} |", cells.join(" | "));
        }
        let _ = writeln!(md);
    }
    let (ut, ux) = upper_x(&upper_path(&cfg.out, &CIRCLE, 0))?;
    let mut series = vec![Series {
        label: "upper layer".into(),
        xs: ut,
        ys: ux,
        dashed: true,
    }];
    for (k, label) in COMPARE_DRIVERS {
        if let Some(r) = select(rows, "compare", |r| {
            r.drawing == "circle" && r.driver == k && r.seed == 0
        })
        .next()
        {
            let (t, x, _) = traces(&cfg.out.join(&r.dir))?;
            series.push(Series {
                label: label.into(),
                xs: t,
                ys: x,
                dashed: false,
            });
        }
    }
    line_chart(
        &cfg.out.join("compare_x.svg"),
        "Circle: pen-nib x of each method vs the upper layer (seed 0)",
        "time [s]",
        "x [mm]",
        &series,
    )?;
    let _ = writeln!(md, "![x traces](compare_x.svg)\n");
    grid(
        cfg,
        rows,
        "compare",
        &["circle", "A", "B"],
        &[0],
        &COMPARE_DRIVERS.map(|d| d.0),
        "compare_drawings.png",
    )?;
    let _ = writeln!(md, "Drawings (seed 0; columns: {}; black = drawn, cyan = upper layer): ![drawings](compare_drawings.png)\n", COMPARE_DRIVERS.map(|d| d.1).join(", "));
    Ok(())
}

fn generalize_report(cfg: &StudyConfig, rows: &[ResultRow], md: &mut String) -> StudyResult<()> {
    let _ = writeln!(
        md,
        "## 3. Generalization: IoU (mean ± std), MLP without / with PID\n"
    );
    for (metric, digits) in [("IoU", 3usize), ("Chamfer [mm]", 2)] {
        let _ = writeln!(md, "{metric}:\n\n| drawing | PID | h = 0 cm | h = 1 cm (unseen) | h = 2 cm | all heights |\n|---|---|---:|---:|---:|---:|");
        let value = |r: &ResultRow| {
            if metric == "IoU" {
                Some(r.iou)
            } else {
                r.chamfer_mm
            }
        };
        for item in ["2", "3", "ABCDx4"] {
            for (k, pid) in [("mlp", "without"), ("mlp_pid", "with")] {
                let mut cells = Vec::new();
                for h in HEIGHTS_MM {
                    let v: Vec<f64> = select(rows, "generalize", |r| {
                        r.drawing == item && r.driver == k && r.height_mm == h
                    })
                    .filter_map(value)
                    .collect();
                    cells.push(cell(&v, digits));
                }
                let all: Vec<f64> =
                    select(rows, "generalize", |r| r.drawing == item && r.driver == k)
                        .filter_map(value)
                        .collect();
                let _ = writeln!(
                    md,
                    "| {item} | {pid} | {} | {} |",
                    cells.join(" | "),
                    cell(&all, digits)
                );
            }
        }
        for (k, pid) in [("mlp", "without"), ("mlp_pid", "with")] {
            let mut cells = Vec::new();
            for h in HEIGHTS_MM {
                let v: Vec<f64> = select(rows, "generalize", |r| r.driver == k && r.height_mm == h)
                    .filter_map(value)
                    .collect();
                cells.push(cell(&v, digits));
            }
            let all: Vec<f64> = select(rows, "generalize", |r| r.driver == k)
                .filter_map(value)
                .collect();
            let _ = writeln!(
                md,
                "| **total** | {pid} | {} | **{}** |",
                cells.join(" | "),
                cell(&all, digits)
            );
        }
        let _ = writeln!(md);
    }
    grid(
        cfg,
        rows,
        "generalize",
        &["2", "3", "ABCDx4"],
        &[10],
        &["mlp", "mlp_pid"],
        "generalize_1cm.png",
    )?;
    let _ = writeln!(md, "Drawings at the unseen h = 1 cm (seed 0; columns: without PID, with PID): ![1 cm](generalize_1cm.png)\n");
    Ok(())
}

/// Tiles the overlays of seed-0 runs: one row per drawing (and height), one column per driver.
fn grid(
    cfg: &StudyConfig,
    rows: &[ResultRow],
    exp: &str,
    drawings: &[&str],
    heights: &[u32],
    drivers: &[&str],
    name: &str,
) -> StudyResult<()> {
    let mut cells: Vec<Vec<Option<PathBuf>>> = Vec::new();
    for d in drawings {
        for h in heights {
            cells.push(
                drivers
                    .iter()
                    .map(|k| {
                        select(rows, exp, |r| {
                            r.drawing == *d && r.height_mm == *h && r.driver == *k && r.seed == 0
                        })
                        .next()
                        .map(|r| cfg.out.join(&r.dir).join("overlay.png"))
                    })
                    .collect(),
            );
        }
    }
    crate::render::tile_pngs(&cells, &cfg.out.join(name))
}
