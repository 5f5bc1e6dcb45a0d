//! The out-of-distribution guard: every network input against the training statistics.
//!
//! Per NN step, per input channel `i`: `z_i = |x_i − μ_i| / σ_i` with the mean and std stored in
//! the weight file (for a held channel σ is its physical floor, so a held hand that moves more
//! than a few encoder counts is flagged even though the network ignores it). A channel is *out*
//! while `z_i > threshold_sigma`; the guard counts the steps each channel spends out and its
//! largest `z`, and reports the channel that left the range first in a step (for one event per
//! excursion, not one per step). A warning by default; `fault` makes it a runtime fault, raised
//! only on a channel the network sees. A held channel is reported per channel but neither
//! faulted on nor counted in the steps out of distribution: the network never sees it (the
//! hand's target at 6.5 σ on every taught case was half of all flagged steps, issue 26).
//!
//! Why: the closed loop failed because the hand's reaction torque reached ~116 σ of training
//! (issue 9); with this guard that is one line of a run's summary.

use crate::error::{CoreError, Result};
use crate::nn::Normalization;

/// Settings of the guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OodParams {
    /// A channel is out of distribution beyond this many training standard deviations.
    pub threshold_sigma: f64,
    /// Latch a fault (brake to a stop) on the first excursion instead of warning.
    pub fault: bool,
}

impl OodParams {
    /// The default threshold [training σ]: far beyond the tails a network was fitted on (a
    /// Gaussian channel exceeds 6 σ once in ~5e8 samples), well below the ~100 σ that
    /// saturated the first release's network.
    pub const DEFAULT_SIGMA: f64 = 6.0;
}

impl Default for OodParams {
    fn default() -> Self {
        Self {
            threshold_sigma: Self::DEFAULT_SIGMA,
            fault: false,
        }
    }
}

impl OodParams {
    /// Refuses a threshold that is not a positive, finite number of σ.
    pub fn validate(&self) -> Result<()> {
        if self.threshold_sigma.is_finite() && self.threshold_sigma > 0.0 {
            Ok(())
        } else {
            Err(CoreError::InvalidParameter {
                block: "OodGuard",
                name: "threshold_sigma",
                value: self.threshold_sigma,
                why: "must be a positive, finite number of training σ",
            })
        }
    }
}

/// The guard's state: preallocated, no allocation per step.
#[derive(Debug, Clone)]
pub struct OodGuard {
    params: OodParams,
    mean: Vec<f64>,
    inv_std: Vec<f64>,
    held: Vec<bool>,
    out: Vec<bool>,
    channel_steps: Vec<u64>,
    max_sigma: Vec<f64>,
    steps: u64,
    steps_flagged: u64,
    entered: Option<(usize, f64)>,
    entered_free: Option<(usize, f64)>,
}

impl OodGuard {
    /// A guard over the inputs of `norm`; `held_inputs` are counted and reported but never
    /// fault (the network does not see them).
    pub fn new(params: OodParams, norm: &Normalization, held_inputs: &[usize]) -> Self {
        let n = norm.input_mean.len();
        let mut held = vec![false; n];
        held_inputs
            .iter()
            .filter(|&&i| i < n)
            .for_each(|&i| held[i] = true);
        Self {
            params,
            held,
            entered_free: None,
            mean: norm.input_mean.iter().map(|&m| f64::from(m)).collect(),
            inv_std: norm.input_std.iter().map(|&s| 1.0 / f64::from(s)).collect(),
            out: vec![false; n],
            channel_steps: vec![0; n],
            max_sigma: vec![0.0; n],
            steps: 0,
            steps_flagged: 0,
            entered: None,
        }
    }

    /// Checks one network input; returns the channel the network sees that newly left the
    /// range this step (the one furthest out), which is what a fault is raised on.
    pub fn check(&mut self, x: &[f32]) -> Option<(usize, f64)> {
        self.steps += 1;
        self.clear_entered();
        let mut any = false;
        for (i, &v) in x.iter().enumerate() {
            let z = (f64::from(v) - self.mean[i]).abs() * self.inv_std[i];
            self.max_sigma[i] = self.max_sigma[i].max(z);
            let out = z > self.params.threshold_sigma;
            if out {
                self.channel_steps[i] += 1;
                if !self.out[i] {
                    let worse = |e: Option<(usize, f64)>| e.is_none_or(|(_, zz)| z > zz);
                    if worse(self.entered) {
                        self.entered = Some((i, z));
                    }
                    if !self.held[i] && worse(self.entered_free) {
                        self.entered_free = Some((i, z));
                    }
                }
            }
            self.out[i] = out;
            any |= out && !self.held[i]; // a held channel is reported, not counted
        }
        self.steps_flagged += u64::from(any);
        self.entered_free
    }

    /// Forgets the last step's report (a step that did not check, e.g. after a fault).
    pub fn clear_entered(&mut self) {
        self.entered = None;
        self.entered_free = None;
    }

    /// The channel that newly left the range in the last step (held or not), with its `z`.
    pub fn entered(&self) -> Option<(usize, f64)> {
        self.entered
    }

    /// Settings.
    pub fn params(&self) -> OodParams {
        self.params
    }

    /// Steps checked, and of those the steps with some channel the network sees out.
    pub fn steps(&self) -> (u64, u64) {
        (self.steps, self.steps_flagged)
    }

    /// Per channel: steps spent out, and the largest `z` seen.
    pub fn per_channel(&self) -> (&[u64], &[f64]) {
        (&self.channel_steps, &self.max_sigma)
    }

    /// Forgets everything seen.
    pub fn reset(&mut self) {
        self.out.fill(false);
        self.channel_steps.fill(0);
        self.max_sigma.fill(0.0);
        self.steps = 0;
        self.steps_flagged = 0;
        self.clear_entered();
    }
}
