//! What a direct teaching records of each tick of the control loop: the follower's log (the
//! same topics and order as the trial loop wrote) and the trial's summary.

use crate::error::{SimError, SimResult};
use crate::log::{Topic, TrialLog};
use crate::scene::{rfob_normal, TrialSummary, DT_SECS};
use crate::sim_plant::SimArmPlant;
use fgil_core::blocks::controller::CRANE_X7_AXES;
use fgil_core::control_loop::{LoopSink, Tick, TickRecord};
use fgil_core::robot::Robot;

/// The log and the summary of one direct teaching.
pub(crate) struct TeachSink<'a> {
    pub(crate) log: &'a mut TrialLog,
    pub(crate) log_timing: bool,
    pub(crate) summary: TrialSummary,
    pub(crate) robot: &'a Robot,
    /// Sums of the RFOB's and the true normal force over steady contact [N].
    pub(crate) est_sum_n: f64,
    pub(crate) true_sum_n: f64,
}

impl LoopSink<SimArmPlant> for TeachSink<'_> {
    fn event(&mut self, tick: Tick, text: &str) -> SimResult<()> {
        self.log.event(tick.t_ns, text)
    }

    fn record(&mut self, rec: &TickRecord<'_>, plant: &SimArmPlant) -> SimResult<()> {
        let t_ns = rec.tick.t_ns;
        let topics = (Topic::FollowerJoints, Topic::FollowerTauRef);
        self.log.arm(
            topics,
            t_ns,
            &CRANE_X7_AXES,
            &rec.state,
            plant.bodies.applied_torques(),
        )?;
        let nib = plant
            .nib
            .as_ref()
            .ok_or_else(|| SimError::Config("the plant has not advanced".into()))?;
        self.log.nib(t_ns, &nib.pose, &nib.contact)?;
        self.summary.ink_ticks += u64::from(nib.contact.inking);
        if self.log_timing {
            self.log
                .timing(t_ns, rec.tick.k, rec.compute_secs, DT_SECS)?;
        }
        self.log.maybe_flush(t_ns)?;
        // Steady pressing: how well the RFOB sees the normal force (the SVD allocates; it runs
        // here, after the tick).
        if nib.contact.normal_n > 0.5 && nib.v.norm() < 2e-3 {
            self.est_sum_n += rfob_normal(self.robot, rec.state.theta_rad, rec.state.tau_res_nm)?;
            self.true_sum_n += nib.contact.normal_n;
            self.summary.steady_ticks += 1;
        }
        self.summary.peak_normal_n = self.summary.peak_normal_n.max(nib.contact.normal_n);
        self.summary.ticks += 1;
        Ok(())
    }
}
