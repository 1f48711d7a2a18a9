//! [nalgebra](https://nalgebra.org) at the API's edges (feature `nalgebra`, on by default), for
//! codes such as rapier or salva that hold their particles as `Point<T, D>` or `SVector<T, D>`.
//!
//! The numerics keep their `[T; D]` arrays (as fast as they are today); nalgebra types are
//! converted where they enter and leave:
//!
//! - [`as_arrays`] and [`vectors_as_arrays`] view `&[Point<T, D>]` / `&[SVector<T, D>]` as
//!   `&[[T; D]]` without copying (the layouts are identical; the cast is checked by
//!   `bytemuck`). Single values convert with nalgebra's own `From`/`Into`:
//!   `Point::from([x, y])`, `<[f64; 2]>::from(p)`, `SVector::from([x, y])`.
//! - [`build_stencil_from_points`] is [`build_stencil`] for nalgebra points.
//! - [`NalgebraStencil`] gives gradients as `SVector<T, D>` and Hessians as `SMatrix<T, D, D>`,
//!   per point and for a whole field.
//!
//! ```
//! use mlsph::basis::Quadratic;
//! use mlsph::interop::{NalgebraStencil, build_stencil_from_points};
//! use mlsph::mls::MlsStencil;
//! use mlsph::operators::StencilOptions;
//! use nalgebra::Point2;
//! let pts: Vec<Point2<f64>> =
//!     (0..400).map(|k| Point2::new((k % 20) as f64 * 0.05, (k / 20) as f64 * 0.05)).collect();
//! let st: MlsStencil<f64, 2, 5, Quadratic> =
//!     build_stencil_from_points(&pts, &StencilOptions::default()).unwrap();
//! let u: Vec<f64> = pts.iter().map(|p| p.x * p.x).collect();
//! let h = st.hessian_matrix(0, &u).unwrap(); // a corner: one-sided, still exact
//! assert!((h[(0, 0)] - 2.0).abs() < 1e-8 && h[(0, 1)].abs() < 1e-8);
//! ```

use crate::Real;
use crate::basis::Basis;
use crate::mls::{MlsStencil, StencilError};
use crate::operators::{StencilOptions, build_stencil};
use bytemuck::Pod;
use nalgebra::{Point, SMatrix, SVector};

/// `&[Point<T, D>]` as `&[[T; D]]`, without copying.
pub fn as_arrays<T: Real + Pod, const D: usize>(points: &[Point<T, D>]) -> &[[T; D]] {
    bytemuck::cast_slice(points)
}

/// `&[SVector<T, D>]` as `&[[T; D]]`, without copying.
pub fn vectors_as_arrays<T: Real + Pod, const D: usize>(v: &[SVector<T, D>]) -> &[[T; D]] {
    bytemuck::cast_slice(v)
}

/// `&[[T; D]]` as `&[SVector<T, D>]`, without copying (for results such as
/// [`MlsStencil::gradient_field`]).
pub fn arrays_as_vectors<T: Real + Pod, const D: usize>(v: &[[T; D]]) -> &[SVector<T, D>] {
    bytemuck::cast_slice(v)
}

/// [`build_stencil`] for a cloud of nalgebra points.
pub fn build_stencil_from_points<T, const D: usize, const N: usize, B>(
    points: &[Point<T, D>],
    opts: &StencilOptions,
) -> Result<MlsStencil<T, D, N, B>, StencilError>
where
    T: Real + Pod,
    B: Basis<D, N>,
{
    build_stencil(as_arrays(points), opts)
}

/// Gradients and Hessians of an [`MlsStencil`] as nalgebra vectors and matrices.
pub trait NalgebraStencil<T: Real, const D: usize> {
    /// The gradient at centre `i` as a column vector.
    fn gradient_vector(&self, i: usize, u: &[T]) -> SVector<T, D>;
    /// The Hessian at centre `i` (`None` for an order-1 basis).
    fn hessian_matrix(&self, i: usize, u: &[T]) -> Option<SMatrix<T, D, D>>;
    /// The gradient at every centre (in parallel).
    fn gradient_vectors(&self, u: &[T]) -> Result<Vec<SVector<T, D>>, StencilError>;
    /// The Hessian at every centre (in parallel; order 2 only).
    fn hessian_matrices(&self, u: &[T]) -> Result<Vec<SMatrix<T, D, D>>, StencilError>;
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>> NalgebraStencil<T, D>
    for MlsStencil<T, D, N, B>
{
    fn gradient_vector(&self, i: usize, u: &[T]) -> SVector<T, D> {
        SVector::from(self.gradient(i, u))
    }
    fn hessian_matrix(&self, i: usize, u: &[T]) -> Option<SMatrix<T, D, D>> {
        self.hessian(i, u).map(|h| SMatrix::from_fn(|a, b| h[a][b]))
    }
    fn gradient_vectors(&self, u: &[T]) -> Result<Vec<SVector<T, D>>, StencilError> {
        Ok(self
            .gradient_field(u)?
            .into_iter()
            .map(SVector::from)
            .collect())
    }
    fn hessian_matrices(&self, u: &[T]) -> Result<Vec<SMatrix<T, D, D>>, StencilError> {
        Ok(self
            .hessian_field(u)?
            .into_iter()
            .map(|h| SMatrix::from_fn(|a, b| h[a][b]))
            .collect())
    }
}
