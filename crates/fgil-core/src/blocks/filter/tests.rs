use super::*;

/// Drives `step` with `sin(ωkT)`, lets the transient die, and fits `y ≈ A sin + B cos` by least
/// squares: the measured response is `A + jB`.
pub(crate) fn measure_response(
    mut step: impl FnMut(f64) -> f64,
    omega: f64,
    dt: f64,
) -> (f64, f64) {
    let settle = (20.0 / (omega * dt)).ceil() as usize + 5000;
    let n = (40.0 * std::f64::consts::PI / (omega * dt)).ceil() as usize;
    for k in 0..settle {
        step((omega * k as f64 * dt).sin());
    }
    let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for k in settle..settle + n {
        let (s, c) = (omega * k as f64 * dt).sin_cos();
        let y = step(s);
        ss += s * s;
        sc += s * c;
        cc += c * c;
        ys += y * s;
        yc += y * c;
    }
    let det = ss * cc - sc * sc;
    ((ys * cc - yc * sc) / det, (yc * ss - ys * sc) / det)
}

fn rel_err(a: (f64, f64), b: (f64, f64)) -> f64 {
    ((a.0 - b.0).hypot(a.1 - b.1)) / b.0.hypot(b.1)
}

/// Continuous `(b1·jω + b0)/(jω + a0)`.
fn continuous(b1: f64, b0: f64, a0: f64, omega: f64) -> (f64, f64) {
    complex_div((b0, b1 * omega), (a0, omega))
}

const METHODS: [Discretization; 3] = [
    Discretization::Tustin,
    Discretization::BackwardEuler,
    Discretization::ForwardEuler,
];

#[test]
fn implementation_equals_discrete_transfer_function() {
    let (g, dt) = (20.0, 0.002);
    for method in METHODS {
        for omega in [2.0, 6.0, 20.0, 60.0, 200.0] {
            let mut d = PseudoDifferentiator::new(g, dt, method).unwrap();
            let coeffs = d.section().coeffs();
            let measured = measure_response(|x| d.step(x).unwrap(), omega, dt);
            let expected = coeffs.frequency_response(omega, dt);
            assert!(
                rel_err(measured, expected) < 1e-6,
                "{method:?} ω={omega}: {measured:?} vs {expected:?}"
            );

            let mut lp = LowPass::new(g, dt, method).unwrap();
            let coeffs = lp.section().coeffs();
            let measured = measure_response(|x| lp.step(x).unwrap(), omega, dt);
            let expected = coeffs.frequency_response(omega, dt);
            assert!(
                rel_err(measured, expected) < 1e-6,
                "{method:?} ω={omega}: {measured:?} vs {expected:?}"
            );
        }
    }
}

#[test]
fn tustin_matches_continuous_within_one_percent() {
    // Control rate (velocity estimate, DOB) and NN rate (the PID's u̇ at 0.3 Hz).
    for (g, dt, omegas) in [
        (20.0, 0.002, [2.0, 6.0, 20.0, 60.0, 100.0]),
        (2.0 * PI * 0.3, 0.02, [0.2, 0.6, 1.885, 6.0, 12.0]),
    ] {
        for omega in omegas {
            let mut d = PseudoDifferentiator::new(g, dt, Discretization::Tustin).unwrap();
            let m = measure_response(|x| d.step(x).unwrap(), omega, dt);
            let e = continuous(g, 0.0, g, omega);
            let err = rel_err(m, e);
            assert!(err < 0.01, "pseudo-diff g={g} ω={omega}: error {err}");
            // Magnitude and phase separately, as the acceptance criterion states them.
            assert!((m.0.hypot(m.1) / e.0.hypot(e.1) - 1.0).abs() < 0.01);
            assert!((m.1.atan2(m.0) - e.1.atan2(e.0)).abs() < 0.01 * e.1.atan2(e.0).abs().max(1.0));

            let mut lp = LowPass::new(g, dt, Discretization::Tustin).unwrap();
            let m = measure_response(|x| lp.step(x).unwrap(), omega, dt);
            let e = continuous(0.0, g, g, omega);
            assert!(
                rel_err(m, e) < 0.01,
                "low-pass g={g} ω={omega}: error {}",
                rel_err(m, e)
            );
        }
    }
}

#[test]
fn lab_forward_euler_form_is_reproduced() {
    // NOTES.md §3.4: ω_k = g(θ_k − θ̃_{k−1}); θ̃_k = θ̃_{k−1} + Tω_k.
    let (g, dt) = (15.0, 0.002);
    let mut d = PseudoDifferentiator::new(g, dt, Discretization::ForwardEuler).unwrap();
    let mut theta_tilde = 0.3_f64.sin();
    for k in 0..500 {
        let theta = (0.3 + 0.01 * k as f64).sin();
        let omega_lab = g * (theta - theta_tilde);
        theta_tilde += dt * omega_lab;
        let omega = d.step(theta).unwrap();
        assert!(
            (omega - omega_lab).abs() < 1e-12,
            "k={k}: {omega} vs {omega_lab}"
        );
    }
}

#[test]
fn pseudo_differentiator_recovers_a_ramp_slope() {
    for method in METHODS {
        let mut d = PseudoDifferentiator::new(20.0, 0.002, method).unwrap();
        let mut y = 0.0;
        for k in 0..5000 {
            y = d.step(1.0 + 0.7 * k as f64 * 0.002).unwrap();
        }
        assert!((y - 0.7).abs() < 1e-9, "{method:?}: {y}");
    }
}

#[test]
fn trapezoidal_integral_is_exact_on_ramps() {
    let dt = 0.02;
    let mut i = TrapezoidalIntegrator::new(dt).unwrap();
    for k in 0..1000 {
        let t = k as f64 * dt;
        let v = i.step(3.0 * t).unwrap();
        assert!((v - 1.5 * t * t).abs() < 1e-9 * (1.0 + t * t), "k={k}");
    }
    // With an offset: exact from the first sample on.
    let mut i = TrapezoidalIntegrator::new(dt).unwrap();
    let i0 = i.step(2.0).unwrap();
    for k in 1..1000 {
        let t = k as f64 * dt;
        let v = i.step(2.0 - 0.5 * t).unwrap() - i0;
        assert!((v - (2.0 * t - 0.25 * t * t)).abs() < 1e-9);
    }
}

#[test]
fn non_finite_input_is_refused_and_state_kept() {
    let mut lp = LowPass::new(10.0, 0.002, Discretization::Tustin).unwrap();
    lp.step(1.0).unwrap();
    let before = lp.section().output();
    let err = lp.step(f64::NAN).unwrap_err();
    assert!(
        err.to_string().contains("LowPass: non-finite input"),
        "{err}"
    );
    assert_eq!(lp.section().output(), before);
    assert!(PseudoDifferentiator::new(-1.0, 0.002, Discretization::Tustin).is_err());
    assert!(LowPass::from_hz(1.0, 0.0, Discretization::Tustin).is_err());
    let mut i = TrapezoidalIntegrator::new(0.01).unwrap();
    assert!(i.step(f64::INFINITY).is_err());
    assert_eq!(i.value(), 0.0);
}

#[test]
fn reset_restores_the_initial_state() {
    let mut d = PseudoDifferentiator::from_hz(0.3, 0.02, Discretization::Tustin).unwrap();
    let first: Vec<f64> = (0..20).map(|k| d.step((k as f64).sin()).unwrap()).collect();
    d.reset();
    let again: Vec<f64> = (0..20).map(|k| d.step((k as f64).sin()).unwrap()).collect();
    assert_eq!(first, again);
}
