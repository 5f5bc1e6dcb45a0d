#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test

use super::*;
use fgil_core::blocks::{Discretization, PseudoDifferentiator};

/// A matrix with known eigenvalues (a complex pair of modulus 1.3 at 0.4 rad per step, and
/// real ones), mixed by a similarity and scaled over twelve orders of magnitude.
#[test]
fn spectral_radius_of_a_badly_scaled_matrix() {
    let n = 6;
    let mut core = DMatrix::<f64>::zeros(n, n);
    core[(0, 0)] = 0.5;
    core[(1, 1)] = -0.9;
    let (r, th) = (1.3_f64, 0.4_f64);
    core[(2, 2)] = r * th.cos();
    core[(2, 3)] = -r * th.sin();
    core[(3, 2)] = r * th.sin();
    core[(3, 3)] = r * th.cos();
    core[(4, 4)] = 0.1;
    core[(5, 5)] = 0.99;
    let s = DMatrix::from_fn(n, n, |i, j| {
        ((i * 7 + j * 3) as f64 * 0.7).sin() + if i == j { 2.0 } else { 0.0 }
    });
    let d = DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| 10f64.powi(2 * i as i32 - 6)));
    let a = &d * &s * core * s.clone().try_inverse().unwrap() * d.clone().try_inverse().unwrap();
    let dt = 0.02;
    let (rho, f) = spectral_radius(&a, dt);
    assert!((rho - 1.3).abs() < 1e-8, "ρ {rho}");
    assert!(
        (f - 0.4 / (2.0 * std::f64::consts::PI * dt)).abs() < 1e-6,
        "f {f}"
    );
}

/// A step where only the network's prediction responds to its upper input, `∂θ̂/∂θ^u = s·I`:
/// the PID's loop through the prediction is scalar per axis, its eigenvalues known.
fn prediction_only_step(s: f64, d: usize) -> LiftedStep {
    let nz = 2;
    let mut net_upper = DMatrix::zeros(6 * d, 2 * d);
    for j in 0..d {
        net_upper[(j, j)] = s;
    }
    LiftedStep {
        observe: DMatrix::zeros(3 * d, nz),
        free: DMatrix::identity(nz, nz) * 0.5,
        from_command: DMatrix::zeros(nz, 3 * d),
        net_state: DMatrix::zeros(6 * d, 3 * d),
        net_upper,
    }
}

fn form(kp: f64, ki: f64, kd: f64) -> PidForm {
    let dt = 0.02;
    PidForm {
        gains: NnPidGains::new(kp, ki, kd),
        feedback: Default::default(),
        dt_secs: dt,
        derivative: PseudoDifferentiator::from_hz(0.3, dt, Discretization::Tustin)
            .unwrap()
            .section()
            .coeffs(),
    }
}

#[test]
fn the_proportional_loop_through_the_prediction_flips_at_one_over_s() {
    // θ̂_{k+1} = s·u_k = −s·Kp·θ̂_k: eigenvalue −s·Kp per axis; the others are the plant's
    // (0.5) and the pseudo-derivative's pole (−d1 = 0.963 at 0.3 Hz), which nothing here feeds
    let step = prediction_only_step(0.4, 3);
    for kp in [1.0, 2.0, 2.5, 3.0, 4.0] {
        let f0 = form(kp, 0.0, 0.0);
        let (rho, f) = spectral_radius(&step.closed_loop(Some(&f0)), 0.02);
        let want = (0.4 * kp).max(-f0.derivative.d1);
        assert!((rho - want).abs() < 1e-9, "Kp {kp}: ρ {rho}, want {want}");
        if 0.4 * kp > -f0.derivative.d1 {
            assert!(
                (f - 25.0).abs() < 1e-9,
                "a sign flip every step is 25 Hz, got {f}"
            );
        }
    }
}

#[test]
fn the_integral_is_the_trapezoid_of_the_prediction_error() {
    // θ̂' = s·Ki·I',  I' = I + (T/2)(e' + e),  e' = −θ̂: the scalar recursion on (θ̂, I, e)
    let (s, ki, t) = (0.5, 20.0, 0.02);
    let f0 = form(0.0, ki, 0.0);
    let a = prediction_only_step(s, 1).closed_loop(Some(&f0));
    #[rustfmt::skip]
    let m = DMatrix::from_row_slice(3, 3, &[
        -s * ki * t / 2.0, s * ki, s * ki * t / 2.0,
        -t / 2.0,          1.0,    t / 2.0,
        -1.0,              0.0,    0.0,
    ]);
    let (want, _) = spectral_radius(&m, t);
    let (got, _) = spectral_radius(&a, t);
    let want = want.max(-f0.derivative.d1);
    assert!((got - want).abs() < 1e-9, "ρ {got}, want {want}");
}

#[test]
fn balancing_keeps_the_eigenvalues_and_sharpens_them() {
    // similar (by diag(1, 1e-8, 1e-14)) to [[1,1,0],[1,2,1],[0,1,3]]: eigenvalues 2 and 2 ± √3
    let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e8, 0.0, 1e-8, 2.0, 1e6, 0.0, 1e-6, 3.0]);
    let exact = [2.0 - 3f64.sqrt(), 2.0, 2.0 + 3f64.sqrt()];
    let mut b = a.clone();
    balance(&mut b);
    let sorted = |m: &DMatrix<f64>| {
        let mut e: Vec<f64> = m.complex_eigenvalues().iter().map(|z| z.re).collect();
        e.sort_by(f64::total_cmp);
        e
    };
    let err = |e: Vec<f64>| {
        e.iter()
            .zip(&exact)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let (ea, eb) = (err(sorted(&a)), err(sorted(&b)));
    assert!(eb < 1e-12, "balanced: off by {eb:.1e}");
    assert!(eb < ea, "balanced {eb:.1e} vs unbalanced {ea:.1e}");
}
