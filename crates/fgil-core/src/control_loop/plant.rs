//! What a control loop drives.

use crate::error::CoreError;

/// One control tick: index `k`, and its time `k · T` in nanoseconds and seconds (computed from
/// `k`, never accumulated, so that tick times are exact and identical on every plant).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tick {
    /// Tick index.
    pub k: u64,
    /// `k · T` [ns].
    pub t_ns: u64,
    /// `k · T` [s].
    pub t_secs: f64,
}

/// The follower: the arm that writes (the only arm outside teleoperation).
pub const FOLLOWER: usize = 0;
/// The leader of bilateral teleoperation, which the operator moves.
pub const LEADER: usize = 1;

/// The robot arm(s) the loop reads and commands once per tick, in the order `read` (each arm)
/// → (controller) → `write` (each arm) → `advance`; `arm` is [`FOLLOWER`] or [`LEADER`]. A simulator steps its physics in `advance`; a real arm's driver
/// reads and writes its bus in `read` and `write` and has nothing to do in `advance` (its
/// clock waits). Errors are the plant's own (a communication error, a non-finite state).
pub trait Plant {
    /// The error of this plant; core errors (of the observers, the controller) convert into it.
    type Error: From<CoreError>;
    /// Encoder angles of `arm` at `tick` into `theta_rad` (one per axis) [rad].
    fn read(&mut self, arm: usize, tick: Tick, theta_rad: &mut [f64]) -> Result<(), Self::Error>;
    /// Applies the joint torque references of `arm` at `tick` [N·m].
    fn write(&mut self, arm: usize, tick: Tick, tau_ref_nm: &[f64]) -> Result<(), Self::Error>;
    /// Lets one control period pass.
    fn advance(&mut self, tick: Tick) -> Result<(), Self::Error>;

    /// What the hardware reported since the last tick that ends the run (a servo's error flag,
    /// a link that failed): the loop logs it, calls [`Plant::halt`] and stops. Polled once per
    /// tick after `read`; a simulator reports nothing.
    fn fault(&mut self) -> Option<PlantFault> {
        None
    }

    /// Stops driving the actuators safely when a run ends early (a plant fault, an error, an
    /// interrupt): a real arm brakes, then turns its torque off. Called once, best effort; a
    /// simulator has nothing to do.
    fn halt(&mut self) -> Result<(), Self::Error> {
        Ok(())
    }
}

/// A fault a plant reports (copyable: the tick path does not allocate).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PlantFault {
    /// An actuator's own error (e.g. a servo's overload or overheating flag): axis and the
    /// hardware's error code.
    Actuator {
        /// Axis.
        axis: usize,
        /// The actuator's error code.
        code: u8,
    },
    /// The link to the hardware failed (no answer, a corrupted packet, a missed deadline).
    Communication {
        /// Axis concerned, if one.
        axis: Option<usize>,
    },
    /// An axis left its joint limits (the driver's own check, not only the runtime's).
    JointLimit {
        /// Axis.
        axis: usize,
    },
    /// The loop missed its deadline too many times in a row.
    Deadline {
        /// Consecutive late ticks.
        late_ticks: u32,
    },
}

impl std::fmt::Display for PlantFault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PlantFault::Actuator { axis, code } => {
                write!(f, "axis {axis}: the actuator reports error {code:#04x}")
            }
            PlantFault::Communication { axis: Some(a) } => {
                write!(f, "axis {a}: the link to the hardware failed")
            }
            PlantFault::Communication { axis: None } => {
                write!(f, "the link to the hardware failed")
            }
            PlantFault::JointLimit { axis } => write!(f, "axis {axis} is outside its joint limits"),
            PlantFault::Deadline { late_ticks } => {
                write!(f, "{late_ticks} ticks in a row missed their deadline")
            }
        }
    }
}
