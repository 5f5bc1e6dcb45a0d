//! Reading back what [`crate::log`] wrote: one trial as columns of numbers.
//!
//! Every per-tick topic shares the follower's tick stamps (`time_secs`); the ink topic, written
//! only on ticks that lay ink, has its own (`ink_time_secs`). Column names carry their unit.
//! A file without its summary (a killed run) is refused unless `allow_truncated` is set; then
//! every message up to the last complete chunk is returned and per-tick columns are cut to the
//! ticks that all topics reached.

use crate::cdr::{CdrError, CdrReader};
use crate::error::{SimError, SimResult};
use crate::log::Topic;
use std::collections::BTreeMap;
use std::path::Path;

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColumnKind {
    /// Real numbers.
    F64,
    /// Flags (stored as 0.0 / 1.0).
    Bool,
}

/// One decoded signal: `rows × width` values, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The values.
    pub values: Vec<f64>,
    /// Values per row (1 for a scalar signal).
    pub width: usize,
    /// Number or flag.
    pub kind: ColumnKind,
}

impl Column {
    fn new(width: usize, kind: ColumnKind) -> Self {
        Self {
            values: Vec::new(),
            width,
            kind,
        }
    }
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.values.len() / self.width.max(1)
    }
}

/// One trial's log as columns.
#[derive(Debug, Clone, Default)]
pub struct Trial {
    /// Signals by name (see [`COLUMNS`]).
    pub columns: BTreeMap<String, Column>,
    /// Joint names of the joint-state topics, in column order.
    pub joint_names: Vec<String>,
    /// The `fgil` metadata record.
    pub metadata: BTreeMap<String, String>,
    /// Joint names of the NN-rate topics (the learned DOF), in column order.
    pub nn_joint_names: Vec<String>,
    /// Runtime events: (time [s], text).
    pub events: Vec<(f64, String)>,
    /// The file ended early (no summary); only complete chunks were read.
    pub truncated: bool,
}

/// The columns [`read_trial`] produces: (name, meaning). Leader columns are present only for
/// bilateral trials, timing columns only when timing was logged.
pub const COLUMNS: &[(&str, &str)] = &[
    ("time_secs", "tick time (follower joint-state stamps) [s]"),
    (
        "follower_theta_rad",
        "follower encoder angles θ, 8 axes [rad]",
    ),
    (
        "follower_omega_rad_s",
        "follower velocity θ̇ (pseudo-differentiated) [rad/s]",
    ),
    (
        "follower_tau_res_nm",
        "follower reaction torque τ^res (RFOB) [N·m]",
    ),
    (
        "follower_tau_ref_nm",
        "follower torque reference τ^ref after saturation [N·m]",
    ),
    ("leader_theta_rad", "leader encoder angles [rad]"),
    ("leader_omega_rad_s", "leader velocity [rad/s]"),
    ("leader_tau_res_nm", "leader reaction torque (RFOB) [N·m]"),
    ("leader_tau_ref_nm", "leader torque reference [N·m]"),
    (
        "nib_force_n",
        "ground truth: force of the board on the nib, world frame, (x, y, z) [N]",
    ),
    (
        "nib_position_m",
        "ground truth: nib position, world frame [m]",
    ),
    (
        "nib_orientation_xyzw",
        "ground truth: nib orientation, quaternion (x, y, z, w)",
    ),
    ("ink_time_secs", "time of each ink sample [s]"),
    (
        "ink_position_m",
        "ink point on the board plane, world frame [m]",
    ),
    (
        "timing_compute_secs",
        "wall-clock compute time of the tick [s]",
    ),
    ("timing_period_secs", "tick period [s]"),
    (
        "timing_deadline_missed",
        "compute time exceeded the period (flag)",
    ),
    ("nn_time_secs", "NN step time (autonomous runs) [s]"),
    (
        "upper_theta_rad",
        "upper layer's point for the NN step, learned DOF [rad]",
    ),
    ("upper_omega_rad_s", "its velocity [rad/s]"),
    (
        "nn_upper_input_theta_rad",
        "upper-layer angle input of the network, PID correction included [rad]",
    ),
    (
        "nn_upper_input_omega_rad_s",
        "upper-layer velocity input of the network [rad/s]",
    ),
    (
        "nn_pred_theta_rad",
        "network's predicted next angle θ̂ [rad]",
    ),
    ("nn_pred_omega_rad_s", "predicted next velocity [rad/s]"),
    ("nn_pred_tau_nm", "predicted next reaction torque [N·m]"),
    ("nn_cmd_theta_rad", "network's command θ^cmd [rad]"),
    ("nn_cmd_omega_rad_s", "command θ̇^cmd [rad/s]"),
    ("nn_cmd_tau_nm", "command τ^cmd [N·m]"),
    ("pid_u_rad", "PID output u [rad]"),
    ("pid_u_dot_rad_s", "PID output u̇ [rad/s]"),
];

/// The (position, velocity, effort) columns of a JointState topic; `None`: not kept.
fn joint_columns(topic: Topic) -> Option<[Option<&'static str>; 3]> {
    Some(match topic {
        Topic::FollowerJoints => [
            Some("follower_theta_rad"),
            Some("follower_omega_rad_s"),
            Some("follower_tau_res_nm"),
        ],
        Topic::LeaderJoints => [
            Some("leader_theta_rad"),
            Some("leader_omega_rad_s"),
            Some("leader_tau_res_nm"),
        ],
        Topic::FollowerTauRef => [None, None, Some("follower_tau_ref_nm")],
        Topic::LeaderTauRef => [None, None, Some("leader_tau_ref_nm")],
        Topic::UpperTarget => [Some("upper_theta_rad"), Some("upper_omega_rad_s"), None],
        Topic::NnUpperInput => [
            Some("nn_upper_input_theta_rad"),
            Some("nn_upper_input_omega_rad_s"),
            None,
        ],
        Topic::NnPrediction => [
            Some("nn_pred_theta_rad"),
            Some("nn_pred_omega_rad_s"),
            Some("nn_pred_tau_nm"),
        ],
        Topic::NnCommand => [
            Some("nn_cmd_theta_rad"),
            Some("nn_cmd_omega_rad_s"),
            Some("nn_cmd_tau_nm"),
        ],
        Topic::Pid => [Some("pid_u_rad"), Some("pid_u_dot_rad_s"), None],
        _ => return None,
    })
}

/// How [`read_trial`] treats a file that ends early.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ReadOptions {
    /// Return what the complete chunks hold instead of refusing the file.
    pub allow_truncated: bool,
}

/// Columns of one topic, filled message by message.
struct TopicColumns {
    topic: Topic,
    stamps: Vec<f64>,
    cols: Vec<(&'static str, Column)>,
}

impl TopicColumns {
    fn new(topic: Topic) -> Self {
        use ColumnKind::{Bool, F64};
        let c = |name, w, k| (name, Column::new(w, k));
        let cols = match topic {
            Topic::NibWrench => vec![c("nib_force_n", 3, F64)],
            Topic::NibPose => vec![
                c("nib_position_m", 3, F64),
                c("nib_orientation_xyzw", 4, F64),
            ],
            Topic::Ink => vec![c("ink_position_m", 3, F64)],
            Topic::Timing => vec![
                c("timing_compute_secs", 1, F64),
                c("timing_period_secs", 1, F64),
                c("timing_deadline_missed", 1, Bool),
            ],
            Topic::Event => vec![],
            t => joint_columns(t)
                .unwrap_or([None; 3])
                .iter()
                .flatten()
                .map(|name| c(name, 0, F64))
                .collect(),
        };
        Self {
            topic,
            stamps: Vec::new(),
            cols,
        }
    }

    /// Decodes one message into the columns.
    fn push(
        &mut self,
        data: &[u8],
        names: &mut Vec<String>,
        events: &mut Vec<(f64, String)>,
        t_secs: f64,
    ) -> Result<(), CdrError> {
        let mut r = CdrReader::new(data)?;
        if let Some(fields) = joint_columns(self.topic) {
            self.stamps.push(r.header_secs()?);
            let mut msg_names = Vec::new();
            r.strings_into(&mut msg_names)?;
            if names.is_empty() {
                *names = msg_names;
            } else if *names != msg_names {
                return Err(CdrError(format!(
                    "joint names {msg_names:?} differ from {names:?}"
                )));
            }
            let mut scratch = Vec::new();
            let mut col = 0;
            for field in fields {
                scratch.clear();
                let n = r.f64s_into(&mut scratch)?;
                if field.is_some() {
                    push_row(&mut self.cols[col].1, &scratch[..n])?;
                    col += 1;
                }
            }
            return Ok(());
        }
        match self.topic {
            Topic::Event => {
                self.stamps.push(t_secs);
                events.push((t_secs, r.string()?.to_string()));
            }
            Topic::NibWrench => {
                self.stamps.push(r.header_secs()?);
                let f = [r.f64()?, r.f64()?, r.f64()?];
                push_row(&mut self.cols[0].1, &f)?;
            }
            Topic::NibPose => {
                self.stamps.push(r.header_secs()?);
                let p = [r.f64()?, r.f64()?, r.f64()?];
                let q = [r.f64()?, r.f64()?, r.f64()?, r.f64()?];
                push_row(&mut self.cols[0].1, &p)?;
                push_row(&mut self.cols[1].1, &q)?;
            }
            Topic::Ink => {
                self.stamps.push(r.header_secs()?);
                let p = [r.f64()?, r.f64()?, r.f64()?];
                push_row(&mut self.cols[0].1, &p)?;
            }
            Topic::Timing => {
                self.stamps.push(r.time_secs()?);
                let _tick = r.u64()?;
                let compute = r.f64()?;
                let period = r.f64()?;
                let missed = r.bool()?;
                self.cols[0].1.values.push(compute);
                self.cols[1].1.values.push(period);
                self.cols[2].1.values.push(f64::from(u8::from(missed)));
            }
            _ => {} // JointState topics are decoded above
        }
        Ok(())
    }
}

/// Appends a row; the first row fixes a variable-width column's width.
fn push_row(col: &mut Column, row: &[f64]) -> Result<(), CdrError> {
    if col.width == 0 {
        col.width = row.len();
    }
    if row.len() != col.width {
        return Err(CdrError(format!(
            "row of {} values where earlier rows had {}",
            row.len(),
            col.width
        )));
    }
    col.values.extend_from_slice(row);
    Ok(())
}

/// Reads one FGIL trial log.
pub fn read_trial(path: &Path, options: ReadOptions) -> SimResult<Trial> {
    let err = |m: String| SimError::Log {
        path: path.display().to_string(),
        message: m,
    };
    let bytes = fgil_core::input::read_bounded(path, fgil_core::input::MAX_LOG_BYTES)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    let mut trial = Trial::default();
    let mut topics: Vec<TopicColumns> = Topic::ALL.iter().map(|t| TopicColumns::new(*t)).collect();
    let read_opts = if options.allow_truncated {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        enumset::EnumSet::empty()
    };
    let records = mcap::read::LinearReader::new_with_options(&bytes, read_opts)
        .map_err(|e| err(format!("not an MCAP file: {e}")))?;
    for rec in records {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) if m.name == "fgil" => {
                trial.metadata = m.metadata
            }
            Ok(_) => {}
            Err(_) => break, // the message pass below reports (or tolerates) the damage
        }
    }
    let stream = mcap::MessageStream::new_with_options(&bytes, read_opts)
        .map_err(|e| err(format!("not an MCAP file: {e}")))?;
    for (count, msg) in stream.enumerate() {
        let msg = match msg {
            Ok(m) => m,
            Err(_) if options.allow_truncated => {
                trial.truncated = true;
                break;
            }
            Err(e) => {
                return Err(err(format!(
                    "corrupt or truncated MCAP after {count} messages: {e} \
                     (allow_truncated=True in Python, --allow-truncated on the command line, \
                     reads up to the last complete chunk)"
                )))
            }
        };
        let Some(tc) = topics
            .iter_mut()
            .find(|t| t.topic.name() == msg.channel.topic)
        else {
            continue; // a topic this reader does not know
        };
        let names = if tc.topic.rate() == crate::log::Rate::NnStep {
            &mut trial.nn_joint_names
        } else {
            &mut trial.joint_names
        };
        let t_secs = msg.log_time as f64 * 1e-9;
        tc.push(&msg.data, names, &mut trial.events, t_secs)
            .map_err(|e| {
                err(format!(
                    "{} message {}: {}",
                    msg.channel.topic,
                    tc.stamps.len(),
                    e.0
                ))
            })?;
    }
    if options.allow_truncated && !bytes.ends_with(mcap::MAGIC) {
        trial.truncated = true;
    }
    assemble(&mut trial, topics).map_err(err)?;
    Ok(trial)
}

/// Aligns the per-tick topics on the follower's stamps and moves the columns into `trial`.
fn assemble(trial: &mut Trial, topics: Vec<TopicColumns>) -> Result<(), String> {
    use crate::log::Rate;
    let ticks: Vec<f64> = topics
        .iter()
        .find(|t| t.topic == Topic::FollowerJoints)
        .map(|t| t.stamps.clone())
        .unwrap_or_default();
    if ticks.is_empty() {
        return Err("no follower joint states: not an FGIL trial log, or empty".into());
    }
    let steps: Vec<f64> = topics
        .iter()
        .find(|t| t.topic.rate() == Rate::NnStep && !t.stamps.is_empty())
        .map(|t| t.stamps.clone())
        .unwrap_or_default();
    let rows_tick = aligned_rows(&topics, Rate::Tick, &ticks, trial.truncated)?;
    let rows_nn = aligned_rows(&topics, Rate::NnStep, &steps, trial.truncated)?;
    let mut time = Column::new(1, ColumnKind::F64);
    time.values = ticks[..rows_tick].to_vec();
    trial.columns.insert("time_secs".into(), time);
    if rows_nn > 0 {
        let mut time = Column::new(1, ColumnKind::F64);
        time.values = steps[..rows_nn].to_vec();
        trial.columns.insert("nn_time_secs".into(), time);
    }
    for t in topics {
        if t.stamps.is_empty() {
            continue;
        }
        let rows = match t.topic.rate() {
            Rate::Tick => rows_tick,
            Rate::NnStep => rows_nn,
            Rate::Sparse => t.stamps.len(),
        };
        if t.topic == Topic::Ink {
            let mut c = Column::new(1, ColumnKind::F64);
            c.values = t.stamps;
            trial.columns.insert("ink_time_secs".into(), c);
        }
        for (name, mut col) in t.cols {
            col.values.truncate(rows * col.width);
            trial.columns.insert(name.into(), col);
        }
    }
    Ok(())
}

/// Rows shared by every topic of `rate`: all must carry the reference stamps (a truncated
/// file is cut to the shortest).
fn aligned_rows(
    topics: &[TopicColumns],
    rate: crate::log::Rate,
    stamps: &[f64],
    truncated: bool,
) -> Result<usize, String> {
    let same = || {
        topics
            .iter()
            .filter(move |t| t.topic.rate() == rate && !t.stamps.is_empty())
    };
    let mut rows = stamps.len();
    for t in same() {
        if t.stamps.len() != stamps.len() && !truncated {
            return Err(format!(
                "{} has {} messages where its rate has {}",
                t.topic.name(),
                t.stamps.len(),
                stamps.len()
            ));
        }
        rows = rows.min(t.stamps.len());
    }
    for t in same() {
        if let Some(i) = (0..rows).find(|&i| t.stamps[i] != stamps[i]) {
            return Err(format!(
                "{} message {i} is stamped {} s where its rate has {} s",
                t.topic.name(),
                t.stamps[i],
                stamps[i]
            ));
        }
    }
    Ok(rows)
}

/// Ink points (world x, y, z [m]) and the file's `fgil` metadata.
pub struct InkLog {
    /// Ink samples in log order.
    pub points: Vec<[f64; 3]>,
    /// The `fgil` metadata record.
    pub metadata: BTreeMap<String, String>,
}

/// Reads the ink of an FGIL log.
pub fn read_ink(path: &Path) -> SimResult<InkLog> {
    read_ink_with(path, ReadOptions::default())
}

/// [`read_ink`] with read options (e.g. a killed run's log, `allow_truncated`).
pub fn read_ink_with(path: &Path, options: ReadOptions) -> SimResult<InkLog> {
    let trial = read_trial(path, options)?;
    let points = trial
        .columns
        .get("ink_position_m")
        .map(|c| {
            c.values
                .chunks_exact(3)
                .map(|p| [p[0], p[1], p[2]])
                .collect()
        })
        .unwrap_or_default();
    Ok(InkLog {
        points,
        metadata: trial.metadata,
    })
}

impl InkLog {
    /// Ink points in board (u, v) [m], using the board centre stored in the metadata.
    pub fn board_points(&self) -> SimResult<Vec<[f64; 2]>> {
        let get = |k: &str| -> SimResult<f64> {
            self.metadata
                .get(k)
                .and_then(|v| v.parse().ok())
                .ok_or_else(|| SimError::Config(format!("log metadata lacks `{k}`")))
        };
        let (cx, cy) = (get("board_center_x_m")?, get("board_center_y_m")?);
        Ok(self.points.iter().map(|p| [cy - p[1], p[0] - cx]).collect())
    }
}
