//! The per-step timing chart of the dam-break runs (the paper's Figure 4 in bar form): for each
//! method, the average wall time per step of the neighbour list, the forces and the integration.

use crate::fluid::dam_break::Summary;
use plotters::prelude::*;
use std::path::Path;

/// Draws stacked bars (ms per step: neighbours, forces, integration) for `runs` into a PNG.
pub fn timing_bars(path: &Path, runs: &[Summary], title: &str) -> Result<(), String> {
    let tmp = crate::report::tmp_path(path, ".png");
    let per = |r: &Summary| {
        let n = r.steps.max(1) as f64;
        [
            1e3 * r.timings_s.neighbors / n,
            1e3 * r.timings_s.forces / n,
            1e3 * r.timings_s.integrate / n,
        ]
    };
    let top = runs
        .iter()
        .map(|r| per(r).iter().sum::<f64>())
        .fold(0.0f64, f64::max)
        .max(1e-6)
        * 1.15;
    {
        let root = BitMapBackend::new(&tmp, (800, 500)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(15)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..runs.len() as f64, 0.0..top)
            .map_err(|e| e.to_string())?;
        let names: Vec<String> = runs
            .iter()
            .map(|r| format!("{} ({} steps)", r.method, r.steps))
            .collect();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(runs.len().max(1) * 2 + 1)
            .x_label_formatter(&|x| {
                let k = x.floor() as usize;
                if (x - k as f64 - 0.5).abs() < 0.26 && k < names.len() {
                    names[k].clone()
                } else {
                    String::new()
                }
            })
            .y_desc("ms per step")
            .draw()
            .map_err(|e| e.to_string())?;
        let colors = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
        ];
        let labels = ["neighbour list", "forces", "integration"];
        for (part, (color, label)) in colors.into_iter().zip(labels).enumerate() {
            let bars: Vec<Rectangle<(f64, f64)>> = runs
                .iter()
                .enumerate()
                .map(|(k, r)| {
                    let v = per(r);
                    let lo: f64 = v[..part].iter().sum();
                    Rectangle::new(
                        [(k as f64 + 0.2, lo), (k as f64 + 0.8, lo + v[part])],
                        color.filled(),
                    )
                })
                .collect();
            chart
                .draw_series(bars)
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 12, y + 5)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    std::fs::rename(&tmp, path).map_err(|e| e.to_string())
}
