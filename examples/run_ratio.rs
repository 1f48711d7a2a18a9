//! `cargo run --release --example run_ratio -- [t_end] [interval]`: the cost per step of
//! `mls-corr` and `mls` relative to `sph`'s over whole runs of the paper's dam break (12 800
//! particles, 2D, f64, default parameters) to `t_end` (default 1.6 s, the paper's), with the
//! three simulations advanced in turn: each round steps the one furthest behind in simulated
//! time, so the three runs stay within one time step of each other and share the machine's
//! state minute by minute. Whole runs made one after the other (`dam_break --method all`)
//! mix the machine's drift into the ratio (10–40 % on shared machines); this does not, and it
//! weights each stage of the flow by its steps, as a whole run does, where
//! `examples/step_ratio` samples a few moments.
//!
//! A step is the solver's step (neighbour-list builds when due, two force evaluations, the
//! integration), without the driver's diagnostics, whose cost per step is the same for every
//! method: the ratios are a little higher than those of the binaries' whole runs. Prints one
//! line per `interval` of simulated time (default 0.1 s) with the ratios of the steps within
//! it, then the totals. Takes about the three runs' time together (10–15 minutes on 2 cores).

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{Method, Params, Simulation};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let t_end: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1.6);
    let interval: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(0.1);
    if !(t_end > 0.0 && interval > 0.0) {
        return Err("t_end and interval must be positive".into());
    }
    let methods = [Method::Sph, Method::MlsCorr, Method::Mls];
    let mut sims = vec![];
    for m in methods {
        let mut p = Params::default();
        p.numerics.method = m;
        p.validate()?;
        let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
        s.prepare()?;
        sims.push(s);
    }
    println!(
        "{} threads; whole runs to t = {t_end} s, advanced in turn",
        rayon::current_num_threads()
    );
    println!(
        "| t (s) | sph steps | sph ms/step | mls-corr steps | mls-corr × sph | mls steps | mls × sph |"
    );
    println!("|---|---|---|---|---|---|---|");
    // Per method: seconds and steps in the current interval, and in total.
    let (mut secs, mut steps) = ([0.0f64; 3], [0usize; 3]);
    let (mut total_secs, mut total_steps) = ([0.0f64; 3], [0usize; 3]);
    let mut mark = interval.min(t_end);
    loop {
        // The simulation furthest behind, if any is short of t_end.
        let (k, t) = sims
            .iter()
            .map(|s| s.time)
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("three simulations");
        if t >= mark || t >= t_end {
            let per = |k: usize| secs[k] / steps[k].max(1) as f64;
            println!(
                "| {mark:.2} | {} | {:.3} | {} | {:.2} | {} | {:.2} |",
                steps[0],
                per(0) * 1e3,
                steps[1],
                per(1) / per(0),
                steps[2],
                per(2) / per(0),
            );
            for m in 0..3 {
                total_secs[m] += secs[m];
                total_steps[m] += steps[m];
            }
            (secs, steps) = ([0.0; 3], [0; 3]);
            if t >= t_end {
                break;
            }
            mark = (mark + interval).min(t_end);
            continue;
        }
        let t0 = Instant::now();
        sims[k]
            .step()
            .map_err(|e| format!("{:?}: {e}", methods[k]))?;
        secs[k] += t0.elapsed().as_secs_f64();
        steps[k] += 1;
    }
    let per = |k: usize| total_secs[k] / total_steps[k] as f64;
    println!();
    println!("| method | steps | solver s | ms/step | × sph per step |");
    println!("|---|---|---|---|---|");
    for (k, name) in ["sph", "mls-corr", "mls"].iter().enumerate() {
        println!(
            "| {name} | {} | {:.1} | {:.3} | {:.2} |",
            total_steps[k],
            total_secs[k],
            per(k) * 1e3,
            per(k) / per(0),
        );
    }
    Ok(())
}
