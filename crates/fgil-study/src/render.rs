//! Ink as a picture: the board region around the strokes rasterized at 0.25 mm/pixel, ink
//! drawn as discs of the nib width; optionally black over a reference in cyan.

use crate::error::{StudyError, StudyResult};
use std::path::Path;

/// A binary raster of ink on the board.
#[derive(Debug, Clone, PartialEq)]
pub struct Raster {
    /// Width [px].
    pub width: usize,
    /// Height [px].
    pub height: usize,
    /// Row-major, `true` = ink; row 0 is the far edge of the board.
    pub ink: Vec<bool>,
}

/// Pixel size [m].
pub const PIXEL_M: f64 = 0.25e-3;

/// Region of the board drawn: centre (u, v) and half sizes [m].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Region {
    /// Centre (u, v) [m].
    pub center_m: [f64; 2],
    /// Half width, half height [m].
    pub half_m: [f64; 2],
}

impl Region {
    /// The bounding box of `points` with a 5 mm margin (at least 2 cm × 2 cm).
    pub fn around(points: &[[f64; 2]]) -> Self {
        let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
        for p in points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if points.is_empty() {
            return Self {
                center_m: [0.0; 2],
                half_m: [0.01; 2],
            };
        }
        Self {
            center_m: [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0],
            half_m: [
                ((hi[0] - lo[0]) / 2.0 + 0.005).max(0.01),
                ((hi[1] - lo[1]) / 2.0 + 0.005).max(0.01),
            ],
        }
    }
}

/// Rasterizes ink points (board u, v [m]) as discs of `nib_width_m`; consecutive samples
/// closer than 2 mm are joined, so a continuous stroke is a continuous line.
pub fn rasterize(points: &[[f64; 2]], region: &Region, nib_width_m: f64) -> Raster {
    let width = (2.0 * region.half_m[0] / PIXEL_M).ceil() as usize;
    let height = (2.0 * region.half_m[1] / PIXEL_M).ceil() as usize;
    let mut ink = vec![false; width * height];
    let r_px = (nib_width_m / 2.0 / PIXEL_M).max(0.5);
    let to_px = |p: &[f64; 2]| {
        (
            (p[0] - region.center_m[0] + region.half_m[0]) / PIXEL_M,
            (region.center_m[1] + region.half_m[1] - p[1]) / PIXEL_M,
        )
    };
    let mut disc = |cx: f64, cy: f64| {
        let (x0, x1) = (
            (cx - r_px).floor().max(0.0) as usize,
            ((cx + r_px).ceil() as usize).min(width),
        );
        let (y0, y1) = (
            (cy - r_px).floor().max(0.0) as usize,
            ((cy + r_px).ceil() as usize).min(height),
        );
        for y in y0..y1 {
            for x in x0..x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= r_px * r_px {
                    ink[y * width + x] = true;
                }
            }
        }
    };
    for (i, p) in points.iter().enumerate() {
        let (cx, cy) = to_px(p);
        disc(cx, cy);
        if let Some(q) = i.checked_sub(1).map(|j| points[j]) {
            let gap = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if gap < 2e-3 {
                let (qx, qy) = to_px(&q);
                let steps = ((cx - qx).hypot(cy - qy) / 0.5).ceil() as usize;
                for s in 1..steps {
                    let f = s as f64 / steps as f64;
                    disc(qx + (cx - qx) * f, qy + (cy - qy) * f);
                }
            }
        }
    }
    Raster { width, height, ink }
}

/// Writes `drawn` (black) over `reference` (cyan) on white as an RGB PNG.
pub fn write_png(path: &Path, drawn: &Raster, reference: Option<&Raster>) -> StudyResult<()> {
    let mut rgb = vec![255u8; drawn.width * drawn.height * 3];
    for i in 0..drawn.width * drawn.height {
        let px = if drawn.ink[i] {
            [0, 0, 0]
        } else if reference.is_some_and(|r| r.ink.get(i).copied().unwrap_or(false)) {
            [0, 200, 230]
        } else {
            continue;
        };
        rgb[3 * i..3 * i + 3].copy_from_slice(&px);
    }
    save_rgb_png(path, drawn.width, drawn.height, &rgb)
}

/// Encodes an RGB image and writes it to `path` through a staged temporary file.
fn save_rgb_png(path: &Path, width: usize, height: usize, rgb: &[u8]) -> StudyResult<()> {
    let err = |e: &dyn std::fmt::Display| StudyError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let mut bytes = Vec::new();
    let mut enc = png::Encoder::new(&mut bytes, width as u32, height as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    let mut w = enc.write_header().map_err(|e| err(&e))?;
    w.write_image_data(rgb).map_err(|e| err(&e))?;
    w.finish().map_err(|e| err(&e))?;
    Ok(fgil_log::staged::write_file(path, &bytes)?)
}

fn read_rgb(path: &Path) -> StudyResult<(usize, usize, Vec<u8>)> {
    let err = |e: &dyn std::fmt::Display| StudyError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let file = std::fs::File::open(path).map_err(|e| err(&e))?;
    let mut dec = png::Decoder::new(std::io::BufReader::new(file));
    dec.set_transformations(png::Transformations::EXPAND);
    let mut reader = dec.read_info().map_err(|e| err(&e))?;
    let mut buf = vec![0; reader.output_buffer_size().unwrap_or(0)];
    let info = reader.next_frame(&mut buf).map_err(|e| err(&e))?;
    if info.color_type != png::ColorType::Rgb || info.bit_depth != png::BitDepth::Eight {
        return Err(err(&"expected an 8-bit RGB PNG (as write_png writes)"));
    }
    buf.truncate(info.buffer_size());
    Ok((info.width as usize, info.height as usize, buf))
}

/// Tiles PNGs (as [`write_png`] writes them) into one image: `cells[row][col]`, each cell as
/// large as the largest image, 12 px gaps on grey; a missing cell stays grey.
pub fn tile_pngs(cells: &[Vec<Option<std::path::PathBuf>>], out: &Path) -> StudyResult<()> {
    let mut images = Vec::new();
    for row in cells {
        let mut r = Vec::new();
        for c in row {
            r.push(match c {
                Some(p) => Some(read_rgb(p)?),
                None => None,
            });
        }
        images.push(r);
    }
    let flat = || images.iter().flatten().flatten();
    let cw = flat().map(|i| i.0).max().unwrap_or(1);
    let ch = flat().map(|i| i.1).max().unwrap_or(1);
    let cols = cells.iter().map(Vec::len).max().unwrap_or(1);
    let gap = 12;
    let (w, h) = (cols * (cw + gap) + gap, images.len() * (ch + gap) + gap);
    let mut rgb = vec![200u8; w * h * 3];
    for (ri, row) in images.iter().enumerate() {
        for (ci, img) in row.iter().enumerate() {
            let (x0, y0) = (gap + ci * (cw + gap), gap + ri * (ch + gap));
            for y in 0..ch {
                for x in 0..cw {
                    let px = match img {
                        Some((iw, ih, d)) if x < *iw && y < *ih => {
                            let i = 3 * (y * iw + x);
                            [d[i], d[i + 1], d[i + 2]]
                        }
                        Some(_) => [255, 255, 255],
                        None => continue,
                    };
                    let o = 3 * ((y0 + y) * w + x0 + x);
                    rgb[o..o + 3].copy_from_slice(&px);
                }
            }
        }
    }
    save_rgb_png(out, w, h, &rgb)
}
