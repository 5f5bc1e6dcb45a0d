//! The map and the lines as PNG figures (plotters on an RGB buffer, encoded by `png`).
//!
//! The font is DejaVu Sans, shipped in `assets/fonts` under its own license: plotters' bitmap
//! backend has no font of its own, and a system font is not there on every machine.

use crate::map::Cell;
use crate::report::{LineReport, Report};
use fgil_sim::{SimError, SimResult};
use plotters::prelude::*;
use std::path::Path;

const FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn err(what: &str) -> impl Fn(String) -> SimError + '_ {
    move |e| SimError::Config(format!("{what}: {e}"))
}

fn register_font() -> SimResult<()> {
    static ONCE: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *ONCE
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(SimError::Config("the figure font does not load".into()))
    }
}

/// Draws with `draw` on a `w × h` canvas and writes the PNG to `path` (staged: a temporary
/// name, then renamed).
fn write_png(
    path: &Path,
    (w, h): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>) -> Result<(), String>,
) -> SimResult<()> {
    register_font()?;
    let mut rgb = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        draw(&root).map_err(err("figure"))?;
        root.present()
            .map_err(|e| SimError::Config(format!("figure: {e}")))?;
    }
    let mut bytes = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut bytes, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut wr = enc
            .write_header()
            .map_err(|e| SimError::Config(format!("png: {e}")))?;
        wr.write_image_data(&rgb)
            .map_err(|e| SimError::Config(format!("png: {e}")))?;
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

/// The map at one Ki: median ρ over Kp × Kd, with the lines' onsets.
pub fn map_png(path: &Path, report: &Report, ki: f64) -> SimResult<()> {
    let cells: Vec<&Cell> = report.map.iter().filter(|c| c.ki == ki).collect();
    let axis = |f: fn(&Cell) -> f64| {
        let mut v: Vec<f64> = cells.iter().map(|c| f(c)).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        v
    };
    let (kp, kd) = (axis(|c| c.kp), axis(|c| c.kd));
    let step = |v: &[f64]| if v.len() > 1 { v[1] - v[0] } else { 1.0 };
    let (sp, sd) = (step(&kp), step(&kd));
    write_png(path, (900, 700), |root| {
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let x = (kp[0] - sp / 2.0)..(kp[kp.len() - 1] + sp / 2.0);
        let y = (kd[0] - sd / 2.0)..(kd[kd.len() - 1] + sd / 2.0);
        let mut chart = ChartBuilder::on(root)
            .caption(
                format!("median spectral radius of the lifted loop along the run (Ki = {ki})"),
                (FAMILY, 20),
            )
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(55)
            .build_cartesian_2d(x, y)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("Kp [rad/rad]")
            .y_desc("Kd [s]")
            .label_style((FAMILY, 14))
            .disable_mesh()
            .draw()
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(cells.iter().map(|c| {
                Rectangle::new(
                    [
                        (c.kp - sp / 2.0, c.kd - sd / 2.0),
                        (c.kp + sp / 2.0, c.kd + sd / 2.0),
                    ],
                    rho_color(c.rho_median).filled(),
                )
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(cells.iter().map(|c| {
                Text::new(
                    format!("{:.2}", c.rho_median),
                    (c.kp - sp * 0.35, c.kd + sd * 0.2),
                    (FAMILY, 10),
                )
            }))
            .map_err(|e| e.to_string())?;
        let marks = onset_marks(report);
        chart
            .draw_series(
                marks
                    .iter()
                    .map(|&(p, d)| Cross::new((p, d), 8, BLACK.stroke_width(3))),
            )
            .map_err(|e| e.to_string())?
            .label("onset measured in simulation")
            .legend(|(x, y)| Cross::new((x, y), 6, BLACK.stroke_width(3)));
        let (p, d) = (report.nominal_gains[0], report.nominal_gains[2]);
        chart
            .draw_series(std::iter::once(Circle::new(
                (p, d),
                8,
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?
            .label("the run linearized (its gains)")
            .legend(|(x, y)| Circle::new((x, y), 6, BLACK.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::LowerRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FAMILY, 14))
            .draw()
            .map_err(|e| e.to_string())
    })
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
pub fn lines_png(path: &Path, report: &Report) -> SimResult<()> {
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

fn line_panel(area: &Area<'_>, line: &LineReport) -> Result<(), String> {
    let g: Vec<f64> = line.points.iter().map(|p| p.gain).collect();
    let (g0, g1) = (g[0], g[g.len() - 1].max(g[0] + 1e-9));
    let [kp, ki, kd] = line.base;
    let held = match line.varied {
        crate::sweep::Varied::Kp => format!("Ki {ki}, Kd {kd}"),
        crate::sweep::Varied::Kd => format!("Kp {kp}, Ki {ki}"),
        crate::sweep::Varied::Ki => format!("Kp {kp}, Kd {kd}"),
    };
    let name = line.varied.name();
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{name} line ({held})"), (FAMILY, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(g0..g1, (0.1f64..20.0).log_scale())
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc(name)
        .y_desc("ρ; measured index / threshold")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    let clamp = |v: f64| v.clamp(0.1, 20.0);
    let series = [
        (
            "predicted median ρ",
            BLUE,
            line.points
                .iter()
                .map(|p| clamp(p.predicted.rho_median))
                .collect::<Vec<_>>(),
        ),
        (
            "predicted max ρ",
            CYAN,
            line.points
                .iter()
                .map(|p| clamp(p.predicted.rho_max))
                .collect(),
        ),
        (
            "measured: command index / threshold",
            RED,
            line.points
                .iter()
                .map(|p| clamp(p.index_ratio.unwrap_or(f64::NAN)))
                .collect(),
        ),
    ];
    for (label, color, ys) in series {
        let pts: Vec<(f64, f64)> = g
            .iter()
            .copied()
            .zip(ys)
            .filter(|(_, y)| y.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(pts.clone(), color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(|e| e.to_string())?;
    }
    chart
        .draw_series(LineSeries::new(
            vec![(g0, 1.0), (g1, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FAMILY, 12))
        .draw()
        .map_err(|e| e.to_string())
}

fn trace_panel(area: &Area<'_>, report: &Report) -> Result<(), String> {
    let t = &report.trace_t_secs;
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-3);
    let top = report
        .trace
        .rho
        .iter()
        .chain(&report.trace_network_alone.rho)
        .copied()
        .fold(1.1, f64::max)
        .min(10.0);
    let mut chart = ChartBuilder::on(area)
        .caption("ρ along the run", (FAMILY, 18))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..t1, 0.8..top)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc("ρ(A_k)")
        .label_style((FAMILY, 13))
        .draw()
        .map_err(|e| e.to_string())?;
    let [kp, ki, kd] = report.nominal_gains;
    for (label, color, rho) in [
        (
            format!("PID Kp {kp}, Ki {ki}, Kd {kd}"),
            RED,
            &report.trace.rho,
        ),
        (
            "the network alone".to_string(),
            BLUE,
            &report.trace_network_alone.rho,
        ),
    ] {
        let pts: Vec<(f64, f64)> = t
            .iter()
            .copied()
            .zip(rho.iter().map(|r| r.min(top)))
            .collect();
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(2)))
            .map_err(|e| e.to_string())?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
    }
    chart
        .draw_series(LineSeries::new(
            vec![(0.0, 1.0), (t1, 1.0)],
            BLACK.stroke_width(1),
        ))
        .map_err(|e| e.to_string())?;
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FAMILY, 12))
        .draw()
        .map_err(|e| e.to_string())
}
