use super::*;
use crate::blocks::filter::PseudoDifferentiator;

/// A one-joint pendulum `J θ̈ = τ − m·g·l·sin θ − D θ̇ − F_c tanh(θ̇/ω_s) − τ_ext`
/// (`τ_ext` the environment's load, the sign of the DOB's disturbance),
/// integrated by RK4 in 20 substeps per tick with τ held.
struct Pendulum {
    theta: f64,
    omega: f64,
    j: f64,
    mgl: f64,
    d: f64,
    fc: f64,
    ws: f64,
    ext: f64,
}

impl Pendulum {
    fn accel(&self, th: f64, w: f64, tau: f64) -> f64 {
        (tau - self.mgl * th.sin() - self.d * w - self.fc * (w / self.ws).tanh() - self.ext)
            / self.j
    }
    fn step(&mut self, tau: f64, dt: f64) {
        let h = dt / 20.0;
        for _ in 0..20 {
            let (t0, w0) = (self.theta, self.omega);
            let k1 = (w0, self.accel(t0, w0, tau));
            let k2 = (
                w0 + 0.5 * h * k1.1,
                self.accel(t0 + 0.5 * h * k1.0, w0 + 0.5 * h * k1.1, tau),
            );
            let k3 = (
                w0 + 0.5 * h * k2.1,
                self.accel(t0 + 0.5 * h * k2.0, w0 + 0.5 * h * k2.1, tau),
            );
            let k4 = (w0 + h * k3.1, self.accel(t0 + h * k3.0, w0 + h * k3.1, tau));
            self.theta += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            self.omega += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
    }
}

const DT: f64 = 0.002;

/// Runs a DOB-compensated PD tracking `θ_r(t)` and returns, per tick,
/// (true disturbance, DOB estimate, RFOB estimate).
fn run(p: &mut Pendulum, tau_ext: impl Fn(f64) -> f64, seconds: f64) -> Vec<(f64, f64, f64)> {
    let g = 20.0;
    let mut dob = Dob::new(&[p.j], &[g], DT, Discretization::Tustin).unwrap();
    let friction = FrictionModel {
        viscous_nms_per_rad: vec![p.d],
        coulomb_nm: vec![p.fc],
        coulomb_smoothing_rad_s: p.ws,
    };
    let mut rfob = Rfob::new(&[p.j], &[g], friction, DT, Discretization::Tustin).unwrap();
    let mut vel = PseudoDifferentiator::new(100.0, DT, Discretization::Tustin).unwrap();
    let (kp, kd) = (400.0, 40.0);
    let mut tau = 0.0;
    let mut out = Vec::new();
    for k in 0..(seconds / DT) as usize {
        let t = k as f64 * DT;
        let omega = vel.step(p.theta).unwrap();
        let dis = dob.step(&[tau], &[omega]).unwrap()[0];
        let hold = p.mgl * p.theta.sin();
        let res = rfob.step(&[tau], &[omega], &[hold]).unwrap()[0];
        let true_dis = hold + p.d * p.omega + p.fc * (p.omega / p.ws).tanh() + tau_ext(t);
        out.push((true_dis, dis, res));
        p.ext = tau_ext(t);
        let (th_r, w_r) = (0.5 * (2.0 * t).sin(), (2.0 * t).cos());
        tau = p.j * (kp * (th_r - p.theta) + kd * (w_r - omega)) + dis;
        p.step(tau, DT);
    }
    out
}

fn pendulum() -> Pendulum {
    Pendulum {
        theta: 0.0,
        omega: 0.0,
        j: 0.04,
        mgl: 1.2,
        d: 0.05,
        fc: 0.03,
        ws: 0.05,
        ext: 0.0,
    }
}

#[test]
fn dob_recovers_a_constant_disturbance() {
    // No gravity or friction: the only disturbance is a constant load.
    let mut p = Pendulum {
        mgl: 0.0,
        d: 0.0,
        fc: 0.0,
        ..pendulum()
    };
    let log = run(&mut p, |_| 0.5, 3.0);
    let (true_dis, dis, res) = *log.last().unwrap();
    assert!((true_dis - 0.5).abs() < 1e-12);
    assert!((dis - 0.5).abs() < 5e-3, "DOB {dis}");
    assert!((res - 0.5).abs() < 5e-3, "RFOB {res}");
}

#[test]
fn rfob_reads_about_zero_in_free_motion_with_an_exact_model() {
    let mut p = pendulum();
    let log = run(&mut p, |_| 0.0, 4.0);
    let after_start = &log[500..];
    let peak_dis = after_start.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
    let peak_res = after_start.iter().map(|r| r.2.abs()).fold(0.0, f64::max);
    // Gravity and friction reach ~0.6 N·m here; what is left is the filtered velocity error.
    assert!(
        peak_dis > 0.3,
        "the test must exercise the model: {peak_dis}"
    );
    assert!(
        peak_res < 0.02 * peak_dis,
        "RFOB peak {peak_res} vs disturbance peak {peak_dis}"
    );
}

#[test]
fn rfob_reads_an_external_load_and_dob_tracks_the_total() {
    let mut p = pendulum();
    let log = run(&mut p, |t| if t > 1.0 { 0.3 } else { 0.0 }, 4.0);
    let tail = &log[log.len() - 250..];
    let mean_res = tail.iter().map(|r| r.2).sum::<f64>() / tail.len() as f64;
    assert!((mean_res - 0.3).abs() < 0.02, "RFOB {mean_res}");
    let worst = tail.iter().map(|r| (r.0 - r.1).abs()).fold(0.0, f64::max);
    assert!(worst < 0.05, "DOB error {worst}");
}

#[test]
fn observers_refuse_bad_parameters_and_samples() {
    assert!(Dob::new(&[0.0], &[20.0], DT, Discretization::Tustin).is_err());
    assert!(Dob::new(&[0.1, 0.2], &[20.0], DT, Discretization::Tustin).is_err());
    let mut dob = Dob::new(&[0.1, 0.2], &[20.0, 20.0], DT, Discretization::Tustin).unwrap();
    let err = dob
        .step(&[0.0, 0.0], &[0.0, f64::NAN])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("Dob: non-finite omega_rad_s on channel 1"),
        "{err}"
    );
    let mut rfob = Rfob::new(
        &[0.1],
        &[20.0],
        FrictionModel::viscous(&[0.0]),
        DT,
        Discretization::Tustin,
    )
    .unwrap();
    let err = rfob
        .step(&[0.0], &[0.0], &[f64::INFINITY])
        .unwrap_err()
        .to_string();
    assert!(err.contains("gravity_hold_nm"), "{err}");
    assert!(rfob.step(&[0.0], &[0.0, 1.0], &[0.0]).is_err());
}
