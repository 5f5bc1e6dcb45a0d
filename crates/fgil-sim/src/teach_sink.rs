//! What a demonstration (direct teaching or bilateral teleoperation) records of each tick of
//! the control loop: the arms' log (the same topics and order as the trial loop wrote) and the
//! trial's summary.

use crate::error::{SimError, SimResult};
use crate::log_tick::log_nib_and_timing;
use crate::nib::rfob_normal;
use crate::observation::SimObservation;
use crate::operator::Target;
use crate::trial_summary::TrialSummary;
use fgil_core::blocks::controller::ArmState;
use fgil_core::control_loop::LoopEnd;
use fgil_core::control_loop::{LoopSink, Plant, Tick, TickRecord, FOLLOWER, LEADER};
use fgil_core::robot::{Profile, Robot};
use fgil_core::schedule::CONTROL_PERIOD_SECS;
use fgil_log::write::{Topic, TrialLog};

/// The log and the summary of one demonstration.
pub(crate) struct TeachSink<'a> {
    pub(crate) log: &'a mut TrialLog,
    pub(crate) log_timing: bool,
    pub(crate) summary: TrialSummary,
    pub(crate) robot: &'a Robot,
    /// The arm's axes (joint names), its learned axes and its gripper axis (the profile's).
    axes: Vec<&'a str>,
    learned: Vec<usize>,
    gripper_axis: usize,
    /// The operator's plan (whether the pen is meant to be down at each tick).
    pub(crate) targets: &'a [Target],
    /// Sums of the RFOB's and the true normal force over steady contact [N].
    pub(crate) est_sum_n: f64,
    pub(crate) true_sum_n: f64,
    /// Sums of |τ^res_l + τ^res_f| and |τ^res_f| while pressing (the action-reaction residual).
    pub(crate) ar_sum_nm: f64,
    pub(crate) ar_ref_nm: f64,
}

impl<'a> TeachSink<'a> {
    pub(crate) fn new(
        log: &'a mut TrialLog,
        log_timing: bool,
        (profile, robot): (&'a Profile, &'a Robot),
        targets: &'a [Target],
    ) -> Self {
        Self {
            log,
            log_timing,
            summary: TrialSummary::default(),
            robot,
            axes: profile.joint_names(),
            learned: profile.learned_axes(),
            gripper_axis: profile.gripper_axis(),
            targets,
            est_sum_n: 0.0,
            true_sum_n: 0.0,
            ar_sum_nm: 0.0,
            ar_ref_nm: 0.0,
        }
    }

    /// The trial's summary once the loop ended.
    pub(crate) fn finish(self, end: LoopEnd) -> TrialSummary {
        let mut summary = self.summary;
        summary.interrupted = end.interrupted;
        summary.fault = end.fault.map(|f| f.to_string());
        summary.secs = summary.ticks as f64 * CONTROL_PERIOD_SECS;
        if summary.steady_ticks > 0 {
            summary.steady_rfob_normal_n = self.est_sum_n / summary.steady_ticks as f64;
            summary.steady_true_normal_n = self.true_sum_n / summary.steady_ticks as f64;
        }
        if self.ar_ref_nm > 0.0 {
            summary.action_reaction_residual = self.ar_sum_nm / self.ar_ref_nm;
        }
        summary
    }

    /// The leader's records, and how far it and the follower part when the pen is up and free.
    fn leader(
        &mut self,
        rec: &TickRecord<'_>,
        ls: &ArmState<'_>,
        plant: &impl SimObservation,
        normal_n: f64,
    ) -> SimResult<()> {
        let topics = (Topic::LeaderJoints, Topic::LeaderTauRef);
        self.log.arm(
            topics,
            rec.tick.t_ns,
            &self.axes,
            ls,
            plant.applied_torques_of(LEADER)?,
        )?;
        let free = self
            .targets
            .get(rec.tick.k as usize)
            .is_some_and(|t| !t.pressing);
        if free && normal_n == 0.0 {
            for &i in &self.learned {
                let d = (ls.theta_rad[i] - rec.state.theta_rad[i]).abs();
                self.summary.max_free_tracking_rad = self.summary.max_free_tracking_rad.max(d);
            }
        }
        Ok(())
    }
}

impl<P: Plant<Error = SimError> + SimObservation> LoopSink<P> for TeachSink<'_> {
    fn event(&mut self, tick: Tick, text: &str) -> SimResult<()> {
        Ok(self.log.event(tick.t_ns, text)?)
    }

    fn record(&mut self, rec: &TickRecord<'_>, plant: &P) -> SimResult<()> {
        let t_ns = rec.tick.t_ns;
        if let Some(f) = rec.new_fault {
            self.log.event(t_ns, &f.to_string())?;
        }
        let topics = (Topic::FollowerJoints, Topic::FollowerTauRef);
        self.log.arm(
            topics,
            t_ns,
            &self.axes,
            &rec.state,
            plant.applied_torques_of(FOLLOWER)?,
        )?;
        let nib = plant.nib_state()?;
        if let Some((ls, _)) = rec.leader {
            self.leader(rec, &ls, plant, nib.contact.normal_n)?;
        }
        self.summary.ink_ticks += u64::from(nib.contact.inking);
        log_nib_and_timing(self.log, rec, nib, self.log_timing)?;
        if nib.contact.normal_n > 0.5 {
            if let Some((ls, _)) = rec.leader {
                for &i in &self.learned {
                    self.ar_sum_nm += (ls.tau_res_nm[i] + rec.state.tau_res_nm[i]).abs();
                    self.ar_ref_nm += rec.state.tau_res_nm[i].abs();
                }
            }
            // Steady pressing: how well the RFOB sees the normal force (the SVD allocates; it
            // runs here, after the tick).
            if nib.v.norm() < 2e-3 {
                self.est_sum_n += rfob_normal(
                    self.robot,
                    self.gripper_axis,
                    rec.state.theta_rad,
                    rec.state.tau_res_nm,
                )?;
                self.true_sum_n += nib.contact.normal_n;
                self.summary.steady_ticks += 1;
            }
        }
        self.summary.peak_normal_n = self.summary.peak_normal_n.max(nib.contact.normal_n);
        self.summary.ticks += 1;
        Ok(())
    }
}
