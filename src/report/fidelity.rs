//! The dam break against the experiment, for the reproduction report: the summed distance of
//! Tables 1–2 to the Martin & Moyce ranges (the verdict on the paper's Claim 2), the layer the
//! left wall holds back, and the density noise (the paper's Figures 1–3 as a number).

use crate::cases::dam_break::{Summary, TableRow, table_rows};
use crate::report::plot::{LinePlot, Series};
use std::fmt::Write as _;
use std::path::Path;

/// The distances of one run's Tables 1–2 entries to the experimental ranges.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Distances {
    /// Σ |Δ| over Table 1 (front).
    pub front: f64,
    /// Σ |Δ| over Table 2, `H` from the gauge at `0.2 a`.
    pub column: f64,
    /// Σ |Δ| over Table 2 from the gauge at `2h`.
    pub column_near: f64,
    /// Σ |Δ| over Table 2 from the highest particle at the wall.
    pub column_wall: f64,
    /// The largest |Δ| of Tables 1 and 2 (gauge column).
    pub largest: f64,
    /// Entries never reached (Tables 1 and 2, gauge column).
    pub missing: usize,
}

impl Distances {
    /// Σ |Δ| over the nine entries of Tables 1 and 2 (gauge column).
    pub fn total(&self) -> f64 {
        self.front + self.column
    }
}

/// The distances of `run` (entries never reached count in `missing`, not in the sums).
pub fn distances(run: &Summary) -> Distances {
    let mut d = Distances::default();
    for row in table_rows() {
        let mut add = |t: Option<f64>, sum: &mut f64, main: bool| match t {
            Some(t) => {
                let x = row.outside(t).abs();
                *sum += x;
                if main {
                    d.largest = d.largest.max(x);
                }
            }
            None if main => d.missing += 1,
            None => {}
        };
        if row.front {
            let mut s = d.front;
            add(row.time_in(run), &mut s, true);
            d.front = s;
        } else {
            let (mut c, mut n, mut w) = (d.column, d.column_near, d.column_wall);
            add(row.time_in(run), &mut c, true);
            add(row.column_time_in(run, true), &mut n, false);
            add(row.column_time_in(run, false), &mut w, false);
            (d.column, d.column_near, d.column_wall) = (c, n, w);
        }
    }
    d
}

/// The target of issue 10 for a method: every entry within 0.1 of its range (`sph`,
/// `mls-corr`), 0.15 for direct MLS.
fn target(method: &str) -> f64 {
    if method == "mls" { 0.15 } else { 0.1 }
}

/// The Markdown of the distance table and the Claim 2 verdict.
pub fn distance_section(runs: &[Summary]) -> String {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "**Distance to the experiment.** Σ|Δ| sums, per method, how far each of the nine times of Tables 1–2 lies \
         outside its experimental range (0 inside). Table 2 uses the free-surface gauge at x = 0.2 a; the sums with the \
         gauge at 2h and with the wall particle are shown beside it.\n"
    );
    let _ = writeln!(
        md,
        "| method | Σ|Δ| Table 1 | Σ|Δ| Table 2 | Σ|Δ| both | largest |Δ| | target | Table 2 at 2h | Table 2 at the wall | not reached |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut all = 0.0;
    for r in runs {
        let d = distances(r);
        all += d.total();
        let t = target(&r.method);
        let _ = writeln!(
            md,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | ≤ {t:.2}: {} | {:.2} | {:.2} | {} |",
            r.method,
            d.front,
            d.column,
            d.total(),
            d.largest,
            if d.largest <= t + 1e-12 && d.missing == 0 {
                "met"
            } else {
                "missed"
            },
            d.column_near,
            d.column_wall,
            d.missing
        );
    }
    let _ = writeln!(
        md,
        "\nOver all {} entries: Σ|Δ| = {all:.2}.\n",
        9 * runs.len()
    );
    let by = |m: &str| runs.iter().find(|r| r.method == m).map(distances);
    if let (Some(s), Some(c)) = (by("sph"), by("mls-corr")) {
        let holds = c.total() < s.total();
        let margin = (c.total() - s.total()).abs();
        let _ = writeln!(
            md,
            "**Claim 2 for our runs:** `mls-corr`'s summed distance ({:.2}) is {} `sph`'s ({:.2}), so the claim that \
             MLS-corrected SPH is closer to the experiment than SPH {} here{}.{}\n",
            c.total(),
            if holds {
                "smaller than"
            } else {
                "not smaller than"
            },
            s.total(),
            if holds { "holds" } else { "does not hold" },
            if margin < 0.05 {
                format!(
                    ", but only by a margin of {margin:.2}: smaller than the changes one setting makes in the \
                     sensitivity runs, so it does not separate the two methods"
                )
            } else {
                String::new()
            },
            match by("mls") {
                Some(m) => format!(
                    " Direct MLS: {:.2} ({} than `sph`).",
                    m.total(),
                    if m.total() < s.total() {
                        "closer"
                    } else {
                        "farther"
                    }
                ),
                None => String::new(),
            }
        );
    }
    md
}

/// The Markdown of the wall-layer table: the thickness of the layer the left wall holds back at
/// each snapshot time, against the viscous estimate `√(ν_art t)`, `ν_art = α c_s h / 8`.
pub fn wall_layer_section(runs: &[Summary]) -> String {
    let mut md = String::new();
    let mut times: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.wall_layer.iter().map(|l| l.t))
        .filter(|&t| t > 0.05)
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-3);
    if times.is_empty() {
        return md;
    }
    let p = &runs[0].params;
    let nu_art = p.numerics.alpha * p.sound_speed() * p.numerics.h / 8.0;
    let _ = writeln!(
        md,
        "**The layer the wall holds back.** With no-slip ghosts and artificial viscosity the fluid next to the left \
         wall falls more slowly than the column: a numerical boundary layer whose thickness grows like √(ν_art t), \
         ν_art = α c_s h / 8 = {nu_art:.3} m²/s at this resolution (for a viscosity acting on every pair; the \
         term acts on approaching pairs only, so the effective value is lower; the 90 % point of Stokes' first \
         problem is at 2.33 √(ν t)). A film clings to the wall above the bulk, which is \
         what the old column measure (the highest particle within Δp of the wall) reads. Measured from the profile \
         v_y(x) over the middle of the column (`wall_profile.csv` of each run): δ is where |v_y| first reaches 90 % of \
         its value at the gauge line x = 0.2 a.\n"
    );
    let mut head = String::from("| t (s) | √(ν_art t) (m) |");
    let mut rule = String::from("|---|---|");
    for r in runs {
        let _ = write!(
            head,
            " δ {} (m) | \\|v_y\\| at 0.2 a, {} (m/s) |",
            r.method, r.method
        );
        rule.push_str("---|---|");
    }
    let _ = writeln!(md, "{head}\n{rule}");
    for t in &times {
        let mut line = format!("| {t:.2} | {:.3} |", (nu_art * t).sqrt());
        for r in runs {
            match r.wall_layer.iter().find(|l| (l.t - t).abs() < 1e-3) {
                Some(l) => {
                    let th = l
                        .thickness
                        .map_or_else(|| "—".to_string(), |x| format!("{x:.3}"));
                    let _ = write!(line, " {th} | {:.2} |", l.v_ref);
                }
                None => line.push_str(" — | — |"),
            }
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(
        md,
        "\nThe gauge at 0.2 a stands outside this layer; the gauge at 2h = {:.3} m stands inside it, which is why \
         Table 2 \"at 2h\" still lags.\n",
        2.0 * p.numerics.h
    );
    md
}

/// The Markdown of the density-noise table, and its plot against t (from each run's
/// `series.csv`) written to `figs/density_noise.png`; returns the Markdown and the figure's
/// path relative to the report, when drawn.
pub fn noise_section(
    runs: &[Summary],
    dam_break: &Path,
    figs: &Path,
) -> Result<(String, Option<String>), String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "**Density noise.** The RMS over the main body of (ρ_i − ρ̄_i)/ρ₀, with ρ̄_i the Shepard-smoothed density over \
         the neighbours within 2h: zero, inside the fluid, for a density field linear over a kernel support (on the \
         top and bottom rows, whose fluid neighbourhoods are one-sided, the hydrostatic gradient leaves \
         1.3·10⁻⁵, about 1.4·10⁻⁶ in the RMS over the initial column), so it measures the particle-to-particle noise the paper's Figures 1–3 show (`summary.json`'s `density_noise`, and every sample \
         in `series.csv`).\n"
    );
    let mut times: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.density_noise.iter().map(|p| p.t))
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-3);
    let mut head = String::from("| t (s) |");
    let mut rule = String::from("|---|");
    for r in runs {
        let _ = write!(head, " {} |", r.method);
        rule.push_str("---|");
    }
    let _ = writeln!(md, "{head}\n{rule}");
    for t in &times {
        let mut line = format!("| {t:.2} |");
        for r in runs {
            match r.density_noise.iter().find(|p| (p.t - t).abs() < 1e-3) {
                Some(p) => {
                    let _ = write!(line, " {:.2e} |", p.rms);
                }
                None => line.push_str(" — |"),
            }
        }
        let _ = writeln!(md, "{line}");
    }
    let _ = writeln!(md);
    // Claim 3 as a number: is each MLS method below SPH at every snapshot time both reached?
    if let Some(sph) = runs.iter().find(|r| r.method == "sph") {
        for r in runs.iter().filter(|r| r.method != "sph") {
            let pairs: Vec<(f64, f64)> = sph
                .density_noise
                .iter()
                .filter(|p| p.t > 0.05)
                .filter_map(|p| {
                    r.density_noise
                        .iter()
                        .find(|q| (q.t - p.t).abs() < 1e-3)
                        .map(|q| (q.rms, p.rms))
                })
                .collect();
            if pairs.is_empty() {
                continue;
            }
            let below = pairs.iter().filter(|(m, s)| m < s).count();
            let mean_ratio = pairs.iter().map(|(m, s)| m / s).sum::<f64>() / pairs.len() as f64;
            let _ = writeln!(
                md,
                "- `{}` against `sph`: below it at {below} of {} snapshot times (t > 0.05 s), {mean_ratio:.2}× on \
                 average{}.",
                r.method,
                pairs.len(),
                if r.params.diffusion() != crate::fluid::DensityDiffusion::None {
                    format!(
                        " — with density diffusion (`{}`), which damps the noise itself",
                        r.params.diffusion().name()
                    )
                } else {
                    String::new()
                }
            );
        }
        let _ = writeln!(md);
    }
    let mut plot = LinePlot::new("density noise of the dam break", "t (s)", "RMS (ρ − ρ̄)/ρ₀");
    plot.log_y = true;
    for r in runs {
        let path = dam_break.join(&r.method).join("series.csv");
        let Ok(table) = crate::report::csv::read(&path) else {
            continue;
        };
        let (Some(it), Some(iv)) = (
            table.header.iter().position(|h| h == "t"),
            table.header.iter().position(|h| h == "density_noise"),
        ) else {
            continue;
        };
        let pts: Vec<(f64, f64)> = table
            .rows
            .iter()
            .filter_map(|row| Some((row[it].parse().ok()?, row[iv].parse().ok()?)))
            .collect();
        let mut s = Series::markers(r.method.clone(), pts);
        s.style = crate::report::plot::LineStyle::Solid;
        plot.series.push(s);
    }
    if plot.series.is_empty() {
        return Ok((md, None));
    }
    plot.save(&figs.join("density_noise"))?;
    Ok((md, Some("figures/density_noise.png".into())))
}

/// The entries of Tables 1–2 (Table 2 from the gauge) more than `limit` outside the experimental
/// range, as text.
pub fn misses(runs: &[Summary], limit: f64) -> Vec<String> {
    let rows: Vec<TableRow> = table_rows();
    let mut v = vec![];
    for r in runs {
        for row in &rows {
            if let Some(t) = row.time_in(r) {
                let d = row.outside(t).abs();
                if d > limit {
                    v.push(format!(
                        "{} {} {:.2} (T = {t:.2}, {d:.2} outside)",
                        r.method,
                        if row.front { "Z/a" } else { "H/H₀" },
                        row.value
                    ));
                }
            }
        }
    }
    v
}
