//! Timing figures of the dam-break runs: the paper's Figure 4 (time per iteration of the
//! neighbour list, the forces and the integration against simulated time, from per-batch
//! timings of either backend: `timings.csv`, `timings.png`) and its bar form (average time per
//! step per method).

use crate::cases::dam_break::Summary;
use crate::fluid::sim::Timings;
use crate::gpu::GpuTimings;
use crate::io::{IoFailure, write_atomic};
use plotters::prelude::*;
use std::fmt::Write as _;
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
    let drawn = (|| -> Result<(), String> {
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
        Ok(())
    })();
    crate::io::finish_tmp(&tmp, path, drawn)
}

/// Per-interval timings from cumulative CPU samples `(t, step, timings)` (as
/// `cases::dam_break::RunResult::timing_samples`), merging samples until an interval has at
/// least `every` steps, so that the CPU's Figure 4 has the GPU's shape.
pub fn batches_from_samples(samples: &[(f64, usize, Timings)], every: usize) -> Vec<GpuTimings> {
    let mut out = vec![];
    let Some(&(_, mut s0, mut c0)) = samples.first() else {
        return out;
    };
    for (k, &(t, step, c)) in samples.iter().enumerate().skip(1) {
        if step - s0 >= every.max(1) || k + 1 == samples.len() {
            if step > s0 {
                let d = |a: f64, b: f64| (a - b).max(0.0);
                out.push(GpuTimings {
                    t,
                    steps: step - s0,
                    neighbors: d(c.neighbors, c0.neighbors),
                    forces: d(c.forces, c0.forces),
                    integrate: d(c.integrate, c0.integrate),
                    wall: d(
                        c.neighbors + c.forces + c.integrate,
                        c0.neighbors + c0.forces + c0.integrate,
                    ),
                });
            }
            s0 = step;
            c0 = c;
        }
    }
    out
}

/// Writes `timings.csv` and `timings.png` (Figure 4) of one or more runs into `dir`.
pub fn write_timings(
    dir: &Path,
    runs: &[(&str, &[GpuTimings])],
    device: &str,
) -> Result<(), IoFailure> {
    let p = dir.join("timings.csv");
    write_atomic(&p, timings_csv(runs).as_bytes()).map_err(|e| IoFailure::other(&p, e))?;
    let p = dir.join("timings.png");
    timings_png(&p, runs, device).map_err(|e| IoFailure::other(&p, e))
}

/// Bins of simulated time for Figure 4: `(t_mid, steps, neighbours, forces, integration)` with
/// the times per iteration (s) averaged over the bin, and the cumulative step count at its end.
pub fn binned(batches: &[GpuTimings], bins: usize) -> Vec<(f64, usize, f64, f64, f64)> {
    let t_max = batches.last().map(|b| b.t).unwrap_or(0.0);
    if t_max <= 0.0 || bins == 0 {
        return vec![];
    }
    let mut acc = vec![(0usize, 0.0, 0.0, 0.0); bins];
    let mut cumulative = vec![0usize; bins];
    let mut total = 0;
    for b in batches {
        let k = (((b.t / t_max) * bins as f64).ceil() as usize).clamp(1, bins) - 1;
        acc[k].0 += b.steps;
        acc[k].1 += b.neighbors;
        acc[k].2 += b.forces;
        acc[k].3 += b.integrate;
        total += b.steps;
        cumulative[k] = total;
    }
    let mut out = vec![];
    let mut last = 0;
    for k in 0..bins {
        let (s, n, f, i) = acc[k];
        if cumulative[k] > 0 {
            last = cumulative[k];
        }
        if s > 0 {
            let d = s as f64;
            out.push((
                (k as f64 + 0.5) * t_max / bins as f64,
                last,
                n / d,
                f / d,
                i / d,
            ));
        }
    }
    out
}

/// The header of [`timings_csv`].
const TIMINGS_CSV_HEADER: &str = "method,t,steps,cumulative_steps,neighbors_per_step_s,\
    forces_per_step_s,integrate_per_step_s,wall_per_step_s";

/// `timings.csv`: per batch, the simulated time, steps, cumulative steps and the time per
/// iteration of each phase (s), for one or more runs.
pub fn timings_csv(runs: &[(&str, &[GpuTimings])]) -> String {
    let mut s = format!("{TIMINGS_CSV_HEADER}\n");
    for (m, batches) in runs {
        let mut total = 0;
        for b in batches.iter() {
            if b.steps == 0 {
                continue;
            }
            total += b.steps;
            let d = b.steps as f64;
            let _ = writeln!(
                s,
                "{m},{:.6},{},{},{:.6e},{:.6e},{:.6e},{:.6e}",
                b.t,
                b.steps,
                total,
                b.neighbors / d,
                b.forces / d,
                b.integrate / d,
                b.wall / d
            );
        }
    }
    s
}

/// Reads back a [`timings_csv`] file: per method, in the order of the file, its batches (the
/// per-step times multiplied back by the batch's steps; the file keeps 7 significant digits).
/// The error names the line and what is wrong with it.
pub fn parse_timings_csv(text: &str) -> Result<Vec<(String, Vec<GpuTimings>)>, String> {
    let t = crate::report::csv::parse(text).map_err(|e| e.to_string())?;
    if t.header.join(",") != TIMINGS_CSV_HEADER {
        return Err("line 1: not the header of a timings.csv".into());
    }
    let mut out: Vec<(String, Vec<GpuTimings>)> = vec![];
    for (f, &line) in t.rows.iter().zip(&t.lines) {
        let field =
            |c: usize, e: &dyn std::fmt::Display| format!("line {line}, field {}: {e}", c + 1);
        let num = |c: usize| f[c].parse::<f64>().map_err(|e| field(c, &e));
        let steps: usize = f[2].parse().map_err(|e| field(2, &e))?;
        let d = steps as f64;
        let b = GpuTimings {
            t: num(1)?,
            steps,
            neighbors: num(4)? * d,
            forces: num(5)? * d,
            integrate: num(6)? * d,
            wall: num(7)? * d,
        };
        match out.last_mut() {
            Some((m, v)) if *m == f[0] => v.push(b),
            _ => out.push((f[0].clone(), vec![b])),
        }
    }
    Ok(out)
}

/// The paper's Figure 4: for each run (side by side), the average time per iteration of the
/// neighbour list, forces and integration against simulated time (top), and the iteration
/// count (bottom).
pub fn timings_png(
    path: &Path,
    runs: &[(&str, &[GpuTimings])],
    device: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    let cols = runs.len().max(1);
    let tmp = crate::io::tmp_keeping_extension(path);
    let drawn = (|| -> Result<(), String> {
        let root = BitMapBackend::new(&tmp, (520 * cols as u32, 700)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (title, body) = root.split_vertically(52);
        for (k, line) in [
            "Figure 4: time per iteration and iterations against simulated time".to_string(),
            device.to_string(),
        ]
        .iter()
        .enumerate()
        {
            title
                .draw(&Text::new(
                    line.clone(),
                    (10, 6 + 22 * k as i32),
                    ("sans-serif", 17),
                ))
                .map_err(|e| e.to_string())?;
        }
        let panels = body.split_evenly((2, cols));
        // One scale for every method's panels, so that the methods' costs and iteration counts
        // compare at a glance.
        let all_bins: Vec<_> = runs.iter().map(|(_, b)| binned(b, 40)).collect();
        let y_max = all_bins
            .iter()
            .flatten()
            .map(|b| b.2.max(b.3).max(b.4))
            .fold(0.0f64, f64::max)
            .max(1e-9)
            * 1e3
            * 1.15;
        let iter_max = all_bins
            .iter()
            .map(|bins| bins.last().map(|b| b.1).unwrap_or(0))
            .max()
            .unwrap_or(0)
            .max(1) as f64
            * 1.1;
        // And one time axis: a run that stopped early ends short of the others.
        let t_max = runs
            .iter()
            .filter_map(|(_, b)| b.last().map(|b| b.t))
            .fold(0.0f64, f64::max)
            .max(1e-9);
        for (c, ((name, batches), bins)) in runs.iter().zip(&all_bins).enumerate() {
            let mut ch = ChartBuilder::on(&panels[c])
                .caption(format!("{name}: time per iteration"), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(55)
                .build_cartesian_2d(0.0..t_max, 0.0..y_max)
                .map_err(|e| e.to_string())?;
            ch.configure_mesh()
                .x_desc("t (s)")
                .y_desc("ms / iteration")
                .draw()
                .map_err(|e| e.to_string())?;
            for (k, (label, color)) in [
                ("neighbour list", BLUE),
                ("forces", RED),
                ("integration", GREEN),
            ]
            .into_iter()
            .enumerate()
            {
                let pts: Vec<(f64, f64)> = bins
                    .iter()
                    .map(|b| (b.0, 1e3 * [b.2, b.3, b.4][k]))
                    .collect();
                ch.draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
            }
            ch.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()
                .map_err(|e| e.to_string())?;
            let mut ch = ChartBuilder::on(&panels[cols + c])
                .caption(format!("{name}: iterations"), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..t_max, 0.0..iter_max)
                .map_err(|e| e.to_string())?;
            ch.configure_mesh()
                .x_desc("t (s)")
                .y_desc("iterations")
                .y_label_formatter(&|v| format!("{v:.0}"))
                .draw()
                .map_err(|e| e.to_string())?;
            let mut pts = vec![(0.0, 0.0)];
            let mut cum = 0usize;
            for b in batches.iter() {
                cum += b.steps;
                pts.push((b.t, cum as f64));
            }
            ch.draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
        Ok(())
    })();
    crate::io::finish_tmp(&tmp, path, drawn)
}

#[cfg(test)]
mod tests {
    use super::{parse_timings_csv, timings_csv};
    use crate::gpu::GpuTimings;

    /// `timings.csv` reads back to its batches (to the file's 7 digits: a relative 1e-6), one
    /// entry per method in the file's order; a batch without steps is not written, so not read.
    #[test]
    fn timings_csv_reads_back() {
        let b = |t: f64, steps: usize, x: f64| GpuTimings {
            t,
            steps,
            neighbors: 1e-4 * x,
            forces: 3e-3 * x,
            integrate: 2e-4 * x,
            wall: 4e-3 * x,
        };
        let a = [b(0.1, 10, 1.0), b(0.2, 0, 0.0), b(0.3, 12, 1.3)];
        let c = [b(0.15, 7, 2.0)];
        let text = timings_csv(&[("sph", &a), ("mls-corr", &c)]);
        let back = parse_timings_csv(&text).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(
            (back[0].0.as_str(), back[1].0.as_str()),
            ("sph", "mls-corr")
        );
        let want = [vec![a[0], a[2]], vec![c[0]]];
        for (got, want) in back.iter().zip(&want) {
            assert_eq!(got.1.len(), want.len());
            for (g, w) in got.1.iter().zip(want) {
                assert_eq!(g.steps, w.steps);
                for (x, y) in [
                    (g.t, w.t),
                    (g.neighbors, w.neighbors),
                    (g.forces, w.forces),
                    (g.integrate, w.integrate),
                    (g.wall, w.wall),
                ] {
                    assert!((x - y).abs() <= 1e-6 * y.abs(), "{x} against {y}");
                }
            }
        }
        assert!(
            parse_timings_csv("t,steps\n")
                .unwrap_err()
                .contains("line 1")
        );
        let bad = text.replacen(",10,", ",ten,", 1);
        assert!(
            parse_timings_csv(&bad)
                .unwrap_err()
                .contains("line 2, field 3")
        );
    }
}
