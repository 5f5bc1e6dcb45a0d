//! The map and the lines as PNG figures (plotters on an RGB buffer, encoded by `png`).
//!
//! The font is DejaVu Sans, shipped in `assets/fonts` under its own license: plotters' bitmap
//! backend has no font of its own, and a system font is not there on every machine.

use crate::error::{StabilityError, StabilityResult};
use crate::map::Cell;
use crate::report::{LineReport, Report};
use plotters::prelude::*;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() -> StabilityResult<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(StabilityError::Config(
            "the figure font does not load".into(),
        ))
    }
}

/// Draws with `draw` on a `w × h` canvas and writes the PNG to `path` (staged: a temporary
/// name, then renamed).
fn write_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> StabilityResult<()> {
    register_font()?;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root).map_err(|e| StabilityError::Config(format!("figure: {e}")))?;
        root.present()
            .map_err(|e| StabilityError::Config(format!("figure: {e}")))?;
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| StabilityError::Config(format!("png: {e}")))?;
        wr.write_image_data(&rgb)
            .map_err(|e| StabilityError::Config(format!("png: {e}")))?;
    }
    Ok(fgil_log::staged::write_file(path, &bytes)?)
}

/// Blue below ρ = 1 (full at 0.9), white at 1, red above (full at 2).
fn rho_color(rho: f64) -> RGBColor {
    let t = if rho >= 1.0 {
        (rho - 1.0).min(1.0)
    } else {
        ((rho - 1.0) / 0.1).max(-1.0)
    };
    let fade = |x: f64| (255.0 * (1.0 - x.abs())) as u8;
    if t >= 0.0 {
        RGBColor(255, fade(t), fade(t))
    } else {
        RGBColor(fade(t), fade(t), 255)
    }
}

/// A plotters error as text (the drawing closures' error type).
fn text(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The series' legend, boxed, at `pos`.
fn legend<'a, 'b: 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, CT>,
    pos: SeriesLabelPosition,
    size: u32,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(pos)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FAMILY, size))
        .draw()
        .map_err(text)
}

type Flat<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// The sorted distinct values of one gain over `cells` and each one's cell edges (midway to
/// its neighbours; half a spacing beyond the ends), so that uneven lists draw true widths.
fn grid_axis(cells: &[&Cell], f: fn(&Cell) -> f64) -> Vec<(f64, f64, f64)> {
    let mut v: Vec<f64> = cells.iter().map(|c| f(c)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    let n = v.len();
    (0..n)
        .map(|i| {
            let left = if i > 0 {
                (v[i] + v[i - 1]) / 2.0
            } else if n > 1 {
                v[0] - (v[1] - v[0]) / 2.0
            } else {
                v[0] - 0.5
            };
            let right = if i + 1 < n {
                (v[i] + v[i + 1]) / 2.0
            } else {
                2.0 * v[i] - left
            };
            (v[i], left, right)
        })
        .collect()
}

/// The edges of value `x` on an axis from [`grid_axis`].
fn edges(axis: &[(f64, f64, f64)], x: f64) -> (f64, f64) {
    axis.iter()
        .find(|a| a.0 == x)
        .map_or((x - 0.5, x + 0.5), |a| (a.1, a.2))
}

/// The map at one Ki: median ρ over Kp × Kd, with the lines' onsets.
pub fn map_png(path: &Path, report: &Report, ki: f64) -> StabilityResult<()> {
    let cells: Vec<&Cell> = report.map.iter().filter(|c| c.ki == ki).collect();
    let (kp, kd) = (grid_axis(&cells, |c| c.kp), grid_axis(&cells, |c| c.kd));
    let (Some(p0), Some(p1), Some(d0), Some(d1)) = (kp.first(), kp.last(), kd.first(), kd.last())
    else {
        return Err(StabilityError::Config(format!("no map cells at Ki = {ki}")));
    };
    let (x, y) = (p0.1..p1.2, d0.1..d1.2);
    write_png(path, (900, 700), |root| {
        root.fill(&WHITE).map_err(text)?;
        let caption =
            format!("median spectral radius of the lifted loop along the run (Ki = {ki})");
        let mut chart = ChartBuilder::on(root)
            .caption(caption, (FAMILY, 20))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(x, y)
            .map_err(text)?;
        chart
            .configure_mesh()
            .x_desc("Kp [rad/rad]")
            .y_desc("Kd [s]")
            .label_style((FAMILY, 14))
            .disable_mesh()
            .draw()
            .map_err(text)?;
        heat_cells(&mut chart, &cells, (&kp, &kd))?;
        map_marks(&mut chart, report)?;
        legend(&mut chart, SeriesLabelPosition::LowerRight, 14)
    })
}

type Axis = [(f64, f64, f64)];

/// One coloured cell per gain pair, its median ρ written in it; grey where the eigenvalues of
/// half the run's steps or more could not be computed.
fn heat_cells(
    chart: &mut Flat<'_, '_>,
    cells: &[&Cell],
    (kp, kd): (&Axis, &Axis),
) -> Result<(), String> {
    let corners = |c: &Cell| {
        let ((x0, x1), (y0, y1)) = (edges(kp, c.kp), edges(kd, c.kd));
        [(x0, y0), (x1, y1)]
    };
    let color = |c: &Cell| match 2 * c.failed_steps >= c.steps.max(1) {
        true => RGBColor(160, 160, 160),
        false => rho_color(c.rho_median),
    };
    chart
        .draw_series(
            cells
                .iter()
                .map(|c| Rectangle::new(corners(c), color(c).filled())),
        )
        .map_err(text)?;
    let label = |c: &Cell| {
        let [(x0, y0), (x1, y1)] = corners(c);
        let at = (x0 + 0.15 * (x1 - x0), y0 + 0.7 * (y1 - y0));
        Text::new(format!("{:.2}", c.rho_median), at, (FAMILY, 10))
    };
    chart
        .draw_series(cells.iter().map(|c| label(c)))
        .map_err(text)?;
    Ok(())
}

/// The measured onsets (crosses) and the linearized run's gains (a circle).
fn map_marks(chart: &mut Flat<'_, '_>, report: &Report) -> Result<(), String> {
    chart
        .draw_series(
            onset_marks(report)
                .into_iter()
                .map(|p| Cross::new(p, 8, BLACK.stroke_width(3))),
        )
        .map_err(text)?
        .label("onset measured in simulation")
        .legend(|p| Cross::new(p, 6, BLACK.stroke_width(3)));
    let nominal = (report.nominal_gains[0], report.nominal_gains[2]);
    chart
        .draw_series(std::iter::once(Circle::new(
            nominal,
            8,
            BLACK.stroke_width(2),
        )))
        .map_err(text)?
        .label("the run linearized (its gains)")
        .legend(|p| Circle::new(p, 6, BLACK.stroke_width(2)));
    Ok(())
}

/// Where each simulated line started to oscillate, in (Kp, Kd).
fn onset_marks(report: &Report) -> Vec<(f64, f64)> {
    report
        .lines
        .iter()
        .filter_map(|l| {
            let at = l.measured_onset?;
            let [kp, _, kd] = l.base;
            match l.varied {
                crate::sweep::Varied::Kp => Some((at, kd)),
                crate::sweep::Varied::Kd => Some((kp, at)),
                crate::sweep::Varied::Ki => None,
            }
        })
        .collect()
}

/// The lines (predicted ρ and the measured index against its threshold, log scale) and the
/// trace of ρ along the run at its gains.
pub fn lines_png(path: &Path, report: &Report) -> StabilityResult<()> {
    write_png(path, (1200, 900), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((2, 2));
        for (panel, line) in panels.iter().zip(&report.lines) {
            line_panel(panel, line)?;
        }
        if let Some(panel) = panels.get(3) {
            trace_panel(panel, report)?;
        }
        Ok(())
    })
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// The gains a line holds, in words.
fn held_gains(line: &LineReport) -> String {
    let [kp, ki, kd] = line.base;
    match line.varied {
        crate::sweep::Varied::Kp => format!("Ki {ki}, Kd {kd}"),
        crate::sweep::Varied::Kd => format!("Kp {kp}, Ki {ki}"),
        crate::sweep::Varied::Ki => format!("Kp {kp}, Kd {kd}"),
    }
}

fn line_panel(area: &Area<'_>, line: &LineReport) -> Result<(), String> {
    let g: Vec<f64> = line.points.iter().map(|p| p.gain).collect();
    let (g0, g1) = (g[0], g[g.len() - 1].max(g[0] + 1e-9));
    let held = held_gains(line);
    let name = line.varied.name();
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{name} line ({held})"), (FAMILY, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(g0..g1, (0.1f64..20.0).log_scale())
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("ρ; measured index / threshold")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(text)?;
    let clamp = |v: f64| v.clamp(0.1, 20.0);
    let column = |f: &dyn Fn(&crate::report::LinePoint) -> f64| -> Vec<(f64, f64)> {
        let ys = line.points.iter().map(|p| clamp(f(p)));
        g.iter()
            .copied()
            .zip(ys)
            .filter(|(_, y)| y.is_finite())
            .collect()
    };
    let series = [
        (
            "predicted median ρ",
            BLUE,
            column(&|p| p.predicted.rho_median),
        ),
        ("predicted max ρ", CYAN, column(&|p| p.predicted.rho_max)),
        (
            "measured: command index / threshold",
            RED,
            column(&|p| p.index_ratio.unwrap_or(f64::NAN)),
        ),
    ];
    for (label, color, pts) in series {
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(text)?;
        labelled_line(&mut chart, pts, color, label.to_string())?;
    }
    unit_line(&mut chart, g0, g1)?;
    legend(&mut chart, SeriesLabelPosition::UpperLeft, 12)
}

fn trace_panel(area: &Area<'_>, report: &Report) -> Result<(), String> {
    let t = &report.trace_t_secs;
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-3);
    let (pid, alone) = (&report.trace.rho, &report.trace_network_alone.rho);
    let top = pid
        .iter()
        .chain(alone)
        .copied()
        .fold(1.1, f64::max)
        .min(10.0);
    let mut chart = ChartBuilder::on(area)
        .caption("ρ along the run", (FAMILY, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t1, 0.8..top)
        .map_err(text)?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("ρ(A_k)")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(text)?;
    let [kp, ki, kd] = report.nominal_gains;
    for (label, color, rho) in [
        (format!("PID Kp {kp}, Ki {ki}, Kd {kd}"), RED, pid),
        ("the network alone".to_string(), BLUE, alone),
    ] {
        let pts: Vec<(f64, f64)> = t
            .iter()
            .copied()
            .zip(rho.iter().map(|r| r.min(top)))
            .collect();
        labelled_line(&mut chart, pts, color, label)?;
    }
    unit_line(&mut chart, 0.0, t1)?;
    legend(&mut chart, SeriesLabelPosition::UpperRight, 12)
}

/// A chart with a linear x axis and any y axis (linear or logarithmic).
type Line2d<'a, 'b, Y> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>;

/// A line through `pts` in `color`, with its entry in the legend.
fn labelled_line<Y: Ranged<ValueType = f64>>(
    chart: &mut Line2d<'_, '_, Y>,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    label: String,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(pts, color.stroke_width(2)))
        .map_err(text)?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
    Ok(())
}

/// The stability boundary ρ = 1 from `x0` to `x1`.
fn unit_line<Y: Ranged<ValueType = f64>>(
    chart: &mut Line2d<'_, '_, Y>,
    x0: f64,
    x1: f64,
) -> Result<(), String> {
    chart
        .draw_series(LineSeries::new(
            vec![(x0, 1.0), (x1, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(text)?;
    Ok(())
}
