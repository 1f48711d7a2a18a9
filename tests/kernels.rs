//! Kernel normalisation and gradient factors.

use mlsph::kernel::{
    CubicSpline, Kernel, KernelKind, KernelVisitor, QuinticSpline, WendlandC2, WendlandC4,
};

/// `∫ W dV` by composite Gauss–Legendre (5 points per panel) in the radial coordinate, with the
/// panels aligned to the kernels' breakpoints (q = 1, 2, 3) so the piecewise polynomials are
/// integrated exactly up to rounding.
fn integral<K: Kernel, const D: usize>(h: f64) -> f64 {
    let nodes = [
        (0.0, 128.0 / 225.0),
        (-0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (0.538_469_310_105_683, 0.478_628_670_499_366_5),
        (-0.906_179_845_938_664, 0.236_926_885_056_189_1),
        (0.906_179_845_938_664, 0.236_926_885_056_189_1),
    ];
    let radius = K::SUPPORT * h;
    let panels = 3000;
    let dr = radius / panels as f64;
    let shell = |r: f64| match D {
        1 => 2.0,
        2 => 2.0 * std::f64::consts::PI * r,
        _ => 4.0 * std::f64::consts::PI * r * r,
    };
    let mut s = 0.0;
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * dr;
        for (x, w) in nodes {
            let r = mid + 0.5 * dr * x;
            s += 0.5 * dr * w * shell(r) * K::value::<f64, D>(r, h);
        }
    }
    s
}

fn check_kernel<K: Kernel>() {
    for h in [0.02, 1.0, 3.7] {
        let i1 = integral::<K, 1>(h);
        let i2 = integral::<K, 2>(h);
        let i3 = integral::<K, 3>(h);
        // Tolerance 1e-6 (the issue's): the quadrature itself is accurate to ~1e-12 here.
        for (d, i) in [(1, i1), (2, i2), (3, i3)] {
            assert!(
                (i - 1.0).abs() < 1e-6,
                "{}: ∫W dV in {d}D = {i} (h = {h})",
                K::NAME
            );
        }
        // Zero at and beyond the support radius.
        assert_eq!(K::value::<f64, 2>(K::SUPPORT * h, h), 0.0);
        assert_eq!(K::grad_factor::<f64, 2>(K::SUPPORT * h * 1.01, h), 0.0);
    }
}

#[test]
fn kernels_are_normalised_in_1d_2d_3d() {
    check_kernel::<WendlandC2>();
    check_kernel::<CubicSpline>();
    check_kernel::<WendlandC4>();
    check_kernel::<QuinticSpline>();
}

fn check_gradient_factor<K: Kernel>() {
    let h = 0.7;
    // F = (1/r) dW/dr against a central difference (step 1e-6 h: truncation ~1e-12,
    // cancellation ~1e-10 relative); tolerance 1e-6 relative to max |F|.
    let fmax = K::grad_factor::<f64, 2>(0.0, h).abs();
    let n = 97;
    for k in 1..n {
        let r = K::SUPPORT * h * k as f64 / n as f64;
        let e = 1e-6 * h;
        let dw = (K::value::<f64, 2>(r + e, h) - K::value::<f64, 2>(r - e, h)) / (2.0 * e);
        let f = K::grad_factor::<f64, 2>(r, h);
        assert!(
            (f - dw / r).abs() < 1e-6 * fmax,
            "{}: F({r}) = {f}, finite difference {}",
            K::NAME,
            dw / r
        );
    }
    // Finite and negative at r = 0 (overlapping particles), in every dimension.
    for f in [
        K::grad_factor::<f64, 1>(0.0, h),
        K::grad_factor::<f64, 2>(0.0, h),
        K::grad_factor::<f64, 3>(0.0, h),
    ] {
        assert!(f.is_finite() && f < 0.0, "{}: F(0) = {f}", K::NAME);
    }
    // The limit r → 0 of (1/r) dW/dr matches F(0).
    let r = 1e-4 * h;
    let e = 1e-7 * h;
    let dw = (K::value::<f64, 2>(r + e, h) - K::value::<f64, 2>(r - e, h)) / (2.0 * e);
    assert!((dw / r - K::grad_factor::<f64, 2>(0.0, h)).abs() < 1e-3 * fmax);
}

#[test]
fn gradient_factor_matches_finite_differences() {
    check_gradient_factor::<WendlandC2>();
    check_gradient_factor::<CubicSpline>();
    check_gradient_factor::<WendlandC4>();
    check_gradient_factor::<QuinticSpline>();
}

/// `w_inside` and `f_inside` give the same bits as `w` and `f` everywhere inside the support,
/// in f64 and f32 (they only drop the support test), on 20 001 points of `[0, SUPPORT)` and the
/// largest `q` below it.
fn check_inside<K: Kernel>() {
    fn same<K: Kernel, T: mlsph::Real>(q: T) {
        // f32 → f64 is exact and keeps the sign of zero: equal f64 bits, equal T bits.
        let bits = |x: T| x.f64().to_bits();
        assert_eq!(bits(K::w_inside(q)), bits(K::w(q)), "{} w({q})", K::NAME);
        assert_eq!(bits(K::f_inside(q)), bits(K::f(q)), "{} f({q})", K::NAME);
    }
    let top = K::SUPPORT;
    let qs = (0..20_001)
        .map(|k| top * k as f64 / 20_001.0)
        .chain([f64::from_bits(top.to_bits() - 1)]);
    for q in qs {
        same::<K, f64>(q);
        if ((q as f32) as f64) < top {
            same::<K, f32>(q as f32);
        }
    }
}

#[test]
fn inside_support_shapes_equal_the_tested_ones() {
    check_inside::<WendlandC2>();
    check_inside::<CubicSpline>();
    check_inside::<WendlandC4>();
    check_inside::<QuinticSpline>();
}

#[test]
fn f32_kernels_match_f64() {
    let h = 0.02;
    for k in 0..50 {
        let r = 0.04 * k as f64 / 50.0;
        let w64 = WendlandC2::value::<f64, 2>(r, h);
        let w32 = WendlandC2::value::<f32, 2>(r as f32, h as f32) as f64;
        assert!((w64 - w32).abs() <= 1e-6 * WendlandC2::value::<f64, 2>(0.0, h));
    }
}

/// What `visit::<K>()` saw: the type's name and support.
struct Seen;

impl KernelVisitor for Seen {
    type Output = (&'static str, f64);
    fn visit<K: Kernel>(self) -> (&'static str, f64) {
        (K::NAME, K::SUPPORT)
    }
}

#[test]
fn kernel_kind_names_parse_serde_and_dispatch() {
    // Each kind dispatches to its own type.
    let types = [
        (WendlandC2::NAME, WendlandC2::SUPPORT),
        (CubicSpline::NAME, CubicSpline::SUPPORT),
        (WendlandC4::NAME, WendlandC4::SUPPORT),
        (QuinticSpline::NAME, QuinticSpline::SUPPORT),
    ];
    for (k, t) in KernelKind::ALL.into_iter().zip(types) {
        assert_eq!(k.dispatch(Seen), t);
        assert_eq!((k.report_name(), k.support()), t);
        // name/parse round trip, and the serde name is the command-line name.
        assert_eq!(KernelKind::parse(k.name()), Ok(k));
        assert_eq!(k.name().parse::<KernelKind>(), Ok(k));
        let json = serde_json::to_string(&k).unwrap();
        assert_eq!(json, format!("\"{}\"", k.name()));
        assert_eq!(serde_json::from_str::<KernelKind>(&json).unwrap(), k);
    }
    assert_eq!(KernelKind::default(), KernelKind::WendlandC2);
    assert_eq!(KernelKind::WendlandC2.name(), "wendland-c2");
    // A bad name is an error that lists every valid name.
    let err = KernelKind::parse("gaussian").unwrap_err();
    assert!(err.contains("'gaussian'"), "{err}");
    for k in KernelKind::ALL {
        assert!(err.contains(k.name()), "{err}");
    }
    assert!(serde_json::from_str::<KernelKind>("\"wendland_c2\"").is_err());
}
