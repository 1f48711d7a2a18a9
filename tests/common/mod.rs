//! Helpers shared by the GPU test files (`mod common;`).
#![allow(dead_code)]

use mlsph::fluid::{Method, Params, Simulation, State};
use mlsph::solve::SolverKind;

/// CPU f32 derivatives of `s` (by id) and the maxima `[|a|, |μ|, ν, c]`.
pub fn cpu_derivatives(p: &Params, s: &State<f32>) -> (Vec<[f32; 3]>, [f32; 4]) {
    let mut sim = Simulation::<f32>::new(p.clone(), s.clone()).unwrap();
    sim.prepare().unwrap();
    let d = sim.derivatives().unwrap();
    let mut out = vec![[0.0; 3]; s.len()];
    for (k, &id) in sim.state.id.iter().enumerate() {
        out[id as usize] = [d.acc[k][0], d.acc[k][1], d.drho[k]];
    }
    (out, [d.max_acc, d.max_mu, d.max_nu, d.max_sound])
}

/// The coarse dam break (Δp = 0.025 m, 3200 particles).
pub fn coarse(method: Method) -> Params {
    {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.method = method;
        p.numerics.dp = 0.025;
        p.numerics.h = 0.04;
        p.case.t_end = 0.7;
        p.output.snapshot_times = vec![];
        p.mls.epsilon = (method != Method::Sph).then_some(1e-2);
        p.mls.solver = SolverKind::Auto;
        // Pure MLS (the plain-SPH fallback is compared separately, with 10).
        p.mls.min_mls_neighbors = 0;
        p
    }
}

pub fn by_id(s: &State<f32>) -> Vec<[f32; 2]> {
    let mut out = vec![[0.0; 2]; s.len()];
    for (k, &id) in s.id.iter().enumerate() {
        out[id as usize] = s.pos[k];
    }
    out
}
