//! The implicit Poisson solve: its error converges with h at the rate theory allows, and bad
//! problems fail with errors that say what to change.
//!
//! Theory (module docs of `mlsph::poisson`): the order-2 MLS Laplacian is O(h) on irregular
//! points, so a stable discretisation converges at least at rate 1; the measured rates are
//! higher (2D ≈ 2.1 interior, ≈ 2.9 boundary over n = 20–160, `cargo run --release --example
//! poisson`), because the irregular O(h) terms cancel in the solve. In 3D the coarse levels are
//! pre-asymptotic: the interior error grows from n = 8 to 10 (the interior region, farther than
//! 2 h_mls = 3.2 Δp from the boundary, is a few cells wide) and the local rate climbs from 1.2
//! (n = 12→16) to 1.9 (n = 20→24). The tests assert the theoretical floor with a margin, 0.9,
//! over three resolutions (2D n = 20, 40, 80; 3D n = 12, 16, 20), and that the error is small
//! in absolute terms at the finest one.

use mlsph::cloud::Field;
use mlsph::convergence::fit_rate;
use mlsph::operators::StencilOptions;
use mlsph::poisson::{
    ManufacturedResult, PoissonError, PoissonOptions, manufactured_dyn, solve_dirichlet,
    unit_box_cloud,
};

fn levels(dim: usize, ns: &[usize]) -> Vec<ManufacturedResult> {
    ns.iter()
        .map(|&n| {
            manufactured_dyn(
                dim,
                n,
                2011,
                Field::Trig,
                1.6,
                &StencilOptions::default(),
                &PoissonOptions::default(),
            )
            .unwrap_or_else(|e| panic!("{dim}D n={n}: {e}"))
        })
        .collect()
}

fn rate(rows: &[ManufacturedResult], f: fn(&ManufacturedResult) -> f64) -> f64 {
    let (r, k) = fit_rate(&rows.iter().map(|r| (r.h, f(r))).collect::<Vec<_>>());
    assert_eq!(k, rows.len(), "every level has a finite, positive error");
    r
}

#[test]
fn poisson_2d_converges() {
    let rows = levels(2, &[20, 40, 80]);
    let (ri, rb) = (
        rate(&rows, |r| r.err_l2_interior),
        rate(&rows, |r| r.err_l2_boundary),
    );
    assert!(ri >= 0.9, "2D interior rate {ri}");
    assert!(rb >= 0.9, "2D boundary rate {rb}");
    let last = rows.last().unwrap();
    // |u| ≤ 1; at n = 80 the measured RMS error is 1.3e-4 (interior).
    assert!(
        last.err_l2_interior < 1e-3 && last.err_linf_interior < 1e-2,
        "{last:?}"
    );
    // κ₁ of a discrete Laplacian grows like h⁻²; solved to round-off.
    assert!(
        last.condition > 1e2 && last.condition < 1e6,
        "κ₁ = {}",
        last.condition
    );
    assert!(last.residual < 1e-10, "residual {}", last.residual);
}

#[test]
fn poisson_3d_converges() {
    let rows = levels(3, &[12, 16, 20]);
    for r in &rows {
        assert!(r.interior > 0, "n = {} has no interior unknowns", r.n);
    }
    let (ri, rb) = (
        rate(&rows, |r| r.err_l2_interior),
        rate(&rows, |r| r.err_l2_boundary),
    );
    assert!(ri >= 0.9, "3D interior rate {ri}");
    assert!(rb >= 0.9, "3D boundary rate {rb}");
}

#[test]
fn quadratic_solutions_are_exact() {
    // The order-2 Laplacian is exact for quadratics, so the discrete solution is the exact one
    // up to round-off: κ₁ ε_M |u| ≈ 1e3 · 2e-16 — we allow 1e-10.
    for dim in [2, 3] {
        let n = if dim == 2 { 24 } else { 8 };
        let r = manufactured_dyn(
            dim,
            n,
            7,
            Field::Poly2,
            1.6,
            &StencilOptions::default(),
            &PoissonOptions::default(),
        )
        .unwrap();
        assert!(r.err_linf_boundary < 1e-10, "{dim}D {r:?}");
        if r.interior > 0 {
            assert!(r.err_linf_interior < 1e-10, "{dim}D {r:?}");
        }
    }
}

#[test]
fn bad_problems_fail_clearly() {
    let e = manufactured_dyn(
        2,
        20,
        1,
        Field::Trig,
        1.6,
        &StencilOptions::default(),
        &PoissonOptions {
            max_condition: 10.0,
        },
    )
    .unwrap_err();
    assert!(matches!(e, PoissonError::IllConditioned { .. }), "{e}");
    assert!(
        e.to_string().contains("badly conditioned") && e.to_string().contains("max_condition"),
        "{e}"
    );

    let (pts, bnd, dp) = unit_box_cloud::<2>(10, 1);
    let opts = StencilOptions {
        support: Some(1.6 * dp),
        ..Default::default()
    };
    let st: mlsph::mls::MlsStencil<f64, 2, 5, mlsph::basis::Quadratic> =
        mlsph::operators::build_stencil(&pts, &opts).unwrap();
    let z = vec![0.0; pts.len()];
    let e = solve_dirichlet(&st, &bnd[1..], &z, &z, &PoissonOptions::default()).unwrap_err();
    assert!(e.to_string().contains("one per point"), "{e}");
    let none = vec![false; pts.len()];
    let e = solve_dirichlet(&st, &none, &z, &z, &PoissonOptions::default()).unwrap_err();
    assert!(e.to_string().contains("Dirichlet"), "{e}");
    // A support too small for some neighbourhood: the stencil error names the point.
    let e = manufactured_dyn(
        2,
        10,
        1,
        Field::Trig,
        0.3,
        &StencilOptions::default(),
        &PoissonOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("particle"), "{e}");
}
