//! `cargo run --release --example skin_sweep -- [method] [marks] [rounds] [skins]`: the cost
//! per step of the neighbour list's skin on the paper's dam break (12 800 particles, 2D, f64).
//! One simulation of `method` (sph, mls-corr or mls; default sph) with the default parameters
//! runs to each of the step counts `marks` (comma-separated, increasing; default `300`); there,
//! one simulation per skin of `skins` (multiples of `h`, comma-separated; default
//! `0.1,0.15,0.2,0.3,0.4`) starts from its state and all of them take `rounds` steps
//! (default 400), interleaved one by one, so that every skin sees the same machine within a
//! few tens of milliseconds (shared machines drift by 10–30 % over minutes).
//!
//! Printed per mark and skin: the mean time per solver step (the neighbour list's builds when
//! due, two force evaluations, the integration; no diagnostics) and its split from the
//! simulation's own timings, the builds per step, and the list's entries per fluid particle.
//! The list is built with radius `2h (1 + skin)` and kept while no particle has moved more than
//! `skin · h`: a larger skin means rarer builds and longer rows to filter in every evaluation.

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{Method, Params, Simulation};
use std::time::Instant;

/// A comma-separated list of numbers.
fn list<N: std::str::FromStr>(s: &str) -> Result<Vec<N>, N::Err> {
    s.split(',').map(|w| w.trim().parse()).collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut p = Params::default();
    if let Some(m) = args.next() {
        p.numerics.method = Method::parse(&m)?;
    }
    let marks: Vec<usize> = args
        .next()
        .map(|s| list(&s))
        .transpose()?
        .unwrap_or(vec![300]);
    let rounds: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(400);
    let skins: Vec<f64> = args
        .next()
        .map(|s| list(&s))
        .transpose()?
        .unwrap_or(vec![0.1, 0.15, 0.2, 0.3, 0.4]);
    if rounds == 0 || skins.is_empty() {
        return Err("rounds must be at least 1, and at least one skin is needed".into());
    }
    if marks.windows(2).any(|w| w[1] <= w[0]) {
        return Err("the marks must increase".into());
    }
    let mut warm = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
    warm.prepare()?;
    println!(
        "{}, {} threads; per mark, {rounds} interleaved steps per skin",
        p.numerics.method.name(),
        rayon::current_num_threads()
    );
    println!(
        "| after (steps) | t (s) | skin (× h) | ms/step | neighbours | forces | integration | builds/step | entries/particle |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for &mark in &marks {
        while warm.step < mark {
            warm.step()?;
        }
        let mut sims = vec![];
        for &skin in &skins {
            let mut q = p.clone();
            q.numerics.skin = skin;
            let mut s = Simulation::<f64, 2>::new(q, warm.state.clone())?;
            (s.time, s.step) = (warm.time, warm.step);
            s.prepare()?;
            sims.push(s);
        }
        let before: Vec<_> = sims.iter().map(|s| (s.timings, s.builds)).collect();
        let mut wall = vec![0.0f64; sims.len()];
        let mut entries = vec![0usize; sims.len()];
        for _ in 0..rounds {
            for (k, s) in sims.iter_mut().enumerate() {
                let t0 = Instant::now();
                s.step()?;
                wall[k] += t0.elapsed().as_secs_f64();
                entries[k] += s.nl.n_pairs();
            }
        }
        for (k, s) in sims.iter().enumerate() {
            let (t0, b0) = before[k];
            let per = |a: f64, b: f64| (a - b) / rounds as f64 * 1e3;
            let n_rows = s.nl.len().max(1);
            println!(
                "| {mark} | {:.3} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} |",
                s.time,
                skins[k],
                wall[k] / rounds as f64 * 1e3,
                per(s.timings.neighbors, t0.neighbors),
                per(s.timings.forces, t0.forces),
                per(s.timings.integrate, t0.integrate),
                (s.builds - b0) as f64 / rounds as f64,
                entries[k] as f64 / rounds as f64 / n_rows as f64,
            );
        }
    }
    Ok(())
}
