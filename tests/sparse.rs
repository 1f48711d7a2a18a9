//! The operators as sparse matrices: `A u` (faer's sparse × dense product) equals the stencil's
//! `apply` at every point to round-off, in 1–3D, for every component and the SPH forms; plus
//! the nalgebra views.
//!
//! Tolerance: both sides sum the same ~30–140 products in a different order (the matrix gathers
//! `−Σ_j a_ij u_i` on the diagonal instead of `Σ_j a_ij (u_j − u_i)`), so they agree to
//! `c · n_nb · ε_M · Σ_j |a_ij| |u|`; we assert `1e-12 · (Σ_j |a_ij|) · max|u|` per row, a
//! relative 1e-12 of the row's scale (ε_M = 2.2e-16, n_nb ≤ 140: worst case ~3e-14).

use faer::Col;
use faer::sparse::SparseRowMat;
use mlsph::basis::{Basis, Linear, Quadratic};
use mlsph::cloud::{Field, jittered_lattice};
use mlsph::kernel::WendlandC2;
use mlsph::mls::MlsStencil;
use mlsph::neighbors::cell_list;
use mlsph::operators::Component;
use mlsph::solve::{Epsilon, Ldlt};
use mlsph::sparse::{morris_laplacian_matrix, sph_gradient_matrix};
use mlsph::sph::{GradientForm, kernel_gradients, laplacian_morris};

/// `A x` with faer's product.
fn faer_mul(a: &SparseRowMat<usize, f64>, x: &[f64]) -> Vec<f64> {
    let xc = Col::<f64>::from_fn(x.len(), |k| x[k]);
    let y: Col<f64> = a * &xc;
    (0..y.nrows()).map(|k| y[k]).collect()
}

/// `Σ_j |A_ij|` of every row.
fn row_abs(a: &SparseRowMat<usize, f64>) -> Vec<f64> {
    let (sym, val) = a.as_ref().parts();
    let p = sym.row_ptr();
    (0..a.nrows())
        .map(|r| val[p[r]..p[r + 1]].iter().map(|v| v.abs()).sum())
        .collect()
}

fn assert_rows_close(what: &str, got: &[f64], want: &[f64], scale: &[f64], umax: f64) {
    assert_eq!(got.len(), want.len(), "{what}: lengths");
    for i in 0..got.len() {
        let tol = 1e-12 * scale[i] * umax;
        assert!(
            (got[i] - want[i]).abs() <= tol,
            "{what}: row {i}: A u = {} but apply = {} (tol {tol:e})",
            got[i],
            want[i]
        );
    }
}

/// Every component of an order-`B` stencil in `D` dimensions on a jittered cloud.
fn check_mls<const D: usize, const N: usize, B: Basis<D, N>>(n: usize) {
    let cloud = jittered_lattice::<D>(n, 0.25, 7 + D as u64);
    let h = 1.6 * cloud.dp;
    let nl = cell_list(&cloud.points, 2.0 * h).unwrap();
    let st = MlsStencil::<f64, D, N, B>::build::<WendlandC2, Ldlt>(
        &cloud.points,
        &cloud.volumes,
        &nl,
        h,
        Epsilon::Paper,
    )
    .unwrap();
    let u: Vec<f64> = cloud.points.iter().map(|p| Field::Trig.value(p)).collect();
    let umax = u.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let c = st.apply_field(&u).unwrap();
    let mut comps: Vec<(Component, usize)> = (0..D)
        .map(|a| (Component::Gradient(a), B::gradient_index(a).unwrap()))
        .collect();
    if B::ORDER >= 2 {
        for a in 0..D {
            for b in 0..D {
                comps.push((Component::Hessian(a, b), B::hessian_index(a, b).unwrap()));
            }
        }
    }
    for (comp, k) in comps {
        let a = st.to_sparse(comp).unwrap();
        assert_eq!((a.nrows(), a.ncols()), (u.len(), u.len()));
        let want: Vec<f64> = c.iter().map(|ci| ci[k]).collect();
        assert_rows_close(
            &format!("{D}D {} {comp}", B::NAME),
            &faer_mul(&a, &u),
            &want,
            &row_abs(&a),
            umax,
        );
    }
    if B::ORDER >= 2 {
        let a = st.to_sparse(Component::Laplacian).unwrap();
        let want = st.laplacian_field(&u).unwrap();
        assert_rows_close(
            &format!("{D}D Laplacian"),
            &faer_mul(&a, &u),
            &want,
            &row_abs(&a),
            umax,
        );
        // Every row sums to zero: constants are in the kernel.
        let ones = vec![1.0; u.len()];
        let scale = row_abs(&a);
        assert_rows_close(
            "A 1 = 0",
            &faer_mul(&a, &ones),
            &vec![0.0; u.len()],
            &scale,
            1.0,
        );
    } else {
        assert!(
            st.to_sparse(Component::Laplacian).is_err(),
            "order 1 has no Laplacian"
        );
    }
    // Divergence of v = (u, 2u, 3u) (interleaved).
    let v: Vec<[f64; D]> = u
        .iter()
        .map(|&x| std::array::from_fn(|d| (d + 1) as f64 * x))
        .collect();
    let flat: Vec<f64> = v.iter().flatten().copied().collect();
    let a = st.to_sparse(Component::Divergence).unwrap();
    assert_eq!((a.nrows(), a.ncols()), (u.len(), D * u.len()));
    let want = st.divergence_field(&v).unwrap();
    assert_rows_close(
        &format!("{D}D divergence"),
        &faer_mul(&a, &flat),
        &want,
        &row_abs(&a),
        D as f64 * umax,
    );
}

#[test]
fn mls_matrices_match_apply_1d() {
    check_mls::<1, 1, Linear>(64);
    check_mls::<1, 2, Quadratic>(64);
}

#[test]
fn mls_matrices_match_apply_2d() {
    check_mls::<2, 2, Linear>(24);
    check_mls::<2, 5, Quadratic>(24);
}

#[test]
fn mls_matrices_match_apply_3d() {
    check_mls::<3, 3, Linear>(8);
    check_mls::<3, 9, Quadratic>(8);
}

#[test]
fn sph_matrices_match_sph_operators() {
    let cloud = jittered_lattice::<2>(20, 0.25, 3);
    let h = 1.6 * cloud.dp;
    let nl = cell_list(&cloud.points, 2.0 * h).unwrap();
    let g = kernel_gradients::<f64, 2, WendlandC2>(&cloud.points, &nl, h);
    let n = cloud.points.len();
    // Uneven densities and masses, so that every form's weights differ.
    let rho: Vec<f64> = (0..n)
        .map(|i| 1000.0 + 10.0 * ((i * 7) % 5) as f64)
        .collect();
    let m: Vec<f64> = (0..n)
        .map(|i| rho[i] * cloud.volumes[i] * (1.0 + 0.01 * (i % 3) as f64))
        .collect();
    let u: Vec<f64> = cloud.points.iter().map(|p| Field::Gauss.value(p)).collect();
    let umax = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    for form in [
        GradientForm::Plain,
        GradientForm::Plus,
        GradientForm::Minus,
        GradientForm::Density,
        GradientForm::Symmetric,
    ] {
        let want = mlsph::sph::gradient(form, &nl, &g, &m, &rho, &u);
        for axis in 0..2 {
            let a = sph_gradient_matrix(form, &nl, &g, &m, &rho, axis).unwrap();
            let w: Vec<f64> = want.iter().map(|x| x[axis]).collect();
            assert_rows_close(
                &format!("SPH {form:?} axis {axis}"),
                &faer_mul(&a, &u),
                &w,
                &row_abs(&a),
                umax,
            );
        }
    }
    let a = morris_laplacian_matrix(&cloud.points, &nl, &g, &m, &rho, h).unwrap();
    let want = laplacian_morris(&cloud.points, &nl, &g, &m, &rho, h, &u);
    assert_rows_close("Morris", &faer_mul(&a, &u), &want, &row_abs(&a), umax);
    assert!(sph_gradient_matrix(GradientForm::Minus, &nl, &g, &m, &rho, 2).is_err());
}

#[test]
fn csr_layout_is_row_target_column_source() {
    // Three points on a line: the order-1 gradient at the middle point is the centred
    // difference (u_2 − u_0)/(x_2 − x_0), so row 1 holds −1/(x_2 − x_0) = −1 in column 0,
    // 0 on the diagonal and +1 in column 2.
    let pts = [[0.0], [0.5], [1.0]];
    let nl = mlsph::neighbors::NeighborList::brute_force(&pts, 1.2);
    let st = MlsStencil::<f64, 1, 1, Linear>::build::<WendlandC2, Ldlt>(
        &pts,
        &[1.0; 3],
        &nl,
        0.6,
        Epsilon::Paper,
    )
    .unwrap();
    let c = st.csr(Component::Gradient(0)).unwrap();
    let k = c.offsets[1]..c.offsets[2];
    assert_eq!(&c.indices[k.clone()], &[0, 1, 2]);
    let v = &c.values[k];
    assert!(
        (v[0] + 1.0).abs() < 1e-12 && v[1].abs() < 1e-12 && (v[2] - 1.0).abs() < 1e-12,
        "{v:?}"
    );
    assert!(
        st.csr(Component::Gradient(1)).is_err(),
        "axis 1 does not exist in 1D"
    );
}

#[test]
fn nalgebra_views_are_the_same_numbers() {
    use mlsph::interop::{NalgebraStencil, as_arrays, build_stencil_from_points};
    use mlsph::operators::{StencilOptions, build_stencil};
    use nalgebra::Point3;
    let cloud = jittered_lattice::<3>(7, 0.25, 5);
    let pts: Vec<Point3<f64>> = cloud.points.iter().map(|&p| Point3::from(p)).collect();
    assert_eq!(as_arrays(&pts), &cloud.points[..]);
    let opts = StencilOptions::default();
    let a: MlsStencil<f64, 3, 9, Quadratic> = build_stencil_from_points(&pts, &opts).unwrap();
    let b: MlsStencil<f64, 3, 9, Quadratic> = build_stencil(&cloud.points, &opts).unwrap();
    assert_eq!(a.alpha, b.alpha);
    let u: Vec<f64> = cloud.points.iter().map(|p| Field::Poly2.value(p)).collect();
    let g = a.gradient_vectors(&u).unwrap();
    let hs = a.hessian_matrices(&u).unwrap();
    for i in [0, 100, 342] {
        let (_, ge, he) = Field::Poly2.eval(&cloud.points[i]);
        let gi = b.gradient(i, &u);
        let hi = b.hessian(i, &u).unwrap();
        for x in 0..3 {
            assert_eq!(g[i][x], gi[x]);
            // Order 2 is exact for the quadratic field: round-off ~1e-10 (h ≈ 0.23, |H| ~ 2).
            assert!((g[i][x] - ge[x]).abs() < 1e-10);
            for y in 0..3 {
                assert_eq!(hs[i][(x, y)], hi[x][y]);
                assert!((hs[i][(x, y)] - he[x][y]).abs() < 1e-9);
            }
        }
    }
}

/// With no support given, `build_stencil` takes `default_support_over_spacing(D)` times the
/// mean spacing of the bounding box: 1.6 in 2D, 1.44 in 3D (the `mlsph::operators` docs say
/// why), and the stencil built with that support given explicitly is the same.
#[test]
fn the_default_support_depends_on_the_dimension() {
    use mlsph::operators::{
        StencilOptions, build_stencil, default_support_over_spacing, mean_spacing,
    };
    /// The default stencil's support over the cloud's mean spacing, and the check that the
    /// same support given explicitly gives the same stencil.
    fn ratio<const D: usize, const N: usize>(pts: &[[f64; D]]) -> f64
    where
        Quadratic: Basis<D, N>,
    {
        let st: MlsStencil<f64, D, N, Quadratic> =
            build_stencil(pts, &StencilOptions::default()).unwrap();
        let dp = mean_spacing(pts).unwrap();
        // The same product as `build_stencil`'s, so the same bits.
        assert_eq!(st.h, default_support_over_spacing(D) * dp, "{D}D");
        let given = StencilOptions {
            support: Some(st.h),
            ..StencilOptions::default()
        };
        let again: MlsStencil<f64, D, N, Quadratic> = build_stencil(pts, &given).unwrap();
        assert_eq!(st.alpha, again.alpha, "{D}D");
        assert_eq!(st.indices, again.indices, "{D}D");
        default_support_over_spacing(D)
    }
    assert_eq!(
        ratio::<2, 5>(&jittered_lattice::<2>(20, 0.25, 3).points),
        1.6
    );
    assert_eq!(
        ratio::<3, 9>(&jittered_lattice::<3>(7, 0.25, 5).points),
        1.44
    );
}
