use super::*;

/// The default arm's profile (the tests' arm).
fn x7() -> &'static crate::robot::Profile {
    crate::robot::Profile::default_ref()
}

fn robot() -> Robot {
    x7().robot().unwrap()
}

fn sample_q(seed: u64) -> Vec<f64> {
    // A small deterministic generator keeps this test free of dev-dependencies.
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (0..8)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0
        })
        .collect()
}

#[test]
fn zero_pose_is_a_vertical_column() {
    let r = robot();
    assert_eq!(r.n_dof(), 8);
    assert!(
        (r.total_mass_kg() - (1.8177 + 0.02)).abs() < 1e-3,
        "{}",
        r.total_mass_kg()
    );
    let nib = r.forward_kinematics(&[0.0; 8]).unwrap();
    // J7 frame at 0.624 m (NOTES §1.3), pen nib 0.15 m beyond it.
    assert!(
        (nib.translation.vector - Vector3::new(0.0, 0.0, 0.774)).norm() < 1e-12,
        "{nib}"
    );
    // Straight up, only the links' small COM offsets load the pitch axes (J2 most, 0.055 N·m).
    let g = r.gravity_torques(&[0.0; 8]).unwrap();
    assert!(g.iter().all(|t| t.abs() < 0.1), "{g:?}");
    // Arm horizontal at J2 (q2 = π/2 about −y tips it toward +x): NOTES §1.3 gives 3.64 N·m
    // for the bare arm; the pen adds about 0.02 kg × 9.81 × 0.67 m.
    let mut q = [0.0; 8];
    q[1] = std::f64::consts::FRAC_PI_2;
    let g = r.gravity_torques(&q).unwrap();
    assert!((g[1].abs() - 3.64 - 0.13).abs() < 0.1, "{g:?}");
}

#[test]
fn jacobian_matches_finite_differences_of_fk() {
    let r = robot();
    for seed in 0..10 {
        let q = sample_q(seed);
        let jac = r.jacobian(&q).unwrap();
        let x0 = r.forward_kinematics(&q).unwrap();
        let h = 1e-6;
        for j in 0..8 {
            let mut qp = q.clone();
            qp[j] += h;
            let x1 = r.forward_kinematics(&qp).unwrap();
            let v = (x1.translation.vector - x0.translation.vector) / h;
            let w = (x1.rotation * x0.rotation.inverse()).scaled_axis() / h;
            for k in 0..3 {
                assert!((jac[(k, j)] - v[k]).abs() < 1e-5, "v seed {seed} joint {j}");
                assert!(
                    (jac[(k + 3, j)] - w[k]).abs() < 1e-5,
                    "ω seed {seed} joint {j}"
                );
            }
        }
    }
}

#[test]
fn gravity_torques_are_the_gradient_of_potential_energy() {
    // g(q) = ∂V/∂q with V = −Σ m·gravity·c; checked through the generic RNEA on a lifted point.
    let r = robot();
    let potential = |q: &[f64]| {
        let mut ws = r.workspace();
        r.forward_kinematics_into(q, &mut ws).unwrap();
        r.bodies
            .iter()
            .zip(&ws.world_from_body)
            .map(|(b, x)| {
                -b.mass_kg
                    * r.gravity()
                        .dot(&(x * nalgebra::Point3::from(b.com_in_body)).coords)
            })
            .sum::<f64>()
    };
    for seed in 0..10 {
        let q = sample_q(seed);
        let g = r.gravity_torques(&q).unwrap();
        for j in 0..8 {
            let h = 1e-6;
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let fd = (potential(&qp) - potential(&qm)) / (2.0 * h);
            assert!(
                (g[j] - fd).abs() < 1e-6,
                "seed {seed} joint {j}: {} vs {fd}",
                g[j]
            );
        }
    }
}

#[test]
fn a_joint_whose_lower_limit_exceeds_its_upper_is_refused() {
    let swapped = x7().urdf_text.as_str().replace(
        r#"lower="-2.96365" upper="2.97132""#,
        r#"lower="2.97132" upper="-2.96365""#,
    );
    assert_ne!(
        swapped,
        x7().urdf_text.as_str(),
        "the wrist's limits are in the URDF"
    );
    let err = Robot::from_urdf_str(&swapped, x7().tool_link.as_str())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(
            "joint 'crane_x7_wrist_joint': lower limit 2.97132 exceeds upper limit -2.96365"
        ),
        "{err}"
    );
}

#[test]
fn bad_urdf_is_refused_with_what_and_where() {
    let err = Robot::from_urdf_str("<robot name='x'><link name='a'>", "a")
        .unwrap_err()
        .to_string();
    assert!(err.contains("URDF <string>: does not parse"), "{err}");
    let err = Robot::from_urdf_file("/nonexistent/robot.urdf", "a")
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("/nonexistent/robot.urdf: cannot read"),
        "{err}"
    );
    let err = Robot::from_urdf_str(x7().urdf_text.as_str(), "no_such_link")
        .unwrap_err()
        .to_string();
    assert!(err.contains("has no tool link 'no_such_link'"), "{err}");
    let without_wrist = x7()
        .urdf_text
        .as_str()
        .replace("crane_x7_wrist_joint", "renamed_joint");
    let r = Robot::from_urdf_str(&without_wrist, x7().tool_link.as_str()).unwrap();
    let err = r
        .require_joints(&x7().joint_names())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("lacks the joint 'crane_x7_wrist_joint'"),
        "{err}"
    );
    let orphan = x7()
        .urdf_text
        .as_str()
        .replace("<parent link=\"pen_link\"/>", "<parent link=\"nowhere\"/>");
    let err = Robot::from_urdf_str(&orphan, x7().tool_link.as_str())
        .unwrap_err()
        .to_string();
    assert!(err.contains("unknown link 'nowhere'"), "{err}");
    let r = robot();
    let err = r.gravity_torques(&[0.0; 7]).unwrap_err().to_string();
    assert!(err.contains("q: expected length 8, got 7"), "{err}");
    let mut q = [0.0; 8];
    q[4] = f64::NAN;
    assert!(r
        .forward_kinematics(&q)
        .unwrap_err()
        .to_string()
        .contains("channel 4"));
}

/// A URDF whose numbers no rigid body has, or nested past any robot description, is refused
/// naming what is wrong (issue 25: these loaded silently, and 20 000 nested elements
/// overflowed the parser's stack and killed the process).
#[test]
fn a_urdf_no_rigid_body_could_be_is_refused_naming_the_problem() {
    let u = x7().urdf_text.as_str();
    let first = |from: &str, to: &str| {
        assert!(u.contains(from), "{from} is in the URDF");
        u.replacen(from, to, 1)
    };
    let all_massless = zero_masses(u);
    let cases = [
        (
            first(r#"ixx="0.000325""#, r#"ixx="-0.000325""#),
            "principal moments",
        ),
        (all_massless, "no mass"),
        (
            first(r#"lower="-2.96365""#, r#"lower="-inf""#),
            "must be finite",
        ),
        (
            first(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 2"/>"#),
            "unit vector",
        ),
        (
            first(r#"upper="2.97132""#, r#"upper="1e308""#),
            "must be finite and in range",
        ),
        (first(r#"rpy="0 0 0""#, r#"rpy="1e308 0 0""#), "rpy"),
        (
            first(r#"multiplier="1""#, r#"multiplier="1e308""#),
            "mimic multiplier",
        ),
        (
            format!(
                "{}{}",
                r#"<x a="/>">"#.repeat(20_000),
                "</x>".repeat(20_000)
            ),
            "nests elements deeper than 64",
        ),
        (
            format!("{}{}", "<a>".repeat(20_000), "</a>".repeat(20_000)),
            "nests elements deeper than 64",
        ),
    ];
    for (text, want) in cases {
        let err = Robot::from_urdf_str(&text, x7().tool_link.as_str())
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains(want), "want {want:?}: {err:?}");
    }
}

/// The URDF with every `<mass value="…"/>` set to 0.
fn zero_masses(u: &str) -> String {
    let mut out = String::new();
    let mut rest = u;
    while let Some(k) = rest.find("<mass value=\"") {
        let start = k + "<mass value=\"".len();
        let end = start + rest[start..].find('"').unwrap_or(0);
        out.push_str(&rest[..start]);
        out.push('0');
        rest = &rest[end..];
    }
    out.push_str(rest);
    out
}

/// `/tf`'s transforms, composed from the tool link up to the root, are the forward kinematics
/// (the mimic fingers and fixed joints included), at any pose.
#[test]
fn the_link_frames_compose_to_the_forward_kinematics() {
    let r = robot();
    let frames: Vec<LinkFrame<'_>> = r.link_frames().collect();
    assert_eq!(frames.len(), r.bodies.len() - 1);
    assert!(frames.iter().any(|f| !f.moving) && frames.iter().filter(|f| f.moving).count() >= 8);
    let mut ws = r.workspace();
    let mut poses = vec![Isometry3::identity(); frames.len()];
    for seed in 0..20 {
        let q = sample_q(seed);
        r.parent_from_child_into(&q, &mut ws, &mut poses).unwrap();
        let (mut link, mut root_from_tool) = (r.tool_link(), Isometry3::identity());
        while link != r.root_link() {
            let i = frames.iter().position(|f| f.child == link).unwrap();
            root_from_tool = poses[i] * root_from_tool;
            link = frames[i].parent;
        }
        let fk = r.forward_kinematics(&q).unwrap();
        assert!((fk.translation.vector - root_from_tool.translation.vector).norm() < 1e-12);
        assert!(fk.rotation.angle_to(&root_from_tool.rotation) < 1e-12);
    }
    assert!(r
        .parent_from_child_into(&[0.0; 3], &mut ws, &mut poses)
        .is_err());
}
