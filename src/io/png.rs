//! Particle snapshots as PNG: a scatter of discs coloured by a per-particle value on a fixed
//! scale (so frames and runs compare by eye), with a colour bar.

use super::tmp_keeping_extension;
use crate::Real;
use std::path::Path;

/// A diverging blue–white–red ramp for a symmetric scale (0.5 is white).
pub fn diverging(v: f64) -> plotters::style::RGBColor {
    let v = v.clamp(0.0, 1.0);
    let (lo, mid, hi) = (
        [33.0, 102.0, 172.0],
        [247.0, 247.0, 247.0],
        [178.0, 24.0, 43.0],
    );
    let (a, b, s) = if v < 0.5 {
        (lo, mid, v / 0.5)
    } else {
        (mid, hi, (v - 0.5) / 0.5)
    };
    let c = |k: usize| (a[k] + s * (b[k] - a[k])).round() as u8;
    plotters::style::RGBColor(c(0), c(1), c(2))
}

/// A perceptually ordered blue–green–yellow ramp (viridis-like), `v ∈ [0, 1]`.
pub fn viridis(v: f64) -> plotters::style::RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let v = v.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if v <= b {
            let s = (v - a) / (b - a);
            let c = |k: usize| (ca[k] + s * (cb[k] - ca[k])).round() as u8;
            return plotters::style::RGBColor(c(0), c(1), c(2));
        }
    }
    plotters::style::RGBColor(253, 231, 37)
}

/// A particle plot: each particle a disc coloured by its value on a fixed scale, the box
/// outline, a colour bar and a title.
#[derive(Clone, Copy, Debug)]
pub struct FieldPlot<'a> {
    /// Title above the plot.
    pub title: &'a str,
    /// One value per particle.
    pub values: &'a [f64],
    /// The colour scale `(lo, hi)`.
    pub scale: (f64, f64),
    /// Label of the colour bar.
    pub label: &'a str,
    /// The colour map, from `[0, 1]`.
    pub map: fn(f64) -> plotters::style::RGBColor,
    /// The box `[0, w] × [0, h]` drawn and used as the axes' range (m).
    pub extent: (f64, f64),
    /// The particle spacing (m): the discs' diameter.
    pub dp: f64,
}

/// Draws `plot` for the particles at `pos` (the first two coordinates: a side view in 3D) as a
/// PNG at `path`, through a temporary file.
pub fn field_png<T: Real, const D: usize>(
    path: &Path,
    pos: &[[T; D]],
    plot: &FieldPlot<'_>,
) -> Result<(), String> {
    let FieldPlot {
        title,
        values,
        scale,
        label,
        map,
        extent: (box_width, box_height),
        dp,
    } = *plot;
    use plotters::prelude::*;
    let tmp = tmp_keeping_extension(path);
    let drawn = (|| -> Result<(), String> {
        let root = BitMapBackend::new(&tmp, (900, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (main, bar) = root.split_horizontally(800);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..box_width, 0.0..box_height)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(|e| e.to_string())?;
        let (lo, hi) = scale;
        let px_per_m = 740.0 / box_width;
        let radius = ((0.5 * dp * px_per_m).round() as i32).max(1);
        chart
            .draw_series(pos.iter().zip(values).map(|(x, r)| {
                let c = map((r - lo) / (hi - lo));
                Circle::new((x[0].f64(), x[1].f64()), radius, c.filled())
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![
                    (0.0, 0.0),
                    (box_width, 0.0),
                    (box_width, box_height),
                    (0.0, box_height),
                    (0.0, 0.0),
                ],
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
        // Colour bar.
        let steps = 100;
        let (top, bottom) = (60, 760);
        for k in 0..steps {
            let y0 = bottom - (k + 1) * (bottom - top) / steps;
            let y1 = bottom - k * (bottom - top) / steps;
            bar.draw(&Rectangle::new(
                [(15, y0), (40, y1)],
                map(k as f64 / (steps - 1) as f64).filled(),
            ))
            .map_err(|e| e.to_string())?;
        }
        for k in 0..=3 {
            let v = lo + (hi - lo) * k as f64 / 3.0;
            let y = bottom - k * (bottom - top) / 3;
            bar.draw(&Text::new(
                if hi - lo < 20.0 {
                    format!("{v:.1}")
                } else {
                    format!("{v:.0}")
                },
                (44, y - 7),
                ("sans-serif", 14),
            ))
            .map_err(|e| e.to_string())?;
        }
        bar.draw(&Text::new(label.to_string(), (5, 35), ("sans-serif", 14)))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
        Ok(())
    })();
    super::finish_tmp(&tmp, path, drawn)
}
