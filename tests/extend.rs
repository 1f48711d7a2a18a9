//! Extending the crate from outside its modules (issue 11): a scheme, a boundary, a body force
//! and a kernel, each defined here in the test file and run through the public API only
//! ([`Simulation::with_model`], [`Model`], [`MlsStencil::build`]).

use mlsph::basis::Quadratic;
use mlsph::cases::dam_break::water_column;
use mlsph::cloud::CloudKind;
use mlsph::fluid::boundary::{Boundary, Ghost};
use mlsph::fluid::forces::{
    BodyForce, Derivs, ForceError, ForceParams, Model, Particles, per_particle, sph_particle,
};
use mlsph::fluid::schemes::{Scheme, scheme_of};
use mlsph::fluid::walls::{BoxWalls, LennardJones};
use mlsph::fluid::{DensityDiffusion, FluidError, Method, Params, Simulation, State};
use mlsph::kernel::Kernel;
use mlsph::mls::MlsStencil;
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Epsilon, Ldlt, SolverKind};

/// The tank at rest of tests/fluid.rs: 1 m wide, 0.5 m deep, Δp = 0.025 m (800 particles),
/// h = 0.04 m, mirror walls with Lennard-Jones, plain SPH.
fn tank() -> Params {
    let mut p = Params::default();
    p.mls.solver = SolverKind::Ldlt;
    p.mls.epsilon = None;
    p.numerics.method = Method::Sph;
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

/// The largest `|a|` of a set of 2D vectors.
fn max_norm(v: &[[f64; 2]]) -> f64 {
    v.iter().fold(0.0f64, |m, a| m.max(a[0].hypot(a[1])))
}

/// Derivatives of `sim` at its initial state.
fn initial_derivs(sim: &mut Simulation<f64, 2>) -> Derivs<f64, 2> {
    sim.prepare().unwrap();
    sim.derivatives().unwrap()
}

// ---------------------------------------------------------------------------------------------
// 1. A scheme.

/// Plain SPH from each particle's side (every pair evaluated twice, once per particle), built
/// from the crate's public per-particle building blocks; the built-in `sph` evaluates each fluid
/// pair once and applies it to both particles.
struct PlainSph;

impl Scheme<f64, 2> for PlainSph {
    fn name(&self) -> &'static str {
        "plain-sph"
    }
    fn interactions(
        &self,
        fp: &ForceParams<f64>,
        parts: &Particles<f64, 2>,
        nl: &NeighborList,
        out: &mut Derivs<f64, 2>,
    ) -> Result<(), ForceError> {
        per_particle(
            parts.n_fluid,
            out,
            || (),
            |_, i| Ok(sph_particle(fp, parts, nl, i)),
        )
    }
}

/// A scheme defined outside the crate runs through `Simulation::with_model`: (a) its derivatives
/// equal the built-in `sph` scheme's on a moving state (a dam break after 40 steps, so that the
/// pressure, the artificial and Morris viscosities and `dρ/dt` all take part; same formulas, and
/// pair-once and per-particle sums differ only in the order of the additions, so the tolerance
/// is 1e-12 of the largest |dv/dt| and |dρ/dt|, as in tests/fluid.rs's pair-once test), and
/// (b) 200 steps of it keep the tank at rest (largest speed below 2 % of √(gH), the limit of
/// tests/fluid.rs's hydrostatic tanks).
#[test]
fn a_scheme_defined_in_the_test_runs_through_with_model() {
    let with_plain_sph = |p: &Params, s: State<f64, 2>| {
        let mut model = Simulation::new(p.clone(), s.clone()).unwrap().model;
        model.scheme = Box::new(PlainSph);
        assert_eq!(model.scheme.name(), "plain-sph");
        Simulation::with_model(p.clone(), s, model).unwrap()
    };

    let mut p = tank();
    p.case.column_width = 0.4;
    let mut dam = Simulation::new(p.clone(), water_column::<f64, 2>(&p)).unwrap();
    for _ in 0..40 {
        dam.step().unwrap();
    }
    let mut builtin = Simulation::new(p.clone(), dam.state.clone()).unwrap();
    let mut ours = with_plain_sph(&p, dam.state.clone());
    let (a, b) = (initial_derivs(&mut builtin), initial_derivs(&mut ours));
    assert_eq!(builtin.state.id, ours.state.id);
    let amax = max_norm(&a.acc);
    let dmax = a.drho.iter().fold(0.0f64, |m, d| m.max(d.abs()));
    assert!(dmax > 0.0 && a.max_mu > 0.0, "the state is at rest");
    let mut worst = (0.0f64, 0.0f64);
    for k in 0..a.acc.len() {
        let da = (a.acc[k][0] - b.acc[k][0]).hypot(a.acc[k][1] - b.acc[k][1]);
        worst.0 = worst.0.max(da / amax);
        worst.1 = worst.1.max((a.drho[k] - b.drho[k]).abs() / dmax);
    }
    eprintln!(
        "plain SPH vs built-in sph: acc {:.1e}, drho {:.1e} (relative to the largest)",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-12 && worst.1 < 1e-12, "{worst:?}");
    assert!((a.max_acc - b.max_acc).abs() <= 1e-12 * a.max_acc);
    assert!((a.max_mu - b.max_mu).abs() <= 1e-12 * a.max_mu);

    let p = tank();
    let mut ours = with_plain_sph(&p, water_column::<f64, 2>(&p));
    for _ in 0..200 {
        ours.step().unwrap();
    }
    let vmax = max_norm(&ours.state.vel);
    let vref = (p.physics.gravity * p.case.column_height).sqrt();
    eprintln!(
        "plain SPH: after {} steps (t = {:.4} s) max speed {vmax:.2e} m/s ({:.3} % of √(gH))",
        ours.step,
        ours.time,
        100.0 * vmax / vref
    );
    assert!(vmax < 0.02 * vref, "max speed {vmax} ≥ 2 % of √(gH)");
}

/// A scheme that wraps another and leaves the density diffusion to `evaluate`'s separate pass:
/// it runs the inner scheme's interactions with the diffusion switched off, so they leave
/// `Derivs::diffusion_added` false.
struct SeparateDiffusion(Box<dyn Scheme<f64, 2>>);

impl Scheme<f64, 2> for SeparateDiffusion {
    fn name(&self) -> &'static str {
        "separate-diffusion"
    }
    fn interactions(
        &self,
        fp: &ForceParams<f64>,
        parts: &Particles<f64, 2>,
        nl: &NeighborList,
        out: &mut Derivs<f64, 2>,
    ) -> Result<(), ForceError> {
        let mut fp = *fp;
        fp.diffusion = DensityDiffusion::None;
        self.0.interactions(&fp, parts, nl, out)
    }
}

/// The MLS schemes add the density diffusion inside their particle loop, over the neighbours
/// within 2h they have selected (and say so in `Derivs::diffusion_added`); `evaluate` adds it in a
/// separate pass over the whole list for the others. The two give the same bits (same terms in
/// the same order; the list's other entries add +0): checked on a dam break after 40 steps for
/// direct MLS (its default, the hydrostatic Fourtakas form), for `mls-corr` with Molteni's, and
/// for direct MLS with every particle on the SPH fallback (`min_mls_neighbors` above any count).
#[test]
fn fused_density_diffusion_equals_the_separate_pass_bit_for_bit() {
    let cases = [
        (Method::Mls, DensityDiffusion::Auto, None),
        (Method::MlsCorr, DensityDiffusion::Molteni, None),
        (Method::Mls, DensityDiffusion::Auto, Some(1000)),
    ];
    for (method, diffusion, min_nb) in cases {
        let mut p = tank();
        p.case.column_width = 0.4;
        p.numerics.method = method;
        p.numerics.density_diffusion = diffusion;
        p.mls.solver = SolverKind::Auto;
        p.mls.epsilon = Some(1e-2);
        let mut dam = Simulation::new(p.clone(), water_column::<f64, 2>(&p)).unwrap();
        for _ in 0..40 {
            dam.step().unwrap();
        }
        if let Some(m) = min_nb {
            p.mls.min_mls_neighbors = m;
        }
        let mut fused = Simulation::new(p.clone(), dam.state.clone()).unwrap();
        let mut model = Simulation::new(p.clone(), dam.state.clone()).unwrap().model;
        model.scheme = Box::new(SeparateDiffusion(scheme_of(method, p.mls.solver)));
        let mut separate = Simulation::with_model(p.clone(), dam.state.clone(), model).unwrap();
        assert!(fused.fp.diffusion != DensityDiffusion::None);
        let (a, b) = (initial_derivs(&mut fused), initial_derivs(&mut separate));
        assert!(a.diffusion_added && !b.diffusion_added);
        let n = a.drho.len();
        if min_nb.is_some() {
            assert_eq!(a.sph_fallbacks, n, "every particle on the SPH fallback");
        }
        // The diffusion must matter here, or the comparison says nothing.
        let mut plain = p.clone();
        plain.numerics.density_diffusion = DensityDiffusion::None;
        let mut none = Simulation::new(plain, dam.state.clone()).unwrap();
        let c = initial_derivs(&mut none);
        let changed = (0..n).filter(|&k| c.drho[k] != a.drho[k]).count();
        eprintln!(
            "{} with {diffusion:?} (fallback for all: {}): diffusion changes dρ/dt of {changed} \
             of {n} particles",
            method.name(),
            min_nb.is_some()
        );
        assert!(changed > n / 2, "{changed} of {n}");
        for k in 0..n {
            assert_eq!(
                a.drho[k].to_bits(),
                b.drho[k].to_bits(),
                "dρ/dt of particle {k}"
            );
            for d in 0..2 {
                assert_eq!(a.acc[k][d].to_bits(), b.acc[k][d].to_bits(), "dv/dt of {k}");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 2. A boundary.

/// A 2D mirror box written from scratch: the box `[0, w] × [0, h]`, one mirror ghost per wall a
/// particle is within reach of, and the corner ghost where it is near two (in the order across
/// x, across y, across both, the order of the crate's `BoxWalls::ghosts`), no-slip ghosts
/// (`−v`), and the crate's Lennard-Jones wall force as its body force. `lid`: particles above
/// it count as outside (`f64::INFINITY`: none).
struct MyMirrorBox {
    w: f64,
    h: f64,
    lid: f64,
    lj: LennardJones<f64, 2>,
}

impl MyMirrorBox {
    fn new(p: &Params, lid: f64) -> Self {
        let fp = ForceParams::<f64>::from_params(p);
        let (w, h) = (p.case.box_width, p.case.box_height);
        MyMirrorBox {
            w,
            h,
            lid,
            lj: LennardJones {
                walls: BoxWalls::new([w, h]),
                strength: fp.lj_strength,
                r0: fp.lj_r0,
            },
        }
    }
}

impl Boundary<f64, 2> for MyMirrorBox {
    fn name(&self) -> &'static str {
        if self.lid.is_finite() {
            "lidded box"
        } else {
            "my box"
        }
    }
    fn ghosts(&self, pos: &[[f64; 2]], reach: f64, out: &mut Vec<Ghost<2>>) {
        out.clear();
        let side = |x: f64, len: f64| -> i8 {
            if x < reach {
                -1
            } else if x > len - reach {
                1
            } else {
                0
            }
        };
        for (i, x) in pos.iter().enumerate() {
            let (sx, sy) = (side(x[0], self.w), side(x[1], self.h));
            let source = i as u32;
            if sx != 0 {
                out.push(Ghost {
                    source,
                    mirror: [sx, 0],
                });
            }
            if sy != 0 {
                out.push(Ghost {
                    source,
                    mirror: [0, sy],
                });
            }
            if sx != 0 && sy != 0 {
                out.push(Ghost {
                    source,
                    mirror: [sx, sy],
                });
            }
        }
    }
    fn ghost_state(&self, g: &Ghost<2>, x: &[f64; 2], v: &[f64; 2]) -> ([f64; 2], [f64; 2]) {
        let image = |m: i8, x: f64, len: f64| match m {
            -1 => -x,
            1 => 2.0 * len - x,
            _ => x,
        };
        (
            [
                image(g.mirror[0], x[0], self.w),
                image(g.mirror[1], x[1], self.h),
            ],
            [-v[0], -v[1]],
        )
    }
    fn contains(&self, x: &[f64; 2]) -> bool {
        (0.0..=self.w).contains(&x[0]) && (0.0..=self.h.min(self.lid)).contains(&x[1])
    }
    fn body_force(&self, x: &[f64; 2]) -> [f64; 2] {
        self.lj.accel(x)
    }
}

/// A boundary defined outside the crate runs through `Simulation::with_model` with the
/// built-in scheme (`scheme_of`): its ghosts are the crate's mirror box's, in the same order,
/// with the same arithmetic, so 100 steps of a dam break (a column 0.4 m × 0.5 m in the 1 m ×
/// 1 m box: the fluid moves, ghosts change, the list is rebuilt and the particles re-sorted)
/// give a trajectory equal to `Simulation::new`'s bit for bit (no tolerance: any difference
/// would mean the boundary is not the one the crate runs).
#[test]
fn a_boundary_defined_in_the_test_reproduces_the_mirror_box() {
    let mut p = tank();
    p.case.column_width = 0.4;
    let s = water_column::<f64, 2>(&p);
    let mut builtin = Simulation::new(p.clone(), s.clone()).unwrap();
    let model = Model {
        scheme: scheme_of::<f64, 2>(Method::Sph, SolverKind::Ldlt),
        boundary: Some(Box::new(MyMirrorBox::new(&p, f64::INFINITY))),
        body: vec![],
    };
    let mut ours = Simulation::with_model(p.clone(), s, model).unwrap();
    for _ in 0..100 {
        let (d1, d2) = (builtin.step().unwrap(), ours.step().unwrap());
        assert_eq!(d1, d2, "Δt differs at step {}", builtin.step);
    }
    assert_eq!(builtin.state, ours.state);
    assert_eq!(builtin.time, ours.time);
    assert!(builtin.builds > 1, "the list was never rebuilt");
    let vmax = max_norm(&ours.state.vel);
    eprintln!(
        "own mirror box: {} steps, t = {:.4} s, max speed {vmax:.3} m/s, {} list builds, \
         identical to the crate's",
        ours.step, ours.time, ours.builds
    );
    assert!(vmax > 0.1, "the column did not move ({vmax} m/s)");
}

/// A boundary's `contains` decides what stops a run: the same box with a lid at 0.48 m, below
/// the tank's top row (y = 0.4875 m), makes the first step fail with a blow-up naming the
/// boundary (`name()`) and a particle of the top row.
#[test]
fn a_boundary_that_rejects_a_region_stops_the_run_with_its_name() {
    let p = tank();
    let s = water_column::<f64, 2>(&p);
    let model = Model {
        scheme: scheme_of::<f64, 2>(Method::Sph, SolverKind::Ldlt),
        boundary: Some(Box::new(MyMirrorBox::new(&p, 0.48))),
        body: vec![],
    };
    let mut sim = Simulation::with_model(p, s.clone(), model).unwrap();
    let err = sim.step().unwrap_err();
    eprintln!("lidded box: {err}");
    match &err {
        FluidError::BlowUp {
            step,
            particle,
            cause,
            ..
        } => {
            assert_eq!(*step, 0);
            assert!(cause.contains("left the lidded box"), "{err}");
            assert!(s.pos[*particle as usize][1] > 0.48, "{err}");
        }
        other => panic!("expected a blow-up, got {other}"),
    }
}

// ---------------------------------------------------------------------------------------------
// 3. A body force.

/// A uniform acceleration (a tilted tank's horizontal gravity component, say).
struct Uniform([f64; 2]);

impl BodyForce<f64, 2> for Uniform {
    fn accel(&self, _x: &[f64; 2]) -> [f64; 2] {
        self.0
    }
}

/// A body force defined outside the crate, added to a model's `body`, adds exactly its
/// acceleration to every particle's `dv/dt` and leaves `dρ/dt` alone. Tolerance: the sum
/// `(a + f)` rounds at `ε |a + f|`, so the difference is within 1e-12 of the largest |dv/dt|
/// (`dρ/dt` is not touched: bit for bit).
#[test]
fn a_body_force_defined_in_the_test_adds_its_acceleration() {
    let p = tank();
    let s = water_column::<f64, 2>(&p);
    let mut plain = Simulation::new(p.clone(), s.clone()).unwrap();
    let mut pushed = Simulation::new(p, s).unwrap();
    let f = [0.3, -0.1];
    pushed.model.body.push(Box::new(Uniform(f)));
    let (a, b) = (initial_derivs(&mut plain), initial_derivs(&mut pushed));
    let scale = max_norm(&b.acc).max(max_norm(&a.acc));
    for k in 0..a.acc.len() {
        for c in 0..2 {
            let d = b.acc[k][c] - a.acc[k][c];
            assert!(
                (d - f[c]).abs() <= 1e-12 * scale,
                "particle {k}, component {c}: {d} vs {}",
                f[c]
            );
        }
    }
    assert_eq!(a.drho, b.drho);
}

// ---------------------------------------------------------------------------------------------
// 4. A kernel.

/// Lucy's (1977) quartic kernel, support `h`: `w(q) = (1 + 3q)(1 − q)³` for `q < 1`,
/// `f(q) = w'(q)/q = −12 (1 − q)²`; `σ_D = 5/4, 5/π, 105/(16π)` from
/// `∫ w = 2 [B(1,4) + 3 B(2,4)]`, `2π [B(2,4) + 3 B(3,4)]`, `4π [B(3,4) + 3 B(4,4)]`
/// (checked numerically below).
#[derive(Clone, Copy, Debug, Default)]
struct Lucy;

impl Kernel for Lucy {
    const NAME: &'static str = "lucy";
    const SUPPORT: f64 = 1.0;
    fn w<T: mlsph::Real>(q: T) -> T {
        let t = T::one() - q;
        if t <= T::zero() {
            return T::zero();
        }
        (T::one() + T::c(3.0) * q) * t * t * t
    }
    fn f<T: mlsph::Real>(q: T) -> T {
        let t = T::one() - q;
        if t <= T::zero() {
            return T::zero();
        }
        T::c(-12.0) * t * t
    }
    fn sigma(dim: usize) -> f64 {
        let pi = std::f64::consts::PI;
        [5.0 / 4.0, 5.0 / pi, 105.0 / (16.0 * pi)][dim - 1]
    }
}

/// The kernel's own consistency through the trait's provided methods: `∫ W dA = 1` in 2D
/// (midpoint rule in r over the support, 20 000 rings: error O(Δr²) ≈ 1e-9, tolerance 1e-7),
/// and `F = (1/r) ∂W/∂r` (central difference of `value`, step 1e-6 h: error ≈ 1e-10
/// relative, tolerance 1e-6).
#[test]
fn a_kernel_defined_in_the_test_is_normalised_and_consistent() {
    let h = 0.3;
    let n = 20_000;
    let dr = Lucy::radius(h) / n as f64;
    let mass: f64 = (0..n)
        .map(|k| {
            let r = (k as f64 + 0.5) * dr;
            Lucy::value::<f64, 2>(r, h) * 2.0 * std::f64::consts::PI * r * dr
        })
        .sum();
    assert!((mass - 1.0).abs() < 1e-7, "∫ W dA = {mass}");
    for q in [0.1, 0.35, 0.6, 0.9] {
        let r = q * h;
        let e = 1e-6 * h;
        let dw = (Lucy::value::<f64, 2>(r + e, h) - Lucy::value::<f64, 2>(r - e, h)) / (2.0 * e);
        let f = Lucy::grad_factor::<f64, 2>(r, h);
        assert!(
            (dw / r - f).abs() < 1e-6 * f.abs(),
            "q = {q}: (1/r) dW/dr = {} vs F = {f}",
            dw / r
        );
    }
    assert_eq!(Lucy::value::<f64, 2>(h, h), 0.0);
}

/// A kernel defined outside the crate as the MLS weight: the order-2 stencils of a jittered
/// 16 × 16 lattice (h = 3.2 Δp: the support `h` covers the ≈ 32 neighbours of the Wendland
/// stencils of tests/mls.rs, edges and corners included) give the exact gradient and Laplacian
/// of a quadratic at every point. Order-2 MLS reproduces quadratics for any positive weights,
/// so only rounding remains: relative 1e-9, as in tests/mls.rs.
#[test]
fn a_kernel_defined_in_the_test_weights_exact_order2_mls() {
    let c = CloudKind::Jittered.build::<2>(16, 11);
    let h = 3.2 * c.dp;
    let nl = NeighborList::brute_force(&c.points, Lucy::radius(h));
    let st = MlsStencil::<f64, 2, 5, Quadratic>::build::<Lucy, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    // u = 1 + 2x − 3y + 1.5x² − 0.7xy + 2.5y²: ∇u = (2 + 3x − 0.7y, −3 − 0.7x + 5y), Δu = 8.
    let u: Vec<f64> = c
        .points
        .iter()
        .map(|x| {
            1.0 + 2.0 * x[0] - 3.0 * x[1] + 1.5 * x[0] * x[0] - 0.7 * x[0] * x[1]
                + 2.5 * x[1] * x[1]
        })
        .collect();
    let (mut eg, mut el) = (0.0f64, 0.0f64);
    for (i, x) in c.points.iter().enumerate() {
        let g = st.gradient(i, &u);
        let ge = [
            2.0 + 3.0 * x[0] - 0.7 * x[1],
            -3.0 - 0.7 * x[0] + 5.0 * x[1],
        ];
        eg = eg.max((g[0] - ge[0]).hypot(g[1] - ge[1]));
        el = el.max((st.laplacian(i, &u).unwrap() - 8.0).abs());
    }
    // Scales: |∇u| ≤ 8, Δu = 8.
    eprintln!("Lucy-weighted order-2 MLS: gradient error {eg:.1e}, Laplacian error {el:.1e}");
    assert!(eg < 1e-9 * 8.0, "gradient error {eg:e}");
    assert!(el < 1e-9 * 8.0, "Laplacian error {el:e}");
}
