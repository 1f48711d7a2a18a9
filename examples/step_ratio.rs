//! `cargo run --release --example step_ratio -- [warm] [rounds]`: the cost of `mls-corr` and
//! `mls` per step relative to `sph`'s, on the paper's dam break (12 800 particles, 2D, f64),
//! measured with the simulations' steps interleaved one by one (`rounds` steps each, default
//! 400, after `warm` steps each, default 300). `warm` may be a comma-separated list of
//! increasing step counts (`300,6000,12000`): the same simulations are then measured at each
//! in turn, which shows how the ratio changes as the flow does.
//!
//! Each MLS scheme is measured twice: with its rows formed at each evaluation (the default,
//! the simulation that runs through all the marks) and once per step
//! (`mls_rows = "once-per-step"`), by a twin started at each mark from the same state, so that
//! both measure the same flow (two runs of a dam break diverge after the impact, and the cost
//! of a step depends on the flow: the pseudo-inverse fallbacks of splashes, the list builds).
//! The last columns give, per MLS scheme over the measured steps, the list builds per step and
//! the pseudo-inverse fallbacks per particle evaluation, and the share of the twin's predictors
//! that reused rows.
//!
//! On a shared machine whose speed drifts by 10–30 % over minutes, the per-step ratio of whole
//! runs made one after the other mixes that drift into the ratio; here every method sees the
//! same machine within a few tens of milliseconds. A step is the solver's step (neighbour-list
//! rebuilds when due, two force evaluations, integration), without the driver's diagnostics,
//! so the ratios are a little higher than the whole runs' (whose per-step diagnostics cost the
//! same for every method).

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::{Method, MlsRows, Params, Simulation};
use std::time::Instant;

fn params(method: Method, rows: MlsRows) -> Params {
    let mut p = Params::default();
    p.numerics.method = method;
    p.mls.mls_rows = rows;
    p
}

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
    if rounds == 0 {
        return Err("rounds must be at least 1".into());
    }
    if marks.windows(2).any(|w| w[1] < w[0] + rounds) {
        return Err("the warm-up marks must increase by at least `rounds` steps".into());
    }
    let methods = [Method::Sph, Method::MlsCorr, Method::Mls];
    let mut sims = vec![];
    for m in methods {
        let p = params(m, MlsRows::EachEvaluation);
        let mut s = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
        s.prepare()?;
        sims.push(s);
    }
    println!(
        "{} threads; per mark, {rounds} interleaved steps each",
        rayon::current_num_threads()
    );
    println!(
        "| after (steps) | t (s) | sph ms/step (mean / median) | mls-corr × sph (means / medians) | \
         mls-corr once-per-step × sph | mls × sph | mls once-per-step × sph | builds/step, \
         fallbacks (mls-corr; mls) | predictors reusing rows (mls-corr; mls) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for &warm in &marks {
        for s in &mut sims {
            while s.step < warm {
                s.step()?;
            }
        }
        // The once-per-step twins of the MLS simulations, from their states now.
        let mut twins = vec![];
        for s in &sims[1..] {
            let p = params(s.params.numerics.method, MlsRows::OncePerStep);
            let mut t = Simulation::<f64, 2>::new(p, s.state.clone())?;
            (t.time, t.last_dt) = (s.time, s.last_dt);
            t.prepare()?;
            twins.push(t);
        }
        let before: Vec<(usize, usize, usize)> = sims[1..]
            .iter()
            .map(|s| (s.builds, s.fallbacks, s.evaluations))
            .collect();
        let mut all: Vec<&mut Simulation<f64, 2>> = vec![];
        let (sph, mls) = sims.split_at_mut(1);
        let (corr, direct) = mls.split_at_mut(1);
        let (corr_once, direct_once) = twins.split_at_mut(1);
        all.push(&mut sph[0]);
        all.push(&mut corr[0]);
        all.push(&mut corr_once[0]);
        all.push(&mut direct[0]);
        all.push(&mut direct_once[0]);
        let mut ms = vec![Vec::with_capacity(rounds); all.len()];
        for _ in 0..rounds {
            for (s, t) in all.iter_mut().zip(&mut ms) {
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
        let ratios: Vec<String> = stats[1..]
            .iter()
            .map(|st| format!("{:.2} / {:.2}", st.0 / stats[0].0, st.1 / stats[0].1))
            .collect();
        let flow: Vec<String> = sims[1..]
            .iter()
            .zip(&before)
            .map(|(s, &(b, f, e))| {
                let evals = (s.evaluations - e).max(1) as f64;
                format!(
                    "{:.2}, {:.1e}",
                    (s.builds - b) as f64 / rounds as f64,
                    (s.fallbacks - f) as f64 / evals
                )
            })
            .collect();
        let reuse: Vec<String> = twins
            .iter()
            .map(|t| format!("{:.0} %", 100.0 * t.rows_reused as f64 / rounds as f64))
            .collect();
        println!(
            "| {warm} | {t_lo:.3}–{t_hi:.3} | {:.3} / {:.3} | {} | {} | {} |",
            stats[0].0,
            stats[0].1,
            ratios.join(" | "),
            flow.join("; "),
            reuse.join("; ")
        );
    }
    Ok(())
}
