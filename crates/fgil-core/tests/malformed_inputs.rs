//! Property-based tests (issue 13): random malformed URDFs and weight files are refused with an
//! error, never a panic, and no case allocates beyond what its bytes justify (a bounded run:
//! the case counts below keep it to a few seconds in release).

use fgil_core::nn::WeightFile;
use fgil_core::robot::{Robot, CRANE_X7_PEN_URDF, CRANE_X7_TOOL_LINK};
use proptest::prelude::*;
use std::path::PathBuf;

const MLP_FIXTURE: &[u8] = include_bytes!("fixtures/nn_mlp.safetensors");

/// One edit of a valid input: overwrite, insert or delete a run of bytes, or truncate.
#[derive(Debug, Clone)]
enum Edit {
    Overwrite(usize, Vec<u8>),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
    Truncate(usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    let bytes = prop::collection::vec(any::<u8>(), 1..16);
    prop_oneof![
        (any::<usize>(), bytes.clone()).prop_map(|(at, b)| Edit::Overwrite(at, b)),
        (any::<usize>(), bytes).prop_map(|(at, b)| Edit::Insert(at, b)),
        (any::<usize>(), 1usize..64).prop_map(|(at, n)| Edit::Delete(at, n)),
        any::<usize>().prop_map(Edit::Truncate),
    ]
}

fn apply(base: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut v = base.to_vec();
    for e in edits {
        let len = v.len().max(1);
        match e {
            Edit::Overwrite(at, b) => {
                let at = at % len;
                for (i, x) in b.iter().enumerate() {
                    if let Some(slot) = v.get_mut(at + i) {
                        *slot = *x;
                    }
                }
            }
            Edit::Insert(at, b) => {
                let at = at % (v.len() + 1);
                v.splice(at..at, b.iter().copied());
            }
            Edit::Delete(at, n) => {
                let at = at % len;
                let end = (at + n).min(v.len());
                v.drain(at.min(end)..end);
            }
            Edit::Truncate(at) => v.truncate(at % len),
        }
    }
    v
}

/// Numbers a hostile URDF would put in an attribute.
fn nasty_number() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "0", "-0", "", "1 2", "x",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn a_mutated_weight_file_is_an_error_not_a_panic(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(MLP_FIXTURE, &edits);
        let _ = WeightFile::from_bytes(&bytes, PathBuf::from("fuzz.safetensors"));
    }

    #[test]
    fn a_weight_header_claiming_any_length_is_refused_without_allocating_it(len in any::<u64>(), tail in prop::collection::vec(any::<u8>(), 0..64)) {
        let mut bytes = len.to_le_bytes().to_vec();
        bytes.extend_from_slice(&tail);
        prop_assert!(WeightFile::from_bytes(&bytes, PathBuf::from("h.safetensors")).is_err());
    }

    #[test]
    fn random_bytes_are_not_a_weight_file(bytes in prop::collection::vec(any::<u8>(), 0..512)) {
        prop_assert!(WeightFile::from_bytes(&bytes, PathBuf::from("r.safetensors")).is_err());
    }

    #[test]
    fn a_mutated_urdf_is_an_error_not_a_panic(edits in prop::collection::vec(edit(), 1..4)) {
        let bytes = apply(CRANE_X7_PEN_URDF.as_bytes(), &edits);
        let _ = Robot::from_urdf_str(&String::from_utf8_lossy(&bytes), CRANE_X7_TOOL_LINK);
    }

    #[test]
    fn a_urdf_with_nasty_numbers_is_refused_or_finite(which in 0usize..400, value in nasty_number()) {
        // Replace the which-th numeric attribute value with a nasty one.
        let text = CRANE_X7_PEN_URDF;
        let spans: Vec<(usize, usize)> = text
            .match_indices('"')
            .map(|(i, _)| i)
            .collect::<Vec<_>>()
            .chunks_exact(2)
            .map(|p| (p[0] + 1, p[1]))
            .filter(|&(a, b)| text[a..b].chars().next().is_some_and(|c| c.is_ascii_digit() || c == '-'))
            .collect();
        let (a, b) = spans[which % spans.len()];
        let mutated = format!("{}{}{}", &text[..a], value, &text[b..]);
        if let Ok(robot) = Robot::from_urdf_str(&mutated, CRANE_X7_TOOL_LINK) {
            // Accepted: then the model must be usable, not carry the bad number into the math.
            let q = vec![0.1; robot.n_dof()];
            if let Ok(g) = robot.gravity_torques(&q) {
                prop_assert!(g.iter().all(|t| t.is_finite()), "{value} at {a}: gravity {g:?}");
            }
        }
    }
}
