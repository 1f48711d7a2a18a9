//! `cargo run --release --example fallback_profile -- [method] [t_end]`: when and where the
//! MLS schemes fall back to plain SPH on the paper's dam break (12 800 particles, 2D, f64).
//! `method` is `mls` (default) or `mls-corr`; the run goes to `t_end` (default 1.6 s).
//!
//! Every 0.05 s it prints the share of the particle evaluations since the last line that fell
//! back (fewer than `min_mls_neighbors` neighbours inside the MLS support `2 h_mls`, ghosts
//! included), the number of particles that have too few such neighbours now, how many of them
//! belong to the main body (links of `1.5 Δp`, `fluid::diagnostics::main_body`) and how many
//! do not (droplets and spray), and the main body's size. The trust check on the fallbacks
//! (`cases::dam_break::bounds::SPH_FALLBACKS`) cites this profile.

use mlsph::cases::dam_break::water_column;
use mlsph::fluid::diagnostics::main_body;
use mlsph::fluid::{Method, Params, Simulation};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let mut p = Params::default();
    p.numerics.method = match args.next().as_deref() {
        None | Some("mls") => Method::Mls,
        Some("mls-corr") => Method::MlsCorr,
        Some(other) => return Err(format!("unknown method {other:?}: mls or mls-corr").into()),
    };
    let t_end: f64 = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1.6);
    let mut sim = Simulation::<f64, 2>::new(p.clone(), water_column::<f64, 2>(&p))?;
    sim.prepare()?;
    let r2 = (2.0 * p.h_mls()).powi(2);
    let (mut f0, mut e0) = (0usize, 0usize);
    println!(
        "| t (s) | step | fallbacks since the last line | particles with too few | in the main body | outside it | main body |"
    );
    println!("|---|---|---|---|---|---|---|");
    let mut next = 0.0;
    while sim.time < t_end {
        sim.step()?;
        if sim.time < next {
            continue;
        }
        next += 0.05;
        let n = sim.state.len();
        let body = main_body(&sim.state, &sim.nl, 1.5 * p.numerics.dp);
        let (mut few, mut few_body) = (0, 0);
        for i in 0..n {
            // The neighbours in the MLS support, ghosts included (the list's positions).
            let xi = sim.parts.pos[i];
            let inside = sim
                .nl
                .neighbors(i)
                .iter()
                .filter(|&&j| {
                    let xj = sim.parts.pos[j as usize];
                    j as usize != i && (xi[0] - xj[0]).powi(2) + (xi[1] - xj[1]).powi(2) < r2
                })
                .count();
            if inside < p.mls.min_mls_neighbors {
                few += 1;
                few_body += body[i] as usize;
            }
        }
        let (f, e) = (sim.sph_fallbacks, sim.evaluations);
        let share = (f - f0) as f64 / (e - e0).max(1) as f64;
        (f0, e0) = (f, e);
        println!(
            "| {:.3} | {} | {:.2} % | {few} | {few_body} | {} | {} |",
            sim.time,
            sim.step,
            100.0 * share,
            few - few_body,
            body.iter().filter(|&&b| b).count()
        );
    }
    println!(
        "over the run: {:.2} % of {} particle evaluations",
        100.0 * sim.sph_fallbacks as f64 / sim.evaluations.max(1) as f64,
        sim.evaluations
    );
    Ok(())
}
