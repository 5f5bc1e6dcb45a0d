//! What a URDF must be before the model is built from it: XML nested no deeper than a robot
//! description needs (the parser recurses: ~20 000 nested elements overflowed the stack and
//! killed the process), and numbers a rigid body can have (inertia positive semi-definite with
//! the triangle inequality, every moving joint carrying mass, finite limits, unit axes).

use super::Body;

/// The deepest element nesting accepted. A URDF needs 5 (`robot/link/visual/geometry/mesh`);
/// xacro output and vendor extensions stay far below this.
pub(super) const MAX_XML_DEPTH: usize = 64;

/// The deepest element nesting of `text`, scanning tags only (comments, processing
/// instructions, CDATA and declarations skipped; attribute values read as values, so a `>` or
/// `/>` inside quotes ends no tag; a malformed document is the parser's to refuse). Stops
/// counting past `limit + 1`.
pub(super) fn xml_depth(text: &str, limit: usize) -> usize {
    let (mut depth, mut deepest, mut i) = (0usize, 0usize, 0usize);
    while let Some(k) = text[i..].find('<') {
        let at = i + k;
        let rest = &text[at..];
        i = if rest.starts_with("<!--") {
            skip_past(text, at + 4, "-->")
        } else if rest.starts_with("<![CDATA[") {
            skip_past(text, at + 9, "]]>")
        } else if rest.starts_with("<?") {
            skip_past(text, at + 2, "?>")
        } else if rest.starts_with("<!") {
            skip_past(text, at + 2, ">")
        } else if rest.starts_with("</") {
            depth = depth.saturating_sub(1);
            skip_past(text, at + 2, ">")
        } else {
            let (end, self_closing) = tag_end(text, at + 1);
            if !self_closing {
                depth += 1;
                deepest = deepest.max(depth);
                if deepest > limit {
                    return deepest;
                }
            }
            end
        };
    }
    deepest
}

/// The index just past the first `end` at or after `from` (the text's end if none).
fn skip_past(text: &str, from: usize, end: &str) -> usize {
    text.get(from..)
        .and_then(|t| t.find(end))
        .map_or(text.len(), |k| from + k + end.len())
}

/// The index just past the `>` that ends the start tag whose name begins at `from`, quoted
/// attribute values skipped, and whether the tag closes itself (`/>`).
fn tag_end(text: &str, from: usize) -> (usize, bool) {
    let b = text.as_bytes();
    let (mut j, mut last) = (from, b' ');
    while j < b.len() {
        match b[j] {
            q @ (b'"' | b'\'') => {
                j = b[j + 1..]
                    .iter()
                    .position(|&c| c == q)
                    .map_or(b.len(), |k| j + 1 + k);
                last = q;
            }
            b'>' => return (j + 1, last == b'/'),
            c if !c.is_ascii_whitespace() => last = c,
            _ => {}
        }
        j += 1;
    }
    (b.len(), false)
}

/// Why a link's inertia about its centre of mass is not a rigid body's, if it is not: its
/// principal moments must be ≥ 0 and each at most the sum of the other two (to a tolerance of
/// 1e-6 of the largest, for numbers printed with few digits).
pub(super) fn inertia_problem(i: &nalgebra::Matrix3<f64>) -> Option<String> {
    let moments = i.symmetric_eigenvalues();
    let tol = 1e-6 * moments.amax() + 1e-12;
    let [a, b, c] = [moments[0], moments[1], moments[2]];
    if moments.iter().any(|&m| m < -tol) {
        return Some(format!(
            "principal moments {a:.3e}, {b:.3e}, {c:.3e} kg·m²: one is negative"
        ));
    }
    if a > b + c + tol || b > a + c + tol || c > a + b + tol {
        return Some(format!(
            "principal moments {a:.3e}, {b:.3e}, {c:.3e} kg·m² break the triangle \
             inequality (each at most the sum of the other two)"
        ));
    }
    None
}

/// The first moving body (with a drive) whose subtree has no mass: the model's mass matrix
/// would be singular in its coordinate.
pub(super) fn massless_moving_body(bodies: &[Body]) -> Option<&str> {
    let mut subtree_kg: Vec<f64> = bodies.iter().map(|b| b.mass_kg).collect();
    // children come after their parents (depth-first order): sum from the leaves up
    for k in (0..bodies.len()).rev() {
        if let Some(p) = bodies[k].parent {
            subtree_kg[p] += subtree_kg[k];
        }
    }
    bodies
        .iter()
        .zip(&subtree_kg)
        .find(|(b, &kg)| b.drive.is_some() && kg <= 0.0)
        .map(|(b, _)| b.link_name.as_str())
}

/// How far a joint axis's length may be from 1: printed unit vectors (0.7071 0.7071 0) pass,
/// a typo (0 0 2, or 1 1 0) does not.
pub(super) const AXIS_LENGTH_TOLERANCE: f64 = 1e-3;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_counts_elements_not_comments_or_self_closing_tags() {
        let t = r#"<?xml version="1.0"?><!-- <a><b> --><robot><link><inertial/><visual><geometry><mesh filename="x"/></geometry></visual></link></robot>"#;
        assert_eq!(xml_depth(t, 64), 4);
        let deep = "<a>".repeat(20_000);
        assert_eq!(xml_depth(&deep, 64), 65, "stops past the limit");
        // a `/>` or `>` inside an attribute value ends no tag (it hid 20 000 levels)
        let quoted = r#"<x a="/>">"#.repeat(100) + &r#"<y b='/>'>"#.repeat(100);
        assert_eq!(xml_depth(&quoted, 64), 65);
        let flat = r#"<r>"#.to_string() + &r#"<gazebo reference="a>b"/>"#.repeat(70) + "</r>";
        assert_eq!(xml_depth(&flat, 64), 1, "siblings, not nested");
        assert_eq!(
            xml_depth("<r><!--><a><b><c>--></r>", 64),
            1,
            "a comment that opens with >"
        );
    }

    #[test]
    fn inertia_must_be_a_rigid_bodys() {
        let ok = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 1.9));
        assert!(inertia_problem(&ok).is_none());
        let neg = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(-1e-3, 1.0, 1.0));
        assert!(inertia_problem(&neg).unwrap().contains("negative"));
        let tri = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 3.0));
        assert!(inertia_problem(&tri).unwrap().contains("triangle"));
    }
}
