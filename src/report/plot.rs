//! Line plots on linear or logarithmic axes, written as PNG and SVG with `plotters`.
//!
//! ```no_run
//! use mlsph::report::plot::{LinePlot, Series};
//! let mut p = LinePlot::new("error against h", "h", "RMS error").log_log();
//! p.series.push(Series::markers("mls2_grad", vec![(0.1, 1e-2), (0.05, 2.5e-3)]));
//! p.series.push(Series::reference_slope("h²", (0.05, 0.1), (0.1, 1e-2), 2.0));
//! p.save(std::path::Path::new("out/errors")).unwrap(); // out/errors.png and out/errors.svg
//! ```

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LineStyle {
    /// A solid line with a marker at every point.
    LineMarkers,
    /// A solid line.
    Solid,
    /// A dashed line (reference slopes, secondary series).
    Dashed,
}

/// One line of a plot.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// The points, drawn in order; non-finite points (and non-positive ones on a log axis) are
    /// skipped and break the line.
    pub points: Vec<(f64, f64)>,
    /// Line style.
    pub style: LineStyle,
    /// Index into the palette; `None` takes the series' position.
    pub color: Option<usize>,
}

impl Series {
    /// A solid line with markers.
    pub fn markers(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            style: LineStyle::LineMarkers,
            color: None,
        }
    }
    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            style: LineStyle::Dashed,
            color: None,
        }
    }
    /// Sets the palette index.
    pub fn with_color(mut self, c: usize) -> Self {
        self.color = Some(c);
        self
    }
    /// A dashed grey reference line `y = y0 (x/x0)^slope` over `x_range`, through `anchor =
    /// (x0, y0)`.
    pub fn reference_slope(
        label: impl Into<String>,
        x_range: (f64, f64),
        anchor: (f64, f64),
        slope: f64,
    ) -> Self {
        let (x0, y0) = anchor;
        let f = |x: f64| y0 * (x / x0).powf(slope);
        Series {
            label: label.into(),
            points: vec![(x_range.0, f(x_range.0)), (x_range.1, f(x_range.1))],
            style: LineStyle::Dashed,
            color: Some(GREY_INDEX),
        }
    }
}

/// A vertical band `[x0, x1]` (a single line when `x0 == x1`), e.g. a recommended window.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Left edge.
    pub x0: f64,
    /// Right edge.
    pub x1: f64,
    /// Legend text.
    pub label: String,
}

/// Where the legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Legend {
    /// Upper left corner.
    UpperLeft,
    /// Upper right corner.
    UpperRight,
    /// Lower left corner.
    LowerLeft,
    /// Lower right corner.
    LowerRight,
    /// No legend.
    None,
}

/// A 2D line plot.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePlot {
    /// Caption.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The lines.
    pub series: Vec<Series>,
    /// Shaded vertical bands.
    pub bands: Vec<Band>,
    /// Legend placement.
    pub legend: Legend,
    /// Size in pixels.
    pub size: (u32, u32),
}

const PALETTE: [RGBColor; 11] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
    RGBColor(188, 189, 34),
    RGBColor(0, 0, 0),
    RGBColor(127, 127, 127),
];
/// The palette index of grey (used by reference slopes).
pub const GREY_INDEX: usize = 10;

impl LinePlot {
    /// An empty plot on linear axes, 900 × 650 pixels, legend upper left.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            log_x: false,
            log_y: false,
            series: Vec::new(),
            bands: Vec::new(),
            legend: Legend::UpperLeft,
            size: (900, 650),
        }
    }
    /// Both axes logarithmic.
    pub fn log_log(mut self) -> Self {
        self.log_x = true;
        self.log_y = true;
        self
    }

    fn usable(&self, p: (f64, f64)) -> bool {
        p.0.is_finite()
            && p.1.is_finite()
            && (!self.log_x || p.0 > 0.0)
            && (!self.log_y || p.1 > 0.0)
    }

    /// The data ranges, padded (multiplicatively on log axes).
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let mut x = (f64::INFINITY, f64::NEG_INFINITY);
        let mut y = x;
        for s in &self.series {
            for &p in s.points.iter().filter(|&&p| self.usable(p)) {
                x = (x.0.min(p.0), x.1.max(p.0));
                y = (y.0.min(p.1), y.1.max(p.1));
            }
        }
        for b in &self.bands {
            for v in [b.x0, b.x1] {
                if v.is_finite() && (!self.log_x || v > 0.0) {
                    x = (x.0.min(v), x.1.max(v));
                }
            }
        }
        let pad = |r: (f64, f64), log: bool| {
            if !(r.0 <= r.1) {
                return if log { (0.1, 10.0) } else { (0.0, 1.0) };
            }
            if log {
                let (a, b) = (r.0.log10(), r.1.log10());
                let m = ((b - a) * 0.06).max(0.15);
                (10f64.powf(a - m), 10f64.powf(b + m))
            } else {
                let m = ((r.1 - r.0) * 0.06).max(1e-12 + r.1.abs() * 0.05);
                (r.0 - m, r.1 + m)
            }
        };
        (pad(x, self.log_x), pad(y, self.log_y))
    }

    /// Writes `stem.png` and `stem.svg` (each atomically) and returns their paths.
    pub fn save(&self, stem: &Path) -> Result<Vec<PathBuf>, String> {
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        let tmp_png = super::tmp_path(&png, ".png");
        let drawn = {
            let root = BitMapBackend::new(&tmp_png, self.size).into_drawing_area();
            self.draw_any(root)
        };
        crate::io::finish_tmp(&tmp_png, &png, drawn)
            .map_err(|e| format!("{}: {e}", png.display()))?;
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, self.size).into_drawing_area();
            self.draw_any(root)?;
        }
        super::write_atomic(&svg, text.as_bytes())
            .map_err(|e| format!("{}: {e}", svg.display()))?;
        Ok(vec![png, svg])
    }

    fn draw_any<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String> {
        let ((x0, x1), (y0, y1)) = self.ranges();
        match (self.log_x, self.log_y) {
            (true, true) => self.draw(root, (x0..x1).log_scale(), (y0..y1).log_scale()),
            (true, false) => self.draw(root, (x0..x1).log_scale(), y0..y1),
            (false, true) => self.draw(root, x0..x1, (y0..y1).log_scale()),
            (false, false) => self.draw(root, x0..x1, y0..y1),
        }
    }

    fn draw<DB, X, Y>(&self, root: DrawingArea<DB, Shift>, xr: X, yr: Y) -> Result<(), String>
    where
        DB: DrawingBackend,
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let ((_, _), (ylo, yhi)) = self.ranges();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(75)
            .build_cartesian_2d(xr, yr)
            .map_err(e)?;
        let fmt = |v: &f64| super::sig(*v, 2);
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(e)?;
        for (k, b) in self.bands.iter().enumerate() {
            let color = PALETTE[(GREY_INDEX + k) % PALETTE.len()];
            let (a, c) = (b.x0.min(b.x1), b.x0.max(b.x1));
            let ann = if a < c {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(a, ylo), (c, yhi)],
                        color.mix(0.18).filled(),
                    )))
                    .map_err(e)?
            } else {
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(a, ylo), (a, yhi)],
                        color.stroke_width(2),
                    )))
                    .map_err(e)?
            };
            if !b.label.is_empty() {
                ann.label(b.label.as_str()).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], color.mix(0.3).filled())
                });
            }
        }
        for (k, s) in self.series.iter().enumerate() {
            let color = PALETTE[s.color.unwrap_or(k) % PALETTE.len()];
            // Split into runs of usable points so that gaps stay gaps.
            let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
            for &p in &s.points {
                if self.usable(p) {
                    runs.last_mut().unwrap().push(p);
                } else if !runs.last().unwrap().is_empty() {
                    runs.push(Vec::new());
                }
            }
            let style = color.stroke_width(2);
            let mut labelled = false;
            for run in runs.into_iter().filter(|r| !r.is_empty()) {
                let ann = match s.style {
                    LineStyle::Dashed => chart
                        .draw_series(DashedLineSeries::new(run, 8, 5, style))
                        .map_err(e)?,
                    LineStyle::Solid => {
                        chart.draw_series(LineSeries::new(run, style)).map_err(e)?
                    }
                    LineStyle::LineMarkers => {
                        chart
                            .draw_series(run.iter().map(|&p| Circle::new(p, 3, color.filled())))
                            .map_err(e)?;
                        chart.draw_series(LineSeries::new(run, style)).map_err(e)?
                    }
                };
                if !labelled && !s.label.is_empty() {
                    labelled = true;
                    let dashed = s.style == LineStyle::Dashed;
                    ann.label(s.label.as_str()).legend(move |(x, y)| {
                        let w = if dashed { 8 } else { 20 };
                        PathElement::new(vec![(x, y), (x + w, y)], color.stroke_width(2))
                    });
                }
            }
        }
        let pos = match self.legend {
            Legend::UpperLeft => Some(SeriesLabelPosition::UpperLeft),
            Legend::UpperRight => Some(SeriesLabelPosition::UpperRight),
            Legend::LowerLeft => Some(SeriesLabelPosition::LowerLeft),
            Legend::LowerRight => Some(SeriesLabelPosition::LowerRight),
            Legend::None => None,
        };
        if let Some(pos) = pos {
            chart
                .configure_series_labels()
                .position(pos)
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .draw()
                .map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("mlsph-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut p = LinePlot::new("t", "h", "err").log_log();
        p.series.push(Series::markers(
            "a",
            vec![(0.1, 1e-2), (0.05, f64::NAN), (0.025, 6e-4)],
        ));
        p.series.push(Series::reference_slope(
            "h²",
            (0.025, 0.1),
            (0.1, 1e-2),
            2.0,
        ));
        p.bands.push(Band {
            x0: 0.03,
            x1: 0.04,
            label: "window".into(),
        });
        let files = p.save(&dir.join("p")).unwrap();
        for f in &files {
            assert!(std::fs::metadata(f).unwrap().len() > 100, "{}", f.display());
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
