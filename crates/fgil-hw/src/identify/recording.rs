//! What an excitation recorded: the input of the fit and of the calibration's check.

/// What the arm did during an excitation, one row per 2 ms period.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Recording {
    /// The period [s].
    pub dt_secs: f64,
    /// Measured angles [rad].
    pub theta_rad: Vec<Vec<f64>>,
    /// The torques commanded, as the servos' goal currents times the nominal constants [N·m].
    pub tau_cmd_nm: Vec<Vec<f64>>,
}
