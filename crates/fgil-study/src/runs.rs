//! One autonomous run from files to files: an upper-layer record and a model in, a directory
//! with `run.mcap`, `overlay.png` (drawn black over the upper layer's drawing in cyan) and
//! `summary.json` out. Bad input (a wrong model, a record that is not direct teaching, a board
//! height out of range) fails before the robot moves and before any file is written.

use crate::error::{StudyError, StudyResult};
use crate::metrics::{compare, rmse_mm, DrawingMetrics};
use crate::session::render;
use fgil_core::nn::{KernelOptions, PolicySpec, WeightPrecision};
use fgil_core::robot::Profile;
use fgil_core::runtime::{LowerLayer, UpperLayer};
use fgil_core::session::RunSettings;
use fgil_log::record::UpperRecord;
use fgil_log::staged::Staged;
use fgil_log::TrialLog;
use fgil_sim::autonomous::{
    driver_label, run_autonomous, AutoOutcome, AutoSpec, AutoSummary, Driver,
};
use fgil_sim::board::BoardParams;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// What drives the run, as files.
#[derive(Debug, Clone, PartialEq)]
pub enum DriverSpec {
    /// A weight file run by the hierarchical runtime.
    Network {
        /// The weight file.
        model: PathBuf,
    },
    /// Playback of the record.
    Playback,
}

/// One run to do.
#[derive(Debug, Clone)]
pub struct RunRequest {
    /// The arm (its profile).
    pub profile: Profile,
    /// Direct-teaching record: the upper layer.
    pub upper: PathBuf,
    /// Board height [m].
    pub height_m: f64,
    /// Driver.
    pub driver: DriverSpec,
    /// The run's settings (the PID and its form, hold, guard, brake and settle).
    pub settings: RunSettings,
    /// The network's weight storage: f32 (the paper's, the default) or f16 (a named option
    /// of simulated rollouts; its effect on the study is in docs/benchmarks.md).
    pub weights: WeightPrecision,
    /// Seed of the run-to-run variation.
    pub seed: u64,
    /// Output directory.
    pub out_dir: PathBuf,
    /// Log wall-clock timing.
    pub log_timing: bool,
}

/// What a run wrote.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunOutput {
    /// The driver, in words.
    pub driver: String,
    /// Upper-layer record.
    pub upper: PathBuf,
    /// Model, if any.
    pub model: Option<PathBuf>,
    /// Board height [m].
    pub height_m: f64,
    /// Seed.
    pub seed: u64,
    /// The log.
    pub mcap: PathBuf,
    /// The overlay.
    pub png: PathBuf,
    /// What happened.
    #[serde(flatten)]
    pub summary: RunSummary,
}

/// A run scored against its upper layer's record, and what the run itself reported.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RunSummary {
    /// Drawing metrics against the upper layer's drawing.
    #[serde(flatten)]
    pub drawing: DrawingMetrics,
    /// RMSE of the nib's x trace against the upper layer's [mm].
    pub x_rmse_mm: Option<f64>,
    /// The run's own account.
    #[serde(flatten)]
    pub run: AutoSummary,
}

impl RunSummary {
    /// Scores `outcome` against the record that was its upper layer.
    pub fn score(outcome: AutoOutcome, record: &UpperRecord) -> Self {
        let n_ref = record.ticks().min(outcome.nib_x_m.len());
        Self {
            drawing: compare(&outcome.drawn_uv_m, &record.ink_uv_m, record.nib_width_m),
            x_rmse_mm: rmse_mm(&outcome.nib_x_m[..n_ref], &record.nib_x_m[..n_ref]),
            run: outcome.summary,
        }
    }
}

/// Loads the weight file and refuses it unless it is what the runtime runs on the arm of
/// `profile`.
pub fn load_lower(profile: &Profile, model: &Path) -> StudyResult<LowerLayer> {
    load_lower_with(profile, model, WeightPrecision::F32)
}

/// [`load_lower`] with the weights stored at `precision` (f16: a named option of simulated
/// rollouts only; its effect on the study is measured in docs/benchmarks.md).
pub fn load_lower_with(
    profile: &Profile,
    model: &Path,
    precision: WeightPrecision,
) -> StudyResult<LowerLayer> {
    let options = KernelOptions {
        precision,
        ..KernelOptions::default()
    };
    Ok(LowerLayer::load(
        model,
        &PolicySpec::from_profile(profile),
        options,
    )?)
}

fn driver(profile: &Profile, spec: &DriverSpec, precision: WeightPrecision) -> StudyResult<Driver> {
    Ok(match spec {
        DriverSpec::Playback => Driver::Playback,
        DriverSpec::Network { model } => {
            Driver::Network(Box::new(load_lower_with(profile, model, precision)?))
        }
    })
}

/// Runs the request; writes the three files. `upper_layer`, if given, replaces the record as
/// the source of the chunks (a planner, a Python model); the record then gives the start pose
/// and the reference drawing.
pub fn run(
    req: &RunRequest,
    upper_layer: Option<&mut dyn UpperLayer>,
    stop: &AtomicBool,
) -> StudyResult<RunOutput> {
    req.settings.validate()?;
    let place = &req.profile.board;
    BoardParams::at_height(place, req.height_m)?;
    check_outputs(req)?;
    let upper = UpperRecord::read(&req.upper, &req.profile)?;
    let drv = driver(&req.profile, &req.driver, req.weights)?;
    let board = BoardParams::at_height(place, req.height_m)?;
    std::fs::create_dir_all(&req.out_dir).map_err(|e| StudyError::File {
        path: req.out_dir.display().to_string(),
        message: format!("cannot create the output directory: {e}"),
    })?;
    let label = driver_label(&drv, &req.settings);
    let model = match &req.driver {
        DriverSpec::Network { model, .. } => Some(model.clone()),
        DriverSpec::Playback => None,
    };
    let meta = run_metadata(req, &upper, &board, &label, model.as_deref());
    // Every output is written under a temporary name and moved into place only when the run
    // completed (interrupted included): a failed run leaves the previous run's files intact
    // and its own log as run.partial-<pid>-<n>.mcap (`staged`).
    let staged_mcap = Staged::new(&req.out_dir.join("run.mcap"));
    let mut log = TrialLog::create(staged_mcap.path(), &meta)?;
    log.show_arm(&req.profile)?;
    let spec = AutoSpec {
        profile: req.profile.clone(),
        upper,
        height_m: req.height_m,
        driver: drv,
        settings: req.settings,
        seed: req.seed,
        log_timing: req.log_timing,
    };
    let outcome = run_autonomous(&spec, upper_layer, Some(&mut log), stop);
    let closed = log.finish(); // whatever happened, what was logged stays readable
    let outcome = outcome?;
    closed?;
    if outcome.summary.ticks == 0 {
        staged_mcap.discard(); // no tick: nothing to keep, and the previous run stays
        return Err(crate::interrupted_before_the_first_tick());
    }
    let summary = RunSummary::score(outcome, &spec.upper);
    let png = req.out_dir.join("overlay.png");
    render(staged_mcap.path(), Some(&req.upper), &png)?;
    let mcap = staged_mcap.commit()?;
    let out = RunOutput {
        driver: label,
        upper: req.upper.clone(),
        model,
        height_m: req.height_m,
        seed: req.seed,
        mcap,
        png,
        summary,
    };
    let json = req.out_dir.join("summary.json");
    let text = serde_json::to_string_pretty(&out)
        .map_err(|e| StudyError::Config(format!("summary: {e}")))?;
    fgil_log::staged::write_file(&json, text.as_bytes())?;
    Ok(out)
}

/// The run's three outputs, before any work: files of their kind, not directories, and none
/// of them the upper-layer record or the model (a run never overwrites its inputs).
fn check_outputs(req: &RunRequest) -> StudyResult<()> {
    let model = match &req.driver {
        DriverSpec::Network { model, .. } => Some(model.as_path()),
        DriverSpec::Playback => None,
    };
    let inputs: Vec<&Path> = std::iter::once(req.upper.as_path()).chain(model).collect();
    for (name, ext) in [
        ("run.mcap", "mcap"),
        ("overlay.png", "png"),
        ("summary.json", "json"),
    ] {
        crate::session::check_output(&req.out_dir.join(name), ext, &inputs)?;
    }
    if req.out_dir.exists() && !req.out_dir.is_dir() {
        return Err(StudyError::Config(format!(
            "output directory {} is an existing file",
            req.out_dir.display()
        )));
    }
    Ok(())
}

/// The log's metadata: what ran, on which board, with which settings.
fn run_metadata(
    req: &RunRequest,
    upper: &UpperRecord,
    board: &BoardParams,
    label: &str,
    model: Option<&Path>,
) -> BTreeMap<String, String> {
    BTreeMap::from([
        ("format".to_string(), "fgil-log/1".to_string()),
        ("mode".to_string(), "autonomous".to_string()),
        ("driver".to_string(), label.to_string()),
        ("drawing".to_string(), upper.drawing.clone()),
        ("upper".to_string(), req.upper.display().to_string()),
        (
            "model".to_string(),
            model.map(|m| m.display().to_string()).unwrap_or_default(),
        ),
        ("board_height_m".to_string(), format!("{}", req.height_m)),
        (
            "board_center_x_m".to_string(),
            format!("{}", board.center_xy_m[0]),
        ),
        (
            "board_center_y_m".to_string(),
            format!("{}", board.center_xy_m[1]),
        ),
        ("nib_width_m".to_string(), format!("{}", board.nib_width_m)),
        ("seed".to_string(), req.seed.to_string()),
        (
            "control_dt_secs".to_string(),
            format!("{}", fgil_core::schedule::CONTROL_PERIOD_SECS),
        ),
        ("axes".to_string(), req.profile.joint_names().join(",")),
    ])
}
