//! One MCAP file per run: ROS 2 messages (ros2msg + cdr), lz4 chunks, chunk and message
//! indexes, flushed at least every second of simulated time. Topics: `docs/logs.md`.

use crate::cdr::{schemas, Cdr};
use crate::error::{LogError, LogResult};
use crate::view::ArmView;
use mcap::records::MessageHeader;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The log's topics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Topic {
    FollowerJoints,
    LeaderJoints,
    FollowerTauRef,
    LeaderTauRef,
    NibWrench,
    NibPose,
    Ink,
    Timing,
    UpperTarget,
    NnUpperInput,
    NnPrediction,
    NnCommand,
    Pid,
    Event,
    RobotDescription,
    TfStatic,
    Tf,
    InkMarker,
    NibForceMarker,
}

impl Topic {
    /// Every topic, in channel order.
    pub const ALL: [Topic; 14] = [
        Topic::FollowerJoints,
        Topic::LeaderJoints,
        Topic::FollowerTauRef,
        Topic::LeaderTauRef,
        Topic::NibWrench,
        Topic::NibPose,
        Topic::Ink,
        Topic::Timing,
        Topic::UpperTarget,
        Topic::NnUpperInput,
        Topic::NnPrediction,
        Topic::NnCommand,
        Topic::Pid,
        Topic::Event,
    ];

    /// The topics viewers draw the arm from (`view.rs`), after the data topics: written only
    /// by a log that was shown its arm ([`TrialLog::show_arm`]), and read by no FGIL reader.
    pub const VIEW: [Topic; 5] = [
        Topic::RobotDescription,
        Topic::TfStatic,
        Topic::Tf,
        Topic::InkMarker,
        Topic::NibForceMarker,
    ];
    /// The number of topics, data and view.
    pub const COUNT: usize = Topic::ALL.len() + Topic::VIEW.len();

    /// How often the topic is written.
    pub fn rate(self) -> Rate {
        match self {
            Topic::Ink | Topic::Event | Topic::RobotDescription | Topic::TfStatic => Rate::Sparse,
            Topic::InkMarker => Rate::Sparse,
            Topic::Tf | Topic::NibForceMarker => Rate::NnStep,
            Topic::UpperTarget
            | Topic::NnUpperInput
            | Topic::NnPrediction
            | Topic::NnCommand
            | Topic::Pid => Rate::NnStep,
            _ => Rate::Tick,
        }
    }

    /// Topic name.
    pub fn name(self) -> &'static str {
        match self {
            Topic::FollowerJoints => "/follower/joint_states",
            Topic::LeaderJoints => "/leader/joint_states",
            Topic::FollowerTauRef => "/follower/torque_reference",
            Topic::LeaderTauRef => "/leader/torque_reference",
            Topic::NibWrench => "/sim/nib_wrench",
            Topic::NibPose => "/sim/nib_pose",
            Topic::Ink => "/sim/ink",
            Topic::Timing => "/timing",
            Topic::UpperTarget => "/upper/joint_states",
            Topic::NnUpperInput => "/nn/upper_input",
            Topic::NnPrediction => "/nn/prediction",
            Topic::NnCommand => "/nn/command",
            Topic::Pid => "/nn/pid",
            Topic::Event => "/runtime/event",
            Topic::RobotDescription => "/robot_description",
            Topic::TfStatic => "/tf_static",
            Topic::Tf => "/tf",
            Topic::InkMarker => "/sim/ink_marker",
            Topic::NibForceMarker => "/sim/nib_force_marker",
        }
    }

    fn schema(self) -> &'static str {
        match self {
            Topic::FollowerJoints
            | Topic::LeaderJoints
            | Topic::FollowerTauRef
            | Topic::LeaderTauRef => "sensor_msgs/msg/JointState",
            Topic::NibWrench => "geometry_msgs/msg/WrenchStamped",
            Topic::NibPose => "geometry_msgs/msg/PoseStamped",
            Topic::Ink => "geometry_msgs/msg/PointStamped",
            Topic::Timing => "fgil_msgs/msg/TickTiming",
            Topic::UpperTarget
            | Topic::NnUpperInput
            | Topic::NnPrediction
            | Topic::NnCommand
            | Topic::Pid => "sensor_msgs/msg/JointState",
            Topic::Event | Topic::RobotDescription => "std_msgs/msg/String",
            Topic::TfStatic | Topic::Tf => "tf2_msgs/msg/TFMessage",
            Topic::InkMarker | Topic::NibForceMarker => "visualization_msgs/msg/Marker",
        }
    }

    fn meaning(self) -> &'static str {
        match self {
            Topic::FollowerJoints | Topic::LeaderJoints => {
                "position = encoder angle θ [rad]; velocity = pseudo-differentiated θ̇ [rad/s]; effort = RFOB reaction torque estimate τ^res [N·m]"
            }
            Topic::FollowerTauRef | Topic::LeaderTauRef => {
                "effort = torque reference τ^ref sent to the motors, after saturation [N·m]; position/velocity empty"
            }
            Topic::NibWrench => "ground truth: force of the board on the pen nib, world frame [N]; torque zero",
            Topic::NibPose => "ground truth: pen nib pose, world frame [m]",
            Topic::Ink => "ink laid this tick: contact point on the board plane, world frame [m]",
            Topic::Timing => "wall-clock compute time of the control tick and its period [s]",
            Topic::UpperTarget => "upper layer's point for this NN step: position θ^u_k [rad], velocity θ̇^u_k [rad/s] (learned DOF; playback: the replayed angles)",
            Topic::NnUpperInput => "upper-layer input given to the network, PID correction included: position θ^u_end + u, velocity θ̇^u_end + u̇",
            Topic::NnPrediction => "network's predicted next state: position θ̂, velocity θ̂̇ [rad/s], effort τ̂ [N·m]",
            Topic::NnCommand => "network's action held for this NN step: position θ^cmd, velocity θ̇^cmd, effort τ^cmd [N·m]",
            Topic::Pid => "PID around the network: position = u [rad], velocity = u̇ [rad/s]",
            Topic::Event => "runtime events (start, faults and the safe stop), as text",
            Topic::RobotDescription => "the arm's URDF, once at the start (as robot_state_publisher latches it)",
            Topic::TfStatic => "the fixed joints' transforms and world → the URDF's root, once at the start",
            Topic::Tf => "the moving joints' transforms, parent_from_child, from the follower's measured angles at every NN step",
            Topic::InkMarker => "the ink laid since the last NN step as a POINTS marker (one id per step, kept), world frame",
            Topic::NibForceMarker => {
                "the board's force on the nib as an ARROW from the nib, 5 cm per N (one id, replaced every NN step), world frame"
            }
        }
    }
}

/// How often a topic is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rate {
    /// Every 2 ms control tick.
    Tick,
    /// Every 20 ms NN step.
    NnStep,
    /// When something happens (ink laid, an event).
    Sparse,
}

/// The metadata key of a log's time origin [ns since the Unix epoch]: every log time and
/// stamp is the origin plus the simulated (or run) time since the first tick.
pub const ORIGIN_KEY: &str = "log_time_origin_ns";
/// The latest origin a ROS 2 `builtin_interfaces/Time` (int32 seconds) can carry an hour past.
pub const MAX_ORIGIN_NS: i64 = (i32::MAX as i64 - 3600) * 1_000_000_000;

/// The latest stamp a ROS 2 `builtin_interfaces/Time` (int32 seconds) holds [ns].
const MAX_STAMP_NS: u64 = i32::MAX as u64 * 1_000_000_000 + 999_999_999;

fn bad_epoch(v: &str, max_secs: u64) -> String {
    format!(
        "SOURCE_DATE_EPOCH={v:?}: expected whole seconds since 1970, at most {max_secs} (ROS 2 \
         time stamps hold int32 seconds)"
    )
}

/// The time origin of a log started now: `SOURCE_DATE_EPOCH` seconds when that is set (the
/// reproducible-builds convention: byte-identical logs of one command), else the wall clock
/// in whole milliseconds, so that a viewer shows the day the run was made, not 1970. A
/// `SOURCE_DATE_EPOCH` that is not a count of seconds up to [`MAX_ORIGIN_NS`], or a clock past
/// it, is an error (ROS 2 stamps end in 2038), never a silent other origin.
pub fn origin_now_ns() -> Result<u64, String> {
    let max_secs = MAX_ORIGIN_NS as u64 / 1_000_000_000;
    let ns = match std::env::var("SOURCE_DATE_EPOCH") {
        Ok(v) => match v.trim().parse::<u64>() {
            Ok(secs) if secs <= max_secs => secs * 1_000_000_000,
            _ => return Err(bad_epoch(&v, max_secs)),
        },
        Err(_) => std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_millis() as u64 * 1_000_000),
    };
    if ns > MAX_ORIGIN_NS as u64 {
        return Err("the wall clock is past 2038: ROS 2 time stamps hold int32 seconds; set SOURCE_DATE_EPOCH".into());
    }
    Ok(ns)
}

/// An open MCAP log.
pub struct TrialLog {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    /// Each topic's channel, declared at its first message (a log holds only what it uses).
    channels: [Option<u16>; Topic::COUNT],
    sequence: [u32; Topic::COUNT],
    schemas: BTreeMap<&'static str, (String, Option<u16>)>,
    cdr: Cdr,
    last_flush_ns: u64,
    origin_ns: u64,
    /// The arm for viewers (`/tf`, the ink marker), once shown.
    view: Option<Box<ArmView>>,
    /// The metadata's `nib_width_m` (the ink marker's width).
    nib_width_m: Option<f64>,
    /// The latest run time written [ns].
    last_t_ns: u64,
}

/// `e` and the chain of its causes: the MCAP writer's "I/O error from writing" alone hides
/// the "No space left on device" beneath it (issue 13).
pub(crate) fn with_causes(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        text = format!("{text}: {c}");
        cause = c.source();
    }
    text
}

fn log_err(path: &Path, e: impl std::fmt::Display) -> LogError {
    LogError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

impl TrialLog {
    /// Creates `path` (its directory must exist and be writable), its time origin now
    /// ([`origin_now_ns`], recorded in the metadata as [`ORIGIN_KEY`]).
    pub fn create(path: &Path, metadata: &BTreeMap<String, String>) -> LogResult<Self> {
        let file = File::create(path).map_err(|e| log_err(path, format!("cannot create: {e}")))?;
        let opts = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Lz4))
            .chunk_size(Some(1 << 20))
            .profile("ros2")
            .library("fgil-sim");
        let mut writer = opts
            .create(BufWriter::new(file))
            .map_err(|e| log_err(path, with_causes(&e)))?;
        let origin_ns = origin_now_ns().map_err(|e| log_err(path, e))?;
        let nib_width_m = metadata.get("nib_width_m").and_then(|v| v.parse().ok());
        let mut metadata = metadata.clone();
        metadata.insert(ORIGIN_KEY.to_string(), origin_ns.to_string());
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "fgil".into(),
                metadata,
            })
            .map_err(|e| log_err(path, with_causes(&e)))?;
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            channels: [None; Topic::COUNT],
            sequence: [0; Topic::COUNT],
            schemas: schemas().into_iter().map(|(n, t)| (n, (t, None))).collect(),
            cdr: Cdr::default(),
            last_flush_ns: 0,
            origin_ns,
            view: None,
            nib_width_m,
            last_t_ns: 0,
        })
    }

    /// The absolute stamp of run time `t_ns` [ns since the Unix epoch].
    fn stamp(&self, t_ns: u64) -> u64 {
        self.origin_ns + t_ns
    }

    /// `topic`'s channel, declared (with its schema) at its first message.
    fn channel(&mut self, topic: Topic) -> LogResult<u16> {
        let i = topic as usize; // discriminants follow Topic::ALL then Topic::VIEW
        if let Some(id) = self.channels[i] {
            return Ok(id);
        }
        let path = &self.path;
        let (text, schema_id) = self
            .schemas
            .get_mut(topic.schema())
            .ok_or_else(|| log_err(path, "no schema"))?;
        let schema = match *schema_id {
            Some(id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(topic.schema(), "ros2msg", text.as_bytes())
                    .map_err(|e| log_err(path, with_causes(&e)))?;
                *schema_id = Some(id);
                id
            }
        };
        let meta = BTreeMap::from([("meaning".to_string(), topic.meaning().to_string())]);
        let id = self
            .writer
            .add_channel(schema, topic.name(), "cdr", &meta)
            .map_err(|e| log_err(&self.path, with_causes(&e)))?;
        self.channels[i] = Some(id);
        Ok(id)
    }

    fn put(&mut self, topic: Topic, t_ns: u64) -> LogResult<()> {
        if t_ns > MAX_STAMP_NS - self.origin_ns {
            return Err(log_err(
                &self.path,
                format!("run time {} s from its origin passes 2038: ROS 2 time stamps hold int32 seconds", t_ns / 1_000_000_000),
            ));
        }
        self.last_t_ns = self.last_t_ns.max(t_ns);
        let channel_id = self.channel(topic)?;
        let i = topic as usize;
        let header = MessageHeader {
            channel_id,
            sequence: self.sequence[i],
            log_time: self.stamp(t_ns),
            publish_time: self.stamp(t_ns),
        };
        self.sequence[i] += 1;
        self.writer
            .write_to_known_channel(&header, self.cdr.bytes())
            .map_err(|e| log_err(&self.path, with_causes(&e)))
    }

    /// A `sensor_msgs/JointState`.
    pub fn joints(
        &mut self,
        topic: Topic,
        t_ns: u64,
        names: &[&str],
        pos: &[f64],
        vel: &[f64],
        effort: &[f64],
    ) -> LogResult<()> {
        // The URDF's root, the frame the angles are about, once the log knows its arm.
        let frame = self.view.as_ref().map_or("", |v| v.root_link());
        self.cdr
            .begin()
            .header(self.origin_ns + t_ns, frame)
            .strings(names)
            .f64s(pos)
            .f64s(vel)
            .f64s(effort);
        self.put(topic, t_ns)?;
        if topic == Topic::FollowerJoints && !pos.is_empty() {
            self.show_pose(t_ns, pos)?;
        }
        Ok(())
    }

    /// One arm's per-tick signals: joint states (θ, θ̇, τ^res) and the applied torque
    /// reference on `joints`/`tau_ref`.
    pub fn arm(
        &mut self,
        (joints, tau_ref): (Topic, Topic),
        t_ns: u64,
        names: &[&str],
        state: &fgil_core::blocks::controller::ArmState<'_>,
        applied_nm: &[f64],
    ) -> LogResult<()> {
        self.joints(
            joints,
            t_ns,
            names,
            state.theta_rad,
            state.omega_rad_s,
            state.tau_res_nm,
        )?;
        self.joints(tau_ref, t_ns, names, &[], &[], applied_nm)
    }

    /// The nib wrench (force only).
    pub fn wrench(&mut self, t_ns: u64, f: [f64; 3]) -> LogResult<()> {
        self.cdr
            .begin()
            .header(self.origin_ns + t_ns, "world")
            .f64_fields(&f)
            .f64_fields(&[0.0; 3]);
        if let Some(view) = self.view.as_mut() {
            view.force(f);
        }
        self.put(Topic::NibWrench, t_ns)
    }

    /// The nib pose: position and quaternion (x, y, z, w).
    pub fn pose(&mut self, t_ns: u64, p: [f64; 3], q_xyzw: [f64; 4]) -> LogResult<()> {
        self.cdr
            .begin()
            .header(self.origin_ns + t_ns, "world")
            .f64_fields(&p)
            .f64_fields(&q_xyzw);
        if let Some(view) = self.view.as_mut() {
            view.nib(p);
        }
        self.put(Topic::NibPose, t_ns)
    }

    /// An ink sample.
    pub fn ink(&mut self, t_ns: u64, p: [f64; 3]) -> LogResult<()> {
        let stamp = self.stamp(t_ns);
        self.cdr.begin().header(stamp, "world").f64_fields(&p);
        self.put(Topic::Ink, t_ns)?;
        if let Some(view) = self.view.as_mut() {
            view.ink(p);
        }
        Ok(())
    }

    /// A runtime event (`std_msgs/String`).
    pub fn event(&mut self, t_ns: u64, text: &str) -> LogResult<()> {
        self.cdr.begin().string(text);
        self.put(Topic::Event, t_ns)
    }

    /// A tick's timing.
    pub fn timing(
        &mut self,
        t_ns: u64,
        tick: u64,
        compute_secs: f64,
        period_secs: f64,
    ) -> LogResult<()> {
        self.cdr
            .begin()
            .time(self.origin_ns + t_ns)
            .u64(tick)
            .f64(compute_secs)
            .f64(period_secs)
            .bool(compute_secs > period_secs);
        self.put(Topic::Timing, t_ns)
    }

    /// Shows viewers the arm of `profile`: its URDF on `/robot_description` and its fixed
    /// frames on `/tf_static` now (at run time 0); from here every follower joint state of a
    /// network step puts the moving frames on `/tf`, and the ink laid goes on
    /// `/sim/ink_marker`. Call it once, before the first tick.
    pub fn show_arm(&mut self, profile: &fgil_core::robot::Profile) -> LogResult<()> {
        let view = ArmView::new(profile, self.nib_width_m).map_err(|e| log_err(&self.path, e))?;
        self.cdr.begin().string(&profile.urdf_text);
        self.put(Topic::RobotDescription, 0)?;
        let stamp = self.stamp(0);
        view.encode_static(&mut self.cdr, stamp);
        self.put(Topic::TfStatic, 0)?;
        self.view = Some(Box::new(view));
        Ok(())
    }

    /// `/tf` (and the ink marker) at a network step, from the follower's angles `theta`.
    fn show_pose(&mut self, t_ns: u64, theta: &[f64]) -> LogResult<()> {
        let stamp = self.stamp(t_ns);
        let Some(view) = self.view.as_mut() else {
            return Ok(());
        };
        if !view.due(t_ns) {
            return Ok(());
        }
        view.encode_moving(&mut self.cdr, stamp, theta)
            .map_err(|e| log_err(&self.path, e))?;
        self.put(Topic::Tf, t_ns)?;
        let inked = self
            .view
            .as_mut()
            .is_some_and(|v| v.encode_ink(&mut self.cdr, stamp));
        if inked {
            self.put(Topic::InkMarker, t_ns)?;
        }
        // a log with a nib (the simulator's) draws its force; a plan or the arm's log has none
        if self.channels[Topic::NibWrench as usize].is_some() {
            if let Some(view) = self.view.as_ref() {
                view.encode_force(&mut self.cdr, stamp);
                self.put(Topic::NibForceMarker, t_ns)?;
            }
        }
        Ok(())
    }

    /// Closes the chunk if a second of log time has passed since the last flush, so that a
    /// killed run keeps everything up to it.
    pub fn maybe_flush(&mut self, t_ns: u64) -> LogResult<()> {
        if t_ns >= self.last_flush_ns + 1_000_000_000 {
            self.writer
                .flush()
                .map_err(|e| log_err(&self.path, with_causes(&e)))?;
            self.last_flush_ns = t_ns;
        }
        Ok(())
    }

    /// Writes the summary and indexes and closes the file.
    pub fn finish(mut self) -> LogResult<PathBuf> {
        // the ink laid since the last network step
        let (t_ns, stamp) = (self.last_t_ns, self.stamp(self.last_t_ns));
        if self
            .view
            .as_mut()
            .is_some_and(|v| v.encode_ink(&mut self.cdr, stamp))
        {
            self.put(Topic::InkMarker, t_ns)?;
        }
        self.writer
            .finish()
            .map_err(|e| log_err(&self.path, with_causes(&e)))?;
        Ok(self.path)
    }
}
