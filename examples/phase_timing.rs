//! `cargo run --release --example phase_timing -- [steps] [method]`: in-process timings of the
//! phases of one step of the paper's dam break (12 800 particles, 2D, f64), taken after `steps`
//! steps (default 2000; `method` sph, mls-corr or mls, default sph), each the best of many
//! repeats: one force evaluation and the scheme's interactions alone, a neighbour-list build
//! (`prepare`: ghosts, particles, list), a diagnostic sample (`measure`) and its main body,
//! density noise and one free-surface gauge, and a whole step.
//!
//! On a machine whose speed drifts from run to run (the shared 2-core machines do, by 10–30 %),
//! a before/after comparison of two whole runs cannot separate a 10 % change; the best of many
//! repeats inside one process can. Run the two binaries alternately, a few times each.

use mlsph::cases::dam_break::{measure, water_column};
use mlsph::fluid::diagnostics::{density_noise, main_body, surface_gauge_at};
use mlsph::fluid::forces::{Derivs, evaluate};
use mlsph::fluid::{Method, Params, Simulation};
use std::time::Instant;

/// The best of `reps` runs of `f`, in ms.
fn best<F: FnMut()>(reps: usize, mut f: F) -> f64 {
    let mut b = f64::INFINITY;
    for _ in 0..reps {
        let t = Instant::now();
        f();
        b = b.min(t.elapsed().as_secs_f64());
    }
    b * 1e3
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let mut p = Params::default();
    if let Some(m) = args.next() {
        p.numerics.method = Method::parse(&m)?;
    }
    let mut sim = Simulation::new(p.clone(), water_column::<f64, 2>(&p))?;
    sim.prepare()?;
    for _ in 0..steps {
        sim.step()?;
    }
    sim.prepare()?;
    let n = sim.parts.n_fluid;
    let upper: usize = (0..n).map(|i| sim.nl.upper(i).len()).sum();
    println!(
        "{} after {steps} steps (t = {:.4} s): {n} fluid, {} with ghosts, {} list entries, \
         {upper} in the rows' upper parts; {} threads; best of repeats, ms",
        p.numerics.method.name(),
        sim.time,
        sim.parts.pos.len(),
        sim.nl.n_pairs(),
        rayon::current_num_threads()
    );
    let (dp, h) = (p.numerics.dp, p.numerics.h);
    let mut d = Derivs::default();
    for rep in 0..3 {
        let eval = best(30, || {
            evaluate(&sim.fp, &sim.model, &sim.parts, &sim.nl, &mut d).expect("evaluation")
        });
        let inter = best(30, || {
            sim.model
                .scheme
                .interactions(&sim.fp, &sim.parts, &sim.nl, &mut d)
                .expect("interactions")
        });
        let prep = best(10, || sim.prepare().expect("prepare"));
        let meas = best(10, || {
            std::hint::black_box(measure(&sim.state, &sim.nl, &p));
        });
        let body = main_body(&sim.state, &sim.nl, 1.5 * dp);
        let tb = best(10, || {
            std::hint::black_box(main_body(&sim.state, &sim.nl, 1.5 * dp));
        });
        let tn = best(10, || {
            std::hint::black_box(density_noise(&sim.state, &sim.nl, &body, h, p.physics.rho0));
        });
        let gauge = [0.2 * p.case.column_width, 0.0];
        let tg = best(10, || {
            std::hint::black_box(surface_gauge_at(&sim.state, &gauge, h, dp));
        });
        // Ten steps, so the state moves on a little between the repeats.
        let step = best(10, || {
            sim.step().expect("step");
        });
        println!(
            "{rep}: evaluate {eval:.3}, interactions {inter:.3}, prepare {prep:.3}, \
             measure {meas:.3} (main body {tb:.3}, density noise {tn:.3}, gauge {tg:.3}), \
             step {step:.3}"
        );
    }
    Ok(())
}
