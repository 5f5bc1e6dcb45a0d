//! One MCAP file per run: ROS 2 messages (ros2msg + cdr), lz4 chunks, chunk and message
//! indexes, flushed at least every second of simulated time. Topics: `docs/logs.md`.

use crate::cdr::{schemas, Cdr};
use crate::error::{LogError, LogResult};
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

    /// How often the topic is written.
    pub fn rate(self) -> Rate {
        match self {
            Topic::Ink | Topic::Event => Rate::Sparse,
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
            Topic::Event => "std_msgs/msg/String",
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

/// An open MCAP log.
pub struct TrialLog {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    channels: [u16; Topic::ALL.len()],
    sequence: [u32; Topic::ALL.len()],
    cdr: Cdr,
    last_flush_ns: u64,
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
    /// Creates `path` (its directory must exist and be writable) with every channel.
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
        let mut schema_ids = BTreeMap::new();
        for (name, text) in schemas() {
            let id = writer
                .add_schema(name, "ros2msg", text.as_bytes())
                .map_err(|e| log_err(path, with_causes(&e)))?;
            schema_ids.insert(name, id);
        }
        let mut channels = [0u16; Topic::ALL.len()];
        for (i, t) in Topic::ALL.iter().enumerate() {
            let meta = BTreeMap::from([("meaning".to_string(), t.meaning().to_string())]);
            channels[i] = writer
                .add_channel(schema_ids[t.schema()], t.name(), "cdr", &meta)
                .map_err(|e| log_err(path, with_causes(&e)))?;
        }
        writer
            .write_metadata(&mcap::records::Metadata {
                name: "fgil".into(),
                metadata: metadata.clone(),
            })
            .map_err(|e| log_err(path, with_causes(&e)))?;
        Ok(Self {
            writer,
            path: path.to_path_buf(),
            channels,
            sequence: [0; Topic::ALL.len()],
            cdr: Cdr::default(),
            last_flush_ns: 0,
        })
    }

    fn put(&mut self, topic: Topic, t_ns: u64) -> LogResult<()> {
        let i = topic as usize; // discriminants follow Topic::ALL, the channel order
        let header = MessageHeader {
            channel_id: self.channels[i],
            sequence: self.sequence[i],
            log_time: t_ns,
            publish_time: t_ns,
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
        self.cdr
            .begin()
            .header(t_ns, "")
            .strings(names)
            .f64s(pos)
            .f64s(vel)
            .f64s(effort);
        self.put(topic, t_ns)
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
            .header(t_ns, "world")
            .f64_fields(&f)
            .f64_fields(&[0.0; 3]);
        self.put(Topic::NibWrench, t_ns)
    }

    /// The nib pose: position and quaternion (x, y, z, w).
    pub fn pose(&mut self, t_ns: u64, p: [f64; 3], q_xyzw: [f64; 4]) -> LogResult<()> {
        self.cdr
            .begin()
            .header(t_ns, "world")
            .f64_fields(&p)
            .f64_fields(&q_xyzw);
        self.put(Topic::NibPose, t_ns)
    }

    /// An ink sample.
    pub fn ink(&mut self, t_ns: u64, p: [f64; 3]) -> LogResult<()> {
        self.cdr.begin().header(t_ns, "world").f64_fields(&p);
        self.put(Topic::Ink, t_ns)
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
            .time(t_ns)
            .u64(tick)
            .f64(compute_secs)
            .f64(period_secs)
            .bool(compute_secs > period_secs);
        self.put(Topic::Timing, t_ns)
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
        self.writer
            .finish()
            .map_err(|e| log_err(&self.path, with_causes(&e)))?;
        Ok(self.path)
    }
}
