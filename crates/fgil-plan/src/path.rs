//! The nib's path on the board, timed.
//!
//! Each move is a straight line (or a stroke's polyline, by arc length) travelled rest to rest
//! with a trapezoidal speed profile: acceleration `a` up to the speed `v`, cruise, deceleration
//! `a` to rest; a move too short to reach `v` peaks at `√(L·a)`. A stroke stops at every corner
//! sharper than `corner_deg`, so the acceleration limit holds there too; smoother corners (the
//! font's arcs, 10° apart) are taken at speed.

use fgil_font::Stroke;
use fgil_sim::operator::OperatorParams;

/// How the planned hand writes.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanParams {
    /// Writing speed [m/s] (default: the simulated operator's, i.e. the demonstrations').
    pub speed_m_s: f64,
    /// Speed of pen-up travel and of pressing and lifting [m/s].
    pub travel_speed_m_s: f64,
    /// Acceleration limit of every move [m/s²].
    pub accel_m_s2: f64,
    /// Height of the nib above the board between strokes [m].
    pub hover_m: f64,
    /// Depth of the nib below the board surface while it writes [m]: the nib spring's
    /// compression at the pressing force.
    pub press_depth_m: f64,
    /// A stroke stops at a corner sharper than this [°].
    pub corner_deg: f64,
    /// Rest before the first move and after the last [s].
    pub settle_secs: f64,
    /// What the IK does with the hand's spin about the pen.
    pub spin: Spin,
}

/// The hand's rotation about the pen axis, which the nib's position and the pen axis leave free.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Spin {
    /// Held fixed in the world (the whole pen-down orientation tracked), as the simulated
    /// operator holds the hand in every demonstration: the wrist turns against the base.
    Held,
    /// Left to the posture term (only the pen axis tracked): the wrist keeps its start angle
    /// and the hand turns with the base — a posture the demonstrations never show.
    Free,
}

impl Default for PlanParams {
    fn default() -> Self {
        let operator = OperatorParams::default();
        Self {
            speed_m_s: operator.speed_m_s,
            travel_speed_m_s: 1.5 * operator.speed_m_s,
            accel_m_s2: 0.5,
            hover_m: operator.hover_m,
            // ~1.2 N on the 1000 N/m nib spring: what the teachings press.
            press_depth_m: 0.0012,
            corner_deg: 30.0,
            settle_secs: 0.4,
            spin: Spin::Held,
        }
    }
}

/// One tick of the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Nib in board coordinates (u, v) and height above the surface [m].
    pub uvz_m: [f64; 3],
    /// The nib is meant to write.
    pub pressing: bool,
    /// The character (index in the text) this point belongs to.
    pub char_index: usize,
}

/// The nib path sampled every control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct NibPath {
    /// Sample period [s].
    pub dt_secs: f64,
    /// One point per tick.
    pub points: Vec<PathPoint>,
}

/// Arc length at time `t` of a rest-to-rest move of length `len` (speed `v`, accel `a`), and
/// the move's duration.
fn trapezoid(len: f64, v: f64, a: f64) -> (f64, impl Fn(f64) -> f64) {
    let v_peak = v.min((len * a).sqrt());
    let t_acc = v_peak / a;
    let cruise = if v_peak > 0.0 {
        (len - v_peak * t_acc) / v_peak
    } else {
        0.0
    };
    let total = 2.0 * t_acc + cruise.max(0.0);
    let s = move |t: f64| {
        if t <= t_acc {
            0.5 * a * t * t
        } else if t <= total - t_acc {
            0.5 * a * t_acc * t_acc + v_peak * (t - t_acc)
        } else {
            (len - 0.5 * a * (total - t).powi(2)).min(len)
        }
    };
    (total, s)
}

/// Appends the ticks of a rest-to-rest move along the polyline `pts` (board u, v, z).
fn push_move(out: &mut NibPath, pts: &[[f64; 3]], v: f64, a: f64, tag: (bool, usize)) {
    let lens: Vec<f64> = pts.windows(2).map(|w| dist(&w[0], &w[1])).collect();
    let len: f64 = lens.iter().sum();
    if len <= 0.0 {
        return;
    }
    let (total, s_of_t) = trapezoid(len, v, a);
    let n = (total / out.dt_secs).ceil().max(1.0) as usize;
    let (mut seg, mut seg_start) = (0, 0.0);
    for i in 1..=n {
        let s = s_of_t((i as f64 * out.dt_secs).min(total));
        while seg + 1 < lens.len() && s > seg_start + lens[seg] {
            seg_start += lens[seg];
            seg += 1;
        }
        let f = if lens[seg] > 0.0 {
            ((s - seg_start) / lens[seg]).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let (p, q) = (pts[seg], pts[seg + 1]);
        out.points.push(PathPoint {
            uvz_m: [0, 1, 2].map(|k| p[k] + (q[k] - p[k]) * f),
            pressing: tag.0,
            char_index: tag.1,
        });
    }
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Splits a stroke at corners sharper than `corner_deg` (each piece travelled rest to rest).
fn pieces(stroke: &Stroke, corner_deg: f64) -> Vec<Vec<[f64; 2]>> {
    let mut out = vec![vec![stroke[0]]];
    for i in 1..stroke.len() {
        if let Some(piece) = out.last_mut() {
            piece.push(stroke[i]);
        }
        if let Some(c) = stroke.get(i + 1) {
            let (a, b) = (stroke[i - 1], stroke[i]);
            let (d1, d2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
            let cos = (d1[0] * d2[0] + d1[1] * d2[1]) / (d1[0].hypot(d1[1]) * d2[0].hypot(d2[1]));
            if cos.is_finite() && cos.acos().to_degrees() > corner_deg {
                out.push(vec![b]);
            }
        }
    }
    out.retain(|p| p.len() > 1);
    out
}

/// The timed nib path writing `chars` (each character's strokes in board coordinates [m]).
pub fn nib_path(chars: &[(char, Vec<Stroke>)], p: &PlanParams, dt_secs: f64) -> NibPath {
    let mut out = NibPath {
        dt_secs,
        points: Vec::new(),
    };
    let strokes = chars
        .iter()
        .enumerate()
        .flat_map(|(i, (_, ss))| ss.iter().filter(|s| s.len() > 1).map(move |s| (i, s)));
    let (hover, depth) = (p.hover_m, -p.press_depth_m);
    let settle = (p.settle_secs / dt_secs).round() as usize;
    let mut strokes = strokes.peekable();
    // At rest above the first stroke, then from stroke to stroke.
    let mut at = match strokes.peek() {
        Some(&(ci, s)) => {
            let start = [s[0][0], s[0][1], hover];
            out.points
                .extend(std::iter::repeat_n(point(start, false, ci), settle));
            start
        }
        None => return out,
    };
    for (ci, stroke) in strokes {
        let start = [stroke[0][0], stroke[0][1], hover];
        push_move(
            &mut out,
            &[at, start],
            p.travel_speed_m_s,
            p.accel_m_s2,
            (false, ci),
        );
        let down = [start[0], start[1], depth];
        push_move(
            &mut out,
            &[start, down],
            p.travel_speed_m_s,
            p.accel_m_s2,
            (true, ci),
        );
        for piece in pieces(stroke, p.corner_deg) {
            let pts: Vec<[f64; 3]> = piece.iter().map(|q| [q[0], q[1], depth]).collect();
            push_move(&mut out, &pts, p.speed_m_s, p.accel_m_s2, (true, ci));
        }
        let end = stroke[stroke.len() - 1];
        let (low, up) = ([end[0], end[1], depth], [end[0], end[1], hover]);
        push_move(
            &mut out,
            &[low, up],
            p.travel_speed_m_s,
            p.accel_m_s2,
            (false, ci),
        );
        at = up;
    }
    if let Some(last) = out.points.last().copied() {
        out.points.extend(std::iter::repeat_n(
            PathPoint {
                pressing: false,
                ..last
            },
            settle,
        ));
    }
    out
}

fn point(uvz_m: [f64; 3], pressing: bool, char_index: usize) -> PathPoint {
    PathPoint {
        uvz_m,
        pressing,
        char_index,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_move_is_rest_to_rest_within_the_speed_and_acceleration_limits() {
        let p = PlanParams::default();
        let strokes = vec![('L', vec![vec![[0.0, 0.0], [0.0, -0.03], [0.02, -0.03]]])];
        let path = nib_path(&strokes, &p, 0.002);
        let pts: Vec<[f64; 3]> = path.points.iter().map(|q| q.uvz_m).collect();
        let v: Vec<f64> = pts.windows(2).map(|w| dist(&w[0], &w[1]) / 0.002).collect();
        let a: Vec<f64> = v.windows(2).map(|w| (w[1] - w[0]).abs() / 0.002).collect();
        let v_max = v.iter().copied().fold(0.0, f64::max);
        let a_max = a.iter().copied().fold(0.0, f64::max);
        assert!(v_max <= p.travel_speed_m_s * 1.001, "{v_max}");
        // The L's corner is sharp: the stroke stops there, so even the vector acceleration
        // (second differences of the sampled points) stays within the limit.
        assert!(a_max <= p.accel_m_s2 * 1.05, "{a_max}");
        let writing = path
            .points
            .iter()
            .filter(|q| q.pressing && q.uvz_m[2] < -1e-4)
            .count();
        // The two legs (3 cm + 2 cm) at 4 cm/s with an accel/decel phase each: > 1.25 s.
        assert!(writing as f64 * 0.002 > 1.25, "{writing}");
        assert_eq!(path.points.first().map(|q| q.uvz_m[2]), Some(p.hover_m));
        assert_eq!(path.points.last().map(|q| q.uvz_m[2]), Some(p.hover_m));
    }

    #[test]
    fn a_sharp_corner_stops_the_stroke_and_an_arc_does_not() {
        let corner = vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.01]];
        assert_eq!(pieces(&corner, 30.0).len(), 2);
        let arc: Stroke = (0..=9)
            .map(|i| {
                let t = (i as f64 * 10.0).to_radians();
                [t.cos() * 0.01, t.sin() * 0.01]
            })
            .collect();
        assert_eq!(pieces(&arc, 30.0).len(), 1);
    }
}
