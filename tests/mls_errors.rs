//! MLS stencils on bad neighbourhoods: too few points, coincident or collinear points, non-finite
//! input — each a clear error (LDLᵀ) or a finite pseudo-inverse (Jacobi, Auto).

use mlsph::basis::{Linear, Quadratic};
use mlsph::kernel::{Kernel, WendlandC2};
use mlsph::mls::{MlsStencil, StencilError};
use mlsph::neighbors::NeighborList;
use mlsph::solve::{Auto, Epsilon, Jacobi, Ldlt};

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
