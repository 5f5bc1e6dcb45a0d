//! What a demonstration (teleoperation or direct teaching) did.

/// What a trial did.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct TrialSummary {
    /// Simulated duration [s].
    pub secs: f64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks with ink.
    pub ink_ticks: u64,
    /// Largest nib normal force [N].
    pub peak_normal_n: f64,
    /// Largest |θ_l − θ_f| over the learned axes while the pen was up [rad] (teleoperation).
    pub max_free_tracking_rad: f64,
    /// Steady contact (nib speed < 2 mm/s, N > 0.5 N): mean of the RFOB's normal force mapped
    /// to the nib, `F̂ = −(Jᵀ)⁺ τ̂^res` over the arm axes, and of the true N [N].
    pub steady_rfob_normal_n: f64,
    /// Mean true normal force over the same ticks [N].
    pub steady_true_normal_n: f64,
    /// Ticks counted as steady contact.
    pub steady_ticks: u64,
    /// Teleoperation in contact: mean |τ^res_l + τ^res_f| / mean |τ^res_f| over the learned
    /// axes (0 = perfect action–reaction).
    pub action_reaction_residual: f64,
    /// Whether SIGINT stopped the run early.
    pub interrupted: bool,
    /// Why the safety supervisor stopped the demonstration, if it did.
    pub fault: Option<String>,
}
