//! `cargo run --release --example upper_timing -- [steps] [rounds]`: what the neighbour list's
//! recorded upper runs (`NeighborList::upper_len`) save, on the paper's dam break (12 800
//! particles, 2D, f64, `sph`) after `steps` steps (default 2000): the SPH interactions and a
//! diagnostic sample (`measure`) on the list as built, against the same list with the record
//! cleared (so `NeighborList::upper` finds each run by bisection), alternated `rounds` times
//! (default 300) in one process. Prints whether the results are the same bits, and the
//! quartiles of the per-round time ratio (recorded / bisection).

use mlsph::cases::dam_break::{measure, water_column};
use mlsph::fluid::forces::Derivs;
use mlsph::fluid::{Params, Simulation};
use std::time::Instant;

/// The seconds `f` takes.
fn time<F: FnMut()>(mut f: F) -> f64 {
    let t = Instant::now();
    f();
    t.elapsed().as_secs_f64()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(2000);
    let rounds: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(300);
    if rounds == 0 {
        return Err("rounds must be at least 1".into());
    }
    let p = Params::default();
    let mut sim = Simulation::new(p.clone(), water_column::<f64, 2>(&p))?;
    sim.prepare()?;
    for _ in 0..steps {
        sim.step()?;
    }
    sim.prepare()?;
    let mut plain = sim.nl.clone();
    plain.upper_len.clear();
    let scheme = &sim.model.scheme;
    let (mut d1, mut d2) = (Derivs::default(), Derivs::default());
    scheme.interactions(&sim.fp, &sim.parts, &sim.nl, &mut d1)?;
    scheme.interactions(&sim.fp, &sim.parts, &plain, &mut d2)?;
    let (s1, s2) = (
        measure(&sim.state, &sim.nl, &p),
        measure(&sim.state, &plain, &p),
    );
    println!(
        "t = {:.3} s, {} threads: same forces {}, same sample {}",
        sim.time,
        rayon::current_num_threads(),
        d1.acc == d2.acc && d1.drho == d2.drho,
        format!("{s1:?}") == format!("{s2:?}")
    );
    let (mut ri, mut rm) = (vec![], vec![]);
    for _ in 0..rounds {
        let a = time(|| {
            scheme
                .interactions(&sim.fp, &sim.parts, &plain, &mut d2)
                .expect("interactions")
        });
        let b = time(|| {
            scheme
                .interactions(&sim.fp, &sim.parts, &sim.nl, &mut d1)
                .expect("interactions")
        });
        ri.push(b / a);
        let a = time(|| {
            std::hint::black_box(measure(&sim.state, &plain, &p));
        });
        let b = time(|| {
            std::hint::black_box(measure(&sim.state, &sim.nl, &p));
        });
        rm.push(b / a);
    }
    let quartiles = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let q = |f: usize| v[(f * (v.len() - 1)) / 4];
        (q(1), q(2), q(3))
    };
    println!(
        "recorded / bisection, per-round quartiles: interactions {:.3?}, diagnostic sample {:.3?}",
        quartiles(&mut ri),
        quartiles(&mut rm)
    );
    Ok(())
}
