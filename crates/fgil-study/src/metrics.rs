//! How well a drawing matches its reference: IoU of ink rasters, symmetric Chamfer distance,
//! ink coverage, and the RMSE of the nib's x trace.

use crate::render::{rasterize, Region};

/// Drawing metrics (lengths in mm). `None` where a set is empty.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct DrawingMetrics {
    /// |A ∩ B| / |A ∪ B| of the binary ink rasters (0.25 mm pixels, the nib's width).
    pub iou: f64,
    /// |A ∩ B| / |B|: the share of the reference's ink that was drawn over.
    pub ink_coverage: f64,
    /// Symmetric Chamfer distance: the mean of both mean nearest-neighbour distances [mm].
    pub chamfer_mm: Option<f64>,
}

/// Compares `drawn` with `reference` (board (u, v) points [m]) drawn with `nib_width_m`.
pub fn compare(drawn: &[[f64; 2]], reference: &[[f64; 2]], nib_width_m: f64) -> DrawingMetrics {
    let all: Vec<[f64; 2]> = drawn.iter().chain(reference).copied().collect();
    let region = Region::around(&all);
    let a = rasterize(drawn, &region, nib_width_m);
    let b = rasterize(reference, &region, nib_width_m);
    let (mut inter, mut union, mut refs) = (0usize, 0usize, 0usize);
    for (&x, &y) in a.ink.iter().zip(&b.ink) {
        inter += usize::from(x && y);
        union += usize::from(x || y);
        refs += usize::from(y);
    }
    let ratio = |n: usize, d: usize| if d == 0 { 0.0 } else { n as f64 / d as f64 };
    DrawingMetrics {
        iou: ratio(inter, union),
        ink_coverage: ratio(inter, refs),
        chamfer_mm: chamfer_m(drawn, reference).map(|d| d * 1e3),
    }
}

/// At most `n` points, evenly spaced through the slice.
fn thin(p: &[[f64; 2]], n: usize) -> Vec<[f64; 2]> {
    if p.len() <= n {
        return p.to_vec();
    }
    (0..n).map(|i| p[i * p.len() / n]).collect()
}

/// Mean over `a` of the distance to the nearest point of `b`.
fn mean_nearest(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let mut by_u = b.to_vec();
    by_u.sort_by(|p, q| p[0].total_cmp(&q[0]));
    let sum: f64 = a.iter().map(|p| nearest_sq(&by_u, p).sqrt()).sum();
    sum / a.len() as f64
}

/// The squared distance from `p` to the nearest point of `by_u` (sorted by u): a scan outward
/// from `p`'s u that stops once the u gap alone exceeds the best. Exactly the minimum of the
/// brute-force scan (the same squares; a pruned point's square is at least its u gap's), in
/// about O(√n) per point of a drawing instead of O(n).
fn nearest_sq(by_u: &[[f64; 2]], p: &[f64; 2]) -> f64 {
    let d2 = |q: &[f64; 2]| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2);
    let i = by_u.partition_point(|q| q[0] < p[0]);
    let mut best = f64::INFINITY;
    for q in &by_u[i..] {
        if (p[0] - q[0]).powi(2) > best {
            break;
        }
        best = best.min(d2(q));
    }
    for q in by_u[..i].iter().rev() {
        if (p[0] - q[0]).powi(2) > best {
            break;
        }
        best = best.min(d2(q));
    }
    best
}

/// Symmetric Chamfer distance [m] on up to 2000 points of each set.
pub fn chamfer_m(a: &[[f64; 2]], b: &[[f64; 2]]) -> Option<f64> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let (a, b) = (thin(a, 2000), thin(b, 2000));
    Some(0.5 * (mean_nearest(&a, &b) + mean_nearest(&b, &a)))
}

/// RMSE [mm] between two equally sampled traces over their common length.
pub fn rmse_mm(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n == 0 {
        return None;
    }
    let s: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    Some((s / n as f64).sqrt() * 1e3)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pruned_nearest_search_is_the_brute_force_minimum_bit_for_bit() {
        let pts = |n: usize, s: f64| -> Vec<[f64; 2]> {
            (0..n)
                .map(|i| {
                    let t = i as f64 * s;
                    let u = (t * 1.7).sin() * 0.03 + (t * 0.31).cos() * 0.01;
                    [u, (t * 2.3).cos() * 0.02]
                })
                .collect()
        };
        let (a, mut b) = (pts(700, 0.37), pts(900, 0.11));
        b.push(b[5]); // a duplicate
        b.push([a[3][0], 0.5]); // a tie in u
        let mut by_u = b.clone();
        by_u.sort_by(|p, q| p[0].total_cmp(&q[0]));
        for p in &a {
            let brute = b
                .iter()
                .map(|q| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                .fold(f64::INFINITY, f64::min);
            assert_eq!(nearest_sq(&by_u, p).to_bits(), brute.to_bits());
        }
    }

    fn line(v: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n).map(|i| [i as f64 * 1e-4, v]).collect()
    }

    #[test]
    fn identical_drawings_match_and_shifted_ones_do_not() {
        let a = line(0.0, 300);
        let same = compare(&a, &a, 0.002);
        assert_eq!(same.iou, 1.0);
        assert_eq!(same.ink_coverage, 1.0);
        assert_eq!(same.chamfer_mm, Some(0.0));
        // 1 mm apart with a 2 mm nib: the strokes overlap by half.
        let half = compare(&line(0.001, 300), &a, 0.002);
        assert!(half.iou > 0.2 && half.iou < 0.5, "{half:?}");
        let d = half.chamfer_mm.unwrap();
        assert!((d - 1.0).abs() < 0.01, "{d}");
        let far = compare(&line(0.01, 300), &a, 0.002);
        assert_eq!(far.iou, 0.0);
        assert!(compare(&[], &a, 0.002).chamfer_mm.is_none());
    }

    #[test]
    fn rmse_of_a_constant_offset() {
        let a = [0.0, 0.1, 0.2];
        let b = [0.001, 0.101, 0.201, 9.0];
        assert!((rmse_mm(&a, &b).unwrap() - 1.0).abs() < 1e-9);
        assert!(rmse_mm(&[], &b).is_none());
    }
}
