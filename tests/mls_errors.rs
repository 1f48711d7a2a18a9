//! MLS stencils on bad neighbourhoods: too few points, coincident or collinear points, non-finite
//! input — each a clear error (LDLᵀ) or a finite pseudo-inverse (Jacobi, Auto).

use mlsph::basis::{Linear, Quadratic};
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::mls::{MlsStencil, StencilError};
use mlsph::neighbors::NeighborList;
use mlsph::operators::{StencilOptions, build_stencil};
use mlsph::solve::{Auto, Epsilon, Jacobi, Ldlt, SolverKind};

fn assert_all_finite<const N: usize>(alpha: &[[f64; N]]) {
    assert!(
        alpha.iter().flatten().all(|v| v.is_finite()),
        "non-finite stencil entry"
    );
}

/// Degenerate neighbourhoods: LDLᵀ names the particle, Jacobi returns a finite least-norm
/// answer, Auto counts its fallbacks; no panic, NaN or infinity.
#[test]
fn bad_neighbourhoods() {
    let h = 0.1;
    let radius = WendlandC2::radius(h);
    // (a) Collinear points in 2D: the y-derivative is undetermined.
    let line: Vec<[f64; 2]> = (0..10).map(|k| [0.03 * k as f64, 0.5]).collect();
    let vol = vec![1e-3; line.len()];
    let nl = NeighborList::brute_force(&line, radius);
    let err = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Ldlt>(
        &line,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap_err();
    match &err {
        StencilError::Singular {
            particle,
            basis_len: 2,
            ..
        } => assert!(*particle < line.len()),
        e => panic!("unexpected error {e:?}"),
    }
    assert!(err.to_string().contains("particle"), "{err}");
    let st = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Jacobi>(
        &line,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    assert_all_finite(&st.alpha);
    let u: Vec<f64> = line.iter().map(|x| 3.0 * x[0] + 7.0 * x[1]).collect();
    for i in 0..line.len() {
        let g = st.gradient(i, &u);
        // Least norm: the determined part (∂x = 3) exactly, the undetermined ∂y set to zero.
        assert!(
            (g[0] - 3.0).abs() < 1e-9 && g[1].abs() < 1e-9,
            "collinear least-norm: {g:?}"
        );
    }
    let auto = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Auto>(
        &line,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    assert_eq!(auto.fallbacks, line.len());

    // (b) Fewer neighbours than basis terms (order 2 in 2D needs 5), (c) duplicated points, and
    // (d) an isolated particle, in one cloud.
    let mut pts: Vec<[f64; 2]> = vec![[0.0, 0.0], [0.05, 0.0], [0.0, 0.05]]; // 3 points
    pts.extend([[1.0, 1.0], [1.0, 1.0], [1.0, 1.0]]); // duplicates
    pts.push([5.0, 5.0]); // isolated
    let vol = vec![1e-3; pts.len()];
    let nl = NeighborList::brute_force(&pts, radius);
    let err = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Ldlt>(
        &pts,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            StencilError::Singular {
                particle: 0,
                in_support: 2,
                basis_len: 5,
                ..
            }
        ),
        "{err:?}"
    );
    let st = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Jacobi>(
        &pts,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    assert_all_finite(&st.alpha);
    let u: Vec<f64> = pts.iter().map(|x| 1.0 + x[0] - x[1]).collect();
    for i in 3..pts.len() {
        // Duplicates and the isolated particle have M = 0: the least-norm answer is zero.
        assert_eq!(st.apply(i, &u), [0.0; 5]);
    }
    let g0 = st.gradient(0, &u);
    assert!(g0.iter().all(|v| v.is_finite()));
    let auto = MlsStencil::<f64, 2, 5, Quadratic>::build::<WendlandC2, Auto>(
        &pts,
        &vol,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    assert_eq!(auto.fallbacks, pts.len());

    // An isolated particle alone, with order 1 and LDLᵀ: an error naming particle 0.
    let one = vec![[0.3, 0.3]];
    let nl = NeighborList::brute_force(&one, radius);
    let err = MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Ldlt>(
        &one,
        &[1e-3],
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap_err();
    assert!(matches!(
        err,
        StencilError::Singular {
            particle: 0,
            in_support: 0,
            ..
        }
    ));

    // Bad input: NaN position, zero volume, bad h — errors, not panics.
    let bad = vec![[0.0, 0.0], [f64::NAN, 0.0]];
    let nl = NeighborList {
        offsets: vec![0, 1, 2],
        indices: vec![0, 1],
        ..NeighborList::default()
    };
    assert!(matches!(
        MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Jacobi>(
            &bad,
            &[1.0, 1.0],
            &nl,
            h,
            Epsilon::Paper
        ),
        Err(StencilError::BadInput { particle: 1, .. })
    ));
    let ok = vec![[0.0, 0.0], [0.1, 0.0]];
    assert!(matches!(
        MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Jacobi>(
            &ok,
            &[1.0, 0.0],
            &nl,
            h,
            Epsilon::Paper
        ),
        Err(StencilError::BadInput { particle: 1, .. })
    ));
    assert!(matches!(
        MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Jacobi>(
            &ok,
            &[1.0, 1.0],
            &nl,
            -1.0,
            Epsilon::Paper
        ),
        Err(StencilError::BadParameter(_))
    ));
    assert!(matches!(
        MlsStencil::<f64, 2, 2, Linear>::build::<WendlandC2, Jacobi>(
            &ok,
            &[1.0, 1.0],
            &nl,
            h,
            Epsilon::Value(-1.0)
        ),
        Err(StencilError::BadParameter(_))
    ));
}

/// `build_stencil` of a 2D cloud with the order-2 basis, `solver` and `support` (`None`: the
/// default).
fn stencil2(
    pts: &[[f64; 2]],
    solver: SolverKind,
    support: Option<f64>,
) -> Result<MlsStencil<f64, 2, 5, Quadratic>, StencilError> {
    build_stencil(
        pts,
        &StencilOptions {
            solver,
            support,
            ..StencilOptions::default()
        },
    )
}

/// `u = 1 + 2x − y + 3x² − xy + 2y²`, its gradient and its Laplacian (10).
fn quadratic(p: &[f64; 2]) -> (f64, [f64; 2]) {
    let [x, y] = *p;
    (
        1.0 + 2.0 * x - y + 3.0 * x * x - x * y + 2.0 * y * y,
        [2.0 + 6.0 * x - y, -1.0 - x + 4.0 * y],
    )
}

/// Uniform random clouds of 10 000 points (seeds 0–9, 74, 77 and 78): the default support of
/// `build_stencil` (1.6 Δp) leaves now and then a point at a corner or an edge with too few
/// neighbours. Given explicitly, that support makes LDLᵀ fail on three of these clouds (74,
/// 77, 78: 8 of seeds 0–99), and on others (2, 7, 9) leaves points with no more neighbours
/// than the 5 basis terms (an interpolation: on 100 such clouds their Laplacian was off by up
/// to 85 for a true value of about 20, `examples/random_clouds`). The default gives those points, and only those, a
/// support of their own: every cloud builds, every row has more neighbours than basis terms
/// in its own support, and every enlarged row is exact for a quadratic. The `auto` solver
/// gives the same stencil (it enlarges the rows it would have taken to the pseudo-inverse).
/// Tolerance 1e-9: the enlarged rows are the clouds' worst conditioned (one-sided
/// neighbourhoods); on these seeds the largest error measured is 8e-11 (seed 9; 3e-13 to
/// 4e-12 on 74, 77 and 78).
#[test]
fn the_default_support_grows_where_a_point_cannot_be_fitted() {
    use mlsph::cloud::CloudKind;
    use mlsph::operators::{ENLARGE_FACTOR, ENLARGE_STEPS, mean_spacing};
    let (mut explicit_failures, mut thin_only) = (0, 0);
    for seed in (0..10).chain([74, 77, 78]) {
        let cloud = CloudKind::Random.build::<2>(100, seed);
        let pts = &cloud.points;
        let dp = mean_spacing(pts).unwrap();
        let explicit = stencil2(pts, SolverKind::Ldlt, Some(1.6 * dp));
        let st: MlsStencil<f64, 2, 5, Quadratic> =
            stencil2(pts, SolverKind::Ldlt, None).expect("the default builds");
        let auto: MlsStencil<f64, 2, 5, Quadratic> = stencil2(pts, SolverKind::Auto, None).unwrap();
        assert_eq!(
            auto.fallbacks, 0,
            "seed {seed}: every fallback row enlarged"
        );
        assert_eq!(auto.enlarged, st.enlarged, "seed {seed}");
        assert_eq!(
            (&auto.offsets, &auto.indices, &auto.alpha),
            (&st.offsets, &st.indices, &st.alpha),
            "seed {seed}: auto's bits are LDLT's wherever LDLT factors"
        );
        // Only the points the default support cannot fit: those with no more than 5
        // neighbours in it, and those LDLT fails on (`auto`'s pseudo-inverse rows).
        let given: MlsStencil<f64, 2, 5, Quadratic> =
            stencil2(pts, SolverKind::Auto, Some(1.6 * dp)).unwrap();
        let r = WendlandC2::radius(st.h);
        let thin: Vec<usize> = (0..pts.len())
            .filter(|&i| {
                given
                    .row(i)
                    .0
                    .iter()
                    .filter(|&&j| {
                        j as usize != i && mlsph::real::dist2(&pts[j as usize], &pts[i]) < r * r
                    })
                    .count()
                    <= 5
            })
            .collect();
        for i in &thin {
            assert!(
                st.enlarged.iter().any(|&(k, _)| k == *i),
                "seed {seed}: thin point {i}"
            );
        }
        assert!(
            st.enlarged.len() <= thin.len() + given.fallbacks,
            "seed {seed}"
        );
        assert!(
            (st.h - 1.6 * dp).abs() < 1e-15,
            "the default support itself"
        );
        let h_of = |i: usize| {
            st.enlarged
                .iter()
                .find(|&&(k, _)| k == i)
                .map_or(st.h, |&(_, h)| h)
        };
        for i in 0..pts.len() {
            let r = WendlandC2::radius(h_of(i));
            let in_support = st
                .row(i)
                .0
                .iter()
                .filter(|&&j| {
                    j as usize != i && mlsph::real::dist2(&pts[j as usize], &pts[i]) < r * r
                })
                .count();
            assert!(
                in_support > 5,
                "seed {seed}, point {i}: {in_support} neighbours"
            );
        }
        let largest = st.h * ENLARGE_FACTOR.powi(ENLARGE_STEPS as i32) * (1.0 + 1e-12);
        let u: Vec<f64> = pts.iter().map(|p| quadratic(p).0).collect();
        for &(i, h) in &st.enlarged {
            assert!(h > st.h && h <= largest, "seed {seed}, point {i}: h = {h}");
            let g = st.gradient(i, &u);
            let want = quadratic(&pts[i]).1;
            let lap = st.laplacian(i, &u).unwrap();
            assert!(
                (g[0] - want[0]).abs() < 1e-9
                    && (g[1] - want[1]).abs() < 1e-9
                    && (lap - 10.0).abs() < 1e-9 * 10.0,
                "seed {seed}, point {i}: {g:?} against {want:?}, Laplacian {lap}"
            );
        }
        match explicit {
            Err(StencilError::Singular { particle, .. }) => {
                explicit_failures += 1;
                assert!(
                    st.enlarged.iter().any(|&(k, _)| k == particle),
                    "seed {seed}: the failing point {particle} is enlarged"
                );
            }
            Err(e) => panic!("seed {seed}: {e}"),
            Ok(ex) => {
                // The other rows are the explicit build's, bit for bit.
                for i in (0..pts.len()).filter(|&i| h_of(i) == st.h) {
                    assert_eq!(st.row(i), ex.row(i), "seed {seed}, row {i}");
                }
                thin_only += (!st.enlarged.is_empty()) as usize;
            }
        }
    }
    assert_eq!(
        explicit_failures, 3,
        "the premise: LDLᵀ fails on three clouds"
    );
    assert_eq!(
        thin_only, 3,
        "the premise: three clouds with thin rows only"
    );
}

/// What the enlargement leaves alone: a support given explicitly, the pseudo-inverse solver
/// (`fallbacks` counts `auto`'s), and a cloud no enlargement can fit (points on a diagonal:
/// the error of the default support, naming the first point).
#[test]
fn the_enlargement_leaves_given_supports_and_degenerate_clouds_alone() {
    let line: Vec<[f64; 2]> = (0..50)
        .map(|k| [0.01 * k as f64, 0.01 * k as f64])
        .collect();
    let err = stencil2(&line, SolverKind::Ldlt, None).expect_err("collinear points");
    assert!(
        matches!(err, StencilError::Singular { particle: 0, .. }),
        "{err:?}"
    );
    let jacobi: MlsStencil<f64, 2, 5, Quadratic> =
        stencil2(&line, SolverKind::Jacobi, None).unwrap();
    assert!(jacobi.enlarged.is_empty());
    let auto: MlsStencil<f64, 2, 5, Quadratic> = stencil2(&line, SolverKind::Auto, None).unwrap();
    assert!(auto.enlarged.is_empty());
    assert_eq!(auto.fallbacks, line.len());
    // A point off a lattice's corner, with one neighbour in the default support: an error
    // with the support given, a support of its own by default.
    let mut pts: Vec<[f64; 2]> = (0..100)
        .map(|k| [(k % 10) as f64 * 0.1 + 0.05, (k / 10) as f64 * 0.1 + 0.05])
        .collect();
    pts.push([-0.2, -0.2]);
    let st: MlsStencil<f64, 2, 5, Quadratic> = stencil2(&pts, SolverKind::Ldlt, None).unwrap();
    assert_eq!(st.enlarged.len(), 1, "{:?}", st.enlarged);
    assert_eq!(st.enlarged[0].0, 100);
    let err = stencil2(&pts, SolverKind::Ldlt, Some(st.h)).expect_err("the point off the corner");
    assert!(
        matches!(err, StencilError::Singular { particle: 100, .. }),
        "{err:?}"
    );
    let u: Vec<f64> = pts.iter().map(|p| quadratic(p).0).collect();
    let lap = st.laplacian(100, &u).unwrap();
    // 1e-9 relative, as for the random clouds' enlarged rows (a one-sided neighbourhood).
    assert!((lap - 10.0).abs() < 1e-9 * 10.0, "{lap}");
    let jacobi: MlsStencil<f64, 2, 5, Quadratic> =
        stencil2(&pts, SolverKind::Jacobi, None).unwrap();
    assert!(jacobi.enlarged.is_empty(), "jacobi's rows are left alone");
    assert_eq!(
        jacobi.row(100).0.len(),
        2,
        "the point and its one neighbour"
    );
}
