//! `cargo run --release --example step_ratio -- [warm] [rounds]`: the cost of `mls-corr` and
//! `mls` per step relative to `sph`'s, on the paper's dam break (12 800 particles, 2D, f64),
//! measured with the three simulations' steps interleaved one by one (`rounds` steps each,
//! default 400, after `warm` steps each, default 300).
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
    let warm: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(300);
    let rounds: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(400);
    if rounds == 0 {
        return Err("rounds must be at least 1".into());
    }
    let methods = [Method::Sph, Method::MlsCorr, Method::Mls];
    let mut sims = vec![];
    for m in methods {
        let mut p = Params::default();
        p.numerics.method = m;
        let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
        s.prepare()?;
        for _ in 0..warm {
            s.step()?;
        }
        sims.push(s);
    }
    let mut ms = vec![Vec::with_capacity(rounds); methods.len()];
    for _ in 0..rounds {
        for (s, t) in sims.iter_mut().zip(&mut ms) {
            let t0 = Instant::now();
            s.step()?;
            t.push(t0.elapsed().as_secs_f64() * 1e3);
        }
    }
    println!(
        "{rounds} interleaved steps each after {warm} (t = {:.3}–{:.3} s), {} threads",
        sims.iter().map(|s| s.time).fold(f64::INFINITY, f64::min),
        sims.iter().map(|s| s.time).fold(0.0, f64::max),
        rayon::current_num_threads()
    );
    println!("| method | mean ms/step | median ms/step | × sph (means) | × sph (medians) |");
    println!("|---|---|---|---|---|");
    let stats: Vec<(f64, f64)> = ms
        .iter_mut()
        .map(|t| {
            let mean = t.iter().sum::<f64>() / t.len() as f64;
            t.sort_by(|a, b| a.total_cmp(b));
            (mean, t[t.len() / 2])
        })
        .collect();
    for (m, &(mean, med)) in methods.iter().zip(&stats) {
        println!(
            "| {} | {mean:.3} | {med:.3} | {:.2} | {:.2} |",
            m.name(),
            mean / stats[0].0,
            med / stats[0].1
        );
    }
    Ok(())
}
