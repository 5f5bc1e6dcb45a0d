//! Reading back what [`crate::write`] wrote: one trial as columns of numbers.
//!
//! Every per-tick topic shares the follower's tick stamps (`time_secs`); the ink topic, written
//! only on ticks that lay ink, has its own (`ink_time_secs`). Column names carry their unit.
//! A file without its summary (a killed run) is refused unless `allow_truncated` is set; then
//! every message up to the last complete chunk is returned and per-tick columns are cut to the
//! ticks that all topics reached.

use crate::cdr::{CdrError, CdrReader};
use crate::error::{LogError, LogResult};
use crate::write::Topic;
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
        (t_secs, origin_ns): (f64, i64),
    ) -> Result<(), CdrError> {
        let mut r = CdrReader::new(data)?.since(origin_ns);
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
pub fn read_trial(path: &Path, options: ReadOptions) -> LogResult<Trial> {
    let err = |m: String| LogError::File {
        path: path.display().to_string(),
        message: m,
    };
    let bytes = fgil_core::input::read_bounded(path, fgil_core::input::MAX_LOG_BYTES)
        .map_err(|e| err(format!("cannot read: {e}")))?;
    // a file that ends in the magic is complete: damage inside it is damage, never read as
    // truncation (a flipped chunk header read as a shorter run with `allow_truncated`)
    let options = ReadOptions {
        allow_truncated: options.allow_truncated && !bytes.ends_with(mcap::MAGIC),
    };
    let mut trial = Trial::default();
    let mut topics: Vec<TopicColumns> = Topic::ALL.iter().map(|t| TopicColumns::new(*t)).collect();
    let read_opts = if options.allow_truncated {
        mcap::read::Options::IgnoreEndMagic.into()
    } else {
        enumset::EnumSet::empty()
    };
    let records = mcap::read::LinearReader::new_with_options(&bytes, read_opts)
        .map_err(|e| err(format!("not an MCAP file: {e}")))?;
    for (index, rec) in records.enumerate() {
        match rec {
            Ok(mcap::records::Record::Metadata(m)) if m.name == "fgil" => {
                if !trial.metadata.is_empty() {
                    return Err(err(format!(
                        "record {index}: a second `fgil` metadata record (a log has one)"
                    )));
                }
                trial.metadata = m.metadata
            }
            Ok(mcap::records::Record::Chunk { header, data }) => {
                check_chunk_size(header.uncompressed_size, data.len())
                    .map_err(|m| err(format!("record {index}: {m}")))?
            }
            Ok(_) => {}
            Err(_) => break, // the message pass below reports (or tolerates) the damage
        }
    }
    // The mcap crate's message pass reserves a chunk's declared size before decompressing it:
    // the check above bounds that; this turns any other panic of a dependency on a corrupt
    // file into an error instead of a crash (and never a panic across the Python boundary).
    // AssertUnwindSafe: after a panic `trial` and `topics` are dropped unread (we return Err).
    let pass =
        std::panic::AssertUnwindSafe(|| read_messages(&bytes, options, &mut trial, &mut topics));
    std::panic::catch_unwind(pass)
        .unwrap_or_else(|_| Err("the MCAP reader failed on a corrupt file".to_string()))
        .map_err(err)?;
    if options.allow_truncated && !bytes.ends_with(mcap::MAGIC) {
        trial.truncated = true;
    }
    assemble(&mut trial, topics).map_err(err)?;
    Ok(trial)
}

/// The largest uncompressed size a chunk may declare per compressed byte. LZ4's ratio cannot
/// exceed ~255; zstd's can, so the bound is generous (a chunk of our logs is ≤ 1 MiB).
const MAX_CHUNK_RATIO: u64 = 1024;
/// Uncompressed size any chunk may declare regardless of its compressed size [bytes].
const MIN_CHUNK_ALLOWANCE_BYTES: u64 = 1 << 20;

/// Refuses a chunk whose declared uncompressed size its compressed bytes cannot hold.
fn check_chunk_size(uncompressed: u64, compressed: usize) -> Result<(), String> {
    let bound = (compressed as u64)
        .saturating_mul(MAX_CHUNK_RATIO)
        .saturating_add(MIN_CHUNK_ALLOWANCE_BYTES)
        .min(fgil_core::input::MAX_LOG_BYTES);
    if uncompressed > bound {
        return Err(format!(
            "a chunk of {compressed} compressed bytes claims {uncompressed} uncompressed \
             (at most {bound}): corrupt"
        ));
    }
    Ok(())
}

/// The largest record the message pass accepts [bytes]. No record of a trial log comes near
/// it; it bounds what a corrupt record length can make the reader reserve (the mcap crate's
/// `MessageStream` has no such limit and aborts on a huge one).
const MAX_RECORD_BYTES: usize = 64 << 20;

/// The message pass of [`read_trial`]: decodes every message into `topics`, through the mcap
/// crate's sans-io reader with a record length limit.
fn read_messages(
    bytes: &[u8],
    options: ReadOptions,
    trial: &mut Trial,
    topics: &mut [TopicColumns],
) -> Result<(), String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_end_magic(options.allow_truncated)
            .with_record_length_limit(MAX_RECORD_BYTES)
            // every checksum the file carries is checked: a flipped bit in a compressed chunk
            // used to decode into a different run without an error
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true),
    );
    let mut pass = Pass {
        origin_ns: log_time_origin_ns(&trial.metadata)?,
        ..Pass::default()
    };
    let (mut rest, mut count) = (bytes, 0usize);
    while let Some(event) = reader.next_event() {
        let damage = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
                continue;
            }
            Ok(LinearReadEvent::Record { data, opcode }) => {
                match mcap::parse_record(opcode, data) {
                    Ok(record) => {
                        count += take_record(record, &mut pass, trial, topics)?;
                        continue;
                    }
                    Err(e) => e,
                }
            }
            Err(e) => e,
        };
        if options.allow_truncated {
            trial.truncated = true;
            return Ok(());
        }
        return Err(format!(
            "corrupt or truncated MCAP after {count} messages: {damage} \
             (allow_truncated=True in Python, --allow-truncated on the command line, \
             reads up to the last complete chunk)"
        ));
    }
    pass.check_counts()
}

/// What the message pass keeps besides the columns.
#[derive(Default)]
struct Pass {
    /// Channel id → index into `topics` (None: a topic this reader does not know).
    channels: std::collections::HashMap<u16, Option<usize>>,
    /// Messages read, per channel id.
    counted: BTreeMap<u16, u64>,
    /// The summary's message count and its counts per channel id (a writer may leave the
    /// latter empty), if the file has its summary.
    summary: Option<(u64, BTreeMap<u16, u64>)>,
    /// The log's time origin [ns since the Unix epoch]: log times and stamps are read relative
    /// to it (0 in logs written before it was recorded).
    origin_ns: i64,
}

/// The metadata's `log_time_origin_ns` (absent: 0, the logs that started at the epoch).
fn log_time_origin_ns(metadata: &BTreeMap<String, String>) -> Result<i64, String> {
    match metadata.get(crate::write::ORIGIN_KEY) {
        None => Ok(0),
        Some(v) => v
            .parse::<i64>()
            .ok()
            .filter(|&ns| (0..=crate::write::MAX_ORIGIN_NS).contains(&ns))
            .ok_or_else(|| {
                format!(
                    "metadata `{}` = {v:?} is not a time in ns since 1970 before 2038",
                    crate::write::ORIGIN_KEY
                )
            }),
    }
}

impl Pass {
    /// Refuses a file whose data does not hold the messages its summary counts: a chunk
    /// deleted at the end, or repeated, with the checksums recomputed or cleared.
    fn check_counts(&self) -> Result<(), String> {
        let Some((total, summary)) = &self.summary else {
            return Ok(());
        };
        let read: u64 = self.counted.values().sum();
        if read != *total {
            return Err(format!(
                "the data holds {read} messages where the file's summary counts {total}: a \
                 chunk is missing or repeated (a damaged or edited log)"
            ));
        }
        if summary.is_empty() {
            return Ok(());
        }
        let want = |id: &u16| summary.get(id).copied().unwrap_or(0);
        let ids = summary.keys().chain(self.counted.keys());
        match ids
            .into_iter()
            .find(|id| self.counted.get(id).copied().unwrap_or(0) != want(id))
        {
            None => Ok(()),
            Some(id) => Err(format!(
                "channel {id} holds {} messages where the file's summary counts {}: a chunk \
                 is missing or repeated (a damaged or edited log)",
                self.counted.get(id).copied().unwrap_or(0),
                want(id)
            )),
        }
    }
}

/// Files one record of the message pass; returns 1 for a message, else 0.
fn take_record(
    record: mcap::records::Record<'_>,
    pass: &mut Pass,
    trial: &mut Trial,
    topics: &mut [TopicColumns],
) -> Result<usize, String> {
    use mcap::records::Record;
    match record {
        Record::Channel(c) => {
            let known = topics.iter().position(|t| t.topic.name() == c.topic);
            pass.channels.insert(c.id, known);
            Ok(0)
        }
        Record::Statistics(st) => {
            pass.summary = Some((st.message_count, st.channel_message_counts));
            Ok(0)
        }
        Record::Message { header, data } => {
            *pass.counted.entry(header.channel_id).or_default() += 1;
            let Some(known) = pass.channels.get(&header.channel_id) else {
                return Err(format!(
                    "a message on channel {}, which the file never declares",
                    header.channel_id
                ));
            };
            let Some(tc) = known.map(|i| &mut topics[i]) else {
                return Ok(1); // a topic this reader does not know
            };
            let names = if tc.topic.rate() == crate::write::Rate::NnStep {
                &mut trial.nn_joint_names
            } else {
                &mut trial.joint_names
            };
            let log_time_ns = i64::try_from(header.log_time).unwrap_or(i64::MAX);
            let t_secs = crate::cdr::secs_since(log_time_ns, pass.origin_ns)
                .map_err(|e| format!("{} message {}: {}", tc.topic.name(), tc.stamps.len(), e.0))?;
            tc.push(&data, names, &mut trial.events, (t_secs, pass.origin_ns))
                .map_err(|e| format!("{} message {}: {}", tc.topic.name(), tc.stamps.len(), e.0))?;
            Ok(1)
        }
        _ => Ok(0),
    }
}

/// Aligns the per-tick topics on the follower's stamps and moves the columns into `trial`.
fn assemble(trial: &mut Trial, topics: Vec<TopicColumns>) -> Result<(), String> {
    use crate::write::Rate;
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
    if ticks[0] != 0.0 {
        return Err(format!(
            "the follower's first tick is stamped {} s, not 0 s: the log's start is missing \
             (a damaged or edited log)",
            ticks[0]
        ));
    }
    check_cadence("the follower's ticks", &ticks)?;
    check_cadence("the network steps", &steps)?;
    check_on_ticks("the network steps", &steps, &ticks)?;
    if steps.first().is_some_and(|&t| t != ticks[0]) {
        return Err(format!(
            "the first network step is stamped {} s, not at the first tick ({} s): a damaged \
             or edited log",
            steps[0], ticks[0]
        ));
    }
    for t in topics.iter().filter(|t| t.topic.rate() == Rate::Sparse) {
        check_order(t.topic.name(), &t.stamps)?;
    }
    if let Some(ink) = topics.iter().find(|t| t.topic == Topic::Ink) {
        check_on_ticks(ink.topic.name(), &ink.stamps, &ticks)?;
    }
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

/// A stamp in whole nanoseconds (the writer's unit; exact for any log shorter than a year).
fn stamp_ns(t_secs: f64) -> i64 {
    (t_secs * 1e9).round() as i64
}

/// Refuses periodic stamps that are not: a gap (a deleted chunk, a lost tick), a repeat or a
/// step back (a duplicated or swapped chunk) would be read as a teaching with a second missing
/// or time running backwards, and played back as a step (issue 25). The period is the first
/// step's; every other must equal it to 1 ns.
fn check_cadence(what: &str, stamps: &[f64]) -> Result<(), String> {
    let [first, second, ..] = stamps else {
        return Ok(());
    };
    let dt = stamp_ns(*second) - stamp_ns(*first);
    if dt <= 0 {
        return Err(format!(
            "{what} run backwards or repeat at message 1 ({first} s, then {second} s): \
             a damaged or edited log"
        ));
    }
    let bad = stamps
        .windows(2)
        .position(|w| (stamp_ns(w[1]) - stamp_ns(w[0]) - dt).abs() > 1);
    match bad {
        None => Ok(()),
        Some(i) => Err(format!(
            "{what} are not periodic: message {} is stamped {} s after {} s where the period is \
             {} s (a gap, a repeat or a step back: a damaged or edited log)",
            i + 1,
            stamps[i + 1],
            stamps[i],
            dt as f64 * 1e-9
        )),
    }
}

/// Refuses stamps of `what` that are not stamps of the follower's ticks (the network steps
/// and the ink are taken at ticks: one shifted, or stamped past the log's end, is an edit).
fn check_on_ticks(what: &str, stamps: &[f64], ticks: &[f64]) -> Result<(), String> {
    let on_tick = |t: f64| {
        let ns = stamp_ns(t);
        ticks.binary_search_by(|k| stamp_ns(*k).cmp(&ns)).is_ok()
    };
    match stamps.iter().position(|&t| !on_tick(t)) {
        None => Ok(()),
        Some(i) => Err(format!(
            "{what} message {i} is stamped {} s, which is no tick of the follower's (ticks \
             from {} s to {} s): a damaged or edited log",
            stamps[i],
            ticks.first().copied().unwrap_or(0.0),
            ticks.last().copied().unwrap_or(0.0)
        )),
    }
}

/// Refuses stamps that step back (events and ink are sparse, but in time order).
fn check_order(topic: &str, stamps: &[f64]) -> Result<(), String> {
    match stamps.windows(2).position(|w| w[1] < w[0]) {
        None => Ok(()),
        Some(i) => Err(format!(
            "{topic} message {} is stamped {} s, before the previous one ({} s): a damaged or \
             edited log",
            i + 1,
            stamps[i + 1],
            stamps[i]
        )),
    }
}

/// Rows shared by every topic of `rate`: all must carry the reference stamps (a truncated
/// file is cut to the shortest).
fn aligned_rows(
    topics: &[TopicColumns],
    rate: crate::write::Rate,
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
pub fn read_ink(path: &Path) -> LogResult<InkLog> {
    read_ink_with(path, ReadOptions::default())
}

/// [`read_ink`] with read options (e.g. a killed run's log, `allow_truncated`).
pub fn read_ink_with(path: &Path, options: ReadOptions) -> LogResult<InkLog> {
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
    /// Ink points in board (u, v) [m], using the board centre stored in the metadata (both
    /// checked: [`board_center_m`], [`ink_to_board`]).
    pub fn board_points(&self) -> LogResult<Vec<[f64; 2]>> {
        ink_to_board(&self.points, board_center_m(&self.metadata)?)
    }

    /// The nib width of the metadata [m], checked to be in (0, 5 cm]; `None` if absent.
    pub fn nib_width_m(&self) -> LogResult<Option<f64>> {
        match self.metadata.get("nib_width_m") {
            None => Ok(None),
            Some(_) => metadata_number(&self.metadata, "nib_width_m", 1e-6, 0.05).map(Some),
        }
    }
}

/// The metadata number `key`, refused unless it parses and lies in `lo..=hi` (a tampered or
/// foreign log must not size a raster or a board).
pub fn metadata_number(
    metadata: &BTreeMap<String, String>,
    key: &str,
    lo: f64,
    hi: f64,
) -> LogResult<f64> {
    let text = metadata
        .get(key)
        .ok_or_else(|| LogError::Content(format!("log metadata lacks `{key}`")))?;
    let v: f64 = text.parse().map_err(|_| {
        LogError::Content(format!("log metadata `{key}` = {text:?} is not a number"))
    })?;
    if !(lo..=hi).contains(&v) {
        return Err(LogError::Content(format!(
            "log metadata `{key}` = {text} is outside {lo}..{hi}"
        )));
    }
    Ok(v)
}

/// The board centre (x, y) of the metadata [m], each within ±10 m.
pub fn board_center_m(metadata: &BTreeMap<String, String>) -> LogResult<[f64; 2]> {
    Ok([
        metadata_number(metadata, "board_center_x_m", -10.0, 10.0)?,
        metadata_number(metadata, "board_center_y_m", -10.0, 10.0)?,
    ])
}

/// Ink points (world) → board (u, v) [m] around `center`; refused unless every point is within
/// 1 m of the centre (a drawing on the board: the arm reaches less).
pub fn ink_to_board(points: &[[f64; 3]], [cx, cy]: [f64; 2]) -> LogResult<Vec<[f64; 2]>> {
    let uv: Vec<[f64; 2]> = points.iter().map(|p| [cy - p[1], p[0] - cx]).collect();
    match uv
        .iter()
        .position(|q| !(q[0].abs() <= 1.0 && q[1].abs() <= 1.0))
    {
        Some(i) => Err(LogError::Content(format!(
            "ink point {i} at (u, v) = ({}, {}) m is not on the board (over 1 m from its centre)",
            uv[i][0], uv[i][1]
        ))),
        None => Ok(uv),
    }
}
