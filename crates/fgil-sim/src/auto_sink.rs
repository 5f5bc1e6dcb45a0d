//! What an autonomous run records of each tick of the control loop: the MCAP log (the same
//! topics and order as before the loop moved into fgil-core), when it keeps one, and the
//! run's metrics, always (an evaluation rollout keeps no log: the metrics are the same).

use crate::autonomous::spec::AutoSummary;
use crate::error::{SimError, SimResult};
use crate::frames::world_to_board;
use crate::log_tick::log_nib_and_timing;
use crate::observation::SimObservation;

use fgil_core::control_loop::{LoopSink, Plant, Tick, TickRecord, FOLLOWER};
use fgil_core::robot::Profile;
use fgil_log::nn_step::{log_nn_step, NnStepNames};
use fgil_log::write::{Topic, TrialLog};

/// The log (if kept) and the metrics of one autonomous run.
pub(crate) struct AutoSink<'a> {
    pub(crate) log: Option<&'a mut TrialLog>,
    pub(crate) log_timing: bool,
    pub(crate) summary: &'a mut AutoSummary,
    /// Ink points in board coordinates [m].
    pub(crate) drawn: Vec<[f64; 2]>,
    /// Nib x (world) at every tick [m].
    pub(crate) nib_x: Vec<f64>,
    /// The arm's axes, its learned axes' indices and their names (the profile's).
    axes: Vec<&'a str>,
    learned_axes: Vec<usize>,
    learned: Vec<&'a str>,
    /// The network's input channel names (`block[joint]`), for the out-of-distribution events.
    input_names: Vec<String>,
}

impl<'a> AutoSink<'a> {
    pub(crate) fn new(
        log: Option<&'a mut TrialLog>,
        log_timing: bool,
        summary: &'a mut AutoSummary,
        ticks: usize,
        (profile, input_names): (&'a Profile, Vec<String>),
    ) -> Self {
        let axes = profile.joint_names();
        let learned_axes = profile.learned_axes();
        Self {
            log,
            log_timing,
            summary,
            drawn: Vec::new(),
            nib_x: Vec::with_capacity(ticks),
            learned: learned_axes.iter().map(|&i| axes[i]).collect(),
            learned_axes,
            axes,
            input_names,
        }
    }
}

impl AutoSink<'_> {
    /// What the run drew and where the nib went: the ink (board u, v) and the nib's x.
    pub(crate) fn gathered(self) -> (Vec<[f64; 2]>, Vec<f64>) {
        (self.drawn, self.nib_x)
    }
}

impl<P: Plant<Error = SimError> + SimObservation> LoopSink<P> for AutoSink<'_> {
    fn event(&mut self, tick: Tick, text: &str) -> SimResult<()> {
        match self.log.as_deref_mut() {
            Some(log) => Ok(log.event(tick.t_ns, text)?),
            None => Ok(()),
        }
    }

    fn record(&mut self, rec: &TickRecord<'_>, plant: &P) -> SimResult<()> {
        if let Some(f) = rec.new_fault {
            self.summary.fault = Some(f.to_string());
        }
        let applied = plant.applied_torques_of(FOLLOWER)?;
        if let Some(log) = self.log.as_deref_mut() {
            let names = NnStepNames {
                learned_axes: &self.learned_axes,
                learned: &self.learned,
                input_names: &self.input_names,
            };
            log_arm_and_network(log, rec, (&self.axes, applied), names)?;
        }
        let nib = plant.nib_state()?;
        if let Some(log) = self.log.as_deref_mut() {
            log_nib_and_timing(log, rec, nib, self.log_timing)?;
        }
        if nib.contact.inking {
            self.drawn.push(world_to_board(
                plant.writing_board(),
                &nib.contact.point_world_m,
            ));
            self.summary.ink_ticks += 1;
        }
        for (peak, t) in self.summary.peak_tau_nm.iter_mut().zip(applied) {
            *peak = peak.max(t.abs());
        }
        self.summary.peak_normal_n = self.summary.peak_normal_n.max(nib.contact.normal_n);
        self.nib_x.push(nib.p.x);
        self.summary.ticks += 1;
        Ok(())
    }
}

/// A tick's first records in the log: a fault that began, the arm, the NN step.
fn log_arm_and_network(
    log: &mut TrialLog,
    rec: &TickRecord<'_>,
    (axes, applied): (&[&str], &[f64]),
    names: NnStepNames<'_>,
) -> SimResult<()> {
    let t_ns = rec.tick.t_ns;
    if let Some(f) = rec.new_fault {
        log.event(t_ns, &f.to_string())?;
    }
    let topics = (Topic::FollowerJoints, Topic::FollowerTauRef);
    log.arm(topics, t_ns, axes, &rec.state, applied)?;
    match rec.nn {
        Some(view) => Ok(log_nn_step(log, t_ns, names, view)?),
        None => Ok(()),
    }
}
