//! Polynomial bases: the paper's "extended vectors" `p(x)` (Eqs. 9, 16) and the affine basis of the
//! first-order kernel correction (Eq. 7).
//!
//! A basis is a zero-sized type implementing [`Basis<D, N>`]: `D` is the space dimension and `N`
//! the number of components. Stable Rust cannot compute `N` from `D`, so it is a second const
//! parameter, fixed by the implementations below and inferred by the compiler at call sites
//! (`mls::gradient_stencil::<2, _, Quadratic, ...>`).
//!
//! | basis | `p(x)` | `N` for D = 1, 2, 3 | component `k` ↔ |
//! |---|---|---|---|
//! | [`Linear`] | `(x_1, …, x_D)` | 1, 2, 3 | `∂u/∂x_k` |
//! | [`Quadratic`] | `(x_1…x_D, x_a x_b/(1+δ_ab), a ≤ b)` | 2, 5, 9 | first, then second derivatives |
//! | [`Affine`] | `(1, x_1, …, x_D)` | 2, 3, 4 | value, then first derivatives |
//!
//! In 2D the quadratic basis is `(x, y, x²/2, xy, y²/2)`, so the least-squares unknowns are
//! `(u_x, u_y, u_xx, u_xy, u_yy)`; the Laplacian (Eq. 17) is the sum of components 2 and 4
//! (0-based). In 3D the second-order part is ordered `xx, xy, xz, yy, yz, zz`.

use crate::Real;

/// A polynomial basis of `N` components in `D` dimensions.
pub trait Basis<const D: usize, const N: usize>:
    Copy + Default + Send + Sync + std::fmt::Debug + 'static
{
    /// Name used in reports.
    const NAME: &'static str;
    /// Highest polynomial degree (1 or 2): the order of consistency.
    const ORDER: usize;
    /// `p(x)` for an offset `x` (neighbour minus centre).
    fn eval<T: Real>(x: &[T; D]) -> [T; N];
    /// The derivative that component `k` of the solution vector estimates, as exponents
    /// `(α_1, …, α_D)` of `∂^α u`. The total degree `|α|` is also the power of `h` by which a
    /// component is rescaled when offsets are scaled by `h`.
    fn multi_index(k: usize) -> [usize; D];
    /// Degree `|α|` of component `k`.
    #[inline(always)]
    fn degree(k: usize) -> usize {
        Self::multi_index(k).iter().sum()
    }
    /// Index of the component holding `∂u/∂x_a`, if the basis has it.
    #[inline(always)]
    fn gradient_index(a: usize) -> Option<usize> {
        let mut want = [0usize; D];
        want[a] = 1;
        (0..N).find(|&k| Self::multi_index(k) == want)
    }
    /// Index of the component holding `∂²u/∂x_a∂x_b`, if the basis has it.
    #[inline(always)]
    fn hessian_index(a: usize, b: usize) -> Option<usize> {
        let mut want = [0usize; D];
        want[a] += 1;
        want[b] += 1;
        (0..N).find(|&k| Self::multi_index(k) == want)
    }
}

/// Order-1 MLS basis `p(x) = x` (Eqs. 9–10).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Linear;

impl<const D: usize> Basis<D, D> for Linear {
    const NAME: &'static str = "linear";
    const ORDER: usize = 1;
    #[inline(always)]
    fn eval<T: Real>(x: &[T; D]) -> [T; D] {
        *x
    }
    #[inline(always)]
    fn multi_index(k: usize) -> [usize; D] {
        let mut a = [0; D];
        a[k] = 1;
        a
    }
}

/// Order-2 MLS basis (Eq. 16): `p(x) = (x_1…x_D, x_a x_b / (1 + δ_ab) for a ≤ b)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Quadratic;

/// Second-order pairs `(a, b)`, `a ≤ b`, in component order, for D = 3 (prefixes serve D = 1, 2
/// only through the explicit impls below).
const PAIRS_2D: [(usize, usize); 3] = [(0, 0), (0, 1), (1, 1)];
const PAIRS_3D: [(usize, usize); 6] = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];

#[inline(always)]
fn quad_multi_index<const D: usize>(k: usize, pairs: &[(usize, usize)]) -> [usize; D] {
    let mut a = [0; D];
    if k < D {
        a[k] = 1;
    } else {
        let (p, q) = pairs[k - D];
        a[p] += 1;
        a[q] += 1;
    }
    a
}

impl Basis<1, 2> for Quadratic {
    const NAME: &'static str = "quadratic";
    const ORDER: usize = 2;
    #[inline(always)]
    fn eval<T: Real>(x: &[T; 1]) -> [T; 2] {
        [x[0], T::c(0.5) * x[0] * x[0]]
    }
    #[inline(always)]
    fn multi_index(k: usize) -> [usize; 1] {
        quad_multi_index::<1>(k, &[(0, 0)])
    }
}

impl Basis<2, 5> for Quadratic {
    const NAME: &'static str = "quadratic";
    const ORDER: usize = 2;
    #[inline(always)]
    fn eval<T: Real>(x: &[T; 2]) -> [T; 5] {
        let half = T::c(0.5);
        [
            x[0],
            x[1],
            half * x[0] * x[0],
            x[0] * x[1],
            half * x[1] * x[1],
        ]
    }
    #[inline(always)]
    fn multi_index(k: usize) -> [usize; 2] {
        quad_multi_index::<2>(k, &PAIRS_2D)
    }
}

impl Basis<3, 9> for Quadratic {
    const NAME: &'static str = "quadratic";
    const ORDER: usize = 2;
    #[inline(always)]
    fn eval<T: Real>(x: &[T; 3]) -> [T; 9] {
        let half = T::c(0.5);
        [
            x[0],
            x[1],
            x[2],
            half * x[0] * x[0],
            x[0] * x[1],
            x[0] * x[2],
            half * x[1] * x[1],
            x[1] * x[2],
            half * x[2] * x[2],
        ]
    }
    #[inline(always)]
    fn multi_index(k: usize) -> [usize; 3] {
        quad_multi_index::<3>(k, &PAIRS_3D)
    }
}

/// The affine basis `q(x) = (1, x)` of the first-order kernel correction (Eq. 7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Affine;

macro_rules! affine_impl {
    ($d:literal, $n:literal) => {
        impl Basis<$d, $n> for Affine {
            const NAME: &'static str = "affine";
            const ORDER: usize = 1;
            #[inline(always)]
            fn eval<T: Real>(x: &[T; $d]) -> [T; $n] {
                let mut p = [T::one(); $n];
                p[1..].copy_from_slice(x);
                p
            }
            #[inline(always)]
            fn multi_index(k: usize) -> [usize; $d] {
                let mut a = [0; $d];
                if k > 0 {
                    a[k - 1] = 1;
                }
                a
            }
        }
    };
}
affine_impl!(1, 2);
affine_impl!(2, 3);
affine_impl!(3, 4);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn index_maps() {
        assert_eq!(<Quadratic as Basis<2, 5>>::hessian_index(0, 0), Some(2));
        assert_eq!(<Quadratic as Basis<2, 5>>::hessian_index(1, 0), Some(3));
        assert_eq!(<Quadratic as Basis<2, 5>>::hessian_index(1, 1), Some(4));
        assert_eq!(<Quadratic as Basis<3, 9>>::hessian_index(2, 2), Some(8));
        assert_eq!(<Quadratic as Basis<3, 9>>::hessian_index(1, 2), Some(7));
        assert_eq!(<Linear as Basis<3, 3>>::gradient_index(2), Some(2));
        assert_eq!(<Linear as Basis<3, 3>>::hessian_index(0, 0), None);
        assert_eq!(<Affine as Basis<2, 3>>::gradient_index(1), Some(2));
        assert_eq!(<Affine as Basis<2, 3>>::degree(0), 0);
        // Every quadratic component is a monomial x^α/α!, so the Taylor coefficient is ∂^α u.
        let x = [0.3f64, -0.7, 1.1];
        let p = <Quadratic as Basis<3, 9>>::eval(&x);
        for (k, pk) in p.iter().enumerate() {
            let a = <Quadratic as Basis<3, 9>>::multi_index(k);
            let mut mono = 1.0;
            let mut fact = 1.0;
            for d in 0..3 {
                mono *= x[d].powi(a[d] as i32);
                fact *= (1..=a[d]).product::<usize>() as f64;
            }
            assert!((pk - mono / fact).abs() < 1e-15);
        }
    }
}
