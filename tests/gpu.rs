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
use mlsph::fluid::{DensityDiffusion, Method, Params, Simulation, State, WallSlip};
use mlsph::gpu::device::test_context;
use mlsph::gpu::layout::{host_layouts, wgsl_layouts};
use mlsph::gpu::pipelines::{Access, bindings};
use mlsph::gpu::shaders::{
    CELLS_COUNT, CELLS_SCAN, CELLS_SCATTER, COMMON, FORCES, INTEGRATE, MLS, PROBE, Shader,
    WORKGROUP_SIZE, header_constants, source,
};
use mlsph::gpu::shared::{self, Value, diffusion, error, flag, red};
use mlsph::gpu::sim::{GhostTag, PROBE_MAX_NB};
use mlsph::gpu::{GpuError, GpuSimulation};
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::mls::{grad_lap_projection, stencil_row_projected};
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Auto, SolverKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeSet;

#[test]
fn host_and_wgsl_struct_layouts_match() {
    let mut wgsl = wgsl_layouts(&source(Shader::Forces, Method::Sph)).unwrap();
    wgsl.extend(wgsl_layouts(&source(Shader::CellsScan, Method::Sph)).unwrap());
    for host in host_layouts() {
        let w = wgsl
            .iter()
            .find(|w| w.name == host.name)
            .unwrap_or_else(|| panic!("struct {} not in the WGSL sources", host.name));
        assert_eq!(w.size, host.size, "size of {}", host.name);
        if host.name == "ScanLevel" {
            // The host packs the three pads into one array.
            assert_eq!(w.fields[0].1, 0);
            assert_eq!(w.fields[1].1, host.fields[1].1);
            continue;
        }
        assert_eq!(w.fields, host.fields, "fields and offsets of {}", host.name);
    }
    assert_eq!(host_layouts().len(), 5);
}

#[test]
fn every_shader_validates() {
    for m in Method::ALL {
        for s in [
            Shader::CellsCount,
            Shader::CellsScan,
            Shader::CellsScatter,
            Shader::Forces,
            Shader::Integrate,
            Shader::Probe,
        ] {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::empty(),
            )
            .validate(&module)
            .unwrap_or_else(|e| panic!("{s:?} ({}): {e:?}", m.name()));
        }
    }
}

/// The named constants of a parsed module with a `u32` or `f32` literal value.
fn wgsl_constants(module: &naga::Module) -> Vec<(String, Value)> {
    module
        .constants
        .iter()
        .filter_map(|(_, c)| {
            let v = match module.global_expressions[c.init] {
                naga::Expression::Literal(naga::Literal::U32(v)) => Value::U32(v),
                naga::Expression::Literal(naga::Literal::F32(v)) => Value::F32(v),
                _ => return None,
            };
            Some((c.name.clone()?, v))
        })
        .collect()
}

/// The length of the fixed-size array global `name` of a parsed module.
fn wgsl_array_len(module: &naga::Module, name: &str) -> Option<u32> {
    let (_, var) = module
        .global_variables
        .iter()
        .find(|(_, v)| v.name.as_deref() == Some(name))?;
    match module.types[var.ty].inner {
        naga::TypeInner::Array {
            size: naga::ArraySize::Constant(n),
            ..
        } => Some(n.get()),
        _ => None,
    }
}

#[test]
fn the_generated_header_holds_the_host_values_in_every_shader() {
    for m in Method::ALL {
        for s in Shader::ALL {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            let wgsl = wgsl_constants(&module);
            let get = |name: &str| {
                let found: Vec<Value> = wgsl
                    .iter()
                    .filter(|(n, _)| n == name)
                    .map(|(_, v)| *v)
                    .collect();
                assert_eq!(found.len(), 1, "{s:?} ({}): const {name}", m.name());
                found[0]
            };
            // Every generated constant, with the Rust value (f32 compared bit for bit).
            let header = header_constants(m);
            for &(name, v) in &header {
                match (v, get(name)) {
                    (Value::U32(a), Value::U32(b)) => assert_eq!(a, b, "{s:?}: {name}"),
                    (Value::F32(a), Value::F32(b)) => {
                        assert_eq!(
                            a.to_bits(),
                            b.to_bits(),
                            "{s:?}: {name} = {b:e}, host {a:e}"
                        )
                    }
                    (a, b) => panic!("{s:?}: {name} is {b:?} in WGSL, {a:?} on the host"),
                }
            }
            // The slots and codes the host reads, by their Rust names.
            let host_slots = [
                ("FLAG_ERRORS", flag::ERRORS),
                ("FLAG_CODE", flag::CODE),
                ("FLAG_PARTICLE", flag::PARTICLE),
                ("FLAG_STEP", flag::STEP),
                ("FLAG_X", flag::X),
                ("FLAG_Y", flag::Y),
                ("FLAG_PIVOT_VALUE", flag::PIVOT_VALUE),
                ("FLAG_PIVOT", flag::PIVOT),
                ("FLAG_NEIGHBORS", flag::NEIGHBORS),
                ("FLAG_FALLBACKS", flag::FALLBACKS),
                ("FLAG_SPH", flag::SPH),
                ("FLAG_SLOTS", flag::SLOTS),
                ("ERROR_SINGULAR", error::SINGULAR),
                ("ERROR_POSITION", error::POSITION),
                ("ERROR_VELOCITY", error::VELOCITY),
                ("ERROR_DENSITY", error::DENSITY),
                ("ERROR_LEFT_BOX", error::LEFT_BOX),
                ("ERROR_DT", error::DT),
                ("ERROR_NONFINITE_MATRIX", error::NONFINITE_MATRIX),
                ("RED_ACC", red::ACC),
                ("RED_MU", red::MU),
                ("RED_NU", red::NU),
                ("RED_SOUND", red::SOUND),
                ("RED_SLOTS", red::SLOTS),
                ("PROBE_MAX_NB", PROBE_MAX_NB as u32),
                ("WG", WORKGROUP_SIZE),
                ("METHOD", shared::method_code(m)),
            ];
            for (name, v) in host_slots {
                assert_eq!(get(name), Value::U32(v), "{s:?}: {name}");
            }
            // The uniform's codes, from the host's encoders.
            for (name, v) in [
                ("METHOD_SPH", shared::method_code(Method::Sph)),
                ("METHOD_MLS_CORR", shared::method_code(Method::MlsCorr)),
                ("METHOD_MLS", shared::method_code(Method::Mls)),
                ("SOLVER_LDLT", shared::solver_code(SolverKind::Ldlt)),
                ("SOLVER_JACOBI", shared::solver_code(SolverKind::Jacobi)),
                ("SOLVER_AUTO", shared::solver_code(SolverKind::Auto)),
            ] {
                assert_eq!(get(name), Value::U32(v), "{s:?}: {name}");
            }
            // The f32 constants: the Rust definitions, and the same f32 as the literals the WGSL
            // carried before the header was generated.
            assert_eq!(get("SIGMA2"), Value::F32(WendlandC2::sigma(2) as f32));
            assert_eq!(get("SIGMA2"), Value::F32(0.5570423008216338f64 as f32));
            assert_eq!(get("MORRIS_EPS"), Value::F32(mlsph::sph::MORRIS_EPS as f32));
            assert_eq!(get("MORRIS_EPS"), Value::F32(0.01f64 as f32));
            assert_eq!(get("F32_EPSILON"), Value::F32(f32::EPSILON));
            // The buffers sized by the header.
            for (buf, len) in [("flags", flag::SLOTS), ("red", red::SLOTS)] {
                if let Some(n) = wgsl_array_len(&module, buf) {
                    assert_eq!(n, len, "{s:?}: length of {buf}");
                }
            }
            // Nothing but the header defines them.
            assert_eq!(wgsl.iter().filter(|(n, _)| n == "FLAG_SLOTS").count(), 1);
            assert!(header.len() > 40);
        }
    }
    // No bare slot index into `flags` or `red` in the WGSL files, no retyped constant.
    for (k, part) in [
        COMMON,
        MLS,
        CELLS_COUNT,
        CELLS_SCAN,
        CELLS_SCATTER,
        FORCES,
        INTEGRATE,
        PROBE,
    ]
    .iter()
    .enumerate()
    {
        for buf in ["flags[", "red["] {
            for (at, _) in part.match_indices(buf) {
                let next = part[at + buf.len()..].chars().next().unwrap();
                assert!(
                    !next.is_ascii_digit(),
                    "part {k}: bare index {buf}{next}..."
                );
            }
        }
        for (name, _) in header_constants(Method::Sph) {
            assert!(
                !part.contains(&format!("const {name}:")),
                "part {k} defines {name}"
            );
        }
    }
    // The uniform's diffusion code, as the CPU decides it.
    let mut p = Params::default();
    p.numerics.density_diffusion = DensityDiffusion::Fourtakas;
    p.numerics.diffusion_delta = 0.1;
    assert_eq!(shared::diffusion_code(&p), diffusion::FOURTAKAS);
    let mut off = p.clone();
    off.numerics.diffusion_delta = 0.0;
    assert_eq!(shared::diffusion_code(&off), diffusion::NONE);
}

#[test]
fn the_host_binding_tables_are_the_wgsl_bindings() {
    for m in Method::ALL {
        for s in Shader::ALL {
            let src = source(s, m);
            let module = naga::front::wgsl::parse_str(&src)
                .unwrap_or_else(|e| panic!("{s:?}: {}", e.emit_to_string(&src)));
            let mut wgsl: Vec<(u32, String, Access)> = module
                .global_variables
                .iter()
                .filter_map(|(_, v)| {
                    let b = v.binding.as_ref()?;
                    assert_eq!(b.group, 0, "{s:?}: {:?}", v.name);
                    let access = match v.space {
                        naga::AddressSpace::Uniform => Access::Uniform,
                        naga::AddressSpace::Storage { access }
                            if access.contains(naga::StorageAccess::STORE) =>
                        {
                            Access::Write
                        }
                        naga::AddressSpace::Storage { .. } => Access::Read,
                        other => panic!("{s:?}: binding in {other:?}"),
                    };
                    Some((b.binding, v.name.clone().unwrap_or_default(), access))
                })
                .collect();
            wgsl.sort_by_key(|w| w.0);
            let host: Vec<(u32, String, Access)> = bindings(s)
                .iter()
                .enumerate()
                .map(|(k, b)| (k as u32, b.name.to_string(), b.access))
                .collect();
            assert_eq!(wgsl, host, "{s:?} ({}): bindings", m.name());
        }
    }
}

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

/// CPU f32 derivatives of `s` (by id) and the maxima `[|a|, |μ|, ν, c]`.
fn cpu_derivatives(p: &Params, s: &State<f32>) -> (Vec<[f32; 3]>, [f32; 4]) {
    let mut sim = Simulation::<f32>::new(p.clone(), s.clone()).unwrap();
    sim.prepare().unwrap();
    let d = sim.derivatives().unwrap();
    let mut out = vec![[0.0; 3]; s.len()];
    for (k, &id) in sim.state.id.iter().enumerate() {
        out[id as usize] = [d.acc[k][0], d.acc[k][1], d.drho[k]];
    }
    (out, [d.max_acc, d.max_mu, d.max_nu, d.max_sound])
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
    // With plain LDLᵀ the lone particle's MLS matrix is singular: the same error as the CPU.
    p.numerics.method = Method::Mls;
    p.mls.solver = SolverKind::Ldlt;
    let mut s = s.clone();
    s.pos[0] = [0.3, 0.25];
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

/// The coarse dam break (Δp = 0.025 m, 3200 particles).
fn coarse(method: Method) -> Params {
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

fn by_id(s: &State<f32>) -> Vec<[f32; 2]> {
    let mut out = vec![[0.0; 2]; s.len()];
    for (k, &id) in s.id.iter().enumerate() {
        out[id as usize] = s.pos[k];
    }
    out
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

/// `p` with the density diffusion `d` (δ as in `p`).
fn with_diffusion(p: &Params, d: DensityDiffusion) -> Params {
    let mut q = p.clone();
    q.numerics.density_diffusion = d;
    q
}

/// The coarse column (hydrostatic, at rest) with ±1 kg/m³ of random density noise (0.1 %, some
/// 16 times the hydrostatic difference between two rows), the masses kept: a density that the
/// diffusion acts on, for both forms, everywhere, walls and free surface included.
fn perturbed_column(p: &Params, seed: u64) -> State<f32> {
    let mut s = water_column::<f32, 2>(p);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for r in &mut s.rho {
        *r += rng.random_range(-1.0..1.0f32);
    }
    s
}

/// The largest `|gpu_i − cpu_i| / (|cpu_i| + median_j |cpu_j|)` (as [`assert_close_rows`], for
/// one column), and that median.
fn worst_relative(gpu: &[f32], cpu: &[f32]) -> (f32, f32) {
    let mut mags: Vec<f32> = cpu.iter().map(|c| c.abs()).collect();
    mags.sort_by(f32::total_cmp);
    let med = mags[mags.len() / 2];
    let typical = med.max(1e-6);
    let worst = gpu
        .iter()
        .zip(cpu)
        .map(|(g, c)| (g - c).abs() / (c.abs() + typical))
        .fold(0.0f32, f32::max);
    (worst, med)
}

#[test]
fn density_diffusion_matches_the_cpu() {
    let Some(ctx) = test_context() else { return };
    for m in Method::ALL {
        let p = coarse(m);
        // Two states whose density is not hydrostatic: the perturbed column at rest, and the
        // (unperturbed) dam break after 30 CPU steps without diffusion (t ≈ 5.6 ms: the
        // collapse has begun, and the pressure waves of the start are in the density).
        let mut after = Simulation::<f32>::new(
            with_diffusion(&p, DensityDiffusion::None),
            water_column::<f32, 2>(&p),
        )
        .unwrap();
        for _ in 0..30 {
            after.step().unwrap();
        }
        for (what, s) in [
            ("perturbed column", perturbed_column(&p, 41)),
            ("30 steps", after.state.clone()),
        ] {
            let off = with_diffusion(&p, DensityDiffusion::None);
            let (cpu_off, _) = cpu_derivatives(&off, &s);
            let mut gpu = GpuSimulation::new(&ctx, &off, &s).unwrap();
            assert_eq!(gpu.sp.diffusion, 0);
            let (gpu_off, _) = gpu.derivatives().unwrap();
            for (d, code) in [
                (DensityDiffusion::Molteni, 1),
                (DensityDiffusion::Fourtakas, 2),
            ] {
                let on = with_diffusion(&p, d);
                let label = format!("{} {} {what}", m.name(), d.name());
                let (cpu, cmax) = cpu_derivatives(&on, &s);
                let mut gpu = GpuSimulation::new(&ctx, &on, &s).unwrap();
                assert_eq!((gpu.sp.diffusion, gpu.sp.delta), (code, 0.1));
                let (g, gmax) = gpu.derivatives().unwrap();
                // dρ/dt with the tolerance of the tests without diffusion, 1e-4 (|cpu_i| +
                // median |cpu|) (measured ≤ 4e-6). The accelerations (untouched by the
                // diffusion) within 1e-3 (|cpu_i| + g) (measured ≤ 3.6e-4): these states are
                // near hydrostatic balance, with an absolute GPU − CPU floor of ~4e-3 m/s²
                // (measured, every method, with and without diffusion), 1e-2 of the median |a|
                // (0.3 m/s² after 30 steps). Our estimate of its source: the f32 Tait pressure,
                // powf on the CPU and repeated squaring on the GPU, differs by a few ulp of
                // B (ρ/ρ₀)^γ, ~0.1 Pa, and 0.1 Pa / (ρ Δp) ≈ 4e-3 m/s².
                let drho = |r: &[[f32; 3]]| -> Vec<f32> { r.iter().map(|x| x[2]).collect() };
                let (worst, _) = worst_relative(&drho(&g), &drho(&cpu));
                eprintln!("{label}: dρ/dt: worst relative difference {worst:.2e}");
                assert!(
                    worst <= 1e-4,
                    "{label}: dρ/dt differs by {worst:e} (relative)"
                );
                let g0 = p.physics.gravity as f32;
                let worst_a = g
                    .iter()
                    .zip(&cpu)
                    .flat_map(|(a, b)| (0..2).map(move |c| (a[c] - b[c]).abs() / (b[c].abs() + g0)))
                    .fold(0.0f32, f32::max);
                eprintln!("{label}: accelerations: worst difference {worst_a:.2e} (|a| + g)");
                assert!(
                    worst_a <= 1e-3,
                    "{label}: accelerations differ by {worst_a:e}"
                );
                for k in 0..4 {
                    let rel = (gmax[k] - cmax[k]).abs() / cmax[k].abs().max(1e-6);
                    eprintln!("{label}: maximum {k}: relative difference {rel:.2e}");
                    assert!(
                        rel < 1e-3,
                        "{label}: maximum {k}: {} vs {}",
                        gmax[k],
                        cmax[k]
                    );
                }
                // The diffusion term alone, D_i = dρ_i/dt (on) − dρ_i/dt (off), on each side:
                // not swamped by the method's own dρ/dt, so an error in D (a ghost let in, a
                // wrong sign or factor) cannot hide inside the 1e-4 of the total. Within
                // 2e-4 (|D_cpu,i| + median |D_cpu|) (measured ≤ 2.1e-5): D is a difference of two
                // f32 rates, so it carries the rounding of the total (|dρ/dt| up to ~10³
                // kg/m³/s, an ulp of 6e-5), against a median |D| of ~3 kg/m³/s after 30 steps.
                let part = |a: &[[f32; 3]], b: &[[f32; 3]]| -> Vec<f32> {
                    a.iter().zip(b).map(|(x, y)| x[2] - y[2]).collect()
                };
                let (dg, dc) = (part(&g, &gpu_off), part(&cpu, &cpu_off));
                let (worst, med) = worst_relative(&dg, &dc);
                let top = dc.iter().fold(0.0f32, |m, d| m.max(d.abs()));
                assert!(med > 0.0, "{label}: no diffusion on the CPU");
                eprintln!(
                    "{label}: |D| median {med:.3e}, largest {top:.3e} kg/m³/s; \
                     D alone: worst relative difference {worst:.2e}"
                );
                assert!(worst <= 2e-4, "{label}: D differs by {worst:e} (relative)");
            }
        }
    }
}

#[test]
fn mls_dam_break_with_the_default_diffusion_takes_steps_like_the_cpu() {
    let Some(ctx) = test_context() else { return };
    let p = coarse(Method::Mls);
    assert_eq!(
        p.diffusion(),
        DensityDiffusion::Fourtakas,
        "the default for mls"
    );
    let steps = 40;
    let s0 = water_column::<f32, 2>(&p);
    let mut cpu = Simulation::<f32>::new(p.clone(), s0.clone()).unwrap();
    // The same run without diffusion, to size what the diffusion does in these steps.
    let mut plain =
        Simulation::<f32>::new(with_diffusion(&p, DensityDiffusion::None), s0.clone()).unwrap();
    let mut gpu = GpuSimulation::new(&ctx, &p, &s0).unwrap();
    assert_eq!(gpu.sp.diffusion, 2);
    for _ in 0..steps {
        cpu.step().unwrap();
        plain.step().unwrap();
    }
    assert_eq!(gpu.run_batch(steps, p.case.t_end).unwrap(), steps as usize);
    // The clock within 1e-4 relative (as one step of the SPH test above; measured 6e-8).
    let dt_rel = (gpu.time - cpu.time).abs() / cpu.time;
    eprintln!("mls fourtakas, {steps} steps: clock relative difference {dt_rel:.2e}");
    assert!(dt_rel < 1e-4, "t {} vs {}", gpu.time, cpu.time);
    let gs = gpu.read_state().unwrap();
    let rho = |s: &State<f32>| {
        let mut out = vec![0.0f32; s.len()];
        for (k, &id) in s.id.iter().enumerate() {
            out[id as usize] = s.rho[k];
        }
        out
    };
    let (rg, rc, rp) = (rho(&gs), rho(&cpu.state), rho(&plain.state));
    let max_diff = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let (d_gpu, d_diff) = (max_diff(&rg, &rc), max_diff(&rc, &rp));
    let (a, b) = (by_id(&gs), by_id(&cpu.state));
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1]))
        .fold(0.0f32, f32::max);
    eprintln!(
        "mls fourtakas, {steps} steps, t = {:.4} s: worst particle {worst:e} m; density: \
         gpu − cpu up to {d_gpu:.3e}, the diffusion's own effect up to {d_diff:.3e} kg/m³",
        gpu.time
    );
    // Positions within 1e-3 Δp (measured 1e-5 Δp: 40 steps are still far from the chaotic
    // splash). The diffusion changes some densities by over 1 kg/m³ in these steps (measured
    // 2.8, at the free surface), and the GPU reproduces that to 2e-3 of it (measured 9e-5: the
    // GPU − CPU difference is the f32 rounding of ρ ≈ 1000, an ulp of 6e-5, over 40 steps).
    assert!(worst < 1e-3 * p.numerics.dp as f32, "{worst:e} m off");
    assert!(
        d_diff > 1.0,
        "the diffusion changed the density by only {d_diff:e} kg/m³"
    );
    assert!(
        d_gpu < 2e-3 * d_diff,
        "density: gpu − cpu {d_gpu:e}, the diffusion's effect {d_diff:e} kg/m³"
    );
}
