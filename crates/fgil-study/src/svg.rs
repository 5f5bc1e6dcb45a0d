//! Line charts as SVG: axes with ticks, labelled series, a legend. Enough for the study's
//! figures, with no plotting dependency.

use crate::error::StudyResult;
use std::fmt::Write;
use std::path::Path;

/// One line of a chart.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// x values.
    pub xs: Vec<f64>,
    /// y values.
    pub ys: Vec<f64>,
    /// Drawn dashed (e.g. the reference).
    pub dashed: bool,
}

const COLORS: [&str; 8] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#17becf",
];

fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let first = (lo / step).ceil() * step;
    (0..)
        .map(|i| first + i as f64 * step)
        .take_while(|t| *t <= hi + 1e-9 * step)
        .collect()
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Writes a chart of `series` to `path`.
pub fn line_chart(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> StudyResult<()> {
    let f = Frame::fit(series);
    let mut svg = String::new();
    let _ = writeln!(
        svg,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{}" height="{}" font-family="sans-serif" font-size="12">"#,
        f.w, f.h
    );
    let _ = writeln!(svg, r#"<rect width="100%" height="100%" fill="white"/>"#);
    f.axes(&mut svg, title, x_label, y_label);
    for (i, s) in series.iter().enumerate() {
        f.series(&mut svg, i, s);
    }
    svg.push_str("</svg>\n");
    Ok(fgil_log::staged::write_file(path, svg.as_bytes())?)
}

/// The chart's layout [px] and the data range it shows.
struct Frame {
    w: f64,
    h: f64,
    left: f64,
    top: f64,
    /// Plot area width and height.
    pw: f64,
    ph: f64,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
}

impl Frame {
    /// The range of every finite point, y padded by 5 %.
    fn fit(series: &[Series]) -> Self {
        let (w, h, left, right, top, bottom) = (760.0, 420.0, 70.0, 200.0, 36.0, 50.0);
        let pts = series
            .iter()
            .flat_map(|s| s.xs.iter().zip(&s.ys))
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for (&x, &y) in pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x0 > x1 {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        let pad = ((y1 - y0) * 0.05).max(1e-9);
        Self {
            w,
            h,
            left,
            top,
            pw: w - left - right,
            ph: h - top - bottom,
            x0,
            x1: if x1 > x0 { x1 } else { x0 + 1.0 },
            y0: y0 - pad,
            y1: y1 + pad,
        }
    }

    fn sx(&self, x: f64) -> f64 {
        self.left + (x - self.x0) / (self.x1 - self.x0) * self.pw
    }

    fn sy(&self, y: f64) -> f64 {
        self.top + (self.y1 - y) / (self.y1 - self.y0) * self.ph
    }

    /// Title, plot frame, grid lines with tick labels, axis labels.
    fn axes(&self, svg: &mut String, title: &str, x_label: &str, y_label: &str) {
        let (left, top, pw, ph) = (self.left, self.top, self.pw, self.ph);
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="22" font-size="14" text-anchor="middle">{}</text>"#,
            left + pw / 2.0,
            escape(title)
        );
        let _ = writeln!(
            svg,
            r##"<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="#444"/>"##
        );
        for t in nice_ticks(self.x0, self.x1) {
            let x = self.sx(t);
            let _ = writeln!(
                svg,
                r##"<line x1="{x:.1}" y1="{}" x2="{x:.1}" y2="{}" stroke="#ddd"/><text x="{x:.1}" y="{}" text-anchor="middle">{}</text>"##,
                top,
                top + ph,
                top + ph + 16.0,
                fmt_tick(t)
            );
        }
        for t in nice_ticks(self.y0, self.y1) {
            let y = self.sy(t);
            let _ = writeln!(
                svg,
                r##"<line x1="{left}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#ddd"/><text x="{}" y="{:.1}" text-anchor="end">{}</text>"##,
                left + pw,
                left - 6.0,
                y + 4.0,
                fmt_tick(t)
            );
        }
        let _ = writeln!(
            svg,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            left + pw / 2.0,
            self.h - 12.0,
            escape(x_label)
        );
        let _ = writeln!(
            svg,
            r#"<text transform="translate(16,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
            top + ph / 2.0,
            escape(y_label)
        );
    }

    /// Series `i` as a path (at most ~1500 points) and its legend entry.
    fn series(&self, svg: &mut String, i: usize, s: &Series) {
        let color = if s.dashed {
            "#000000"
        } else {
            COLORS[i % COLORS.len()]
        };
        let dash = if s.dashed {
            r#" stroke-dasharray="6,4""#
        } else {
            ""
        };
        let mut d = String::new();
        let step = (s.xs.len() / 1500).max(1); // keep files small
        for (j, (&x, &y)) in s.xs.iter().zip(&s.ys).enumerate().step_by(step) {
            if x.is_finite() && y.is_finite() {
                let m = if j == 0 { "M" } else { "L" };
                let _ = write!(d, "{m}{:.1},{:.1} ", self.sx(x), self.sy(y));
            }
        }
        let _ = writeln!(
            svg,
            r#"<path d="{d}" fill="none" stroke="{color}" stroke-width="1.4"{dash}/>"#
        );
        let (lx, ly) = (self.left + self.pw, self.top + 10.0 + 18.0 * i as f64);
        let _ = writeln!(
            svg,
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{color}" stroke-width="2"{dash}/><text x="{}" y="{}">{}</text>"#,
            lx + 12.0,
            lx + 36.0,
            lx + 42.0,
            ly + 4.0,
            escape(&s.label)
        );
    }
}

fn fmt_tick(t: f64) -> String {
    let s = format!("{t:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(
            nice_ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        let t = nice_ticks(-3.3, 7.9);
        assert!(t.first().is_some_and(|&v| v >= -3.3) && t.last().is_some_and(|&v| v <= 7.9));
        assert_eq!(fmt_tick(0.25), "0.25");
    }

    #[test]
    fn writes_a_chart() {
        let dir = std::env::temp_dir().join(format!("fgil-svg-{}", std::process::id()));
        std::fs::create_dir_all(&dir)
            .map_err(|e| e.to_string())
            .ok();
        let p = dir.join("c.svg");
        let s = Series {
            label: "a<b".into(),
            xs: vec![0.0, 1.0],
            ys: vec![1.0, 2.0],
            dashed: true,
        };
        line_chart(&p, "t", "x", "y", &[s]).ok();
        let text = std::fs::read_to_string(&p).unwrap_or_default();
        assert!(
            text.starts_with("<svg")
                && text.contains("a&lt;b")
                && text.contains("stroke-dasharray")
        );
    }
}
