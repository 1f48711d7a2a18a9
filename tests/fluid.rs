//! The weakly compressible model: hydrostatics, conservation, the coarse dam break, determinism
//! and failure handling.

use mlsph::cases::dam_break::water_column;
use mlsph::cases::dam_break::{RunOptions, run};
use mlsph::fluid::eos::Tait;
use mlsph::fluid::{DensityDiffusion, FluidError, Method, MlsPressure, Params, Simulation, State};
use mlsph::mls::{Dim, MlsDim};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Direct MLS with its defaults (the free-surface switch of the pressure gradient, the viscosity
/// factor 1/8 and the hydrostatically consistent density diffusion): measured 0.36 % of √(gH)
/// and +0.16 % at the bottom after 0.5 s (with the paper's viscosity factor 1 and no diffusion it
/// was 0.02 % and +0.05 %: the surface corners move more with less viscosity).
#[test]
fn hydrostatic_tank_stays_at_rest_mls() {
    hydrostatic(Method::Mls, Some(1e-2));
}

/// The paper's difference form `Σ α_ij (P_j − P_i)` everywhere: the top row's self-coupling
/// (see `mlsph::fluid::forces`) grows like `exp(c |Σ α| t)` and the tank blows up (measured at
/// t ≈ 0.057 s); the same tank with the switch stays at rest (the test above). The limit 0.2 s
/// leaves room for rounding to shift the blow-up.
#[test]
fn the_difference_form_of_direct_mls_blows_up_at_the_free_surface() {
    let mut p = tank(Method::Mls);
    p.mls.solver = mlsph::solve::SolverKind::Auto;
    p.mls.epsilon = Some(1e-2);
    p.mls.mls_pressure = MlsPressure::Difference;
    let mut sim = Simulation::new(p.clone(), water_column::<f64, 2>(&p)).unwrap();
    let err = loop {
        match sim.step() {
            Ok(_) => assert!(sim.time < 0.2, "still running at t = {} s", sim.time),
            Err(e) => break e,
        }
    };
    eprintln!("difference form: {err}");
    assert!(err.to_string().contains("blew up"), "{err}");
}

/// A 1 m wide, 0.5 m deep tank at rest, coarse (Δp = 0.025 m, 800 particles).
fn tank(method: Method) -> Params {
    {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.method = method;
        p.numerics.dp = 0.025;
        p.numerics.h = 0.04;
        p.case.box_width = 1.0;
        p.case.box_height = 1.0;
        p.case.column_width = 1.0;
        p.case.column_height = 0.5;
        p.case.t_end = 0.5;
        p.output.snapshot_times = vec![];
        p
    }
}

fn hydrostatic(method: Method, solver_eps: Option<f64>) {
    let mut p = tank(method);
    if let Some(e) = solver_eps {
        p.mls.solver = mlsph::solve::SolverKind::Jacobi;
        p.mls.epsilon = Some(e);
    }
    if method == Method::Mls {
        // The dam break's settings (experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Auto;
    }
    let (vmax, p_bottom, p_exact, vref) = tank_at_rest(&p);
    assert!(
        vmax < 0.02 * vref,
        "{}: max speed {vmax} ≥ 2% of √(gH) = {}",
        method.name(),
        0.02 * vref
    );
    assert!(
        (p_bottom / p_exact - 1.0).abs() < 0.05,
        "{}: bottom pressure {p_bottom} vs {p_exact}",
        method.name()
    );
}

/// Runs the tank of `p` to `p.case.t_end`; returns the largest speed, the bottom pressure, `ρ₀ g H`
/// and `√(gH)`.
fn tank_at_rest(p: &Params) -> (f64, f64, f64, f64) {
    tank_at_rest_in::<2>(p)
}

/// [`tank_at_rest`] in `D` dimensions.
fn tank_at_rest_in<const D: usize>(p: &Params) -> (f64, f64, f64, f64)
where
    Dim<D>: MlsDim<D>,
{
    let method = p.numerics.method;
    let mut sim = Simulation::<f64, D>::new(p.clone(), water_column::<f64, D>(p)).unwrap();
    while sim.time < p.case.t_end - 1e-12 {
        sim.step().unwrap();
    }
    let g = p.physics.gravity;
    let depth = p.case.column_height;
    let vmax = sim
        .state
        .vel
        .iter()
        .map(|v| v.iter().fold(0.0f64, |a, c| a.hypot(*c)))
        .fold(0.0, f64::max);
    let tait = Tait {
        rho0: p.physics.rho0,
        c0: p.sound_speed(),
        gamma: p.physics.gamma,
    };
    // Bottom pressure: the bottom layer's mean pressure, extrapolated to y = 0 with the
    // hydrostatic gradient over the layer's mean height (≈ Δp/2).
    let (mut ps, mut ys, mut n) = (0.0, 0.0, 0.0);
    for (x, r) in sim.state.pos.iter().zip(&sim.state.rho) {
        if x[1] < p.numerics.dp {
            ps += tait.pressure(*r);
            ys += x[1];
            n += 1.0;
        }
    }
    let p_bottom = ps / n + p.physics.rho0 * g * ys / n;
    let p_exact = p.physics.rho0 * g * depth;
    let vref = (g * depth).sqrt();
    eprintln!(
        "{}: after {} steps, max speed {vmax:.4} m/s ({:.2}% of √(gH)), bottom pressure {p_bottom:.0} Pa vs ρ₀gH = {p_exact:.0} Pa ({:+.2}%)",
        method.name(),
        sim.step,
        100.0 * vmax / vref,
        100.0 * (p_bottom / p_exact - 1.0)
    );
    (vmax, p_bottom, p_exact, vref)
}

/// The tank with the hydrostatically consistent density diffusion, to t = 1 s: largest speed
/// ≤ 0.1 % of √(gH) and bottom pressure within 1 % of ρ₀ g H (issue 10's limits: tighter than
/// the other tanks' 2 % and 5 % at 0.5 s, because a diffusion term that is not zero at rest
/// shows as a steady drift). MLS-corrected SPH (measured 0.05 %, −0.39 %). Plain SPH's own bottom
/// pressure is +1.9 % high without any diffusion (its wall truncation), so it cannot show a 1 %
/// limit (with this term: 0.02 %, +1.06 %). Direct MLS with its default diffusion is the
/// `hydrostatic_tank_stays_at_rest_mls` test above: its free-surface corners keep moving at
/// ~0.3–0.8 % of √(gH) with the viscosity factor 1/8, with or without diffusion, so it does not
/// meet 0.1 %: that test holds it to the other tanks' 2 % and 5 % at 0.5 s.
#[test]
fn hydrostatic_tank_with_density_diffusion_stays_at_rest() {
    let mut p = tank(Method::MlsCorr);
    p.case.t_end = 1.0;
    p.mls.solver = mlsph::solve::SolverKind::Auto;
    p.mls.epsilon = Some(1e-2);
    p.numerics.density_diffusion = DensityDiffusion::Fourtakas;
    let (vmax, p_bottom, p_exact, vref) = tank_at_rest(&p);
    assert!(
        vmax <= 1e-3 * vref,
        "mls-corr + fourtakas: max speed {vmax} > 0.1% of √(gH) = {}",
        1e-3 * vref
    );
    assert!(
        (p_bottom / p_exact - 1.0).abs() <= 0.01,
        "mls-corr + fourtakas: bottom pressure {p_bottom} vs {p_exact}"
    );
}

/// Plain Molteni–Colagrossi diffusion diffuses the hydrostatic density profile itself: on the
/// same SPH tank the bottom pressure falls steadily (measured −2.5 % at 0.5 s, −4.8 % at 1 s).
/// Asserted: more than 2 % low after 1 s, twice the 1 % the hydrostatically consistent term
/// keeps (the test above), so that the subtraction is shown to matter.
#[test]
fn plain_molteni_diffusion_drifts_in_the_tank() {
    let mut p = tank(Method::Sph);
    p.case.t_end = 1.0;
    p.numerics.density_diffusion = DensityDiffusion::Molteni;
    let (_, p_bottom, p_exact, _) = tank_at_rest(&p);
    assert!(
        p_bottom / p_exact - 1.0 < -0.02,
        "molteni: bottom pressure {p_bottom} vs {p_exact}: no drift"
    );
}

#[test]
fn hydrostatic_tank_stays_at_rest_sph() {
    hydrostatic(Method::Sph, None);
}

#[test]
fn hydrostatic_tank_stays_at_rest_mls_corr() {
    hydrostatic(Method::MlsCorr, Some(1e-2));
}

/// A jittered blob with random velocities in free space (no walls, no gravity).
fn blob(seed: u64) -> (Params, State<f64>) {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.boundary.walls = false;
        p.physics.gravity = 0.0;
        p.physics.sound_speed = Some(20.0);
        p.physics.nu = 1e-3;
        p.case.column_width = 0.5;
        p.case.column_height = 0.5;
        p.numerics.dp = 0.025;
        p.numerics.h = 0.04;
        p.output.snapshot_times = vec![];
        p
    };
    let mut s = water_column::<f64, 2>(&p);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for k in 0..s.len() {
        s.pos[k][0] += rng.random_range(-0.2..0.2) * p.numerics.dp + 1.0;
        s.pos[k][1] += rng.random_range(-0.2..0.2) * p.numerics.dp + 1.0;
        s.vel[k] = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
        s.rho[k] = p.physics.rho0 * (1.0 + rng.random_range(-0.01..0.01));
    }
    (p, s)
}

/// Σ m_i dv_i/dt = 0 for the symmetric SPH forces (pressure, artificial and Morris viscosity),
/// and the mass never changes.
/// The pair-once SPH evaluation against the per-particle loop (which MLS-corrected SPH uses for
/// its sparse-neighbourhood fallback: `min_mls_neighbors = usize::MAX` sends every particle
/// there), on a jittered blob with random velocities, walls on (the blob sits against the left
/// wall and the floor) and gravity: every acceleration and density rate to 1e-12 relative to the
/// largest (rounding of sums taken in another order).
#[test]
fn pair_once_sph_equals_the_per_particle_loop() {
    let (mut p, mut s) = blob(7);
    p.boundary.walls = true;
    p.physics.gravity = 9.81;
    for x in &mut s.pos {
        x[0] -= 0.99;
        x[1] -= 0.99;
    }
    let mut q = p.clone();
    q.numerics.method = Method::MlsCorr;
    q.mls.min_mls_neighbors = usize::MAX;
    q.mls.solver = mlsph::solve::SolverKind::Auto;
    let eval = |p: &Params| {
        let mut sim = Simulation::new(p.clone(), s.clone()).unwrap();
        sim.prepare().unwrap();
        sim.derivatives().unwrap()
    };
    let (a, b) = (eval(&p), eval(&q));
    assert_eq!(b.sph_fallbacks, s.len());
    let amax = b.acc.iter().fold(0.0f64, |m, v| m.max(v[0].hypot(v[1])));
    let dmax = b.drho.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..s.len() {
        worst.0 = worst
            .0
            .max((a.acc[k][0] - b.acc[k][0]).hypot(a.acc[k][1] - b.acc[k][1]) / amax);
        worst.1 = worst.1.max((a.drho[k] - b.drho[k]).abs() / dmax);
    }
    eprintln!(
        "pair-once vs per-particle SPH: acc {:.1e}, drho {:.1e} (relative to the largest)",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
    assert!((a.max_mu - b.max_mu).abs() <= 1e-12 * b.max_mu.abs().max(1.0));
    assert!((a.max_acc - b.max_acc).abs() <= 1e-12 * b.max_acc);
}

/// With a smaller MLS support (`h_mls = 0.8 h`), the schemes' rows are formed over the
/// neighbours within `2 h_mls` only: the others, out to `2h`, would have rows of zero weight.
/// Checked on the jittered blob against the full stencil of the cloud (`MlsStencil`, over the
/// whole Verlet list, zero rows included), with direct MLS's continuity equation
/// `dρ_i/dt = −ρ_i Σ_j α_ij·(v_j − v_i)` (no density diffusion): to 1e-10 of the largest rate
/// (the same rows, their sums taken over other lanes). The time step's `|μ|` is still the
/// largest over the pairs within `2h`: the same bits as with `h_mls = h`.
#[test]
fn a_smaller_mls_support_leaves_out_only_zero_rows() {
    use mlsph::basis::Quadratic;
    use mlsph::fluid::forces::FluidKernel;
    use mlsph::mls::MlsStencil;
    use mlsph::solve::{Auto, Epsilon, SolverKind};
    let (mut p, s) = blob(5);
    p.numerics.method = Method::Mls;
    p.numerics.density_diffusion = DensityDiffusion::None;
    p.mls.solver = SolverKind::Auto;
    p.mls.epsilon = Some(1e-2);
    // Every particle through the MLS rows, however few its neighbours.
    p.mls.min_mls_neighbors = 0;
    p.mls.h_mls_ratio = 0.8;
    let eval = |p: &Params| {
        let mut sim = Simulation::new(p.clone(), s.clone()).unwrap();
        sim.prepare().unwrap();
        let d = sim.derivatives().unwrap();
        (sim, d)
    };
    let (sim, d) = eval(&p);
    assert_eq!(d.sph_fallbacks, 0);
    let (pos, vol) = (&sim.parts.pos, &sim.parts.vol);
    let st = MlsStencil::<f64, 2, 5, Quadratic>::build::<FluidKernel, Auto>(
        pos,
        vol,
        &sim.nl,
        p.h_mls(),
        Epsilon::Value(1e-2),
    )
    .unwrap();
    let n = sim.parts.n_fluid;
    let want: Vec<f64> = (0..n)
        .map(|i| -sim.parts.rho[i] * st.divergence(i, &sim.parts.vel))
        .collect();
    let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
    let worst = (0..n).fold(0.0f64, |m, i| m.max((d.drho[i] - want[i]).abs()));
    eprintln!(
        "h_mls = 0.8 h: dρ/dt against the full stencil {:.1e} of the largest {scale:.2e}",
        worst / scale
    );
    assert!(
        scale > 0.0 && worst <= 1e-10 * scale,
        "{worst:e} of {scale:e}"
    );
    let mut q = p.clone();
    q.mls.h_mls_ratio = 1.0;
    let (_, e) = eval(&q);
    assert!(d.max_mu > 0.0);
    assert_eq!(d.max_mu, e.max_mu);
}

/// A lone particle's MLS matrix is 0, so plain LDLᵀ fails on it. With the default
/// `min_mls_neighbors` the particle is too sparse for the MLS rows anyway and takes plain SPH,
/// as any such particle does; with `min_mls_neighbors = 0` its rows are needed and the
/// evaluation stops, naming the particle and its 0 neighbours within the support (the count
/// was once one short, which wrapped around for a lone particle).
#[test]
fn a_lone_particle_under_ldlt_falls_back_or_is_named_with_its_neighbour_count() {
    let (mut p, mut s) = blob(11);
    p.numerics.method = Method::Mls;
    s.pos[0] = [0.2, 0.2];
    let derivs = |p: &Params| {
        let mut sim = Simulation::new(p.clone(), s.clone()).unwrap();
        sim.prepare().unwrap();
        sim.derivatives()
    };
    let d = derivs(&p).unwrap();
    assert!(d.sph_fallbacks >= 1);
    p.mls.min_mls_neighbors = 0;
    let e = derivs(&p).unwrap_err();
    match &e {
        mlsph::fluid::forces::ForceError::Singular { neighbors, .. } => {
            assert_eq!(*neighbors, 0, "{e}")
        }
    }
    assert!(e.to_string().contains("has 0 neighbours"), "{e}");
}

/// A splash fragment collapsed onto itself (12 particles within 0.15 h of one point, far from
/// the rest) has 11 neighbours each, over `min_mls_neighbors`, but no spread: with the default
/// `min_mls_offset` (0.25) its neighbours do not count and it takes plain SPH, for both MLS
/// schemes. Exact comparisons (the same code on the same data gives the same bits): the clump's
/// `dv/dt` and `dρ/dt` equal those of a run with every particle on SPH
/// (`min_mls_neighbors = usize::MAX`); every other particle's equal those with
/// `min_mls_offset = 0` (the rule before the key), whose jittered lattice has no pair closer than
/// 0.6 Δp ≈ 0.37 h; and with `min_mls_offset = 0` exactly the clump's 12 fewer particles take SPH.
#[test]
fn a_collapsed_clump_takes_plain_sph() {
    let (mut p, mut s) = blob(13);
    p.mls.solver = mlsph::solve::SolverKind::Auto;
    p.mls.epsilon = Some(1e-2);
    let h = p.numerics.h;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let (n0, clump) = (s.len(), 12);
    for _ in 0..clump {
        let (a, r) = (
            rng.random_range(0.0..std::f64::consts::TAU),
            rng.random_range(0.0..0.075),
        );
        s.pos.push([2.5 + r * h * a.cos(), 2.5 + r * h * a.sin()]);
        s.vel
            .push([rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0)]);
        s.rho.push(800.0 + rng.random_range(0.0..50.0));
        s.mass.push(s.mass[0]);
        s.id.push(s.id.len() as u32);
    }
    for method in [Method::Mls, Method::MlsCorr] {
        p.numerics.method = method;
        // (dv/dt, dρ/dt) by original index, and the count of SPH evaluations.
        let eval = |p: &Params| {
            let mut sim = Simulation::new(p.clone(), s.clone()).unwrap();
            sim.prepare().unwrap();
            let d = sim.derivatives().unwrap();
            let mut by_id = vec![([0.0; 2], 0.0); sim.state.len()];
            for (k, &id) in sim.state.id.iter().enumerate() {
                by_id[id as usize] = (d.acc[k], d.drho[k]);
            }
            (by_id, d.sph_fallbacks)
        };
        assert_eq!(Params::default().mls.min_mls_offset, 0.25);
        let (new, sph_new) = eval(&p);
        let mut q = p.clone();
        q.mls.min_mls_offset = 0.0;
        let (old, sph_old) = eval(&q);
        let mut q = p.clone();
        q.mls.min_mls_neighbors = usize::MAX;
        let (all_sph, _) = eval(&q);
        assert_eq!(sph_new, sph_old + clump, "{method:?}");
        assert!(new[..n0] == old[..n0], "{method:?}: the blob changed");
        assert!(
            new[n0..] == all_sph[n0..],
            "{method:?}: the clump is not plain SPH"
        );
        assert!(
            new[n0..] != old[n0..],
            "{method:?}: the clump's MLS terms are SPH's too"
        );
    }
}

#[test]
fn sph_conserves_momentum_and_mass() {
    let (p, s) = blob(3);
    let mass0: Vec<f64> = s.mass.clone();
    let mut sim = Simulation::new(p, s).unwrap();
    sim.prepare().unwrap();
    let d = sim.derivatives().unwrap();
    let (mut fx, mut fy, mut scale) = (0.0f64, 0.0f64, 0.0f64);
    for (m, a) in sim.state.mass.iter().zip(&d.acc) {
        fx += m * a[0];
        fy += m * a[1];
        scale += m * a[0].hypot(a[1]);
    }
    // Pairwise-antisymmetric terms cancel up to rounding: |Σ m a| ≤ 1e-12 Σ |m a|.
    assert!(
        fx.abs() < 1e-12 * scale && fy.abs() < 1e-12 * scale,
        "Σ m a = ({fx:e}, {fy:e}), scale {scale:e}"
    );
    for _ in 0..20 {
        sim.step().unwrap();
    }
    // Masses are never modified (only reordered): the total is exact.
    let mut now = sim.state.mass.clone();
    let mut before = mass0;
    now.sort_by(|a, b| a.partial_cmp(b).unwrap());
    before.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(now, before);
    // Linear momentum after 20 steps stays at its rounding level.
    let px: f64 = sim
        .state
        .mass
        .iter()
        .zip(&sim.state.vel)
        .map(|(m, v)| m * v[0])
        .sum();
    let py: f64 = sim
        .state
        .mass
        .iter()
        .zip(&sim.state.vel)
        .map(|(m, v)| m * v[1])
        .sum();
    let (p0x, p0y) = {
        let (_, s) = blob(3);
        (
            s.mass
                .iter()
                .zip(&s.vel)
                .map(|(m, v)| m * v[0])
                .sum::<f64>(),
            s.mass
                .iter()
                .zip(&s.vel)
                .map(|(m, v)| m * v[1])
                .sum::<f64>(),
        )
    };
    let pscale: f64 = sim
        .state
        .mass
        .iter()
        .zip(&sim.state.vel)
        .map(|(m, v)| m * v[0].hypot(v[1]))
        .sum();
    assert!((px - p0x).abs() < 1e-10 * pscale && (py - p0y).abs() < 1e-10 * pscale);
}

/// Direct MLS on the coarse dam break to t = 0.45 s (T = 2.0): it runs (the paper's formula
/// without the free-surface switch blows up at t ≈ 0.03 s here), conserves mass exactly, stays
/// weakly compressible (measured peak ρ/ρ₀ 1.08 with the defaults, 1.04 with the paper's
/// viscosity factor 1; limit 1.1, the Tait model's few per cent plus impact transients) and the
/// front passes Z/a = 1.89 (measured T = 1.54 with the defaults, against the experiment's
/// 1.56–1.67; 1.89 with the factor 1, whose viscosity slows the front).
#[test]
fn coarse_dam_break_with_direct_mls_runs() {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.method = Method::Mls;
        p.numerics.dp = 0.025;
        p.numerics.h = 0.04;
        p.case.t_end = 0.45;
        p.mls.solver = mlsph::solve::SolverKind::Auto;
        p.mls.epsilon = Some(1e-2);
        p.output.snapshot_times = vec![];
        p
    };
    let dir = tempdir("mls-front");
    let opts = quiet(&dir);
    let r = run::<f64>(&p, &opts).unwrap();
    assert!(r.error.is_none(), "{:?}", r.error);
    let s = &r.summary;
    let t = s
        .front
        .iter()
        .find(|c| (c.value - 1.89).abs() < 1e-9)
        .unwrap()
        .t_nd;
    eprintln!(
        "coarse direct MLS: Z/a = 1.89 at T = {t:?}, max ρ/ρ₀ {}, {} steps",
        s.max_density_ratio, s.steps
    );
    assert!(t.is_some(), "the front never reached Z/a = 1.89");
    assert!(s.mass_drift == 0.0);
    assert!(s.max_density_ratio < 1.1, "{}", s.max_density_ratio);
    let _ = std::fs::remove_dir_all(dir);
}

/// Table 1's Z/a = 1.89 with SPH at Δp = 0.025: the experiment says T ∈ [1.56, 1.67], the paper's
/// SPH 1.46; we accept [1.40, 1.80].
#[test]
fn coarse_dam_break_front() {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.dp = 0.025;
        p.numerics.h = 0.04;
        p.case.t_end = 0.45;
        p.output.snapshot_times = vec![];
        p
    };
    let dir = tempdir("front");
    let opts = quiet(&dir);
    let r = run::<f64>(&p, &opts).unwrap();
    assert!(r.error.is_none(), "{:?}", r.error);
    let t = r
        .summary
        .front
        .iter()
        .find(|c| (c.value - 1.89).abs() < 1e-9)
        .unwrap()
        .t_nd;
    eprintln!("coarse SPH: Z/a = 1.89 at T = {t:?}");
    let t = t.expect("the front reaches Z/a = 1.89");
    assert!((1.40..=1.80).contains(&t), "T = {t}");
    assert!(r.summary.mass_drift == 0.0);
    let _ = std::fs::remove_dir_all(dir);
}

/// Run options without snapshots, VTK or progress bar, writing under `dir`.
fn quiet(dir: &std::path::Path) -> RunOptions {
    RunOptions {
        out_dir: dir.to_path_buf(),
        vtk: false,
        snapshots: false,
        progress: false,
        pace: None,
        progress_group: None,
    }
}

fn tempdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mlsph-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// The summary without what differs between two identical runs: the clock and the run's id.
fn without_timings(v: &mut serde_json::Value) {
    let o = v.as_object_mut().unwrap();
    for k in [
        "wall_s",
        "particle_steps_per_s",
        "step_s",
        "timings_s",
        "cpu_steal",
        "run_id",
    ] {
        o.remove(k);
    }
}

#[test]
fn identical_runs_give_identical_summaries() {
    // The second run of each pair on one thread: the sums must not depend on the scheduling.
    for method in [Method::MlsCorr, Method::Sph] {
        let p = {
            let mut p = Params::default();
            // The solver settings this test was written with (the default before it became the
            // shipped experiments/dam_break.toml).
            p.mls.solver = mlsph::solve::SolverKind::Ldlt;
            p.mls.epsilon = None;
            p.numerics.method = method;
            p.numerics.dp = 0.05;
            p.numerics.h = 0.08;
            p.case.t_end = 0.05;
            p.mls.epsilon = Some(1e-2);
            p.mls.solver = mlsph::solve::SolverKind::Jacobi;
            p.output.snapshot_times = vec![];
            p
        };
        let mut out = vec![];
        for k in 0..2 {
            let dir = tempdir(&format!("det{k}"));
            let opts = quiet(&dir);
            if k == 0 {
                run::<f64>(&p, &opts).unwrap();
            } else {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .build()
                    .unwrap()
                    .install(|| run::<f64>(&p, &opts))
                    .unwrap();
            }
            let m = dir.join(method.name());
            let text = std::fs::read_to_string(m.join("summary.json")).unwrap();
            let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
            without_timings(&mut v);
            out.push((v, std::fs::read_to_string(m.join("series.csv")).unwrap()));
            let _ = std::fs::remove_dir_all(dir);
        }
        assert_eq!(out[0].0, out[1].0, "{}", method.name());
        assert_eq!(out[0].1, out[1].1, "{}", method.name());
        assert!(out[0].0["steps"].as_u64().unwrap() > 10);
    }
}

#[test]
fn negative_dp_is_rejected_naming_the_key() {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.dp = -0.01;
        p
    };
    let err = p.validate().unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("`dp`") && msg.contains("> 0"), "{msg}");
    let dir = tempdir("neg");
    let opts = quiet(&dir);
    assert!(matches!(run::<f64>(&p, &opts), Err(FluidError::Config(_))));
    assert!(!dir.exists(), "nothing is written for a bad config");
    let err = Params::from_toml("[numerics]\ndp = 0.01\nbogus_key = 3\n").unwrap_err();
    assert!(err.to_string().contains("bogus_key"), "{err}");
    let q = Params::from_toml("[mls]\nsurface_lo = 0.3\nsurface_hi = 0.2\n").unwrap();
    let err = q.validate().unwrap_err();
    assert!(err.to_string().contains("`surface_hi`"), "{err}");
    let err = Params::from_toml("[mls]\nmls_pressure = \"sum\"\n").unwrap_err();
    assert!(err.to_string().contains("surface-switch"), "{err}");
}

/// Without pressure support (a tiny sound speed) and without Lennard-Jones walls the column
/// falls through the floor: the run stops naming step, time, particle and cause, and the files
/// written so far are complete.
#[test]
fn a_blow_up_is_reported_and_outputs_stay_valid() {
    let p = {
        let mut p = Params::default();
        // The solver settings this test was written with (the default before it became the
        // shipped experiments/dam_break.toml).
        p.mls.solver = mlsph::solve::SolverKind::Ldlt;
        p.mls.epsilon = None;
        p.numerics.dp = 0.05;
        p.numerics.h = 0.08;
        p.case.t_end = 2.0;
        p.physics.sound_speed = Some(0.01);
        p.boundary.lj_strength = 0.0;
        p.output.snapshot_times = vec![];
        p
    };
    let dir = tempdir("blow");
    let opts = RunOptions {
        out_dir: dir.clone(),
        vtk: true,
        snapshots: false,
        progress: false,
        pace: None,
        progress_group: None,
    };
    let r = run::<f64>(&p, &opts).unwrap();
    let err = r.error.expect("the run must fail");
    let msg = err.to_string();
    assert!(matches!(err, FluidError::BlowUp { .. }), "{msg}");
    assert!(
        msg.contains("step")
            && msg.contains("t = ")
            && msg.contains("particle")
            && msg.contains("left the box"),
        "{msg}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sph/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["status"], "failed");
    assert!(summary["error"].as_str().unwrap().contains("left the box"));
    let series = std::fs::read_to_string(dir.join("sph/series.csv")).unwrap();
    // The first seven columns as before; the column gauges, the density noise and the mean
    // density deviation follow.
    assert!(series.starts_with(
        "t,step,dt,front_z,column_h,kinetic_energy,max_density_ratio,column_near,column_wall,density_noise,mean_density_dev\n"
    ));
    assert!(series.lines().count() > 2);
    for line in series.lines().skip(1) {
        assert_eq!(line.split(',').count(), 11);
        assert!(
            line.split(',')
                .all(|v| v.parse::<f64>().is_ok_and(f64::is_finite)),
            "{line}"
        );
    }
    let pvd = std::fs::read_to_string(dir.join("sph/dam_break.pvd")).unwrap();
    assert!(pvd.contains("frame_00000.vtu") && pvd.trim_end().ends_with("</VTKFile>"));
    // No temporary files are left behind.
    for e in std::fs::read_dir(dir.join("sph")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains(".tmp"), "{name}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `Params::default()` is the shipped `experiments/dam_break.toml`, so the tests, the binary and
/// the docs agree on one set of values.
#[test]
fn the_default_is_the_shipped_config() {
    assert_eq!(Params::shipped(), Params::default());
}

/// The old flat layout is refused with the table each key moved to; a bad value names its line
/// and column; an unknown key in a table is named.
#[test]
fn config_errors_say_what_moved_where_and_where_the_error_is() {
    let err = Params::from_toml("dp = 0.01\nsolver = \"ldlt\"\n").unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("dp → [numerics]") && msg.contains("solver → [mls]"),
        "{msg}"
    );
    let err = Params::from_toml("[case]\nt_end = 1.0\n\n[numerics]\ndp = \"fine\"\n").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("line 5, column 6"), "{msg}");
    assert!(msg.contains("config key `numerics.dp`"), "{msg}");
    // The key, not the value the message quotes; a syntax error with no key names the file.
    let err = Params::from_toml("[case]\ndim = -1\n").unwrap_err();
    assert!(
        err.to_string()
            .contains("config key `case.dim`: line 2, column 7"),
        "{err}"
    );
    let err = Params::from_toml("[numerics\ndp = 1\n").unwrap_err();
    assert!(
        err.to_string()
            .starts_with("the config file: line 1, column 10"),
        "{err}"
    );
    let err = Params::from_toml("[mls]\nsolverr = \"ldlt\"\n").unwrap_err();
    assert!(err.to_string().contains("solverr"), "{err}");
    let err = Params::from_toml("[numerics]\ndp = -1.0\n")
        .unwrap()
        .validate()
        .unwrap_err();
    assert!(err.to_string().contains("`dp` in [numerics]"), "{err}");
}

/// A 3D tank at rest, 0.5 m × 0.5 m of water 0.5 m deep in a walled box (the dam break's 3D
/// geometry: the channel as wide as the column), coarse (Δp = 0.05 m, h = 1.6 Δp, 1 000
/// particles, some 130 neighbours each with ghosts): after 0.5 s the largest speed is below 2 %
/// of √(gH) and the bottom pressure within 5 % of ρ₀ g H, the 2D tank's limits (SPH measured
/// 0.12 %, +2.6 %). The MLS schemes run in 3D (9 × 9 systems) but do not meet these limits at
/// this resolution with the shipped solver settings (measured: `mls-corr` 5.5 % of √(gH),
/// +1.0 %; `mls` 3.3 %, −1.3 %; `mls-corr` with LDLᵀ and the paper's ε stops on a singular
/// corner matrix): an open gap, not asserted here.
#[test]
fn hydrostatic_tank_3d_stays_at_rest() {
    let method = Method::Sph;
    {
        let mut p = Params::default();
        p.case.dim = 3;
        p.numerics.method = method;
        p.numerics.dp = 0.05;
        p.numerics.h = 0.08;
        p.case.box_width = 0.5;
        p.case.box_height = 1.0;
        p.case.column_width = 0.5;
        p.case.column_height = 0.5;
        p.case.t_end = 0.5;
        p.output.snapshot_times = vec![];
        let (vmax, p_bottom, p_exact, vref) = tank_at_rest_in::<3>(&p);
        assert!(
            vmax < 0.02 * vref,
            "3D {}: max speed {vmax} ≥ 2% of √(gH) = {}",
            method.name(),
            0.02 * vref
        );
        assert!(
            (p_bottom / p_exact - 1.0).abs() < 0.05,
            "3D {}: bottom pressure {p_bottom} vs {p_exact}",
            method.name()
        );
    }
}

#[test]
fn pace_gives_the_turn_to_the_run_furthest_behind() {
    // Three runs with steps of 1, 0.7 and 0.3 to t = 10, and a fourth that ends before its
    // first step (as a run whose setup fails): every step must start at the smallest time of
    // the runs still going, so the log of start times is non-decreasing, no step is lost, and
    // the fourth run keeps nobody waiting.
    use mlsph::cases::dam_break::Pace;
    let steps = [1.0, 0.7, 0.3];
    let log = std::sync::Mutex::new(vec![]);
    let paces = Pace::group(steps.len() + 1);
    std::thread::scope(|s| {
        for (id, pace) in paces.iter().enumerate() {
            let log = &log;
            s.spawn(move || {
                let _done = pace.guard();
                let Some(&dt) = steps.get(id) else {
                    return;
                };
                let mut t = 0.0;
                while t < 10.0 {
                    pace.wait_turn(t);
                    log.lock().unwrap().push((id, t));
                    t += dt;
                }
            });
        }
    });
    let log = log.into_inner().unwrap();
    for w in log.windows(2) {
        assert!(
            w[1].1 >= w[0].1,
            "{w:?}: a step started ahead of another run"
        );
    }
    for (id, dt) in steps.iter().enumerate() {
        let n = log.iter().filter(|e| e.0 == id).count();
        assert_eq!(n, (10.0 / dt - 1e-9).ceil() as usize, "run {id}");
    }
}

#[test]
fn interleaved_runs_give_the_results_of_runs_made_alone() {
    use mlsph::cases::dam_break::Pace;
    let p_of = |method: Method| {
        let mut p = Params::default();
        p.numerics.method = method;
        p.numerics.dp = 0.05;
        p.numerics.h = 0.08;
        p.case.t_end = 0.05;
        p.output.snapshot_times = vec![];
        p
    };
    let methods = [Method::Sph, Method::MlsCorr];
    let alone = tempdir("alone");
    for m in methods {
        run::<f64>(&p_of(m), &quiet(&alone)).unwrap();
    }
    let paced = tempdir("paced");
    let t0 = std::time::Instant::now();
    std::thread::scope(|s| {
        for (m, pace) in methods.iter().zip(Pace::group(methods.len())) {
            let opts = RunOptions {
                pace: Some(pace),
                ..quiet(&paced)
            };
            let p = p_of(*m);
            s.spawn(move || run::<f64>(&p, &opts).unwrap());
        }
    });
    let elapsed = t0.elapsed().as_secs_f64();
    let mut own = 0.0;
    for m in methods {
        let read = |dir: &std::path::Path| {
            let d = dir.join(m.name());
            let text = std::fs::read_to_string(d.join("summary.json")).unwrap();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            (v, std::fs::read_to_string(d.join("series.csv")).unwrap())
        };
        let (mut a, sa) = read(&alone);
        let (mut b, sb) = read(&paced);
        assert_eq!(a["interleaved"], false);
        assert_eq!(b["interleaved"], true);
        let wall = b["wall_s"].as_f64().unwrap();
        assert!(wall > 0.0);
        own += wall;
        for v in [&mut a, &mut b] {
            without_timings(v);
            v.as_object_mut().unwrap().remove("interleaved");
        }
        assert_eq!(a, b, "{}", m.name());
        assert_eq!(sa, sb, "{}", m.name());
        assert!(b["steps"].as_u64().unwrap() > 10);
    }
    // One run works at a time and each wall time leaves out the waits: together they fit in
    // the time the pair took (with the waits counted, they would add up to about twice it).
    assert!(own <= elapsed, "own times {own} s within {elapsed} s");
    let _ = std::fs::remove_dir_all(alone);
    let _ = std::fs::remove_dir_all(paced);
}

/// `Particles::push_images` (the step's ghost refresh, a whole ghost set at once) gives exactly
/// what `push_image` ghost by ghost gives: the same arrays bit for bit, for both wall-slip rules,
/// in 2D and 3D, and also when it replaces an older, longer ghost set. Exact equality: both
/// copy the same values and call the same `ghost_state`.
#[test]
fn ghost_images_at_once_match_one_by_one() {
    use mlsph::fluid::WallSlip;
    use mlsph::fluid::boundary::{Boundary, Ghost};
    use mlsph::fluid::forces::Particles;
    use mlsph::fluid::walls::{BoxWalls, LennardJones, MirrorBox};

    fn check<const D: usize>(slip: WallSlip, seed: u64) {
        let size = [1.0f64; D];
        let walls = BoxWalls::new(size);
        let b = MirrorBox {
            walls,
            slip,
            lj: LennardJones {
                walls,
                strength: 1.0,
                r0: 0.01,
            },
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let n = 400;
        let mut p = Particles::<f64, D> {
            n_fluid: n,
            ..Default::default()
        };
        for _ in 0..n {
            p.pos
                .push(std::array::from_fn(|_| rng.random_range(0.0..1.0)));
            p.vel
                .push(std::array::from_fn(|_| rng.random_range(-1.0..1.0)));
            for a in [
                &mut p.rho,
                &mut p.mass,
                &mut p.press,
                &mut p.p_rho2,
                &mut p.sound,
                &mut p.vol,
            ] {
                a.push(rng.random_range(0.5..2.0));
            }
        }
        let mut ghosts: Vec<Ghost<D>> = Vec::new();
        b.ghosts(&p.pos[..n], 0.2, &mut ghosts);
        assert!(ghosts.len() > 50, "{} ghosts", ghosts.len());
        let mut one = p.clone();
        for g in &ghosts {
            let k = g.source as usize;
            let (x, v) = b.ghost_state(g, &one.pos[k], &one.vel[k]);
            one.push_image(k, x, v);
        }
        // Starting from a longer, stale ghost set: push_images drops what followed the fluid.
        let mut all = one.clone();
        for v in all.pos[n..].iter_mut().chain(all.vel[n..].iter_mut()) {
            *v = [f64::NAN; D];
        }
        all.rho[n..].fill(f64::NAN);
        all.push_images(&ghosts[..ghosts.len() / 2], &b);
        all.push_images(&ghosts, &b);
        assert_eq!(all.pos, one.pos);
        assert_eq!(all.vel, one.vel);
        assert_eq!(all.rho, one.rho);
        assert_eq!(all.mass, one.mass);
        assert_eq!(all.press, one.press);
        assert_eq!(all.p_rho2, one.p_rho2);
        assert_eq!(all.sound, one.sound);
        assert_eq!(all.vol, one.vol);
    }
    for (i, slip) in [WallSlip::NoSlip, WallSlip::FreeSlip]
        .into_iter()
        .enumerate()
    {
        check::<2>(slip, 7 + i as u64);
        check::<3>(slip, 11 + i as u64);
    }
}
