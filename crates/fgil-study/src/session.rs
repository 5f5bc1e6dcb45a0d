//! The commands' work, shared by the binary and the Python bindings: one trial to one file,
//! and the paper's dataset.

use crate::error::{StudyError, StudyResult};
use crate::render::{rasterize, write_png, Region};
use fgil_core::robot::Profile;
use fgil_font::{shape_strokes, text_strokes, Stroke};
use fgil_log::staged::Staged;
use fgil_log::TrialLog;
use fgil_sim::board::BoardParams;
use fgil_sim::operator::{OperatorParams, Variation};
use fgil_sim::plant::PlantParams;
use fgil_sim::scene::{prepare, run_trial, Mode, TrialSpec};
use fgil_sim::trial_summary::TrialSummary;
use fgil_sim::SimError;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

/// What to draw.
#[derive(Debug, Clone, PartialEq)]
pub enum Drawing {
    /// Text in the stroke font, characters `char_height_m` high.
    Text {
        /// The text.
        text: String,
        /// Character height [m].
        char_height_m: f64,
    },
    /// A named shape (`circle`, `line-3`, …).
    Shape(String),
}

/// Character heights a teaching can write [m]: below 5 mm the 2 mm nib fills the glyph, above
/// 20 cm one character leaves the board (issue 13: 0 drew a dot, −3 cm an upside-down "A").
pub const CHAR_HEIGHT_RANGE_M: (f64, f64) = (0.005, 0.2);

impl Drawing {
    /// Its strokes in board coordinates, or an error naming what is unknown or out of range.
    pub fn strokes(&self) -> StudyResult<Vec<Stroke>> {
        match self {
            Drawing::Text {
                text,
                char_height_m,
            } => {
                let (lo, hi) = CHAR_HEIGHT_RANGE_M;
                if !(lo..=hi).contains(char_height_m) {
                    return Err(StudyError::Config(format!(
                        "character height {char_height_m} m: must be within [{lo}, {hi}] m"
                    )));
                }
                Ok(text_strokes(text, *char_height_m)?)
            }
            Drawing::Shape(name) => Ok(shape_strokes(name)?),
        }
    }

    /// A short label for file names and metadata.
    pub fn label(&self) -> String {
        match self {
            Drawing::Text { text, .. } => format!("text:{text}"),
            Drawing::Shape(s) => s.clone(),
        }
    }
}

/// One trial to one MCAP file (and an optional PNG of its ink).
pub struct TrialJob {
    /// The arm (its profile).
    pub profile: Profile,
    /// Mode.
    pub mode: Mode,
    /// What to draw.
    pub drawing: Drawing,
    /// Board height h [m].
    pub height_m: f64,
    /// Seed of the human variation.
    pub seed: u64,
    /// Output MCAP.
    pub out: PathBuf,
    /// Log tick timing (wall clock; not reproducible byte for byte).
    pub log_timing: bool,
}

impl TrialJob {
    /// A direct teaching of `drawing` on the board at `height_m` [m] with the operator's
    /// variation `seed`, logged to `out` without wall-clock timing (byte-reproducible): the
    /// upper layer of an autonomous run.
    pub fn direct_teaching(
        profile: &Profile,
        drawing: Drawing,
        height_m: f64,
        seed: u64,
        out: PathBuf,
    ) -> Self {
        Self {
            profile: profile.clone(),
            mode: Mode::DirectTeaching,
            drawing,
            height_m,
            seed,
            out,
            log_timing: false,
        }
    }
}

/// The trial `job` describes (its drawing, board and operator), checked; nothing is written.
pub fn spec_of(job: &TrialJob) -> StudyResult<TrialSpec> {
    let strokes = job.drawing.strokes()?;
    let board = BoardParams::at_height(&job.profile.board, job.height_m)?;
    Ok(TrialSpec {
        profile: job.profile.clone(),
        mode: job.mode,
        strokes,
        board,
        operator: OperatorParams::default(),
        variation: Variation::from_seed(job.seed),
        log_timing: job.log_timing,
        plant: PlantParams::from_profile(&job.profile),
    })
}

/// Refuses an output that would destroy an input or is not of its kind (issue 13): `out` must
/// end in `.ext` and be none of `inputs` (the same file by any path).
pub fn check_output(out: &Path, ext: &str, inputs: &[&Path]) -> StudyResult<()> {
    Ok(fgil_log::staged::check_destination(out, ext, inputs)?)
}

fn ensure_parent(path: &Path) -> StudyResult<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| StudyError::File {
            path: dir.display().to_string(),
            message: format!("cannot create the output directory: {e}"),
        })?;
    }
    Ok(())
}

/// Runs a job: validate, plan, then simulate and log. Bad input fails before any file exists.
pub fn run_job(job: &TrialJob, stop: &AtomicBool) -> StudyResult<TrialSummary> {
    check_output(&job.out, "mcap", &[])?;
    let spec = spec_of(job)?;
    let prepared = prepare(&spec)?;
    ensure_parent(&job.out)?;
    let mode = match job.mode {
        Mode::Bilateral => "bilateral",
        Mode::DirectTeaching => "direct_teaching",
    };
    let v = &spec.variation;
    let meta = BTreeMap::from([
        ("format".to_string(), "fgil-log/1".to_string()),
        ("mode".to_string(), mode.to_string()),
        ("drawing".to_string(), job.drawing.label()),
        ("board_height_m".to_string(), format!("{}", job.height_m)),
        (
            "board_surface_z_m".to_string(),
            format!("{}", spec.board.surface_z_m()),
        ),
        (
            "board_center_x_m".to_string(),
            format!("{}", spec.board.center_xy_m[0]),
        ),
        (
            "board_center_y_m".to_string(),
            format!("{}", spec.board.center_xy_m[1]),
        ),
        (
            "nib_width_m".to_string(),
            format!("{}", spec.board.nib_width_m),
        ),
        ("seed".to_string(), job.seed.to_string()),
        (
            "variation".to_string(),
            format!(
                "speed {:.3} size {:.3} offset_m [{:.4}, {:.4}] press {:.3} tremor_hz {:.2}",
                v.speed, v.size, v.offset_m[0], v.offset_m[1], v.press, v.tremor_hz
            ),
        ),
        (
            "control_dt_secs".to_string(),
            format!("{}", fgil_core::schedule::CONTROL_PERIOD_SECS),
        ),
        ("axes".to_string(), job.profile.joint_names().join(",")),
    ]);
    // Written as <name>.partial-<pid>-<n>.mcap and moved into place when the trial completed: a failed
    // or killed trial never leaves a half log under the final name (collect's resume relies on it).
    let staged = Staged::new(&job.out);
    let mut log = TrialLog::create(staged.path(), &meta)?;
    log.show_arm(&job.profile)?;
    let summary = run_trial(&spec, &prepared, &mut log, stop);
    // Close the file whatever happened: what was logged stays readable.
    let closed = log.finish();
    let summary = summary?;
    closed?;
    if summary.ticks == 0 {
        staged.discard(); // no tick: nothing to keep, and the previous file stays
        return Err(crate::interrupted_before_the_first_tick());
    }
    staged.commit()?;
    Ok(summary)
}

/// Draws the ink of `log` (black) over that of `reference` (cyan) to `out`.
pub fn render(log: &Path, reference: Option<&Path>, out: &Path) -> StudyResult<()> {
    render_with(log, reference, out, fgil_log::read::ReadOptions::default())
}

/// [`render`] reading `log` with `options` (e.g. a killed run's log, `allow_truncated`).
pub fn render_with(
    log: &Path,
    reference: Option<&Path>,
    out: &Path,
    options: fgil_log::read::ReadOptions,
) -> StudyResult<()> {
    let inputs: Vec<&Path> = std::iter::once(log).chain(reference).collect();
    check_output(out, "png", &inputs)?;
    let drawn = fgil_log::read::read_ink_with(log, options)?;
    let width = drawn.nib_width_m()?.unwrap_or(fgil_sim::board::NIB_WIDTH_M);
    let pts = drawn.board_points()?;
    let ref_pts = match reference {
        Some(r) => Some(fgil_log::read::read_ink(r)?.board_points()?),
        None => None,
    };
    let all: Vec<[f64; 2]> = pts
        .iter()
        .chain(ref_pts.iter().flatten())
        .copied()
        .collect();
    let region = Region::around(&all);
    ensure_parent(out)?;
    let a = rasterize(&pts, &region, width);
    let b = ref_pts.map(|r| rasterize(&r, &region, width));
    write_png(out, &a, b.as_ref())
}

/// How the ink of `log` matches that of `reference` (IoU, coverage, Chamfer; at the
/// reference's nib width), each read with `options`.
pub fn compare_ink(
    log: &Path,
    reference: &Path,
    options: fgil_log::read::ReadOptions,
) -> StudyResult<crate::metrics::DrawingMetrics> {
    let drawn = fgil_log::read::read_ink_with(log, options)?.board_points()?;
    let r = fgil_log::read::read_ink_with(reference, options)?;
    let width = r.nib_width_m()?.unwrap_or(fgil_sim::board::NIB_WIDTH_M);
    Ok(crate::metrics::compare(&drawn, &r.board_points()?, width))
}

/// One entry of the dataset manifest.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct ManifestEntry {
    /// File name inside the dataset directory.
    pub file: String,
    /// Shape drawn.
    pub shape: String,
    /// Board height [m].
    pub height_m: f64,
    /// Trial number within its (shape, height) group, 0..5.
    pub trial: u32,
    /// Seed of the human variation.
    pub seed: u64,
    /// `train` or `validation`.
    pub split: String,
    /// What the trial did.
    pub summary: TrialSummary,
}

/// The dataset's shapes (the paper's 5 lines and 2 circles).
pub const DATASET_SHAPES: [&str; 7] = [
    "line-1", "line-2", "line-3", "line-4", "line-5", "circle-1", "circle-2",
];

/// Trials per shape and height in the paper's dataset.
pub const DATASET_TRIALS: u32 = 5;

/// Which part of the dataset to record: a smaller one for a test or a rehearsal, each of its
/// trials the same (file, seed) as in the whole dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct DatasetPart {
    /// Shapes of [`DATASET_SHAPES`] (all: the paper's).
    pub shapes: Vec<String>,
    /// Trials per shape and height, 2–5: the first ones; the last is the validation trial.
    pub trials: u32,
}

impl DatasetPart {
    /// The paper's whole dataset.
    pub fn all() -> Self {
        Self {
            shapes: DATASET_SHAPES.iter().map(|s| s.to_string()).collect(),
            trials: DATASET_TRIALS,
        }
    }

    /// Refuses an unknown shape, a shape twice, or a trial count outside 2–5.
    pub fn validate(&self) -> StudyResult<()> {
        if !(2..=DATASET_TRIALS).contains(&self.trials) {
            return Err(StudyError::Config(format!(
                "{} trials per shape and height: 2–{DATASET_TRIALS} (one is the validation trial)",
                self.trials
            )));
        }
        for (i, s) in self.shapes.iter().enumerate() {
            if !DATASET_SHAPES.contains(&s.as_str()) || self.shapes[..i].contains(s) {
                return Err(StudyError::Config(format!(
                    "dataset shape {s:?}: one of {} (each once)",
                    DATASET_SHAPES.join(", ")
                )));
            }
        }
        match self.shapes.is_empty() {
            true => Err(StudyError::Config("no dataset shape".into())),
            false => Ok(()),
        }
    }
}

/// The paper's dataset jobs: 5 lines and 2 circles at h = 0 and 2 cm, 5 trials each; trial 4
/// of every group is validation (14 files), the rest training (56).
pub fn dataset_jobs(profile: &Profile, dir: &Path, seed: u64) -> Vec<(TrialJob, ManifestEntry)> {
    dataset_part_jobs(profile, dir, seed, &DatasetPart::all())
}

/// The jobs of `part` of the dataset, each with its file name and seed in the whole one; the
/// last trial of every group is validation.
pub fn dataset_part_jobs(
    profile: &Profile,
    dir: &Path,
    seed: u64,
    part: &DatasetPart,
) -> Vec<(TrialJob, ManifestEntry)> {
    let mut out = Vec::new();
    for (si, shape) in DATASET_SHAPES.iter().enumerate() {
        if !part.shapes.iter().any(|s| s == shape) {
            continue;
        }
        for (hi, h_mm) in [0u32, 20].into_iter().enumerate() {
            for trial in 0..part.trials {
                // the index in the whole dataset: a part's trial is the whole one's
                let i = ((si * 2 + hi) as u64) * u64::from(DATASET_TRIALS) + u64::from(trial);
                let s = seed.wrapping_mul(1_000_003).wrapping_add(i);
                let file = format!("{shape}_h{h_mm}mm_t{trial}.mcap");
                let job = TrialJob {
                    profile: profile.clone(),
                    mode: Mode::Bilateral,
                    drawing: Drawing::Shape(shape.to_string()),
                    height_m: f64::from(h_mm) * 1e-3,
                    seed: s,
                    out: dir.join(&file),
                    log_timing: true,
                };
                let entry = ManifestEntry {
                    file,
                    shape: shape.to_string(),
                    height_m: job.height_m,
                    trial,
                    seed: s,
                    split: match trial + 1 == part.trials {
                        true => "validation",
                        false => "train",
                    }
                    .to_string(),
                    summary: TrialSummary::default(),
                };
                out.push((job, entry));
            }
        }
    }
    out
}

/// The complete trials of an earlier, interrupted `collect` into `dir` with the same seed
/// and arm (listed in its manifest, file present), by file name: a rerun does not record them
/// again. A manifest from before profiles names no robot: the default arm's.
fn previous_trials(
    (profile, dir): (&Profile, &Path),
    seed: u64,
) -> std::collections::HashMap<String, ManifestEntry> {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap_or_default();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
    let robot = doc
        .get("robot")
        .and_then(|r| r.as_str())
        .unwrap_or(fgil_core::robot::DEFAULT_ROBOT);
    if doc.get("seed").and_then(|s| s.as_u64()) != Some(seed) || robot != profile.name {
        return Default::default();
    }
    let entries: Vec<ManifestEntry> = doc
        .get("trials")
        .and_then(|t| serde_json::from_value(t.clone()).ok())
        .unwrap_or_default();
    entries
        .into_iter()
        .filter(|e| dir.join(&e.file).is_file())
        .map(|e| (e.file.clone(), e))
        .collect()
}

/// Runs every job of [`dataset_jobs`] on `threads` workers, calling `progress(done, total,
/// entry)` after each trial, and writes `manifest.json`. Returns the manifest entries in job
/// order. The first failing trial's error is returned (after the other workers finish).
///
/// Interrupted (`stop`), the workers start no new trial, a trial cut short is deleted, and the
/// manifest lists only the complete trials with `"complete": false`; a rerun with the same
/// seed keeps those and records the rest (issue 13).
pub fn collect(
    (profile, dir): (&Profile, &Path),
    seed: u64,
    threads: usize,
    stop: &AtomicBool,
    progress: &(dyn Fn(usize, usize, &ManifestEntry) + Sync),
) -> StudyResult<Vec<ManifestEntry>> {
    collect_part(
        (profile, dir),
        seed,
        &DatasetPart::all(),
        threads,
        stop,
        progress,
    )
}

/// [`collect`] of `part` of the dataset.
pub fn collect_part(
    (profile, dir): (&Profile, &Path),
    seed: u64,
    part: &DatasetPart,
    threads: usize,
    stop: &AtomicBool,
    progress: &(dyn Fn(usize, usize, &ManifestEntry) + Sync),
) -> StudyResult<Vec<ManifestEntry>> {
    crate::pool::check_threads(threads, "--jobs")?;
    part.validate()?;
    std::fs::create_dir_all(dir).map_err(|e| StudyError::File {
        path: dir.display().to_string(),
        message: format!("cannot create the dataset directory: {e}"),
    })?;
    let work = dataset_part_jobs(profile, dir, seed, part);
    let previous = previous_trials((profile, dir), seed);
    let results = run_jobs(&work, &previous, threads, stop, progress)?;
    let mut manifest = Vec::with_capacity(results.len());
    let mut first_error = None;
    for (i, r) in results {
        match r {
            Ok(Some(e)) => manifest.push(e),
            Ok(None) => {
                let _ = std::fs::remove_file(&work[i].0.out); // cut short: not a demonstration
            }
            Err(e) => {
                first_error.get_or_insert(match e {
                    e @ (StudyError::File { .. } | StudyError::Sim(SimError::Log { .. })) => e, // names its file
                    other => StudyError::Config(format!("trial {}: {other}", work[i].1.file)),
                });
            }
        }
    }
    // the trials that completed are listed whatever failed: the same command resumes
    let complete = manifest.len() == work.len();
    write_manifest((profile, dir), seed, &manifest, complete)?;
    match first_error {
        Some(e) => Err(e),
        None => Ok(manifest),
    }
}

type JobResult = (usize, StudyResult<Option<ManifestEntry>>);

/// The workers of [`collect`]: `Ok(None)` for a trial cut short by `stop`.
fn run_jobs(
    work: &[(TrialJob, ManifestEntry)],
    previous: &std::collections::HashMap<String, ManifestEntry>,
    threads: usize,
    stop: &AtomicBool,
    progress: &(dyn Fn(usize, usize, &ManifestEntry) + Sync),
) -> StudyResult<Vec<JobResult>> {
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let done = AtomicUsize::new(0);
    // after a failure no new trial starts (a full disk made every queued one fail in turn)
    let failed = std::sync::atomic::AtomicBool::new(false);
    let results = crate::pool::parallel(work, threads, |i, (job, entry)| {
        if stop.load(Relaxed) || failed.load(Relaxed) {
            return None; // interrupted or failed: no new trial
        }
        let r = match previous.get(&entry.file) {
            // kept, in this part's split (a trial is validation in a part that ends with it)
            Some(kept) => Ok(Some(ManifestEntry {
                split: entry.split.clone(),
                ..kept.clone()
            })),
            None => match run_job(job, stop) {
                // a demonstration the supervisor stopped is not one: the dataset fails
                Ok(summary) if summary.fault.is_some() => {
                    failed.store(true, Relaxed);
                    Err(StudyError::Config(format!(
                        "{}: {}",
                        job.out.display(),
                        summary.fault.unwrap_or_default()
                    )))
                }
                Ok(summary) => {
                    let interrupted = summary.interrupted;
                    let e = ManifestEntry {
                        summary,
                        ..entry.clone()
                    };
                    Ok((!interrupted).then_some(e))
                }
                Err(_) if stop.load(Relaxed) => Ok(None), // cut before its first tick
                Err(e) => {
                    failed.store(true, Relaxed);
                    Err(e)
                }
            },
        };
        if let Ok(Some(e)) = &r {
            progress(done.fetch_add(1, Relaxed) + 1, work.len(), e);
        }
        Some((i, r))
    })?;
    Ok(results.into_iter().flatten().collect())
}

/// Writes `manifest.json` whole (a temporary file renamed over it).
fn write_manifest(
    (profile, dir): (&Profile, &Path),
    seed: u64,
    manifest: &[ManifestEntry],
    complete: bool,
) -> StudyResult<()> {
    let names = |split: &str| -> Vec<String> {
        manifest
            .iter()
            .filter(|e| e.split == split)
            .map(|e| e.file.clone())
            .collect()
    };
    let doc = serde_json::json!({
        "format": "fgil-dataset/1",
        "robot": profile.name,
        "seed": seed,
        "complete": complete,
        "train": names("train"),
        "validation": names("validation"),
        "trials": manifest,
    });
    let text = serde_json::to_string_pretty(&doc)
        .map_err(|e| StudyError::Config(format!("manifest: {e}")))?;
    Ok(fgil_log::staged::write_file(
        &dir.join("manifest.json"),
        text.as_bytes(),
    )?)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// A part of the dataset is the whole one's trials (same file, same seed), its last trial
    /// of each group the validation; a part that is no part is refused by name.
    #[test]
    fn a_dataset_part_is_the_whole_one_s_trials() {
        let dir = Path::new("d");
        let whole = dataset_jobs(fgil_core::robot::Profile::default_ref(), dir, 7);
        assert_eq!(whole.len(), 70);
        let part = DatasetPart {
            shapes: vec!["circle-1".into(), "line-2".into()],
            trials: 2,
        };
        part.validate().unwrap();
        let jobs = dataset_part_jobs(fgil_core::robot::Profile::default_ref(), dir, 7, &part);
        assert_eq!(jobs.len(), 2 * 2 * 2);
        for (job, e) in &jobs {
            let (w, we) = whole.iter().find(|(_, we)| we.file == e.file).unwrap();
            assert_eq!((job.seed, e.seed, &job.out), (w.seed, we.seed, &w.out));
            let last = e.trial + 1 == part.trials;
            assert_eq!(e.split == "validation", last, "{}", e.file);
        }
        let bad = |shapes: &[&str], trials| {
            let p = DatasetPart {
                shapes: shapes.iter().map(|s| s.to_string()).collect(),
                trials,
            };
            p.validate().unwrap_err().to_string()
        };
        assert!(bad(&["line-9"], 2).contains("line-9"));
        assert!(bad(&["line-1", "line-1"], 2).contains("each once"));
        assert!(bad(&["line-1"], 1).contains("2–5"));
        assert!(bad(&["line-1"], 6).contains("2–5"));
        assert!(bad(&[], 2).contains("no dataset shape"));
    }
}
