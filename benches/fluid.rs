//! One force evaluation and one neighbour-list build of the paper's dam break (12 800 fluid
//! particles plus ghosts), per method, and one diagnostic sample (`series.csv`'s row, taken
//! every `diag_every` steps): `cargo bench --bench fluid`.
//!
//! All are taken on the state after 2000 SPH steps (t ≈ 0.18 s), with the column collapsing,
//! not on the initial lattice: on the lattice the distances take a few values only, so the
//! branches of the loops are predicted perfectly, which flatters branchy code (the density noise
//! ran twice as fast there as after 2000 steps).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mlsph::cases::dam_break::{measure, water_column};
use mlsph::fluid::{Method, Params, Simulation};
use mlsph::solve::SolverKind;
use std::hint::black_box;

/// SPH steps taken before the benches.
const STEPS: usize = 2000;

fn fluid(c: &mut Criterion) {
    let p = Params::default();
    let mut sim = Simulation::new(p.clone(), water_column::<f64, 2>(&p)).unwrap();
    for _ in 0..STEPS {
        sim.step().unwrap();
    }
    let moved = sim.state.clone();
    let mut g = c.benchmark_group("dam_break_12800");
    g.throughput(Throughput::Elements(12_800));
    for (method, solver) in [
        (Method::Sph, SolverKind::Ldlt),
        (Method::MlsCorr, SolverKind::Jacobi),
        (Method::MlsCorr, SolverKind::Auto),
        (Method::Mls, SolverKind::Auto),
    ] {
        let p = {
            let mut p = Params::default();
            p.numerics.method = method;
            p.mls.solver = solver;
            p.mls.epsilon = Some(1e-2);
            p
        };
        let mut s = Simulation::new(p.clone(), moved.clone()).unwrap();
        s.prepare().unwrap();
        g.bench_function(format!("forces_{}_{}", method.name(), solver.name()), |b| {
            b.iter(|| black_box(s.derivatives().unwrap()))
        });
    }
    g.bench_function("neighbors_and_ghosts", |b| {
        b.iter(|| sim.prepare().unwrap())
    });
    g.bench_function("diagnostic_sample", |b| {
        b.iter(|| black_box(measure(&sim.state, &sim.nl, &p)))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500))
        .measurement_time(std::time::Duration::from_secs(3)).sample_size(20);
    targets = fluid
}
criterion_main!(benches);
