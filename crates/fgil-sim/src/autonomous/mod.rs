//! Autonomous writing: the follower alone, driven by the hierarchical runtime (an upper layer
//! from a direct-teaching record, the network every 20 ms, the PID, the hybrid controller
//! every 2 ms) or by playback of the record (angles as position commands, no force control).
//!
//! Per tick `k`: encoders → observers; every 10th tick the NN step; the controller with the
//! held command; the plant and the nib contact; the log. The same
//! [`fgil_core::runtime::NnRuntime`] and [`fgil_core::blocks::controller::HybridController`] run on hardware; only the plant and the clock differ. A fault of the
//! runtime (non-finite network output, joint limit) brakes the arm to a stop, is logged on
//! `/runtime/event`, and ends the run after the settings' brake time. The run is assembled
//! by [`fgil_core::session::Session`], as on hardware.

use crate::error::SimResult;
use crate::run_parts::RunParts;
use fgil_core::runtime::UpperLayer;
use fgil_core::schedule::SimClock;
use fgil_log::TrialLog;

use std::sync::atomic::AtomicBool;

pub(crate) mod setup;
pub(crate) mod spec;

pub use setup::{setup_plant, setup_plant_as, ArmTruth};
pub use spec::{
    driver_label, AutoOutcome, AutoSpec, AutoSummary, Driver, OodChannel, OodSummary, RunVariation,
    TickTiming,
};

/// Runs `spec` into `log` (`None`: an evaluation rollout, no log, the same metrics). The
/// network was loaded and checked by the caller, so a wrong model never starts the run.
///
/// `upper_layer` replaces the record as the source of the chunks (a planner, a Python model);
/// the record still gives the start pose and the reference of the metrics.
pub fn run_autonomous(
    spec: &AutoSpec,
    upper_layer: Option<&mut dyn UpperLayer>,
    mut log: Option<&mut TrialLog>,
    stop: &AtomicBool,
) -> SimResult<AutoOutcome> {
    let mut rollout = RunParts::new(spec)?;
    if let Some(log) = log.as_deref_mut() {
        log.event(
            0,
            &format!("start: {}", driver_label(&spec.driver, &spec.settings)),
        )?;
    }
    let ticks = rollout.total_ticks;
    let upper_layer = upper_layer.map(|u| u as &mut dyn UpperLayer); // a shorter reborrow
    let mut lane = rollout.lane(&spec.upper, upper_layer, log, spec.log_timing);
    let end = lane.looped.run(
        lane.plant,
        &mut lane.drive,
        &mut lane.sink,
        &mut SimClock::default(),
        ticks,
        lane.brake_ticks,
        stop,
    )?;
    let gathered = lane.sink.gathered();
    Ok(rollout.conclude(end, gathered))
}
