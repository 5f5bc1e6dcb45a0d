//! A single-stroke font: A–Z, 0–9, plus circles and straight lines, as pen strokes.
//!
//! Glyphs live in a box 0.6 wide and 1 high (unit = character height), origin at the bottom
//! left; each stroke is a polyline drawn with the pen down. Arcs are sampled every 10°.

mod error;
pub use error::FontError;

/// What the font's functions return.
pub type FontResult<T> = std::result::Result<T, FontError>;

/// The character height a drawing of text is given when none is asked for [m]: the study's
/// and the demonstrations' (3 cm), for `teach`, `plan`, `write`, the demo and Python.
pub const DEFAULT_CHAR_HEIGHT_M: f64 = 0.03;
/// [`DEFAULT_CHAR_HEIGHT_M`] as the command line writes it (a test checks they agree).
pub const DEFAULT_CHAR_HEIGHT: &str = "3cm";

/// A pen-down polyline, in glyph or board units.
pub type Stroke = Vec<[f64; 2]>;

fn arc(cx: f64, cy: f64, rx: f64, ry: f64, deg0: f64, deg1: f64) -> Stroke {
    let n = (((deg1 - deg0).abs() / 10.0).ceil() as usize).max(2);
    (0..=n)
        .map(|i| {
            let t = (deg0 + (deg1 - deg0) * i as f64 / n as f64).to_radians();
            [cx + rx * t.cos(), cy + ry * t.sin()]
        })
        .collect()
}

fn join(mut a: Stroke, b: Stroke) -> Stroke {
    a.extend(b);
    a
}

fn l(points: &[[f64; 2]]) -> Stroke {
    points.to_vec()
}

/// The strokes of one glyph, or an error naming it.
pub fn glyph(c: char) -> FontResult<Vec<Stroke>> {
    let g = match c.to_ascii_uppercase() {
        'A' => vec![
            l(&[[0.0, 0.0], [0.3, 1.0], [0.6, 0.0]]),
            l(&[[0.1, 0.35], [0.5, 0.35]]),
        ],
        'B' => vec![
            l(&[[0.0, 0.0], [0.0, 1.0]]),
            join(
                join(
                    l(&[[0.0, 1.0], [0.35, 1.0]]),
                    arc(0.35, 0.77, 0.2, 0.23, 90.0, -90.0),
                ),
                l(&[[0.0, 0.54]]),
            ),
            join(
                join(
                    l(&[[0.0, 0.54], [0.38, 0.54]]),
                    arc(0.38, 0.27, 0.22, 0.27, 90.0, -90.0),
                ),
                l(&[[0.0, 0.0]]),
            ),
        ],
        'C' => vec![arc(0.33, 0.5, 0.3, 0.5, 50.0, 310.0)],
        'D' => vec![join(
            l(&[[0.0, 0.0], [0.0, 1.0], [0.2, 1.0]]),
            join(arc(0.2, 0.5, 0.4, 0.5, 90.0, -90.0), l(&[[0.0, 0.0]])),
        )],
        'E' => vec![
            l(&[[0.6, 1.0], [0.0, 1.0], [0.0, 0.0], [0.6, 0.0]]),
            l(&[[0.0, 0.5], [0.45, 0.5]]),
        ],
        'F' => vec![
            l(&[[0.6, 1.0], [0.0, 1.0], [0.0, 0.0]]),
            l(&[[0.0, 0.5], [0.45, 0.5]]),
        ],
        'G' => vec![join(
            arc(0.33, 0.5, 0.3, 0.5, 50.0, 360.0),
            l(&[[0.63, 0.45], [0.35, 0.45]]),
        )],
        'H' => vec![
            l(&[[0.0, 1.0], [0.0, 0.0]]),
            l(&[[0.6, 1.0], [0.6, 0.0]]),
            l(&[[0.0, 0.5], [0.6, 0.5]]),
        ],
        'I' => vec![
            l(&[[0.3, 1.0], [0.3, 0.0]]),
            l(&[[0.1, 1.0], [0.5, 1.0]]),
            l(&[[0.1, 0.0], [0.5, 0.0]]),
        ],
        'J' => vec![join(
            l(&[[0.6, 1.0], [0.6, 0.3]]),
            arc(0.3, 0.3, 0.3, 0.3, 0.0, -180.0),
        )],
        'K' => vec![
            l(&[[0.0, 1.0], [0.0, 0.0]]),
            l(&[[0.6, 1.0], [0.0, 0.4]]),
            l(&[[0.18, 0.58], [0.6, 0.0]]),
        ],
        'L' => vec![l(&[[0.0, 1.0], [0.0, 0.0], [0.6, 0.0]])],
        'M' => vec![l(&[
            [0.0, 0.0],
            [0.0, 1.0],
            [0.3, 0.4],
            [0.6, 1.0],
            [0.6, 0.0],
        ])],
        'N' => vec![l(&[[0.0, 0.0], [0.0, 1.0], [0.6, 0.0], [0.6, 1.0]])],
        'O' => vec![arc(0.3, 0.5, 0.3, 0.5, 90.0, 450.0)],
        'P' => vec![join(
            l(&[[0.0, 0.0], [0.0, 1.0], [0.35, 1.0]]),
            join(arc(0.35, 0.75, 0.25, 0.25, 90.0, -90.0), l(&[[0.0, 0.5]])),
        )],
        'Q' => vec![
            arc(0.3, 0.5, 0.3, 0.5, 90.0, 450.0),
            l(&[[0.38, 0.22], [0.62, -0.05]]),
        ],
        'R' => vec![
            join(
                l(&[[0.0, 0.0], [0.0, 1.0], [0.35, 1.0]]),
                join(arc(0.35, 0.75, 0.25, 0.25, 90.0, -90.0), l(&[[0.0, 0.5]])),
            ),
            l(&[[0.3, 0.5], [0.6, 0.0]]),
        ],
        'S' => vec![join(
            arc(0.3, 0.75, 0.28, 0.25, 20.0, 270.0),
            arc(0.3, 0.25, 0.3, 0.25, 90.0, -160.0),
        )],
        'T' => vec![l(&[[0.0, 1.0], [0.6, 1.0]]), l(&[[0.3, 1.0], [0.3, 0.0]])],
        'U' => vec![join(
            join(
                l(&[[0.0, 1.0], [0.0, 0.3]]),
                arc(0.3, 0.3, 0.3, 0.3, 180.0, 360.0),
            ),
            l(&[[0.6, 1.0]]),
        )],
        'V' => vec![l(&[[0.0, 1.0], [0.3, 0.0], [0.6, 1.0]])],
        'W' => vec![l(&[
            [0.0, 1.0],
            [0.15, 0.0],
            [0.3, 0.6],
            [0.45, 0.0],
            [0.6, 1.0],
        ])],
        'X' => vec![l(&[[0.0, 1.0], [0.6, 0.0]]), l(&[[0.6, 1.0], [0.0, 0.0]])],
        'Y' => vec![
            l(&[[0.0, 1.0], [0.3, 0.5], [0.6, 1.0]]),
            l(&[[0.3, 0.5], [0.3, 0.0]]),
        ],
        'Z' => vec![l(&[[0.0, 1.0], [0.6, 1.0], [0.0, 0.0], [0.6, 0.0]])],
        '0' => vec![
            arc(0.3, 0.5, 0.3, 0.5, 90.0, 450.0),
            l(&[[0.05, 0.2], [0.55, 0.8]]),
        ],
        '1' => vec![
            l(&[[0.1, 0.8], [0.35, 1.0], [0.35, 0.0]]),
            l(&[[0.1, 0.0], [0.6, 0.0]]),
        ],
        '2' => vec![join(
            arc(0.3, 0.7, 0.3, 0.3, 160.0, -30.0),
            l(&[[0.0, 0.0], [0.6, 0.0]]),
        )],
        '3' => vec![join(
            arc(0.28, 0.76, 0.27, 0.24, 150.0, -90.0),
            arc(0.28, 0.27, 0.3, 0.27, 90.0, -150.0),
        )],
        '4' => vec![l(&[[0.45, 0.0], [0.45, 1.0], [0.0, 0.3], [0.6, 0.3]])],
        '5' => vec![join(
            l(&[[0.55, 1.0], [0.05, 1.0], [0.0, 0.55]]),
            arc(0.28, 0.32, 0.32, 0.32, 135.0, -150.0),
        )],
        '6' => vec![join(
            arc(0.33, 0.6, 0.3, 0.4, 60.0, 180.0),
            arc(0.3, 0.3, 0.3, 0.3, 180.0, 540.0),
        )],
        '7' => vec![l(&[[0.0, 1.0], [0.6, 1.0], [0.2, 0.0]])],
        '8' => vec![join(
            arc(0.3, 0.76, 0.25, 0.24, 270.0, -90.0),
            arc(0.3, 0.26, 0.3, 0.26, 90.0, 450.0),
        )],
        '9' => vec![join(
            arc(0.3, 0.7, 0.3, 0.3, 0.0, 360.0),
            l(&[[0.6, 0.7], [0.5, 0.0]]),
        )],
        ' ' => vec![],
        other => return Err(FontError::UnknownGlyph(other)),
    };
    Ok(g)
}

/// Checks every character of `text` before any work.
pub fn check_text(text: &str) -> FontResult<()> {
    if text.trim().is_empty() {
        return Err(FontError::EmptyText);
    }
    text.chars().try_for_each(|c| glyph(c).map(|_| ()))
}

/// `text` laid out left to right, characters `height_m` high with 0.25 height of spacing,
/// centred on the origin, in board coordinates [m] (u right, v up).
pub fn text_strokes(text: &str, height_m: f64) -> FontResult<Vec<Stroke>> {
    Ok(text_strokes_by_char(text, height_m)?
        .into_iter()
        .flat_map(|(_, strokes)| strokes)
        .collect())
}

/// [`text_strokes`], each character with its strokes (a space has none).
pub fn text_strokes_by_char(text: &str, height_m: f64) -> FontResult<Vec<(char, Vec<Stroke>)>> {
    check_text(text)?;
    let advance = 0.85 * height_m;
    let n = text.chars().count() as f64;
    let width = n * advance - 0.25 * height_m;
    let mut out = Vec::new();
    for (i, c) in text.chars().enumerate() {
        let x0 = -width / 2.0 + i as f64 * advance;
        let strokes = glyph(c)?
            .iter()
            .map(|s| {
                s.iter()
                    .map(|[x, y]| [x0 + x * height_m, (y - 0.5) * height_m])
                    .collect()
            })
            .collect();
        out.push((c, strokes));
    }
    Ok(out)
}

/// The study's shapes: `circle` (= `circle-1`, radius 2 cm), `circle-2` (radius 3 cm), and
/// `line-1` … `line-5` (8 cm lines: horizontal, vertical, two diagonals, a lower horizontal).
pub fn shape_strokes(name: &str) -> FontResult<Vec<Stroke>> {
    let circle = |r: f64| vec![arc(0.0, 0.0, r, r, 90.0, 450.0)];
    let s = match name {
        "circle" | "circle-1" => circle(0.02),
        "circle-2" => circle(0.03),
        "line-1" => vec![l(&[[-0.04, 0.0], [0.04, 0.0]])],
        "line-2" => vec![l(&[[0.0, 0.04], [0.0, -0.04]])],
        "line-3" => vec![l(&[[-0.028, -0.028], [0.028, 0.028]])],
        "line-4" => vec![l(&[[-0.028, 0.028], [0.028, -0.028]])],
        "line-5" => vec![l(&[[-0.04, -0.02], [0.04, -0.02]])],
        other => return Err(FontError::UnknownShape(other.to_string())),
    };
    Ok(s)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {

    use super::*;

    #[test]
    fn every_advertised_glyph_exists_and_stays_in_its_box() {
        for c in ('A'..='Z').chain('0'..='9') {
            let g = glyph(c).unwrap();
            assert!(!g.is_empty(), "{c}");
            for p in g.iter().flatten() {
                assert!(
                    (-0.1..=0.75).contains(&p[0]) && (-0.1..=1.05).contains(&p[1]),
                    "{c}: {p:?}"
                );
            }
        }
    }

    #[test]
    fn unknown_glyphs_are_named() {
        let e = check_text("AB?").unwrap_err().to_string();
        assert!(e.contains("'?'"), "{e}");
        assert!(shape_strokes("triangle").is_err());
    }

    #[test]
    fn text_is_centred() {
        let s = text_strokes("ABCD", 0.03).unwrap();
        let xs: Vec<f64> = s.iter().flatten().map(|p| p[0]).collect();
        let (lo, hi) = xs
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!((lo + hi).abs() < 0.01, "{lo} {hi}");
    }
}
