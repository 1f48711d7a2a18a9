//! `cargo run --release --example step_ratio -- [warm] [rounds]`: the cost of `mls-corr` and
//! `mls` per step relative to `sph`'s, on the paper's dam break (12 800 particles, 2D, f64),
//! measured with the three simulations' steps interleaved one by one (`rounds` steps each,
//! default 400, after `warm` steps each, default 300). `warm` may be a comma-separated list of
//! increasing step counts (`300,6000,12000`): the same three simulations are then measured at
//! each in turn, which shows how the ratio changes as the flow does. A third argument sets the
//! MLS support `h_mls_ratio` of the two MLS runs (default 1, the paper's).
//!
//! On a shared machine whose speed drifts by 10–30 % over minutes, the per-step ratio of three
//! whole runs made one after the other mixes that drift into the ratio; here every method sees
//! the same machine within a few tens of milliseconds. A step is the solver's step
//! (neighbour-list rebuilds when due, two force evaluations, integration), without the
//! driver's diagnostics, so the ratios are a little higher than the whole runs' (whose
//! per-step diagnostics cost the same for every method).

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{Method, Params, Simulation};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let marks: Vec<usize> = match args.next() {
        Some(s) => s
            .split(',')
            .map(|w| w.trim().parse())
            .collect::<Result<_, _>>()?,
        None => vec![300],
    };
    let rounds: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(400);
    let h_mls_ratio: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1.0);
    if rounds == 0 {
        return Err("rounds must be at least 1".into());
    }
    if marks.windows(2).any(|w| w[1] < w[0] + rounds) {
        return Err("the warm-up marks must increase by at least `rounds` steps".into());
    }
    let methods = [Method::Sph, Method::MlsCorr, Method::Mls];
    let mut sims = vec![];
    for m in methods {
        let mut p = Params::default();
        p.numerics.method = m;
        p.mls.h_mls_ratio = h_mls_ratio;
        p.validate()?;
        let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
        s.prepare()?;
        sims.push(s);
    }
    println!(
        "{} threads; h_mls/h = {h_mls_ratio}; per mark, {rounds} interleaved steps each",
        rayon::current_num_threads()
    );
    println!(
        "| after (steps) | t (s) | sph ms/step (mean / median) | mls-corr × sph (means / medians) | mls × sph (means / medians) |"
    );
    println!("|---|---|---|---|---|");
    for &warm in &marks {
        for s in &mut sims {
            while s.step < warm {
                s.step()?;
            }
        }
        let mut ms = vec![Vec::with_capacity(rounds); methods.len()];
        for _ in 0..rounds {
            for (s, t) in sims.iter_mut().zip(&mut ms) {
                let t0 = Instant::now();
                s.step()?;
                t.push(t0.elapsed().as_secs_f64() * 1e3);
            }
        }
        let stats: Vec<(f64, f64)> = ms
            .iter_mut()
            .map(|t| {
                let mean = t.iter().sum::<f64>() / t.len() as f64;
                t.sort_by(|a, b| a.total_cmp(b));
                (mean, t[t.len() / 2])
            })
            .collect();
        let (t_lo, t_hi) = (
            sims.iter().map(|s| s.time).fold(f64::INFINITY, f64::min),
            sims.iter().map(|s| s.time).fold(0.0, f64::max),
        );
        println!(
            "| {warm} | {t_lo:.3}–{t_hi:.3} | {:.3} / {:.3} | {:.2} / {:.2} | {:.2} / {:.2} |",
            stats[0].0,
            stats[0].1,
            stats[1].0 / stats[0].0,
            stats[1].1 / stats[0].1,
            stats[2].0 / stats[0].0,
            stats[2].1 / stats[0].1,
        );
    }
    Ok(())
}
