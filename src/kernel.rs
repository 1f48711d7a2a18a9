//! Smoothing kernels (SPH weights, also used as MLS weights).
//!
//! Every kernel has the form
//!
//! ```text
//! W(r, h) = σ_D w(q) / h^D,          q = r / h,
//! F(r, h) = (1/r) ∂W/∂r = σ_D f(q) / h^(D+2),   f(q) = w'(q) / q,
//! ```
//!
//! so that `∇_i W_ij = x_ij F_ij` with `x_ij = x_i − x_j` (the paper's Eqs. 1–2). `f` is coded
//! analytically, without a division by `q` near the origin, so `F` is finite for overlapping
//! particles. `σ_D` normalises `∫ W dV = 1` in `D = 1, 2, 3` dimensions, and the support radius is
//! [`Kernel::SUPPORT`]` · h`.
//!
//! | kernel | `w(q)` | support | `σ_1, σ_2, σ_3` |
//! |---|---|---|---|
//! | [`WendlandC2`] (the paper's ψ₃,₁) | `(1 − q/2)^4 (2q + 1)` | `2h` | `3/4, 7/(4π), 21/(16π)` |
//! | [`CubicSpline`] (Monaghan–Lattanzio) | `1 − 3q²/2 + 3q³/4` (q<1), `(2 − q)³/4` (q<2) | `2h` | `2/3, 10/(7π), 1/π` |
//! | [`WendlandC4`] (ψ₄,₂) | `(1 − q/2)^6 (35q²/12 + 3q + 1)` | `2h` | `27/32, 9/(4π), 495/(256π)` |
//! | [`QuinticSpline`] (Morris 1996) | `(3−q)⁵ − 6(2−q)⁵ + 15(1−q)⁵` (terms where positive) | `3h` | `1/120, 7/(478π), 1/(120π)` |
//!
//! The kernels are zero-sized types chosen by a generic parameter (`K: Kernel`). [`KernelKind`]
//! names one at run time (command line, configuration files); [`KernelKind::dispatch`] turns it
//! into the type parameter by calling a [`KernelVisitor`]'s `visit::<K>()`.

use crate::Real;

/// A radially symmetric smoothing kernel, as a zero-sized type chosen by a generic parameter.
pub trait Kernel: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// Name used in reports and CSV files (`wendland_c2`, ...).
    const NAME: &'static str;
    /// Support radius in units of `h`: `W(r, h) = 0` for `r ≥ SUPPORT · h`.
    const SUPPORT: f64;
    /// The dimensionless shape `w(q)` (zero for `q ≥ SUPPORT`).
    fn w<T: Real>(q: T) -> T;
    /// The dimensionless gradient factor `f(q) = w'(q)/q`, finite at `q = 0`.
    fn f<T: Real>(q: T) -> T;
    /// Normalisation `σ_D` for dimension `D ∈ {1, 2, 3}`.
    fn sigma(dim: usize) -> f64;

    /// [`w`](Self::w) for `q < SUPPORT`, without the test for the support (any value for
    /// `q ≥ SUPPORT`): for loops that select the in-support values themselves, where the test is
    /// a branch the CPU cannot predict and keeps the loop from being vector code. The same
    /// value as `w` inside the support.
    #[inline(always)]
    fn w_inside<T: Real>(q: T) -> T {
        Self::w(q)
    }
    /// [`f`](Self::f) for `q < SUPPORT`, without the test for the support (any value for
    /// `q ≥ SUPPORT`), as [`w_inside`](Self::w_inside).
    #[inline(always)]
    fn f_inside<T: Real>(q: T) -> T {
        Self::f(q)
    }

    /// `W(r, h)` in `D` dimensions.
    #[inline(always)]
    fn value<T: Real, const D: usize>(r: T, h: T) -> T {
        T::c(Self::sigma(D)) * Self::w(r / h) / h.powi(D as i32)
    }
    /// `F(r, h) = (1/r) ∂W/∂r` in `D` dimensions (finite at `r = 0`).
    #[inline(always)]
    fn grad_factor<T: Real, const D: usize>(r: T, h: T) -> T {
        T::c(Self::sigma(D)) * Self::f(r / h) / h.powi(D as i32 + 2)
    }
    /// `∇_i W_ij = x_ij F(r_ij, h)` for the offset `x_ij = x_i − x_j`.
    #[inline(always)]
    fn gradient<T: Real, const D: usize>(x_ij: &[T; D], h: T) -> [T; D] {
        let r = crate::real::dot(x_ij, x_ij).sqrt();
        let f = Self::grad_factor::<T, D>(r, h);
        let mut g = *x_ij;
        for v in &mut g {
            *v *= f;
        }
        g
    }
    /// Support radius `SUPPORT · h`.
    #[inline(always)]
    fn radius<T: Real>(h: T) -> T {
        T::c(Self::SUPPORT) * h
    }
}

fn check_dim(dim: usize) {
    assert!(
        (1..=3).contains(&dim),
        "kernel dimension must be 1, 2 or 3, got {dim}"
    );
}

/// Wendland ψ₃,₁ (C2), the paper's kernel: `w(q) = (1 − q/2)^4 (2q + 1)`, `f(q) = −5 (1 − q/2)^3`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC2;

impl Kernel for WendlandC2 {
    const NAME: &'static str = "wendland_c2";
    const SUPPORT: f64 = 2.0;
    #[inline(always)]
    fn w<T: Real>(q: T) -> T {
        if T::one() - q * T::c(0.5) <= T::zero() {
            return T::zero();
        }
        Self::w_inside(q)
    }
    #[inline(always)]
    fn f<T: Real>(q: T) -> T {
        if T::one() - q * T::c(0.5) <= T::zero() {
            return T::zero();
        }
        Self::f_inside(q)
    }
    #[inline(always)]
    fn w_inside<T: Real>(q: T) -> T {
        let t = T::one() - q * T::c(0.5);
        let t2 = t * t;
        t2 * t2 * (T::c(2.0) * q + T::one())
    }
    #[inline(always)]
    fn f_inside<T: Real>(q: T) -> T {
        let t = T::one() - q * T::c(0.5);
        T::c(-5.0) * t * t * t
    }
    fn sigma(dim: usize) -> f64 {
        check_dim(dim);
        [
            0.75,
            7.0 / (4.0 * std::f64::consts::PI),
            21.0 / (16.0 * std::f64::consts::PI),
        ][dim - 1]
    }
}

/// The cubic B-spline of Monaghan & Lattanzio (1985), support `2h`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CubicSpline;

impl Kernel for CubicSpline {
    const NAME: &'static str = "cubic_spline";
    const SUPPORT: f64 = 2.0;
    #[inline(always)]
    fn w<T: Real>(q: T) -> T {
        if q < T::one() {
            T::one() - T::c(1.5) * q * q + T::c(0.75) * q * q * q
        } else if q < T::c(2.0) {
            let t = T::c(2.0) - q;
            T::c(0.25) * t * t * t
        } else {
            T::zero()
        }
    }
    #[inline(always)]
    fn f<T: Real>(q: T) -> T {
        if q < T::one() {
            T::c(-3.0) + T::c(2.25) * q
        } else if q < T::c(2.0) {
            let t = T::c(2.0) - q;
            T::c(-0.75) * t * t / q
        } else {
            T::zero()
        }
    }
    fn sigma(dim: usize) -> f64 {
        check_dim(dim);
        let pi = std::f64::consts::PI;
        [2.0 / 3.0, 10.0 / (7.0 * pi), 1.0 / pi][dim - 1]
    }
}

/// Wendland C4 (ψ₄,₂ in Wendland's `ψ_{ℓ,k}`, `ℓ = ⌊d/2⌋ + k + 1`: positive definite up to 3D; used
/// in 1D too), support `2h`:
/// `w(q) = (1 − q/2)^6 (35q²/12 + 3q + 1)`, `f(q) = −(14/3)(1 − q/2)^5 (1 + 5q/2)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WendlandC4;

impl Kernel for WendlandC4 {
    const NAME: &'static str = "wendland_c4";
    const SUPPORT: f64 = 2.0;
    #[inline(always)]
    fn w<T: Real>(q: T) -> T {
        let t = T::one() - q * T::c(0.5);
        if t <= T::zero() {
            return T::zero();
        }
        let t3 = t * t * t;
        t3 * t3 * (T::c(35.0 / 12.0) * q * q + T::c(3.0) * q + T::one())
    }
    #[inline(always)]
    fn f<T: Real>(q: T) -> T {
        let t = T::one() - q * T::c(0.5);
        if t <= T::zero() {
            return T::zero();
        }
        let t2 = t * t;
        T::c(-14.0 / 3.0) * t2 * t2 * t * (T::one() + T::c(2.5) * q)
    }
    fn sigma(dim: usize) -> f64 {
        check_dim(dim);
        let pi = std::f64::consts::PI;
        [27.0 / 32.0, 9.0 / (4.0 * pi), 495.0 / (256.0 * pi)][dim - 1]
    }
}

/// The quintic spline of Morris (1996), support `3h`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct QuinticSpline;

impl Kernel for QuinticSpline {
    const NAME: &'static str = "quintic_spline";
    const SUPPORT: f64 = 3.0;
    #[inline(always)]
    fn w<T: Real>(q: T) -> T {
        let p5 = |a: f64| {
            let t = T::c(a) - q;
            if t > T::zero() {
                t * t * t * t * t
            } else {
                T::zero()
            }
        };
        p5(3.0) - T::c(6.0) * p5(2.0) + T::c(15.0) * p5(1.0)
    }
    #[inline(always)]
    fn f<T: Real>(q: T) -> T {
        if q < T::one() {
            // w'(q)/q expanded: the constant term of w' cancels exactly.
            T::c(-120.0) + T::c(120.0) * q * q - T::c(50.0) * q * q * q
        } else if q < T::c(3.0) {
            let p4 = |a: f64| {
                let t = T::c(a) - q;
                if t > T::zero() {
                    t * t * t * t
                } else {
                    T::zero()
                }
            };
            (T::c(-5.0) * p4(3.0) + T::c(30.0) * p4(2.0)) / q
        } else {
            T::zero()
        }
    }
    fn sigma(dim: usize) -> f64 {
        check_dim(dim);
        let pi = std::f64::consts::PI;
        [1.0 / 120.0, 7.0 / (478.0 * pi), 1.0 / (120.0 * pi)][dim - 1]
    }
}

/// A kernel chosen at run time. The names ([`KernelKind::name`]) are those of the command line
/// and, in kebab case, of serde: `wendland-c2`, `cubic-spline`, `wendland-c4`, `quintic-spline`.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// [`WendlandC2`], the paper's kernel.
    #[default]
    WendlandC2,
    /// [`CubicSpline`].
    CubicSpline,
    /// [`WendlandC4`].
    WendlandC4,
    /// [`QuinticSpline`].
    QuinticSpline,
}

impl KernelKind {
    /// Every kernel, in the order of the table in the module docs.
    pub const ALL: [KernelKind; 4] = [
        KernelKind::WendlandC2,
        KernelKind::CubicSpline,
        KernelKind::WendlandC4,
        KernelKind::QuinticSpline,
    ];

    /// Runs `visitor` with the zero-sized kernel type of this kind. This is the one place where
    /// a run-time choice of kernel becomes a type parameter; code generic over `K: Kernel`
    /// implements [`KernelVisitor`] and is monomorphised once per kernel.
    #[inline]
    pub fn dispatch<V: KernelVisitor>(self, visitor: V) -> V::Output {
        match self {
            KernelKind::WendlandC2 => visitor.visit::<WendlandC2>(),
            KernelKind::CubicSpline => visitor.visit::<CubicSpline>(),
            KernelKind::WendlandC4 => visitor.visit::<WendlandC4>(),
            KernelKind::QuinticSpline => visitor.visit::<QuinticSpline>(),
        }
    }

    /// The command-line (and serde) name: `wendland-c2`, `cubic-spline`, `wendland-c4` or
    /// `quintic-spline`.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::WendlandC2 => "wendland-c2",
            KernelKind::CubicSpline => "cubic-spline",
            KernelKind::WendlandC4 => "wendland-c4",
            KernelKind::QuinticSpline => "quintic-spline",
        }
    }

    /// Parses a command-line name ([`KernelKind::name`]); the error lists the valid names.
    pub fn parse(s: &str) -> Result<Self, String> {
        KernelKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = KernelKind::ALL.iter().map(|k| k.name()).collect();
                format!("unknown kernel '{s}': use {}", names.join(", "))
            })
    }

    /// The name in reports and CSV files, [`Kernel::NAME`] (`wendland_c2`, ...).
    pub fn report_name(self) -> &'static str {
        struct Name;
        impl KernelVisitor for Name {
            type Output = &'static str;
            fn visit<K: Kernel>(self) -> &'static str {
                K::NAME
            }
        }
        self.dispatch(Name)
    }

    /// The support radius in units of `h`, [`Kernel::SUPPORT`].
    pub fn support(self) -> f64 {
        struct Support;
        impl KernelVisitor for Support {
            type Output = f64;
            fn visit<K: Kernel>(self) -> f64 {
                K::SUPPORT
            }
        }
        self.dispatch(Support)
    }

    /// The name in prose (`Wendland C2`, `cubic spline`, ...).
    pub fn title(self) -> &'static str {
        match self {
            KernelKind::WendlandC2 => "Wendland C2",
            KernelKind::CubicSpline => "cubic spline",
            KernelKind::WendlandC4 => "Wendland C4",
            KernelKind::QuinticSpline => "quintic spline",
        }
    }
}

impl std::fmt::Display for KernelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for KernelKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        KernelKind::parse(s)
    }
}

/// Code generic over the kernel type, to run for a [`KernelKind`] chosen at run time with
/// [`KernelKind::dispatch`]: the visitor carries the arguments, `visit::<K>()` does the work.
///
/// ```
/// use mlsph::kernel::{Kernel, KernelKind, KernelVisitor};
///
/// struct Support;
/// impl KernelVisitor for Support {
///     type Output = f64;
///     fn visit<K: Kernel>(self) -> f64 {
///         K::SUPPORT
///     }
/// }
/// assert_eq!(KernelKind::QuinticSpline.dispatch(Support), 3.0);
/// ```
pub trait KernelVisitor {
    /// What the visit returns.
    type Output;
    /// Runs the generic code with the kernel `K`.
    fn visit<K: Kernel>(self) -> Self::Output;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wendland_2d_values_match_equations_md() {
        let h = 0.02_f64;
        let w0 = WendlandC2::value::<f64, 2>(0.0, h);
        assert!((w0 - 7.0 / (4.0 * std::f64::consts::PI * h * h)).abs() < 1e-9 * w0);
        let r = 0.013;
        let q = r / h;
        let want = -(35.0 / (4.0 * std::f64::consts::PI * h.powi(4))) * (1.0 - q / 2.0).powi(3);
        let got = WendlandC2::grad_factor::<f64, 2>(r, h);
        assert!((got - want).abs() < 1e-12 * want.abs());
    }
}
