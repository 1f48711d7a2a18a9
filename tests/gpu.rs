//! The GPU pipelines against the CPU reference in f32 (run on Mesa's software Vulkan device in
//! CI). Without an adapter these tests print why and pass, unless `MLSPH_REQUIRE_GPU=1`.
//!
//! Tolerances (stated once here): neighbour lists are compared as exact sets; density rates and
//! accelerations within `1e-4 (|cpu_i| + median |cpu|)` per particle and component (f32 sums of
//! ~30 pair terms with cancellation, in another order; measured ≤ 1e-5 on llvmpipe), the CFL
//! maxima within `1e-3`; MLS stencil results within `1e-3` relative to the field's derivative
//! scale; the coarse dam break within `0.1 Δp` per particle after one step and
//! the front within `1 Δp` after 200 steps. The density-diffusion tests state their own
//! (near-hydrostatic states, where accelerations are compared against `|a| + g`, and the
//! diffusion term compared on its own), each with what it measured.

use mlsph::basis::Quadratic;
use mlsph::cases::dam_break::water_column;
use mlsph::fluid::walls::BoxWalls;
use mlsph::fluid::{Method, Params, Simulation, State, WallSlip};
use mlsph::gpu::device::test_context;
use mlsph::gpu::sim::GhostTag;
use mlsph::gpu::{GpuError, GpuSimulation};
use mlsph::kernel::WendlandC2;
use mlsph::mls::{grad_lap_projection, stencil_row_projected};
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Auto, SolverKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;
/// A small box case: `n` random particles in a 0.6 m × 0.5 m box, some pinned at a wall and a
/// corner, masses and densities near rest, random velocities.
fn random_case(n: usize, seed: u64, walls: bool) -> (Params, State<f32>) {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.dp = 0.02;
        p.numerics.h = 0.032;
        p.case.box_width = 0.6;
        p.case.box_height = 0.5;
        p.case.column_width = 0.6;
        p.case.column_height = 0.5;
        p.boundary.walls = walls;
        p.case.t_end = 1.0;
        p.output.snapshot_times = vec![];
        p.numerics.sort_every = 0;
        // Pure MLS (the plain-SPH fallback is compared separately, with 10).
        p.mls.min_mls_neighbors = 0;
        p
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = State::default();
    for k in 0..n {
        let mut x = [
            rng.random_range(0.002..0.598f32),
            rng.random_range(0.002..0.498f32),
        ];
        match k {
            0 => x = [0.01, 0.25],  // at the left wall
            1 => x = [0.01, 0.012], // at the bottom-left corner
            2 => x = [0.59, 0.49],  // at the top-right corner
            3 => x = [0.3, 0.004],  // inside the Lennard-Jones range of the bottom
            _ => {}
        }
        s.pos.push(x);
        s.vel
            .push([rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)]);
        let rho = 1000.0 + rng.random_range(-5.0..15.0f32);
        s.rho.push(rho);
        s.mass
            .push(rho * 0.02 * 0.02 * rng.random_range(0.9..1.1f32));
        s.id.push(k as u32);
    }
    (p, s)
}

/// Fluid followed by CPU ghosts (reach 2h), with each ghost's `(source, mx, my)`.
fn with_ghosts(p: &Params, s: &State<f32>) -> (Vec<[f32; 2]>, Vec<[f32; 2]>, Vec<GhostTag>) {
    let mut pos = s.pos.clone();
    let mut vel = s.vel.clone();
    let mut tag: Vec<GhostTag> = (0..s.len() as u32).map(|i| (i, 0, 0)).collect();
    if p.boundary.walls {
        let w = BoxWalls::new([p.case.box_width as f32, p.case.box_height as f32]);
        let mut g = vec![];
        w.ghosts(&s.pos, 2.0 * p.numerics.h as f32, &mut g);
        for gh in g {
            let k = gh.source as usize;
            pos.push(w.ghost_position(&gh, &s.pos[k]));
            vel.push(BoxWalls::ghost_velocity(
                &gh,
                &s.vel[k],
                p.boundary.wall_slip,
            ));
            tag.push((gh.source, gh.mirror[0], gh.mirror[1]));
        }
    }
    (pos, vel, tag)
}

mod common;
use common::{by_id, coarse, cpu_derivatives};

#[test]
fn neighbour_lists_are_the_brute_force_sets() {
    let Some(ctx) = test_context() else { return };
    for (n, seed, walls) in [(400, 1, true), (300, 2, false), (1, 3, true)] {
        let (p, s) = random_case(n, seed, walls);
        let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
        let got = gpu.probe_neighbors().unwrap();
        let (pos, _, tag) = with_ghosts(&p, &s);
        let nl = NeighborList::brute_force(&pos, 2.0 * p.numerics.h as f32);
        let mut pairs = 0;
        for i in 0..n {
            let want: BTreeSet<GhostTag> =
                nl.neighbors(i).iter().map(|&j| tag[j as usize]).collect();
            let have: BTreeSet<GhostTag> = got[i].iter().cloned().collect();
            assert_eq!(have.len(), got[i].len(), "duplicates in row {i}");
            assert_eq!(have, want, "row {i} (n = {n}, walls = {walls})");
            pairs += want.len();
        }
        assert!(pairs >= n, "every particle is its own neighbour");
    }
}

/// Every row within `tol · (|cpu_i| + median_j |cpu_j|)` per component: relative where a value
/// is large (a Lennard-Jones push at a wall), absolute at the typical scale where it is small.
fn assert_close_rows(gpu: &[[f32; 3]], cpu: &[[f32; 3]], tol: f32, what: &str) {
    for c in 0..3 {
        let mut mags: Vec<f32> = cpu.iter().map(|r| r[c].abs()).collect();
        mags.sort_by(f32::total_cmp);
        let typical = mags[mags.len() / 2].max(1e-6);
        let worst = gpu
            .iter()
            .zip(cpu)
            .map(|(g, r)| (g[c] - r[c]).abs() / (r[c].abs() + typical))
            .fold(0.0f32, f32::max);
        eprintln!("{what}: component {c}: worst relative difference {worst:.2e}");
        assert!(
            worst <= tol,
            "{what}: component {c} differs by {worst:e} (relative), over {tol}"
        );
    }
}

#[test]
fn forces_match_the_cpu_for_each_method() {
    let Some(ctx) = test_context() else { return };
    // min_mls_neighbors = 10 on the sparse case (≈ 9 neighbours on average) sends 145 of the 200
    // particles to the plain-SPH fallback (asserted > 0 on the CPU), on both sides.
    for m in Method::ALL {
        for (n, seed, walls, min_mls) in [
            (500, 11, true, 0),
            (200, 12, false, 0),
            (200, 12, false, 10),
        ] {
            let (mut p, s) = random_case(n, seed, walls);
            p.numerics.method = m;
            p.mls.solver = SolverKind::Auto;
            p.mls.epsilon = Some(1e-2);
            p.mls.min_mls_neighbors = min_mls;
            let (cpu, cmax) = cpu_derivatives(&p, &s);
            if min_mls > 0 && m != Method::Sph {
                let mut sim = Simulation::<f32>::new(p.clone(), s.clone()).unwrap();
                sim.prepare().unwrap();
                let n = sim.derivatives().unwrap().sph_fallbacks;
                eprintln!(
                    "{}: {n} of {} particles use the SPH fallback",
                    m.name(),
                    s.len()
                );
                assert!(n > 0 && n < s.len(), "{n} fallbacks");
            }
            let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
            let (g, gmax) = gpu.derivatives().unwrap();
            assert_close_rows(
                &g,
                &cpu,
                1e-4,
                &format!("{} walls={walls} min_mls={min_mls}", m.name()),
            );
            for k in 0..4 {
                let rel = (gmax[k] - cmax[k]).abs() / cmax[k].abs().max(1e-6);
                assert!(
                    rel < 1e-3,
                    "{}: maximum {k}: {} vs {}",
                    m.name(),
                    gmax[k],
                    cmax[k]
                );
            }
        }
    }
}

/// A splash fragment collapsed onto itself (12 particles within 0.1 h of one point, nothing
/// else within 2h) beside a jittered block: with the default `min_mls_offset` its neighbours do
/// not count towards `min_mls_neighbors = 10`, and it takes plain SPH on the GPU as on the CPU
/// (within this file's tolerance). The test is sensitive to the rule: on the CPU, counting every
/// neighbour (`min_mls_offset = 0`) changes the clump's rows by far more than the tolerance.
#[test]
fn a_collapsed_clump_takes_plain_sph_like_the_cpu() {
    let Some(ctx) = test_context() else { return };
    let (mut p, _) = random_case(1, 3, false);
    p.mls.solver = SolverKind::Auto;
    p.mls.epsilon = Some(1e-2);
    p.mls.min_mls_neighbors = 10;
    let (dp, h) = (p.numerics.dp as f32, p.numerics.h as f32);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut s = State::<f32>::default();
    let push = move |s: &mut State<f32>, x: [f32; 2], v: [f32; 2], rho: f32| {
        s.id.push(s.pos.len() as u32);
        s.pos.push(x);
        s.vel.push(v);
        s.rho.push(rho);
        s.mass.push(1000.0 * dp * dp);
    };
    for i in 0..12 {
        for j in 0..12 {
            let x = [
                0.08 + dp * (i as f32 + rng.random_range(-0.2..0.2)),
                0.08 + dp * (j as f32 + rng.random_range(-0.2..0.2)),
            ];
            let v = [rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)];
            push(&mut s, x, v, 1000.0 + rng.random_range(-5.0..5.0));
        }
    }
    let n0 = s.len();
    for _ in 0..12 {
        let (a, r) = (
            rng.random_range(0.0..std::f32::consts::TAU),
            rng.random_range(0.0..0.05f32),
        );
        let x = [0.48 + r * h * a.cos(), 0.4 + r * h * a.sin()];
        let v = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        push(&mut s, x, v, 850.0 + rng.random_range(0.0..50.0));
    }
    for m in [Method::Mls, Method::MlsCorr] {
        p.numerics.method = m;
        let (cpu, _) = cpu_derivatives(&p, &s);
        let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
        let (g, _) = gpu.derivatives().unwrap();
        assert_close_rows(&g, &cpu, 1e-4, &format!("{} with a clump", m.name()));
        let mut q = p.clone();
        q.mls.min_mls_offset = 0.0;
        let (old, _) = cpu_derivatives(&q, &s);
        let mut moved = 0.0f32;
        for k in n0..s.len() {
            for c in 0..3 {
                moved = moved.max((old[k][c] - cpu[k][c]).abs() / (cpu[k][c].abs() + 1.0));
            }
        }
        assert!(
            moved > 1e-2,
            "{}: the clump's rows barely depend on the rule ({moved:.1e})",
            m.name()
        );
    }
}

#[test]
fn a_lone_particle_falls_freely() {
    let Some(ctx) = test_context() else { return };
    let (mut p, s) = random_case(1, 5, true);
    for m in Method::ALL {
        p.numerics.method = m;
        p.mls.solver = SolverKind::Auto;
        let mut s = s.clone();
        s.pos[0] = [0.3, 0.25];
        let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
        let (g, _) = gpu.derivatives().unwrap();
        let (cpu, _) = cpu_derivatives(&p, &s);
        assert!(
            (g[0][1] + 9.81).abs() < 1e-5 && g[0][0].abs() < 1e-6,
            "{g:?}"
        );
        assert_close_rows(&g, &cpu, 1e-6, m.name());
    }
    // With plain LDLᵀ the lone particle's MLS matrix is singular. Too sparse for the MLS rows
    // (fewer than `min_mls_neighbors`), it takes plain SPH on both, as with `auto`; once its
    // rows are needed (`min_mls_neighbors = 0`), the same error as the CPU.
    p.numerics.method = Method::Mls;
    p.mls.solver = SolverKind::Ldlt;
    p.mls.min_mls_neighbors = Params::default().mls.min_mls_neighbors;
    let mut s = s.clone();
    s.pos[0] = [0.3, 0.25];
    let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
    let (g, _) = gpu.derivatives().unwrap();
    let (cpu, _) = cpu_derivatives(&p, &s);
    assert!(
        (g[0][1] + 9.81).abs() < 1e-5 && g[0][0].abs() < 1e-6,
        "{g:?}"
    );
    assert_close_rows(&g, &cpu, 1e-6, "mls, ldlt");
    p.mls.min_mls_neighbors = 0;
    let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
    match gpu.derivatives() {
        Err(GpuError::Fluid(e)) => assert!(e.to_string().contains("singular"), "{e}"),
        other => panic!("expected a singular-matrix error, got {other:?}"),
    }
}

/// The CPU's MLS stencil (auto solver) applied to the velocity components, as the probe.
fn cpu_stencils(p: &Params, s: &State<f32>) -> Vec<[f32; 8]> {
    let (pos, vel, tag) = with_ghosts(p, s);
    let h = p.numerics.h as f32;
    let nl = NeighborList::brute_force(&pos, 2.0 * h);
    let vol: Vec<f32> = tag
        .iter()
        .map(|t| s.mass[t.0 as usize] / s.rho[t.0 as usize])
        .collect();
    let proj = grad_lap_projection::<f32, 2, 5, 3, Quadratic>();
    let eps = p.mls.epsilon.unwrap_or(5.0 * f32::EPSILON as f64) as f32;
    (0..s.len())
        .map(|i| {
            let nb = nl.neighbors(i);
            let mut scratch = vec![[0.0f32; 5]; nb.len()];
            let mut rows = vec![[0.0f32; 3]; nb.len()];
            let info = stencil_row_projected::<f32, 2, 5, 3, Quadratic, WendlandC2, Auto>(
                i,
                nb,
                &pos,
                &vol,
                p.h_mls() as f32,
                eps,
                &proj,
                &mut scratch,
                &mut rows,
            )
            .unwrap();
            let mut o = [0.0f32; 8];
            for (&j, a) in nb.iter().zip(&rows) {
                let j = j as usize;
                for r in 0..3 {
                    o[r] += a[r] * (vel[j][0] - vel[i][0]);
                    o[4 + r] += a[r] * (vel[j][1] - vel[i][1]);
                }
            }
            o[3] = if info.fell_back { 1.0 } else { 0.0 };
            o[7] = info.in_support as f32;
            o
        })
        .collect()
}

#[test]
fn mls_stencils_match_the_cpu_and_are_exact_for_quadratics() {
    let Some(ctx) = test_context() else { return };
    // A quadratic velocity field: the stencils reproduce its derivatives exactly (up to f32).
    let field = |x: [f32; 2]| {
        [
            0.3 + 2.0 * x[0] - x[1] + 1.5 * x[0] * x[0] + 0.5 * x[0] * x[1],
            -1.0 + x[0] + 3.0 * x[1] * x[1],
        ]
    };
    for (n, seed, walls) in [(300, 21, false), (400, 22, true)] {
        let (mut p, mut s) = random_case(n, seed, walls);
        p.mls.solver = SolverKind::Auto;
        p.mls.epsilon = Some(1e-2);
        // A near-singular neighbourhood: an isolated row of five particles on a line, and one a
        // hair off it (above the cloud without walls, so that nothing else is near).
        let y_row = if walls { 0.40 } else { 0.70 };
        for (q, k) in (n - 6..n).enumerate() {
            s.pos[k] = [0.05 + 0.015 * q as f32, y_row];
            if q == 5 {
                s.pos[k] = [0.08, y_row + 1e-4];
            }
        }
        for k in 0..n {
            s.vel[k] = field(s.pos[k]);
        }
        let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
        let g = gpu.probe_stencils().unwrap();
        let c = cpu_stencils(&p, &s);
        let mut exact_checked = 0;
        for i in 0..n {
            assert_eq!(g[i][7], c[i][7], "in-support count of {i}");
            assert_eq!(
                g[i][3] == 1.0,
                c[i][3] == 1.0,
                "fallback of {i}: {:?} vs {:?}",
                g[i],
                c[i]
            );
            let scale = c[i].iter().map(|v| v.abs()).fold(1.0f32, f32::max);
            for r in [0, 1, 2, 4, 5, 6] {
                assert!(
                    (g[i][r] - c[i][r]).abs() <= 1e-3 * scale,
                    "particle {i} component {r}: gpu {:?} cpu {:?}",
                    g[i],
                    c[i]
                );
            }
            // Interior particles with full LDLᵀ neighbourhoods, away from walls: exact.
            let x = s.pos[i];
            let interior = x[0] > 0.07 && x[0] < 0.53 && x[1] > 0.07 && x[1] < 0.43;
            if !walls && interior && g[i][3] == 0.0 && i < n - 6 && g[i][7] >= 12.0 {
                let want = [2.0 + 3.0 * x[0] + 0.5 * x[1], -1.0 + 0.5 * x[0], 3.0];
                for r in 0..3 {
                    assert!(
                        (g[i][r] - want[r]).abs() < 2e-2 * want[r].abs().max(1.0),
                        "exactness at {x:?}: {:?} vs {want:?}",
                        &g[i][..3]
                    );
                }
                exact_checked += 1;
            }
        }
        if !walls {
            assert!(
                exact_checked > 20,
                "only {exact_checked} interior particles checked"
            );
        }
        // The isolated collinear row needs the pseudo-inverse.
        if !walls {
            assert_eq!(
                g[n - 4][3],
                1.0,
                "the near-singular row falls back: {:?}",
                g[n - 4]
            );
        }
    }
}

fn front(s: &State<f32>, p: &Params) -> f64 {
    let nl = mlsph::neighbors::cell_list(&s.pos, 1.5 * p.numerics.dp as f32).unwrap();
    mlsph::fluid::diagnostics::sample(
        &s.clone(),
        &nl,
        p.numerics.dp,
        p.case.column_width,
        p.case.column_height,
        p.physics.rho0,
    )
    .0 * p.case.column_width
}

#[test]
fn one_step_and_200_steps_of_the_coarse_dam_break_match_the_cpu() {
    let Some(ctx) = test_context() else { return };
    let p = coarse(Method::Sph);
    let s0 = water_column::<f32, 2>(&p);
    let mut cpu = Simulation::<f32>::new(p.clone(), s0.clone()).unwrap();
    let mut gpu = GpuSimulation::new(&ctx, &p, &s0).unwrap();
    let dp = p.numerics.dp as f32;

    cpu.step().unwrap();
    assert_eq!(gpu.run_batch(1, p.case.t_end).unwrap(), 1);
    assert!(
        (gpu.time - cpu.time).abs() < 1e-4 * cpu.time,
        "Δt {} vs {}",
        gpu.time,
        cpu.time
    );
    let (a, b) = (by_id(&gpu.read_state().unwrap()), by_id(&cpu.state));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0f32, f32::max);
    assert!(worst < 0.1 * dp, "one step: a particle is {worst:e} m off");

    for _ in 1..200 {
        cpu.step().unwrap();
    }
    let mut left = 199;
    while left > 0 {
        left -= gpu.run_batch(left.min(50) as u32, p.case.t_end).unwrap();
    }
    assert_eq!(gpu.step, 200);
    assert!(
        (gpu.time - cpu.time).abs() < 1e-3 * cpu.time,
        "t {} vs {}",
        gpu.time,
        cpu.time
    );
    let gs = gpu.read_state().unwrap();
    let (zf, zc) = (front(&gs, &p), front(&cpu.state, &p));
    assert!((zf - zc).abs() < p.numerics.dp, "front {zf} vs {zc}");
    let (a, b) = (by_id(&gs), by_id(&cpu.state));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0f32, f32::max);
    eprintln!(
        "200 steps, t = {:.4} s: front {zf:.4} vs {zc:.4} m, worst particle {worst:e} m",
        gpu.time
    );
}

#[test]
fn mls_methods_take_steps_like_the_cpu() {
    let Some(ctx) = test_context() else { return };
    for m in [Method::MlsCorr, Method::Mls] {
        let p = coarse(m);
        let s0 = water_column::<f32, 2>(&p);
        let mut cpu = Simulation::<f32>::new(p.clone(), s0.clone()).unwrap();
        let mut gpu = GpuSimulation::new(&ctx, &p, &s0).unwrap();
        for _ in 0..10 {
            cpu.step().unwrap();
        }
        assert_eq!(gpu.run_batch(10, p.case.t_end).unwrap(), 10);
        let (a, b) = (by_id(&gpu.read_state().unwrap()), by_id(&cpu.state));
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 0.1 * p.numerics.dp as f32,
            "{}: 10 steps, {worst:e} m off",
            m.name()
        );
        // The same rows need the pseudo-inverse (up to pivots within rounding of ε).
        let (gf, cf) = (gpu.fallbacks as f64, cpu.fallbacks as f64);
        eprintln!(
            "{}: fallbacks gpu {gf} cpu {cf}, worst particle {worst:e} m",
            m.name()
        );
        assert!(
            (gf - cf).abs() <= 0.05 * cf + 2.0,
            "{}: fallbacks {gf} vs {cf}",
            m.name()
        );
    }
}

#[test]
fn free_slip_and_blow_up_are_reported() {
    let Some(ctx) = test_context() else { return };
    let (mut p, mut s) = random_case(200, 31, true);
    p.boundary.wall_slip = WallSlip::FreeSlip;
    let (cpu, _) = cpu_derivatives(&p, &s);
    let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
    let (g, _) = gpu.derivatives().unwrap();
    assert_close_rows(&g, &cpu, 1e-4, "free slip");
    // A particle with a negative density: the run stops with the CPU's sentence.
    s.rho[7] = -1000.0;
    let mut gpu = GpuSimulation::new(&ctx, &p, &s).unwrap();
    match gpu.run_batch(5, p.case.t_end) {
        Err(GpuError::Fluid(e)) => {
            let msg = e.to_string();
            assert!(
                msg.contains("blew up at step 0") && msg.contains("particle 7 has density"),
                "{msg}"
            );
        }
        other => panic!("expected a blow-up, got {other:?}"),
    }
}

#[test]
fn the_gpu_driver_writes_the_cpu_outputs_with_backend_gpu() {
    let Some(ctx) = test_context() else { return };
    let mut p = coarse(Method::Sph);
    p.case.t_end = 0.004;
    p.output.snapshot_times = vec![0.002];
    p.output.vtk_interval = 0.0015;
    let dir = std::env::temp_dir().join(format!("mlsph_gpu_driver_{}", std::process::id()));
    let opts = mlsph::cases::dam_break::RunOptions {
        out_dir: dir.clone(),
        vtk: true,
        snapshots: true,
        progress: false,
        pace: None,
        progress_group: None,
    };
    let run = mlsph::gpu::dam_break::run(&ctx, &p, &opts, 8).unwrap();
    let s = &run.result.summary;
    assert!(run.result.error.is_none());
    assert_eq!(s.backend, "gpu");
    assert_eq!(s.adapter.as_deref(), Some(ctx.adapter_name.as_str()));
    assert!(
        (s.t_reached - p.case.t_end).abs() < 1e-6,
        "t = {}",
        s.t_reached
    );
    let m = dir.join("sph");
    for f in [
        "summary.json",
        "series.csv",
        "tables.md",
        "density_t0.00.png",
        "timings.csv",
        "timings.png",
        "gpu.json",
    ] {
        assert!(m.join(f).exists(), "{f} missing");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(m.join("summary.json")).unwrap()).unwrap();
    assert_eq!(json["backend"], "gpu");
    assert_eq!(json["status"], "completed");
    if ctx.timestamps {
        assert!(s.timings_s.forces > 0.0 && s.timings_s.neighbors > 0.0);
    }
    // One series row per batch of 8 steps (plus t = 0), and the steps add up in timings.csv.
    let csv = std::fs::read_to_string(m.join("timings.csv")).unwrap();
    let total: usize = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse::<usize>().unwrap())
        .sum();
    assert_eq!(total, s.steps);
    assert!(run.result.series.len() >= s.steps / 8);
    // VTU frames at t = 0, 0.0015, 0.003 and the end (0.004), each a full frame, indexed in order.
    let pvd = std::fs::read_to_string(m.join("dam_break.pvd")).unwrap();
    let times: Vec<f64> = pvd
        .split("timestep=\"")
        .skip(1)
        .map(|t| t.split('"').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 4, "{pvd}");
    for (t, want) in times.iter().zip([0.0, 0.0015, 0.003, 0.004]) {
        assert!((t - want).abs() < 2e-4, "frame at {t} s, wanted {want} s");
    }
    for k in 0..4 {
        let vtu = std::fs::read_to_string(m.join(format!("vtk/frame_{k:05}.vtu"))).unwrap();
        assert!(
            vtu.contains(&format!("NumberOfPoints=\"{}\"", s.n_fluid)) && vtu.contains("pressure")
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn gpu_runs_are_deterministic() {
    let Some(ctx) = test_context() else { return };
    let p = coarse(Method::MlsCorr);
    let s0 = water_column::<f32, 2>(&p);
    let run = || {
        let mut gpu = GpuSimulation::new(&ctx, &p, &s0).unwrap();
        assert_eq!(gpu.run_batch(30, p.case.t_end).unwrap(), 30);
        (gpu.read_state().unwrap(), gpu.time)
    };
    let (a, ta) = run();
    let (b, tb) = run();
    assert_eq!(ta, tb);
    assert_eq!(a, b, "two runs of the same case differ");
}
