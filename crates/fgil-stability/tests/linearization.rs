#![allow(clippy::unwrap_used)] // test code: a failed unwrap is a failed test
//! The linear model against the code and the simulator it linearizes: the observers and the
//! hybrid law against fgil-core's blocks, the plant against rapier, free and pressing.

use fgil_core::blocks::{ArmParams, HybridController, Reference};
use fgil_core::schedule::CONTROL_PERIOD_SECS as DT;
use fgil_core::tick::{ArmObserver, ObserverParams};
use fgil_sim::board::{nib_contact, BoardParams};
use fgil_sim::plant::{physics_world, ArmBodies, PlantParams};
use fgil_stability::plant_model::PlantModel;
use fgil_stability::tick_model::{at, Slot, TickModel, TickPoint, SLOTS};
use nalgebra::{DVector, Isometry3, Vector3};
use rapier3d_f64::prelude::PhysicsWorld;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static fgil_core::robot::Profile {
    fgil_core::robot::Profile::default_ref()
}

fn pose() -> Vec<f64> {
    x7().ik_seed_rad().to_vec()
}

/// A deterministic perturbation sequence (no RNG crate needed for a test signal).
fn wiggle(k: usize, i: usize) -> f64 {
    ((k as f64) * 0.37 + (i as f64) * 1.3).sin()
}

fn rel_err(got: &DVector<f64>, want: &DVector<f64>) -> f64 {
    (got - want).norm() / want.norm().max(1e-300)
}

/// The observers and the law, fed encoder angles and commands, against their linear rows.
#[test]
fn observer_and_law_match_the_blocks() {
    let robot = x7().robot().unwrap();
    let obs_p = ObserverParams::from_profile(x7());
    let arm = ArmParams::from_profile(x7());
    let n = arm.n_dof();
    let q0 = pose();
    let ctrl = HybridController::new(arm.clone()).unwrap();
    let mut nominal = ArmObserver::new(robot.clone(), &obs_p).unwrap();
    let cmd_theta = q0.clone();
    let zeros = vec![0.0; n];
    let tau0 = robot.gravity_torques(&q0).unwrap();
    for _ in 0..500 {
        nominal.update(&q0).unwrap();
        nominal.commit(&tau0);
    }
    let mut perturbed = nominal.clone();
    let model = PlantModel::new(
        robot.clone(),
        &PlantParams::from_profile(x7()),
        BoardParams::at_height(&x7().board, 0.0).unwrap(),
    )
    .unwrap();
    let lin = model.linearize(&q0, &zeros, &zeros).unwrap();
    let point = TickPoint {
        theta_rad: &q0,
        omega_rad_s: &zeros,
        saturated: &[false; 8],
    };
    let tick = TickModel::new(&obs_p, &arm, &robot, &lin, &point).unwrap();
    let eps = 1e-5;
    let mut z = DVector::zeros(SLOTS * n);
    let (mut tau_n, mut tau_p) = (vec![0.0; n], vec![0.0; n]);
    let mut worst: f64 = 0.0;
    for k in 0..40 {
        let dq: Vec<f64> = (0..n).map(|i| eps * wiggle(k, i)).collect();
        let da: Vec<f64> = (0..3 * n).map(|i| eps * wiggle(k + 7, i)).collect();
        let qp: Vec<f64> = q0.iter().zip(&dq).map(|(a, b)| a + b).collect();
        let c_n = Reference {
            theta_rad: &cmd_theta,
            omega_rad_s: &zeros,
            tau_nm: &zeros,
        };
        let s = nominal.update(&q0).unwrap();
        ctrl.step(c_n, s, &mut tau_n).unwrap();
        nominal.commit(&tau_n);
        let ct: Vec<f64> = (0..n).map(|i| cmd_theta[i] + da[i]).collect();
        let (cw, cf) = (&da[n..2 * n], &da[2 * n..]);
        let c_p = Reference {
            theta_rad: &ct,
            omega_rad_s: cw,
            tau_nm: cf,
        };
        let s = perturbed.update(&qp).unwrap();
        ctrl.step(c_p, s, &mut tau_p).unwrap();
        perturbed.commit(&tau_p);
        // the linear tick with the plant's angle driven from outside
        for i in 0..n {
            z[at(Slot::Q, i, n)] = dq[i];
        }
        let mid = &tick.observe * &z;
        z = &tick.act_z * &mid + &tick.act_a * DVector::from_vec(da);
        let want = DVector::from_iterator(n, (0..n).map(|i| tau_p[i] - tau_n[i]));
        let got = z.rows(at(Slot::Tp, 0, n), n).into_owned();
        if k > 0 {
            worst = worst.max(rel_err(&got, &want));
        }
    }
    eprintln!("observers and law: worst relative error {worst:.1e}");
    assert!(
        worst < 1e-3,
        "linear τ^ref differs from the blocks' by {worst:.2e} (relative)"
    );
}

struct Rig {
    world: PhysicsWorld,
    arm: ArmBodies,
    board: Option<BoardParams>,
}

impl Rig {
    fn new(q0: &[f64], board: Option<BoardParams>) -> Self {
        let mut world = physics_world(DT, 1);
        let mut params = PlantParams::from_profile(x7());
        params.coulomb_nm.fill(0.0); // sticking is not linear; the model leaves it out
        params.encoder_resolution.fill(0.0);
        let mut arm = ArmBodies::build(
            &mut world,
            x7().urdf_text.as_str(),
            &x7().joint_names(),
            params,
            &Isometry3::identity(),
        )
        .unwrap();
        arm.set_angles(&mut world, q0).unwrap();
        Self { world, arm, board }
    }

    fn step(&mut self, tau: &[f64]) {
        self.arm.write_torques(tau).unwrap();
        self.arm.apply(&mut self.world);
        if let Some(b) = &self.board {
            let pose = self
                .arm
                .link_pose(&self.world, x7().tool_link.as_str())
                .unwrap();
            let p = pose.translation.vector;
            let v = self
                .arm
                .point_velocity(&self.world, x7().tool_link.as_str(), &p);
            let c = nib_contact(b, &p, &v, &(pose.rotation * Vector3::z()));
            self.arm.add_force_at(
                &mut self.world,
                x7().tool_link.as_str(),
                &c.force_world_n,
                &p,
            );
        }
        self.world.step();
    }

    fn angles(&self) -> Vec<f64> {
        let mut q = vec![0.0; x7().n_axes()];
        self.arm.true_angles(&self.world, &mut q).unwrap();
        q
    }
}

/// The torque that holds rapier's arm at rest at `q0`: the model's `g(q) − J_vᵀf` corrected by
/// Newton steps on one tick's velocity (the model's gravity is not rapier's to the last gram,
/// and a drifting hold would take the nib's friction out of its linear range, |v| < 2 mm/s).
fn rest_torque(model: &PlantModel, q0: &[f64], board: &Option<BoardParams>) -> Vec<f64> {
    let n = q0.len();
    let zeros = vec![0.0; n];
    let contact = model.contact_torques(q0, &zeros).unwrap();
    let g = model.robot().gravity_torques(q0).unwrap();
    let mut tau = DVector::from_iterator(n, (0..n).map(|i| g[i] - contact[i]));
    let mass = model.mass_matrix(q0).unwrap();
    for _ in 0..6 {
        let mut rig = Rig::new(q0, board.clone());
        rig.step(tau.as_slice());
        let mut v = vec![0.0; n];
        rig.arm.true_velocities(&rig.world, &mut v).unwrap();
        tau -= &mass * DVector::from_vec(v) / DT;
    }
    tau.as_slice().to_vec()
}

/// Runs the rapier arm held at rest at `q0` with and without `δτ` for `ticks`, and the linear
/// plant from the same start; returns the relative error of δq.
fn plant_error(board: Option<BoardParams>, ticks: usize) -> f64 {
    let robot = x7().robot().unwrap();
    let q0 = pose();
    let zeros = vec![0.0; q0.len()];
    let n = q0.len();
    let b = board
        .clone()
        .unwrap_or(BoardParams::at_height(&x7().board, 0.0).unwrap());
    let mut model = PlantModel::new(robot.clone(), &PlantParams::from_profile(x7()), b).unwrap();
    if board.is_none() {
        model.place_board(&q0, -0.05).unwrap(); // 5 cm clear of the nib
    }
    let tau0 = rest_torque(&model, &q0, &board);
    let dtau: Vec<f64> = (0..n).map(|i| 2e-3 * wiggle(3, i)).collect();
    let tau1: Vec<f64> = (0..n).map(|i| tau0[i] + dtau[i]).collect();
    let (mut nominal, mut pushed) = (Rig::new(&q0, board.clone()), Rig::new(&q0, board));
    for _ in 0..ticks {
        nominal.step(&tau0);
        pushed.step(&tau1);
    }
    let lin = model.linearize(&q0, &zeros, &zeros).unwrap();
    let (phi, gamma) = lin.discretize(DT).unwrap();
    let mut x = DVector::zeros(3 * n);
    let dt = DVector::from_vec(dtau);
    for _ in 0..ticks {
        x = &phi * &x + &gamma * &dt;
    }
    let (qn, qp) = (nominal.angles(), pushed.angles());
    let want = DVector::from_iterator(n, (0..n).map(|i| qp[i] - qn[i]));
    rel_err(&x.rows(0, n).into_owned(), &want)
}

#[test]
fn plant_matches_rapier_in_free_motion() {
    let e = plant_error(None, 25);
    eprintln!("free motion: δq off by {:.2} %", 100.0 * e);
    assert!(e < 0.05, "free-motion δq off by {:.1} %", 100.0 * e);
}

/// The nib pressed 1.5 mm into its spring and damper, without the board's friction: at rest the
/// friction's regularized slope, μN/(2 mm/s) ≈ 150 N·s/m on ~0.14 kg of the hand, delayed one
/// step, is unstable without a controller (`T·c/m ≈ 2 > 1`) in rapier and in the model alike,
/// so there is no rest to perturb.
#[test]
fn plant_matches_rapier_pressing_on_the_board() {
    let robot = x7().robot().unwrap();
    let nib_z = robot
        .forward_kinematics(&pose())
        .unwrap()
        .translation
        .vector
        .z;
    let mut b = BoardParams::at_height(&x7().board, 0.0).unwrap();
    b.base_z_m = nib_z + 0.0015; // the nib 1.5 mm into its spring
    b.friction_mu = 0.0;
    let e = plant_error(Some(b), 25);
    eprintln!("pressing: δq off by {:.2} %", 100.0 * e);
    assert!(e < 0.05, "pressing δq off by {:.1} %", 100.0 * e);
}

/// What the model assumes of rapier: a link's point velocity is the joints' velocity of the
/// step before (`J_v q̇_{k−1}`), so the nib's damping and friction act one step late.
#[test]
fn the_nib_velocity_is_one_step_late() {
    let q0 = pose();
    let n = q0.len();
    let robot = x7().robot().unwrap();
    let mut rig = Rig::new(&q0, None);
    let g = robot.gravity_torques(&q0).unwrap();
    let tau: Vec<f64> = (0..n).map(|i| g[i] + 0.05 * wiggle(3, i)).collect();
    rig.step(&tau); // from rest
    let mut v = vec![0.0; n];
    rig.arm.true_velocities(&rig.world, &mut v).unwrap();
    let jv = robot.jacobian(&rig.angles()).unwrap().rows(0, 3) * DVector::from_vec(v);
    let mut before = Vector3::new(jv[0], jv[1], jv[2]);
    for _ in 0..6 {
        rig.step(&tau);
        let (mut q, mut v) = (vec![0.0; n], vec![0.0; n]);
        rig.arm.true_angles(&rig.world, &mut q).unwrap();
        rig.arm.true_velocities(&rig.world, &mut v).unwrap();
        let jv = robot.jacobian(&q).unwrap().rows(0, 3) * DVector::from_vec(v);
        let p = rig
            .arm
            .link_pose(&rig.world, x7().tool_link.as_str())
            .unwrap()
            .translation
            .vector;
        let seen = rig
            .arm
            .point_velocity(&rig.world, x7().tool_link.as_str(), &p);
        let now = Vector3::new(jv[0], jv[1], jv[2]);
        // within 1 % of the step before's (its Jacobian moved a little), far from this step's
        assert!(
            (seen - before).norm() <= 1e-2 * before.norm(),
            "{seen:?} vs {before:?}"
        );
        assert!(
            (seen - now).norm() > 0.1 * now.norm(),
            "{seen:?} vs {now:?}"
        );
        before = now;
    }
}
