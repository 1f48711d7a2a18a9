//! MLS stencils: polynomial reproduction (also on the cloud's edge), invariances, the corrected
//! kernel gradient identity, bad neighbourhoods and single precision.

use mlsph::basis::{Basis, Linear, Quadratic};
use mlsph::cloud::{Cloud, CloudKind, Field, edge_distance};
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::mls::{MlsStencil, density_filter, kernel_correction};
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Epsilon, Jacobi, Ldlt, SymSolver};
use mlsph::sph::{GradientForm, gradient as sph_gradient, kernel_gradients};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// `u = c + g·x + ½ xᵀ H x` with random coefficients (H = 0 for order 1).
struct Poly<const D: usize> {
    c: f64,
    g: [f64; D],
    h: [[f64; D]; D],
}

impl<const D: usize> Poly<D> {
    fn random(rng: &mut ChaCha8Rng, order: usize) -> Self {
        let g = std::array::from_fn(|_| rng.random_range(-2.0..2.0));
        let mut h = [[0.0; D]; D];
        if order >= 2 {
            for a in 0..D {
                for b in a..D {
                    let v = rng.random_range(-2.0..2.0);
                    h[a][b] = v;
                    h[b][a] = v;
                }
            }
        }
        Poly {
            c: rng.random_range(-5.0..5.0),
            g,
            h,
        }
    }
    fn value(&self, x: &[f64; D]) -> f64 {
        let mut v = self.c;
        for a in 0..D {
            v += self.g[a] * x[a];
            for b in 0..D {
                v += 0.5 * self.h[a][b] * x[a] * x[b];
            }
        }
        v
    }
    fn grad(&self, x: &[f64; D]) -> [f64; D] {
        std::array::from_fn(|a| self.g[a] + (0..D).map(|b| self.h[a][b] * x[b]).sum::<f64>())
    }
}

fn cloud<const D: usize>(seed: u64, random: bool) -> Cloud<D> {
    let n = match D {
        1 => 24,
        2 => 12,
        _ => 6,
    };
    if random {
        CloudKind::Random.build(n, seed)
    } else {
        CloudKind::Jittered.build(n, seed)
    }
}

/// h/Δp: 1.6 on the jittered lattice (about 32 neighbours in 2D); 2.0 for uniform random clouds,
/// whose corners may otherwise hold too few points for order 2 in 3D.
fn h_of<const D: usize>(c: &Cloud<D>, random: bool) -> f64 {
    c.dp * if random { 2.0 } else { 1.6 }
}

/// Max over the cloud of |estimate − exact|, divided by max |exact| (at least 1).
fn rel_err(est: &[f64], exact: &[f64]) -> f64 {
    let scale = exact.iter().fold(1.0f64, |a, b| a.max(b.abs()));
    est.iter()
        .zip(exact)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
        / scale
}

fn reproduction<const D: usize, const N: usize, B: Basis<D, N>, S: SymSolver>(
    seed: u64,
    random: bool,
) {
    let c = cloud::<D>(seed, random);
    let h = h_of(&c, random);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed);
    let poly = Poly::<D>::random(&mut rng, B::ORDER);
    let u: Vec<f64> = c.points.iter().map(|x| poly.value(x)).collect();
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    let st = MlsStencil::<f64, D, N, B>::build::<WendlandC2, S>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let radius = WendlandC2::radius(h);
    let mut est = vec![];
    let mut exact = vec![];
    let mut hest = vec![];
    let mut hexact = vec![];
    let mut n_edge = 0;
    for (i, x) in c.points.iter().enumerate() {
        if edge_distance(x) < radius {
            n_edge += 1;
        }
        let g = st.gradient(i, &u);
        let ge = poly.grad(x);
        est.extend_from_slice(&g);
        exact.extend_from_slice(&ge);
        if let Some(hm) = st.hessian(i, &u) {
            hest.extend(hm.iter().flatten());
            hexact.extend(poly.h.iter().flatten());
        }
    }
    assert!(n_edge > 0);
    // f64 exactness: rounding of u_ji (≈ ε|u| ≈ 1e-15) amplified by 1/h and 1/h² and κ(M)
    // stays far below 1e-9.
    let e = rel_err(&est, &exact);
    assert!(
        e <= 1e-9,
        "{} {} D={D}: gradient relative error {e:e}",
        B::NAME,
        S::NAME
    );
    if B::ORDER >= 2 {
        let e = rel_err(&hest, &hexact);
        assert!(
            e <= 1e-9,
            "{} {} D={D}: Hessian relative error {e:e}",
            B::NAME,
            S::NAME
        );
    }
}

fn config() -> Config {
    Config {
        cases: 12,
        rng_seed: RngSeed::Fixed(20110905),
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn order1_reproduces_linear_gradients(seed in 0u64..1_000_000, random in any::<bool>()) {
        reproduction::<1, 1, Linear, Ldlt>(seed, random);
        reproduction::<2, 2, Linear, Ldlt>(seed, random);
        reproduction::<3, 3, Linear, Ldlt>(seed, random);
        reproduction::<1, 1, Linear, Jacobi>(seed, random);
        reproduction::<2, 2, Linear, Jacobi>(seed, random);
        reproduction::<3, 3, Linear, Jacobi>(seed, random);
    }

    #[test]
    fn order2_reproduces_quadratic_gradients_and_hessians(seed in 0u64..1_000_000, random in any::<bool>()) {
        reproduction::<1, 2, Quadratic, Ldlt>(seed, random);
        reproduction::<2, 5, Quadratic, Ldlt>(seed, random);
        reproduction::<3, 9, Quadratic, Ldlt>(seed, random);
        reproduction::<1, 2, Quadratic, Jacobi>(seed, random);
        reproduction::<2, 5, Quadratic, Jacobi>(seed, random);
        reproduction::<3, 9, Quadratic, Jacobi>(seed, random);
    }
}

/// Plain SPH (Eq. 4, minus form) on a linear field: accurate inside, wrong on the edge, where
/// the kernel support is cut and the surface integral is missing. MLS is exact on both.
#[test]
fn sph_gradient_fails_on_the_edge_where_mls_is_exact() {
    let c = CloudKind::Jittered.build::<2>(20, 7);
    let h = 1.6 * c.dp;
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    let u: Vec<f64> = c
        .points
        .iter()
        .map(|x| 2.0 * x[0] - 3.0 * x[1] + 1.0)
        .collect();
    let grads = kernel_gradients::<f64, 2, WendlandC2>(&c.points, &nl, h);
    let rho = vec![1.0; u.len()];
    let sph = sph_gradient(GradientForm::Minus, &nl, &grads, &c.volumes, &rho, &u);
    let st = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let gnorm = 13f64.sqrt();
    let (mut edge_sph, mut int_sph, mut edge_mls) = (0.0f64, 0.0f64, 0.0f64);
    for (i, x) in c.points.iter().enumerate() {
        let e = ((sph[i][0] - 2.0).powi(2) + (sph[i][1] + 3.0).powi(2)).sqrt() / gnorm;
        let m = st.gradient(i, &u);
        let em = ((m[0] - 2.0).powi(2) + (m[1] + 3.0).powi(2)).sqrt() / gnorm;
        if edge_distance(x) < c.dp {
            edge_sph = edge_sph.max(e);
            edge_mls = edge_mls.max(em);
        } else if edge_distance(x) > WendlandC2::radius(h) {
            int_sph = int_sph.max(e);
        }
    }
    // On the edge, half the support is missing: SPH's moment matrix is about I/2 or less, so the
    // error is tens of percent (measured 0.80). Inside, the ±25 % jitter leaves a discretisation
    // error that does not vanish with resolution (measured 0.18).
    assert!(edge_sph > 0.3, "SPH edge error only {edge_sph}");
    assert!(int_sph < 0.25, "SPH interior error {int_sph}");
    assert!(edge_mls < 1e-12, "MLS edge error {edge_mls}");
}

fn rotate2(x: &[f64; 2], t: f64) -> [f64; 2] {
    [
        t.cos() * x[0] - t.sin() * x[1],
        t.sin() * x[0] + t.cos() * x[1],
    ]
}

/// Translating, rotating, or scaling all weights leaves MLS derivatives unchanged (rotation:
/// they rotate with the frame).
#[test]
fn mls_derivatives_are_invariant() {
    let c = CloudKind::Jittered.build::<2>(14, 3);
    let h = 1.6 * c.dp;
    let u: Vec<f64> = c.points.iter().map(|x| Field::Trig.value(x)).collect();
    let build = |pts: &[[f64; 2]], vol: &[f64]| {
        let nl = NeighborList::brute_force(pts, WendlandC2::radius(h));
        MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Ldlt>(
            pts,
            vol,
            &nl,
            h,
            Epsilon::Paper,
        )
        .unwrap()
    };
    let base = build(&c.points, &c.volumes);
    let shift = [10.25, -7.5];
    let moved: Vec<[f64; 2]> = c
        .points
        .iter()
        .map(|x| [x[0] + shift[0], x[1] + shift[1]])
        .collect();
    let t = 0.7;
    let rotated: Vec<[f64; 2]> = c.points.iter().map(|x| rotate2(x, t)).collect();
    let heavy: Vec<f64> = c.volumes.iter().map(|v| v * 1e3).collect();
    let light: Vec<f64> = c.volumes.iter().map(|v| v * 1e-3).collect();
    let st_moved = build(&moved, &c.volumes);
    let st_rot = build(&rotated, &c.volumes);
    let st_heavy = build(&c.points, &heavy);
    let st_light = build(&c.points, &light);
    // Tolerance: derivatives are O(π²) ≈ 10; the translated coordinates lose about 4 bits in
    // x_j − x_i (|x| ≈ 10 vs spacing 0.07), amplified by 1/h² ≈ 1e4 in the Hessian: ~1e-9.
    let tol = 1e-8;
    let mut worst = [0.0f64; 4];
    for i in 0..u.len() {
        let g = base.gradient(i, &u);
        let hm = base.hessian(i, &u).unwrap();
        let gm = st_moved.gradient(i, &u);
        let hmm = st_moved.hessian(i, &u).unwrap();
        let gr = st_rot.gradient(i, &u);
        let hr = st_rot.hessian(i, &u).unwrap();
        // In the rotated frame, ∇'u = R ∇u and H' = R H Rᵀ.
        let rg = rotate2(&g, t);
        let (ct, s) = (t.cos(), t.sin());
        let r = [[ct, -s], [s, ct]];
        let mut rh = [[0.0; 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                for k in 0..2 {
                    for l in 0..2 {
                        rh[a][b] += r[a][k] * hm[k][l] * r[b][l];
                    }
                }
            }
        }
        for a in 0..2 {
            worst[0] = worst[0]
                .max((gm[a] - g[a]).abs())
                .max((hmm[a][0] - hm[a][0]).abs());
            worst[0] = worst[0].max((hmm[a][1] - hm[a][1]).abs());
            worst[1] = worst[1].max((gr[a] - rg[a]).abs());
            for b in 0..2 {
                worst[1] = worst[1].max((hr[a][b] - rh[a][b]).abs());
            }
        }
        for (w, st) in [(2, &st_heavy), (3, &st_light)] {
            let (gs, hs) = (st.gradient(i, &u), st.hessian(i, &u).unwrap());
            for a in 0..2 {
                worst[w] = worst[w].max((gs[a] - g[a]).abs());
                for b in 0..2 {
                    worst[w] = worst[w].max((hs[a][b] - hm[a][b]).abs());
                }
            }
        }
    }
    for (name, w) in ["translation", "rotation", "weights ×1e3", "weights ×1e-3"]
        .iter()
        .zip(worst)
    {
        assert!(w < tol, "{name}: derivatives changed by {w:e}");
    }
}

/// `Σ_j V_j x_ji ⊗ ∇̃_i W_ij = I` exactly for the corrected gradients (order 2 also annihilates
/// the quadratic moments); plain SPH meets it only approximately, even on a full lattice.
#[test]
fn corrected_kernel_gradient_identity() {
    let c = CloudKind::Jittered.build::<2>(14, 5);
    let h = 1.6 * c.dp;
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    let check = |grads: &[[f64; 2]], order: usize| -> f64 {
        let mut worst = 0.0f64;
        for i in 0..c.points.len() {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let mut s = [[0.0; 2]; 2];
            let mut q = [[0.0; 2]; 3];
            for (&j, g) in nl.indices[r.clone()].iter().zip(&grads[r]) {
                let j = j as usize;
                let x = [
                    c.points[j][0] - c.points[i][0],
                    c.points[j][1] - c.points[i][1],
                ];
                let p = <Quadratic as Basis<2, 5>>::eval(&x);
                for a in 0..2 {
                    for b in 0..2 {
                        s[a][b] += c.volumes[j] * x[a] * g[b];
                    }
                    for k in 0..3 {
                        q[k][a] += c.volumes[j] * p[2 + k] * g[a];
                    }
                }
            }
            for a in 0..2 {
                for b in 0..2 {
                    worst = worst.max((s[a][b] - if a == b { 1.0 } else { 0.0 }).abs());
                }
            }
            if order == 2 {
                // Quadratic moments are O(h²); divide by h to compare with the O(1) identity.
                for row in q {
                    for v in row {
                        worst = worst.max(v.abs() / h);
                    }
                }
            }
        }
        worst
    };
    let st1 = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let st2 = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let e1 = check(&st1.corrected_kernel_gradients(&c.volumes), 1);
    let e2 = check(&st2.corrected_kernel_gradients(&c.volumes), 2);
    assert!(e1 < 1e-10, "order 1: identity off by {e1:e}");
    assert!(e2 < 1e-10, "order 2: identity off by {e2:e}");

    // Plain SPH on a perfect lattice, interior point: Σ V_j x_ji ⊗ x_ij F_ij ≈ I.
    let n = 21;
    let dp = 1.0 / n as f64;
    let h = 1.6 * dp;
    let mid = (n / 2) as f64 * dp;
    let mut s = [[0.0; 2]; 2];
    for a in 0..n {
        for b in 0..n {
            let x = [a as f64 * dp - mid, b as f64 * dp - mid];
            let g = WendlandC2::gradient::<f64, 2>(&[-x[0], -x[1]], h);
            for p in 0..2 {
                for q in 0..2 {
                    s[p][q] += dp * dp * x[p] * g[q];
                }
            }
        }
    }
    let dev = (s[0][0] - 1.0)
        .abs()
        .max(s[0][1].abs())
        .max((s[1][1] - 1.0).abs());
    // Measured: 4.2e-3 for Wendland C2 at h/Δp = 1.6 — the lattice quadrature error of the
    // kernel's second moment. Neither exact nor large.
    assert!(
        dev > 1e-6 && dev < 1e-2,
        "SPH lattice moment deviation {dev:e}"
    );
}

/// The first-order kernel correction reproduces linear fields, and the density filter returns a
/// constant density exactly, also on the cloud's edge.
#[test]
fn kernel_correction_and_density_filter() {
    let c = CloudKind::Jittered.build::<2>(14, 9);
    let h = 1.6 * c.dp;
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    let wt = kernel_correction::<f64, 2, 3, WendlandC2, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let u: Vec<f64> = c
        .points
        .iter()
        .map(|x| 1.5 - 2.0 * x[0] + 0.5 * x[1])
        .collect();
    for i in 0..c.points.len() {
        let r = nl.offsets[i]..nl.offsets[i + 1];
        let v: f64 = nl.indices[r.clone()]
            .iter()
            .zip(&wt[r])
            .map(|(&j, w)| c.volumes[j as usize] * w * u[j as usize])
            .sum();
        assert!(
            (v - u[i]).abs() < 1e-12,
            "corrected interpolation at {i}: {v} vs {}",
            u[i]
        );
    }
    let rho0 = 1000.0;
    let masses: Vec<f64> = c.volumes.iter().map(|v| v * rho0).collect();
    let rho = vec![rho0; masses.len()];
    let filtered = density_filter::<f64, 2, 3, WendlandC2, Ldlt>(
        &c.points,
        &masses,
        &rho,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    for r in filtered {
        assert!((r - rho0).abs() < 1e-9 * rho0);
    }
}

/// f32 stencils under the paper's ε agree with f64 to single-precision level.
#[test]
fn f32_agrees_with_f64() {
    let c = CloudKind::Jittered.build::<2>(20, 13);
    let h = 1.6 * c.dp;
    let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
    let u: Vec<f64> = c.points.iter().map(|x| Field::Trig.value(x)).collect();
    let st = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Ldlt>(
        &c.points,
        &c.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let p32: Vec<[f32; 2]> = c
        .points
        .iter()
        .map(|x| [x[0] as f32, x[1] as f32])
        .collect();
    let v32: Vec<f32> = c.volumes.iter().map(|&v| v as f32).collect();
    let u32v: Vec<f32> = u.iter().map(|&v| v as f32).collect();
    for solver in ["ldlt", "jacobi"] {
        let st32 = if solver == "ldlt" {
            MlsStencil::<f32, 2, 5, Quadratic>::build::<WendlandC2, Ldlt>(
                &p32,
                &v32,
                &nl,
                h as f32,
                Epsilon::Paper,
            )
        } else {
            MlsStencil::<f32, 2, 5, Quadratic>::build::<WendlandC2, Jacobi>(
                &p32,
                &v32,
                &nl,
                h as f32,
                Epsilon::Paper,
            )
        }
        .unwrap();
        let (mut eg, mut el) = (0.0f64, 0.0f64);
        for i in 0..u.len() {
            let g = st.gradient(i, &u);
            let g32 = st32.gradient(i, &u32v);
            for a in 0..2 {
                eg = eg.max((g[a] - g32[a] as f64).abs());
            }
            el = el.max(
                (st.laplacian(i, &u).unwrap() - st32.laplacian(i, &u32v).unwrap() as f64).abs(),
            );
        }
        // Single-precision rounding of positions and values, δ ≈ ε_32 ≈ 1.2e-7 relative, enters
        // u_ji / h and u_ji / h² and is amplified by the conditioning of M (κ ≈ 10–50): bounds
        // 50 ε_32 / h for the gradient and 50 ε_32 / h² for the Laplacian (|u| ≤ 1). Measured
        // here: 5e-6 to 8e-6 (bound 7.5e-5) and 2.5e-4 (bound 9.3e-4).
        let e32 = f32::EPSILON as f64;
        assert!(
            eg < 50.0 * e32 / h,
            "{solver}: f32 gradient differs by {eg:e}"
        );
        assert!(
            el < 50.0 * e32 / (h * h),
            "{solver}: f32 Laplacian differs by {el:e}"
        );
    }
}

/// `MlsStencil::build` runs each row through `mlsph::wide::run`, which takes a copy compiled for
/// AVX2 and FMA where the CPU has them; this test then calls `stencil_row` with
/// `mlsph::wide::set_baseline_only(true)`, so that it runs the portable baseline copy. The
/// claim of `mlsph::wide` is that both give the same bits (the same operations in the same
/// order, each fused multiply-add correctly rounded in both): the rows must be equal exactly,
/// not to a tolerance. On a CPU without AVX2 both sides take the baseline and the test is
/// trivial.
#[test]
fn wide_copy_gives_the_same_bits() {
    use mlsph::mls::stencil_row;
    /// The baseline copy while alive (reset on drop, so a failed assertion leaves the other
    /// tests of this binary on the CPU's choice).
    struct Baseline;
    impl Baseline {
        fn on() -> Self {
            mlsph::wide::set_baseline_only(true);
            Baseline
        }
    }
    impl Drop for Baseline {
        fn drop(&mut self) {
            mlsph::wide::set_baseline_only(false);
        }
    }
    let wide = mlsph::wide::avx2();
    fn check<S: SymSolver>() {
        for random in [false, true] {
            let c = cloud::<2>(11, random);
            let h = h_of(&c, random);
            let nl = NeighborList::brute_force(&c.points, WendlandC2::radius(h));
            let st = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, S>(
                &c.points,
                &c.volumes,
                &nl,
                h,
                Epsilon::Paper,
            )
            .unwrap();
            let eps = Epsilon::Paper.value::<f64>(5);
            let _baseline = Baseline::on();
            assert!(!mlsph::wide::avx2(), "the baseline copy is forced");
            for i in 0..c.points.len() {
                let nb = nl.neighbors(i);
                let mut row = vec![[0.0; 5]; nb.len()];
                stencil_row::<f64, 2, 5, Quadratic, WendlandC2, S>(
                    i, nb, &c.points, &c.volumes, h, eps, &mut row,
                )
                .unwrap();
                let (_, built) = st.row(i);
                for (a, b) in built.iter().zip(&row) {
                    for k in 0..5 {
                        assert_eq!(a[k].to_bits(), b[k].to_bits(), "row {i}, term {k}");
                    }
                }
            }
        }
    }
    check::<Ldlt>();
    check::<Jacobi>();
    println!("AVX2 copy taken by MlsStencil::build: {wide}");
}

/// A stencil built on the neighbour list of its own support (`NeighborList::within`) equals the
/// one built on a larger list, whose extra neighbours have zero weight: the convergence study
/// and the fluid build their MLS rows on the support's own neighbours, and this is the premise.
/// Dropping the zero-weight entries moves the others to other lanes of the assembly's partial
/// sums, so the results agree to rounding, not bit for bit: within 1e-11 of the largest
/// derivative (the matrices' entries move by a few ulps; their scaled condition numbers are
/// below 1e4 here).
#[test]
fn a_stencil_on_its_own_support_equals_one_on_a_larger_list() {
    for random in [false, true] {
        let c = cloud::<2>(17, random);
        let h = h_of(&c, random);
        let big = NeighborList::brute_force(&c.points, WendlandC2::radius(h) * 1.5);
        let h_mls = 0.8 * h;
        let own = big.within(&c.points, WendlandC2::radius(h_mls));
        assert!(own.n_pairs() < big.n_pairs());
        fn build<S: SymSolver>(
            c: &Cloud<2>,
            nl: &NeighborList,
            h_mls: f64,
        ) -> MlsStencil<f64, 2, 5, Quadratic> {
            MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, S>(
                &c.points,
                &c.volumes,
                nl,
                h_mls,
                Epsilon::Paper,
            )
            .unwrap()
        }
        for (a, b) in [
            (
                build::<Ldlt>(&c, &big, h_mls),
                build::<Ldlt>(&c, &own, h_mls),
            ),
            (
                build::<Jacobi>(&c, &big, h_mls),
                build::<Jacobi>(&c, &own, h_mls),
            ),
        ] {
            // Not a quadratic, which both would reproduce exactly: the rows themselves are compared.
            let u: Vec<f64> = c
                .points
                .iter()
                .map(|x| (3.0 * x[0]).sin() * (2.0 * x[1]).cos())
                .collect();
            let ga: Vec<[f64; 2]> = (0..c.points.len()).map(|i| a.gradient(i, &u)).collect();
            let gb: Vec<[f64; 2]> = (0..c.points.len()).map(|i| b.gradient(i, &u)).collect();
            let la: Vec<f64> = (0..c.points.len())
                .map(|i| a.laplacian(i, &u).unwrap())
                .collect();
            let lb: Vec<f64> = (0..c.points.len())
                .map(|i| b.laplacian(i, &u).unwrap())
                .collect();
            let gscale = ga.iter().flatten().fold(1.0f64, |m, x| m.max(x.abs()));
            let lscale = la.iter().fold(1.0f64, |m, x| m.max(x.abs()));
            for i in 0..c.points.len() {
                for k in 0..2 {
                    assert!(
                        (ga[i][k] - gb[i][k]).abs() <= 1e-11 * gscale,
                        "gradient {k} of {i}: {} against {}",
                        ga[i][k],
                        gb[i][k]
                    );
                }
                assert!(
                    (la[i] - lb[i]).abs() <= 1e-11 * lscale,
                    "Laplacian of {i}: {} against {}",
                    la[i],
                    lb[i]
                );
            }
        }
    }
}
