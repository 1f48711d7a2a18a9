//! The small symmetric solvers against faer's dense factorisations, and the Moore–Penrose
//! conditions of the Jacobi pseudo-inverse.

use faer::Mat;
use faer::linalg::solvers::{DenseSolveCore, Solve};
use mlsph::Real;
use mlsph::solve::{
    Auto, Epsilon, Jacobi, Ldlt, SolveError, SolverKind, SolverVisitor, SymSolver, jacobi_eigen,
    paper_epsilon, paper_window,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn to_faer<const N: usize>(m: &[[f64; N]; N]) -> Mat<f64> {
    Mat::from_fn(N, N, |i, j| m[i][j])
}

/// `B Bᵀ + shift I` with `B` an `N × r` Gaussian-ish matrix: SPD for shift > 0 or r = N,
/// rank r otherwise.
fn random_psd<const N: usize>(rng: &mut ChaCha8Rng, rank: usize, shift: f64) -> [[f64; N]; N] {
    let b: Vec<[f64; N]> = (0..rank)
        .map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)))
        .collect();
    let mut m = [[0.0; N]; N];
    for i in 0..N {
        for j in 0..N {
            m[i][j] = b.iter().map(|c| c[i] * c[j]).sum::<f64>();
        }
        m[i][i] += shift;
    }
    m
}

fn cond<const N: usize>(m: &[[f64; N]; N]) -> f64 {
    let (e, _) = jacobi_eigen(m);
    let max = e.iter().cloned().fold(0.0, f64::max);
    let min = e.iter().cloned().fold(f64::INFINITY, f64::min);
    max / min
}

fn check_against_faer<const N: usize>(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..50 {
        let m = random_psd::<N>(&mut rng, N + 2, 1e-3);
        let b: [f64; N] = std::array::from_fn(|_| rng.random_range(-1.0..1.0));
        let fm = to_faer(&m);
        let fb = Mat::from_fn(N, 1, |i, _| b[i]);
        let want = fm.llt(faer::Side::Lower).expect("SPD").solve(&fb);
        let want_inv = fm.llt(faer::Side::Lower).unwrap().inverse();
        // Backward-stable solvers: relative forward error ≤ c · n · ε · κ(M); c = 8 as in faer's
        // own tests.
        let tol = 8.0 * N as f64 * f64::EPSILON * cond(&m);
        for (name, x, inv) in [
            (
                "ldlt",
                Ldlt::factor(&m, 1e-14).unwrap().solve(&b),
                Ldlt::factor(&m, 1e-14).unwrap().inverse(),
            ),
            (
                "jacobi",
                Jacobi::factor(&m, 1e-14).unwrap().solve(&b),
                Jacobi::factor(&m, 1e-14).unwrap().inverse(),
            ),
        ] {
            let xn = (0..N).map(|i| want[(i, 0)].powi(2)).sum::<f64>().sqrt();
            let err = (0..N)
                .map(|i| (x[i] - want[(i, 0)]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                err <= tol * xn,
                "{name} N={N}: |x − x_faer| = {err:e} > {:e}",
                tol * xn
            );
            let inv_n = (0..N * N)
                .map(|k| want_inv[(k / N, k % N)].powi(2))
                .sum::<f64>()
                .sqrt();
            let inv_err = (0..N * N)
                .map(|k| (inv[k / N][k % N] - want_inv[(k / N, k % N)]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(
                inv_err <= tol * inv_n,
                "{name} N={N}: inverse error {inv_err:e}"
            );
        }
    }
}

#[test]
fn solvers_match_faer_on_random_spd() {
    check_against_faer::<2>(1);
    check_against_faer::<3>(2);
    check_against_faer::<4>(3);
    check_against_faer::<5>(4);
    check_against_faer::<9>(5);
    // Both paths of `ldlt`: the columns unrolled by a constant index (N ≤ 10) and the loop.
    check_against_faer::<10>(6);
    check_against_faer::<12>(7);
}

fn mat_mul<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> [[f64; N]; N] {
    std::array::from_fn(|i| std::array::from_fn(|j| (0..N).map(|k| a[i][k] * b[k][j]).sum()))
}

fn max_abs_diff<const N: usize>(a: &[[f64; N]; N], b: &[[f64; N]; N]) -> f64 {
    (0..N * N)
        .map(|k| (a[k / N][k % N] - b[k / N][k % N]).abs())
        .fold(0.0, f64::max)
}

fn check_moore_penrose<const N: usize>(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for rank in 0..N {
        let m = random_psd::<N>(&mut rng, rank, 0.0);
        // Zero eigenvalues come out of the rotations as O(ε ‖M‖) ≈ 1e-15; the non-zero ones are
        // O(0.1..10). ε = 1e-10 separates them.
        let f = Jacobi::factor(&m, 1e-10).unwrap();
        let p = f.inverse();
        match f {
            mlsph::solve::Factor::Pinv { dropped, .. } => assert_eq!(dropped, N - rank),
            _ => unreachable!(),
        }
        let mp = mat_mul(&m, &p);
        let pm = mat_mul(&p, &m);
        let mpm = mat_mul(&mp, &m);
        let pmp = mat_mul(&pm, &p);
        let pnorm = p.iter().flatten().fold(1.0f64, |a, &b| a.max(b.abs()));
        // Residuals scale with ε_M times the norms and κ of the non-zero part.
        let (e, _) = jacobi_eigen(&m);
        let nz: Vec<f64> = e.iter().cloned().filter(|v| v.abs() > 1e-10).collect();
        let kappa = if nz.is_empty() {
            1.0
        } else {
            nz.iter().cloned().fold(0.0, f64::max)
                / nz.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        let tol = 64.0 * N as f64 * f64::EPSILON * kappa;
        let mnorm = m.iter().flatten().fold(1.0f64, |a, &b| a.max(b.abs()));
        assert!(
            max_abs_diff(&mpm, &m) <= tol * mnorm,
            "M M⁺ M ≠ M (rank {rank}, N {N})"
        );
        assert!(
            max_abs_diff(&pmp, &p) <= tol * pnorm,
            "M⁺ M M⁺ ≠ M⁺ (rank {rank}, N {N})"
        );
        let mpt: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| mp[j][i]));
        let pmt: [[f64; N]; N] = std::array::from_fn(|i| std::array::from_fn(|j| pm[j][i]));
        assert!(
            max_abs_diff(&mp, &mpt) <= tol,
            "M M⁺ not symmetric (rank {rank})"
        );
        assert!(
            max_abs_diff(&pm, &pmt) <= tol,
            "M⁺ M not symmetric (rank {rank})"
        );
        // LDLᵀ refuses the singular matrix and names a pivot.
        match Ldlt::factor(&m, 1e-10) {
            Err(SolveError::ZeroPivot { index, .. }) => assert!(index < N),
            other => panic!("LDLᵀ on a rank-{rank} {N}×{N} matrix gave {other:?}"),
        }
        // Auto falls back and says so.
        assert!(Auto::factor(&m, 1e-10).unwrap().fell_back());
        // Against faer's pseudo-inverse from its self-adjoint EVD.
        let want = to_faer(&m).self_adjoint_eigen(faer::Side::Lower).unwrap();
        let s = want.S();
        let u = want.U();
        let mut pinv = [[0.0; N]; N];
        for k in 0..N {
            if s[k].abs() > 1e-10 {
                for i in 0..N {
                    for j in 0..N {
                        pinv[i][j] += u[(i, k)] * u[(j, k)] / s[k];
                    }
                }
            }
        }
        assert!(
            max_abs_diff(&pinv, &p) <= tol * pnorm,
            "M⁺ differs from faer's"
        );
    }
}

#[test]
fn jacobi_pseudo_inverse_meets_moore_penrose() {
    check_moore_penrose::<2>(11);
    check_moore_penrose::<3>(12);
    check_moore_penrose::<5>(13);
    check_moore_penrose::<9>(14);
}

#[test]
fn non_finite_and_zero_matrices() {
    let mut m = [[1.0, 0.0], [0.0, 1.0]];
    m[1][0] = f64::NAN;
    assert!(matches!(
        Ldlt::factor(&m, 1e-12),
        Err(SolveError::NonFinite { row: 1, col: 0 })
    ));
    assert!(matches!(
        Jacobi::factor(&m, 1e-12),
        Err(SolveError::NonFinite { .. })
    ));
    let z = [[0.0f32; 5]; 5];
    assert!(matches!(
        Ldlt::factor(&z, 1e-6),
        Err(SolveError::ZeroPivot { index: 0, .. })
    ));
    let p = Jacobi::factor(&z, 1e-6).unwrap().solve(&[1.0; 5]);
    assert_eq!(p, [0.0; 5]);
}

/// LDLᵀ names the first pivot below ε and its value, whatever the pivots after it (the
/// factorisation runs to the end and reports afterwards). The values are exact in binary:
/// pivot 1 of the first matrix is `1 − (2/4)² · 4 = 0`, after which the factor holds infinities
/// and NaN; the second's pivot 3 is −2 (a diagonal matrix), and its pivot 4 (0) is not the one
/// named; the third's pivot 1 is 2⁻¹⁰, below ε = 10⁻²; a 12 × 12 diagonal matrix's pivot 7
/// is −3, and its pivot 9 (0) is not the one named.
#[test]
fn ldlt_names_the_first_failed_pivot() {
    let mut m = [[0.0f64; 5]; 5];
    m[0][0] = 4.0;
    (m[1][0], m[0][1], m[1][1]) = (2.0, 2.0, 1.0);
    (m[2][1], m[1][2], m[2][2]) = (3.0, 3.0, 5.0);
    (m[3][3], m[4][4]) = (1.0, 1.0);
    match Ldlt::factor(&m, 1e-12) {
        Err(SolveError::ZeroPivot {
            index,
            value,
            epsilon,
        }) => {
            assert_eq!((index, value, epsilon), (1, 0.0, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    let d = |v: [f64; 5]| -> [[f64; 5]; 5] {
        std::array::from_fn(|i| std::array::from_fn(|j| if i == j { v[i] } else { 0.0 }))
    };
    assert!(matches!(
        Ldlt::factor(&d([1.0, 1.0, 1.0, -2.0, 0.0]), 1e-12),
        Err(SolveError::ZeroPivot {
            index: 3,
            value: -2.0,
            ..
        })
    ));
    let tiny = (2.0f64).powi(-10);
    assert!(matches!(
        Ldlt::factor(&d([1.0, tiny, 1.0, 1.0, 1.0]), 1e-2),
        Err(SolveError::ZeroPivot { index: 1, value, .. }) if value == tiny
    ));
    // Auto falls back on each of them.
    assert!(Auto::factor(&m, 1e-12).unwrap().fell_back());
    // The same from the loop that factors matrices larger than 10 × 10.
    let big: [[f64; 12]; 12] = std::array::from_fn(|i| {
        std::array::from_fn(|j| match (i == j, i) {
            (false, _) => 0.0,
            (true, 7) => -3.0,
            (true, 9) => 0.0,
            (true, _) => 2.0,
        })
    });
    assert!(matches!(
        Ldlt::factor(&big, 1e-12),
        Err(SolveError::ZeroPivot {
            index: 7,
            value: -3.0,
            ..
        })
    ));
}

#[test]
fn paper_epsilon_sits_in_the_paper_window() {
    for d_m in [2, 3, 5, 9] {
        let e = paper_epsilon::<f32>(d_m);
        let (lo, hi) = paper_window::<f32>(d_m);
        assert!(lo <= e && e <= hi);
        assert_eq!(Epsilon::Paper.value::<f32>(d_m), d_m as f32 * f32::EPSILON);
        assert_eq!(Epsilon::Paper.value::<f64>(d_m), d_m as f64 * f64::EPSILON);
        assert_eq!(<f32 as Real>::MACHINE_EPSILON, f32::EPSILON);
    }
    assert!(Epsilon::Value(-1.0).validate().is_err());
    assert!(Epsilon::Value(f64::NAN).validate().is_err());
    assert!(Epsilon::Value(1e-7).validate().is_ok());
}

#[test]
fn f32_solvers_agree_with_f64() {
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for _ in 0..100 {
        let m = random_psd::<5>(&mut rng, 7, 0.05);
        let m32: [[f32; 5]; 5] = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j] as f32));
        let b = [0.3, -1.0, 0.25, 0.7, -0.1];
        let b32 = b.map(|v| v as f32);
        let x = Ldlt::factor(&m, paper_epsilon::<f64>(5)).unwrap().solve(&b);
        let k = cond(&m);
        let xn = x.iter().map(|v| v * v).sum::<f64>().sqrt();
        for x32 in [
            Ldlt::factor(&m32, paper_epsilon::<f32>(5))
                .unwrap()
                .solve(&b32),
            Jacobi::factor(&m32, paper_epsilon::<f32>(5))
                .unwrap()
                .solve(&b32),
        ] {
            let err = (0..5)
                .map(|i| (x32[i] as f64 - x[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            // Input rounding to f32 alone perturbs the solution by ~ε_32 κ.
            assert!(
                err <= 40.0 * f32::EPSILON as f64 * k * xn,
                "err {err:e}, κ {k:e}"
            );
        }
    }
}

/// What `visit::<S>()` saw: the type's name, and its factorisation of a singular matrix.
struct Seen<'a>(&'a [[f64; 2]; 2]);

impl SolverVisitor for Seen<'_> {
    type Output = (&'static str, bool);
    fn visit<S: SymSolver>(self) -> (&'static str, bool) {
        (S::NAME, S::factor(self.0, 1e-12).is_ok())
    }
}

#[test]
fn solver_kind_dispatches_to_its_type() {
    let singular = [[1.0, 1.0], [1.0, 1.0]];
    let want = [
        (Ldlt::NAME, false),
        (Jacobi::NAME, true),
        (Auto::NAME, true),
    ];
    for (k, w) in SolverKind::ALL.into_iter().zip(want) {
        assert_eq!(k.dispatch(Seen(&singular)), w);
        assert_eq!(k.name(), w.0);
        assert_eq!(SolverKind::parse(k.name()), Ok(k));
        assert_eq!(k.factor(&singular, 1e-12).is_ok(), w.1);
    }
    assert!(SolverKind::parse("lu").is_err());
}

/// `Factor::solve_many` interleaves its right-hand sides; each must come out bit for bit as
/// from `Factor::solve` (the MLS rows rely on it for reproducible results), for the LDLᵀ factor
/// and for the pseudo-inverse (a rank-deficient matrix).
#[test]
fn solve_many_equals_solve_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for (rank, shift) in [(5, 0.1), (3, 0.0)] {
        let m = random_psd::<5>(&mut rng, rank, shift);
        let b: [[f64; 5]; 3] = std::array::from_fn(|_| std::array::from_fn(|_| rng.random()));
        for f in [Ldlt::factor(&m, 1e-12), Jacobi::factor(&m, 1e-10)] {
            let Ok(f) = f else {
                assert!(rank < 5, "LDLᵀ must factor the full-rank matrix");
                continue;
            };
            let many = f.solve_many(&b);
            for (x, br) in many.iter().zip(&b) {
                let one = f.solve(br);
                let same = x.iter().zip(&one).all(|(p, q)| p.to_bits() == q.to_bits());
                assert!(same, "rank {rank}: {x:?} vs {one:?}");
            }
        }
    }
}
