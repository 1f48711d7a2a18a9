//! The scalar type: `f32` or `f64`.

use num_traits::{Float, FloatConst};
use std::fmt::{Debug, Display};
use std::iter::Sum;

/// A floating-point scalar the numerics are generic over (`f32` for the GPU and the ε study,
/// `f64` for reference computations).
pub trait Real:
    Float
    + FloatConst
    + Default
    + Debug
    + Display
    + Sum
    + Send
    + Sync
    + std::ops::AddAssign
    + std::ops::SubAssign
    + std::ops::MulAssign
    + std::ops::DivAssign
    + 'static
{
    /// Machine epsilon `ε_M` (the gap between 1 and the next representable number).
    const MACHINE_EPSILON: Self;
    /// A short name, `"f32"` or `"f64"`, used in reports.
    const NAME: &'static str;
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn c(x: f64) -> Self;
    /// Converts to `f64` (exact).
    fn f64(self) -> f64;
}

impl Real for f64 {
    const MACHINE_EPSILON: Self = f64::EPSILON;
    const NAME: &'static str = "f64";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self
    }
}

impl Real for f32 {
    const MACHINE_EPSILON: Self = f32::EPSILON;
    const NAME: &'static str = "f32";
    #[inline(always)]
    fn c(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn f64(self) -> f64 {
        self as f64
    }
}

/// `[f(0), …, f(D − 1)]`, as `std::array::from_fn` builds it, but always inlined: the closure
/// of `from_fn` is not always inlined into the hot loops (seen in profiles as a call per
/// element), this one is. `D ≥ 1` (`f(0)` is always called).
#[inline(always)]
pub fn arr<X: Copy, const D: usize>(mut f: impl FnMut(usize) -> X) -> [X; D] {
    let mut a = [f(0); D];
    for (k, e) in a.iter_mut().enumerate().skip(1) {
        *e = f(k);
    }
    a
}

/// Squared Euclidean distance between two points.
#[inline(always)]
pub fn dist2<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = T::zero();
    for k in 0..D {
        let d = a[k] - b[k];
        s += d * d;
    }
    s
}

/// `a − b`, componentwise.
#[inline(always)]
pub fn sub<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> [T; D] {
    let mut o = [T::zero(); D];
    for k in 0..D {
        o[k] = a[k] - b[k];
    }
    o
}

/// The dot product `a · b`.
#[inline(always)]
pub fn dot<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = T::zero();
    for k in 0..D {
        s += a[k] * b[k];
    }
    s
}
