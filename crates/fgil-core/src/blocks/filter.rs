//! First-order discrete-time filters: pseudo-differentiator, low-pass, trapezoidal integrator.
//!
//! Every filter here is one first-order section, the discretization of a continuous
//!
//! ```text
//! H(s) = (b1·s + b0) / (s + a0)
//! ```
//!
//! by a substitution `s → f(z)` with sample period `T = dt_secs` (see [`Discretization`]),
//! which yields the difference equation
//!
//! ```text
//! y_k = −d1·y_{k−1} + n0·x_k + n1·x_{k−1}
//! ```
//!
//! with the coefficients of [`FirstOrderCoeffs`]. The state is `(x_{k−1}, y_{k−1})`.

use crate::error::{check_finite, CoreError, Result};
use std::f64::consts::PI;
use std::marker::PhantomData;

/// How a continuous transfer function is mapped to discrete time.
///
/// The default, [`Discretization::Tustin`], keeps a stable filter stable and matches the
/// continuous response within 1 % up to about a tenth of the sampling rate. The two Euler
/// maps are there to reproduce existing controllers: [`Discretization::ForwardEuler`] is the
/// form of the lab's public CRANE-X7 code (`ω_k = g(θ_k − θ̃_{k−1}), θ̃_k = θ̃_{k−1} + Tω_k`,
/// see `shared/crane_x7/NOTES.md` §3.4), [`Discretization::BackwardEuler`] that of the 2024 one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretization {
    /// Bilinear map `s = (2/T)(z − 1)/(z + 1)`.
    #[default]
    Tustin,
    /// `s = (1 − z⁻¹)/T`.
    BackwardEuler,
    /// `s = (z − 1)/T`; stable only while `a0·T < 2`.
    ForwardEuler,
}

/// Coefficients of `y_k = −d1·y_{k−1} + n0·x_k + n1·x_{k−1}` (already divided by `d0`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstOrderCoeffs {
    /// Gain on `x_k`.
    pub n0: f64,
    /// Gain on `x_{k−1}`.
    pub n1: f64,
    /// Gain on `y_{k−1}`, negated.
    pub d1: f64,
}

impl FirstOrderCoeffs {
    /// Discretizes `H(s) = (b1·s + b0)/(s + a0)` with period `dt_secs`.
    pub fn discretize(b1: f64, b0: f64, a0: f64, dt_secs: f64, method: Discretization) -> Self {
        // Each map turns H into (N0 + N1 z⁻¹)/(D0 + D1 z⁻¹); derivation in the module docs.
        let (nn0, nn1, dd0, dd1) = match method {
            Discretization::Tustin => {
                let c = 2.0 / dt_secs;
                (b1 * c + b0, b0 - b1 * c, c + a0, a0 - c)
            }
            Discretization::BackwardEuler => {
                let c = 1.0 / dt_secs;
                (b1 * c + b0, -b1 * c, c + a0, -c)
            }
            Discretization::ForwardEuler => {
                let c = 1.0 / dt_secs;
                (b1 * c, b0 - b1 * c, c, a0 - c)
            }
        };
        Self {
            n0: nn0 / dd0,
            n1: nn1 / dd0,
            d1: dd1 / dd0,
        }
    }

    /// The discrete frequency response `H(e^{jωT})` at `omega_rad_s`, as (re, im).
    pub fn frequency_response(&self, omega_rad_s: f64, dt_secs: f64) -> (f64, f64) {
        let (s, c) = (omega_rad_s * dt_secs).sin_cos();
        // z⁻¹ = cos − j sin
        let num = (self.n0 + self.n1 * c, -self.n1 * s);
        let den = (1.0 + self.d1 * c, -self.d1 * s);
        complex_div(num, den)
    }
}

/// Divides two complex numbers given as (re, im).
pub fn complex_div(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let d = b.0 * b.0 + b.1 * b.1;
    ((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
}

/// One first-order section with its state; the common engine of the filters below.
#[derive(Debug, Clone)]
pub struct FirstOrder {
    name: &'static str,
    coeffs: FirstOrderCoeffs,
    x_prev: f64,
    y_prev: f64,
    primed: bool,
}

impl FirstOrder {
    fn new(name: &'static str, coeffs: FirstOrderCoeffs) -> Self {
        Self {
            name,
            coeffs,
            x_prev: 0.0,
            y_prev: 0.0,
            primed: false,
        }
    }

    /// The coefficients in use.
    pub fn coeffs(&self) -> FirstOrderCoeffs {
        self.coeffs
    }

    /// Clears the state: the next sample is treated as the first.
    pub fn reset(&mut self) {
        self.x_prev = 0.0;
        self.y_prev = 0.0;
        self.primed = false;
    }

    /// Sets the state as if the input had been `x` and the output `y` forever.
    pub fn reset_to(&mut self, x: f64, y: f64) {
        self.x_prev = x;
        self.y_prev = y;
        self.primed = true;
    }

    /// Advances one sample: `y_k = −d1·y_{k−1} + n0·x_k + n1·x_{k−1}`.
    ///
    /// A non-finite `x` is refused and leaves the state unchanged.
    #[inline]
    pub fn step(&mut self, x: f64) -> Result<f64> {
        self.step_channel(x, 0)
    }

    /// [`Self::step`], naming `channel` in the error of a non-finite sample.
    #[inline]
    pub fn step_channel(&mut self, x: f64, channel: usize) -> Result<f64> {
        check_finite(self.name, "input", channel, x)?;
        let c = self.coeffs;
        let y = -c.d1 * self.y_prev + c.n0 * x + c.n1 * self.x_prev;
        self.x_prev = x;
        self.y_prev = y;
        self.primed = true;
        Ok(y)
    }

    /// Whether a sample has been seen since construction or [`reset`](Self::reset).
    pub fn is_primed(&self) -> bool {
        self.primed
    }

    /// Last output `y_{k−1}`.
    pub fn output(&self) -> f64 {
        self.y_prev
    }
}

fn check_positive(block: &'static str, name: &'static str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(CoreError::InvalidParameter {
            block,
            name,
            value,
            why: "must be finite and > 0",
        })
    }
}

/// Pseudo-differentiator `H(s) = g·s/(s + g)`: a derivative band-limited at `g` rad/s.
///
/// Difference equation (Tustin, `c = 2/T`): `y_k = ((c − g)y_{k−1} + g·c(x_k − x_{k−1}))/(c + g)`.
/// Choosing `g`: it is the bandwidth of the velocity estimate. Higher `g` lags less and amplifies
/// encoder quantization more (noise gain ≈ `g·Δθ`); the lab's CRANE-X7 code uses 15–20 rad/s
/// for velocity at 500 Hz, the paper 0.3 Hz (1.885 rad/s) for the PID's `u̇` at 50 Hz.
///
/// The first sample primes the state (`x_{−1} = x_0`), so a constant offset gives zero output
/// rather than an impulse.
pub type PseudoDifferentiator = FirstOrderFilter<Derivative>;

/// First-order low-pass `H(s) = g/(s + g)`, unit DC gain.
///
/// Difference equation (Tustin, `c = 2/T`): `y_k = ((c − g)y_{k−1} + g(x_k + x_{k−1}))/(c + g)`.
/// The first sample primes the state to steady state at that value (no start-up transient).
pub type LowPass = FirstOrderFilter<LowPassKind>;

/// What tells the first-order filters apart: the numerator of `H(s) = (b₁s + b₀)/(s + g)` and
/// the steady-state output the first sample primes to.
pub trait FirstOrderKind {
    /// The block's name in errors.
    const NAME: &'static str;
    /// `(b₁, b₀)` for cutoff `g` [rad/s].
    fn numerator(g: f64) -> (f64, f64);
    /// The output at steady state under a constant input `x`.
    fn steady_output(x: f64) -> f64;
}

/// The kind of [`PseudoDifferentiator`].
#[derive(Debug, Clone, Copy)]
pub enum Derivative {}

impl FirstOrderKind for Derivative {
    const NAME: &'static str = "PseudoDifferentiator";
    fn numerator(g: f64) -> (f64, f64) {
        (g, 0.0)
    }
    fn steady_output(_x: f64) -> f64 {
        0.0
    }
}

/// The kind of [`LowPass`].
#[derive(Debug, Clone, Copy)]
pub enum LowPassKind {}

impl FirstOrderKind for LowPassKind {
    const NAME: &'static str = "LowPass";
    fn numerator(g: f64) -> (f64, f64) {
        (0.0, g)
    }
    fn steady_output(x: f64) -> f64 {
        x
    }
}

/// A first-order section of kind `K` ([`LowPass`], [`PseudoDifferentiator`]), primed by its
/// first finite sample.
#[derive(Debug, Clone)]
pub struct FirstOrderFilter<K> {
    inner: FirstOrder,
    kind: PhantomData<K>,
}

impl<K: FirstOrderKind> FirstOrderFilter<K> {
    /// Builds the filter with cutoff `cutoff_rad_s` [rad/s] and period `dt_secs` [s].
    pub fn new(cutoff_rad_s: f64, dt_secs: f64, method: Discretization) -> Result<Self> {
        check_positive(K::NAME, "cutoff_rad_s", cutoff_rad_s)?;
        check_positive(K::NAME, "dt_secs", dt_secs)?;
        let g = cutoff_rad_s;
        let (b1, b0) = K::numerator(g);
        let coeffs = FirstOrderCoeffs::discretize(b1, b0, g, dt_secs, method);
        Ok(Self {
            inner: FirstOrder::new(K::NAME, coeffs),
            kind: PhantomData,
        })
    }

    /// Same, with the cutoff in hertz (`g = 2π·cutoff_hz`).
    pub fn from_hz(cutoff_hz: f64, dt_secs: f64, method: Discretization) -> Result<Self> {
        check_positive(K::NAME, "cutoff_hz", cutoff_hz)?;
        Self::new(2.0 * PI * cutoff_hz, dt_secs, method)
    }

    /// Advances one sample; returns the filtered value (the derivative estimate).
    #[inline]
    pub fn step(&mut self, x: f64) -> Result<f64> {
        self.step_channel(x, 0)
    }

    /// [`Self::step`], naming `channel` in the error of a non-finite sample.
    #[inline]
    pub fn step_channel(&mut self, x: f64, channel: usize) -> Result<f64> {
        if !self.inner.is_primed() && x.is_finite() {
            self.inner.reset_to(x, K::steady_output(x));
        }
        self.inner.step_channel(x, channel)
    }

    /// Clears the state.
    pub fn reset(&mut self) {
        self.inner.reset();
    }

    /// Starts from steady state at the input `x`.
    pub fn reset_to(&mut self, x: f64) {
        self.inner.reset_to(x, K::steady_output(x));
    }

    /// The underlying first-order section.
    pub fn section(&self) -> &FirstOrder {
        &self.inner
    }
}

/// Trapezoidal integrator `I_k = I_{k−1} + (T/2)(x_k + x_{k−1})`, i.e. Tustin's `1/s`.
///
/// It starts from `I = 0` with `x_{−1} = 0`, so it is exact on any ramp that starts at 0
/// at `k = −1`; on a general piecewise-linear input it is exact at the samples.
#[derive(Debug, Clone)]
pub struct TrapezoidalIntegrator {
    dt_secs: f64,
    x_prev: f64,
    value: f64,
}

impl TrapezoidalIntegrator {
    /// Builds an integrator with period `dt_secs`.
    pub fn new(dt_secs: f64) -> Result<Self> {
        check_positive("TrapezoidalIntegrator", "dt_secs", dt_secs)?;
        Ok(Self {
            dt_secs,
            x_prev: 0.0,
            value: 0.0,
        })
    }

    /// Advances one sample and returns `I_k`.
    #[inline]
    pub fn step(&mut self, x: f64) -> Result<f64> {
        self.step_channel(x, 0)
    }

    /// [`Self::step`], naming `channel` in the error of a non-finite sample.
    #[inline]
    pub fn step_channel(&mut self, x: f64, channel: usize) -> Result<f64> {
        check_finite("TrapezoidalIntegrator", "input", channel, x)?;
        self.value += 0.5 * self.dt_secs * (x + self.x_prev);
        self.x_prev = x;
        Ok(self.value)
    }

    /// Current integral.
    pub fn value(&self) -> f64 {
        self.value
    }

    /// Sets `I = 0`, `x_{−1} = 0`.
    pub fn reset(&mut self) {
        self.x_prev = 0.0;
        self.value = 0.0;
    }
}

#[cfg(test)]
mod tests;
