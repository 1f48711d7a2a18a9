//! Python bindings of mlsph: `mlsph.stencil(points, ...)` builds the order-1 or order-2 MLS
//! stencil of a scattered cloud (through `mlsph::operators::build_stencil`, the same code a
//! Rust caller runs) and returns a `Stencil` with `gradient`, `laplacian`, `hessian`,
//! `divergence`, `csr` and `to_scipy`.
//!
//! Every numerical call releases the GIL and runs in parallel on rayon's pool; the crate's
//! errors become `mlsph.StencilError` (a `ValueError`) carrying the crate's message, which names
//! the point for a singular neighbourhood.

use mlsph::basis::{Basis, Linear, Quadratic};
use mlsph::kernel::KernelKind;
use mlsph::mls::{MlsStencil, StencilError as RsError};
use mlsph::operators::{Component, Csr, StencilOptions, build_stencil};
use mlsph::solve::{Epsilon, SolverKind};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods,
};
use pyo3::create_exception;
use pyo3::exceptions::{PyImportError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

create_exception!(
    mlsph,
    StencilError,
    PyValueError,
    "A stencil could not be built or applied; the message says what to change."
);

fn err(e: RsError) -> PyErr {
    StencilError::new_err(e.to_string())
}

/// A stencil of one of the six (dimension, order) kinds.
enum Inner {
    L1(MlsStencil<f64, 1, 1, Linear>),
    L2(MlsStencil<f64, 2, 2, Linear>),
    L3(MlsStencil<f64, 3, 3, Linear>),
    Q1(MlsStencil<f64, 1, 2, Quadratic>),
    Q2(MlsStencil<f64, 2, 5, Quadratic>),
    Q3(MlsStencil<f64, 3, 9, Quadratic>),
}

/// Runs `$body` with `$s` bound to the stencil of any kind.
macro_rules! with_stencil {
    ($inner:expr, $s:ident => $body:expr) => {
        match $inner {
            Inner::L1($s) => $body,
            Inner::L2($s) => $body,
            Inner::L3($s) => $body,
            Inner::Q1($s) => $body,
            Inner::Q2($s) => $body,
            Inner::Q3($s) => $body,
        }
    };
}

/// The gradient of a stencil of any kind as an `(n, D)` row-major array.
fn gradient_of<const D: usize, const N: usize, B: Basis<D, N>>(
    s: &MlsStencil<f64, D, N, B>,
    u: &[f64],
) -> Result<(Vec<f64>, usize), RsError> {
    let g = s.gradient_field(u)?;
    Ok((g.into_iter().flatten().collect(), D))
}

/// The Hessian of a stencil of any kind as an `(n, D, D)` row-major array.
fn hessian_of<const D: usize, const N: usize, B: Basis<D, N>>(
    s: &MlsStencil<f64, D, N, B>,
    u: &[f64],
) -> Result<(Vec<f64>, usize), RsError> {
    let h = s.hessian_field(u)?;
    Ok((h.into_iter().flatten().flatten().collect(), D))
}

/// The divergence of an `(n, D)` vector field.
fn divergence_of<const D: usize, const N: usize, B: Basis<D, N>>(
    s: &MlsStencil<f64, D, N, B>,
    v: &[f64],
) -> Result<Vec<f64>, RsError> {
    let vv: Vec<[f64; D]> = v
        .chunks_exact(D)
        .map(|c| std::array::from_fn(|d| c[d]))
        .collect();
    s.divergence_field(&vv)
}

/// The MLS stencil of a point cloud (see `mlsph.stencil`).
#[pyclass(module = "mlsph", frozen)]
struct Stencil {
    inner: Inner,
    dim: usize,
    order: usize,
    support: f64,
}

/// Converts anything array-like to a C-contiguous float64 numpy array.
fn as_f64_array<'py>(
    py: Python<'py>,
    x: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let np = py.import("numpy")?;
    let kwargs = pyo3::types::PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let a = np.call_method("ascontiguousarray", (x,), Some(&kwargs))?;
    Ok(a.cast_into::<PyArrayDyn<f64>>()?)
}

/// Parses a component name for `csr` / `to_scipy`.
fn component(name: &str, dim: usize) -> PyResult<Component> {
    let axis = |c: char| "xyz"[..dim].find(c);
    let bad = || {
        PyValueError::new_err(format!(
            "unknown component '{name}': use 'x'..'{}' (gradient), two axes such as 'xy' \
             (Hessian), 'laplacian' or 'divergence'",
            &"xyz"[dim - 1..dim]
        ))
    };
    match name {
        "laplacian" => Ok(Component::Laplacian),
        "divergence" => Ok(Component::Divergence),
        _ => {
            let cs: Vec<char> = name.chars().collect();
            match cs.as_slice() {
                [a] => Ok(Component::Gradient(axis(*a).ok_or_else(bad)?)),
                [a, b] => Ok(Component::Hessian(
                    axis(*a).ok_or_else(bad)?,
                    axis(*b).ok_or_else(bad)?,
                )),
                _ => Err(bad()),
            }
        }
    }
}

impl Stencil {
    fn n(&self) -> usize {
        with_stencil!(&self.inner, s => s.len())
    }

    /// A scalar field as a slice of `n` values, with an error naming the expected shape.
    fn field<'py>(&self, py: Python<'py>, u: &Bound<'py, PyAny>) -> PyResult<Vec<f64>> {
        let a = as_f64_array(py, u)?;
        let n = self.n();
        if a.shape() != [n] {
            return Err(PyValueError::new_err(format!(
                "u has shape {:?}; give one value per point, shape ({n},)",
                a.shape()
            )));
        }
        Ok(a.readonly().as_slice()?.to_vec())
    }

    fn csr_of(&self, py: Python<'_>, name: &str) -> PyResult<Csr<f64>> {
        let c = component(name, self.dim)?;
        py.detach(|| with_stencil!(&self.inner, s => s.csr(c)))
            .map_err(err)
    }
}

#[pymethods]
impl Stencil {
    /// Number of points.
    #[getter]
    fn n_points(&self) -> usize {
        self.n()
    }

    /// Space dimension (1, 2 or 3).
    #[getter]
    fn dim(&self) -> usize {
        self.dim
    }

    /// Order of the basis (1 or 2).
    #[getter]
    fn order(&self) -> usize {
        self.order
    }

    /// The MLS support length h_mls (the kernel reaches 2 h_mls for Wendland C2).
    #[getter]
    fn support(&self) -> f64 {
        self.support
    }

    /// How many points the 'auto' solver took to the pseudo-inverse (their matrices were
    /// singular for LDLᵀ): their derivatives are least-norm answers, not fits.
    #[getter]
    fn fallbacks(&self) -> usize {
        with_stencil!(&self.inner, s => s.fallbacks)
    }

    /// The points whose default support could not fit the basis (LDLᵀ failed, or no more
    /// neighbours than basis terms) and were given a larger one of their own, as a list of
    /// (point, support) in point order; empty when the support was given, with the 'jacobi'
    /// solver, or when more than 16 plus 1 % of the points would need it (the cloud as a whole
    /// is then too sparse for the support, or degenerate).
    #[getter]
    fn enlarged(&self) -> Vec<(usize, f64)> {
        with_stencil!(&self.inner, s => s.enlarged.clone())
    }

    /// The gradient of the scalar field `u` (shape (n,)) at every point: shape (n, dim).
    fn gradient<'py>(
        &self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let u = self.field(py, u)?;
        let (flat, d) = py
            .detach(|| with_stencil!(&self.inner, s => gradient_of(s, &u)))
            .map_err(err)?;
        let a = Array2::from_shape_vec((u.len(), d), flat).expect("n × d values");
        Ok(a.into_pyarray(py))
    }

    /// The Laplacian of `u` at every point: shape (n,). Order 2 only.
    fn laplacian<'py>(
        &self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let u = self.field(py, u)?;
        let l = py
            .detach(|| with_stencil!(&self.inner, s => s.laplacian_field(&u)))
            .map_err(err)?;
        Ok(Array1::from_vec(l).into_pyarray(py))
    }

    /// The Hessian of `u` at every point: shape (n, dim, dim). Order 2 only.
    fn hessian<'py>(
        &self,
        py: Python<'py>,
        u: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let u = self.field(py, u)?;
        let (flat, d) = py
            .detach(|| with_stencil!(&self.inner, s => hessian_of(s, &u)))
            .map_err(err)?;
        let a = Array3::from_shape_vec((u.len(), d, d), flat).expect("n × d × d values");
        Ok(a.into_pyarray(py))
    }

    /// The divergence of the vector field `v` (shape (n, dim)) at every point: shape (n,).
    fn divergence<'py>(
        &self,
        py: Python<'py>,
        v: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = as_f64_array(py, v)?;
        let (n, d) = (self.n(), self.dim);
        if a.shape() != [n, d] {
            return Err(PyValueError::new_err(format!(
                "v has shape {:?}; give one {d}-vector per point, shape ({n}, {d})",
                a.shape()
            )));
        }
        let flat = a.readonly().as_slice()?.to_vec();
        let r = py
            .detach(|| with_stencil!(&self.inner, s => divergence_of(s, &flat)))
            .map_err(err)?;
        Ok(Array1::from_vec(r).into_pyarray(py))
    }

    /// One derivative as CSR arrays `(data, indices, indptr, shape)`: row = target point,
    /// column = source point, the `- u_i` of the difference form on the diagonal (every row
    /// sums to zero). `component`: 'x', 'y', 'z' (gradient), two axes such as 'xy' (Hessian),
    /// 'laplacian', or 'divergence' (shape (n, dim·n), over the vector field flattened row by
    /// row).
    fn csr<'py>(&self, py: Python<'py>, component: &str) -> PyResult<Bound<'py, PyTuple>> {
        let c = self.csr_of(py, component)?;
        let shape = (c.nrows, c.ncols);
        let data = Array1::from_vec(c.values).into_pyarray(py);
        let indices = Array1::from_vec(c.indices.into_iter().map(|x| x as i64).collect::<Vec<_>>())
            .into_pyarray(py);
        let indptr = Array1::from_vec(c.offsets.into_iter().map(|x| x as i64).collect::<Vec<_>>())
            .into_pyarray(py);
        (data, indices, indptr, shape).into_pyobject(py)
    }

    /// `csr(component)` as a `scipy.sparse.csr_matrix` (needs scipy).
    fn to_scipy<'py>(&self, py: Python<'py>, component: &str) -> PyResult<Bound<'py, PyAny>> {
        let sp = py.import("scipy.sparse").map_err(|_| {
            PyImportError::new_err("Stencil.to_scipy needs scipy: pip install scipy (or use Stencil.csr, which returns the arrays)")
        })?;
        let t = self.csr(py, component)?;
        let (data, indices, indptr, shape): (
            Bound<PyAny>,
            Bound<PyAny>,
            Bound<PyAny>,
            (usize, usize),
        ) = t.extract()?;
        let kwargs = pyo3::types::PyDict::new(py);
        kwargs.set_item("shape", shape)?;
        sp.call_method("csr_matrix", ((data, indices, indptr),), Some(&kwargs))
    }

    fn __repr__(&self) -> String {
        format!(
            "mlsph.Stencil(n_points={}, dim={}, order={}, support={})",
            self.n(),
            self.dim,
            self.order,
            self.support
        )
    }
}

/// Builds the stencil of every kind from row-major coordinates.
fn build(flat: &[f64], dim: usize, order: usize, opts: &StencilOptions) -> Result<Inner, RsError> {
    fn pts<const D: usize>(flat: &[f64]) -> Vec<[f64; D]> {
        flat.chunks_exact(D)
            .map(|c| std::array::from_fn(|d| c[d]))
            .collect()
    }
    Ok(match (dim, order) {
        (1, 1) => Inner::L1(build_stencil(&pts::<1>(flat), opts)?),
        (2, 1) => Inner::L2(build_stencil(&pts::<2>(flat), opts)?),
        (3, 1) => Inner::L3(build_stencil(&pts::<3>(flat), opts)?),
        (1, _) => Inner::Q1(build_stencil(&pts::<1>(flat), opts)?),
        (2, _) => Inner::Q2(build_stencil(&pts::<2>(flat), opts)?),
        _ => Inner::Q3(build_stencil(&pts::<3>(flat), opts)?),
    })
}

/// The support length of a built stencil.
fn support_of(inner: &Inner) -> f64 {
    with_stencil!(inner, s => s.h)
}

/// Builds the MLS stencil of a scattered cloud.
///
/// points: array of shape (n, d), d = 1, 2 or 3 (a 1-D array is a 1-D cloud).
/// order: 1 (linear basis, gradients exact for linear fields) or 2 (quadratic basis: gradients,
///   Hessians and Laplacians exact for quadratic fields, also at the cloud's edge).
/// kernel: 'wendland_c2' (the default), 'cubic_spline', 'wendland_c4' or 'quintic_spline'.
/// solver: 'ldlt' (the default), 'jacobi' (pseudo-inverse) or 'auto'.
/// eps: the solvers' zero threshold (default: the paper's d_M · machine epsilon).
/// support: the MLS support length h_mls (default 1.6 times the mean spacing of the bounding
///   box in 1-D and 2-D, 1.44 times in 3-D: how and why, in the docs of the Rust crate's
///   mlsph::operators); the kernel reaches 2 h_mls (3 h_mls for the quintic spline). With the
///   default (and a solver other than 'jacobi'), a point whose support cannot fit the basis (LDLᵀ fails there, or it holds no
///   more neighbours than the basis has terms: a corner of a random cloud) gets a support of
///   its own, 1.25, 1.25², ... up to 1.25⁴ times larger; the stencil's `enlarged` lists them.
///   A support given here is used as given, for every point.
#[pyfunction]
#[pyo3(signature = (points, order = 2, kernel = "wendland_c2", solver = "ldlt", eps = None, support = None))]
fn stencil<'py>(
    py: Python<'py>,
    points: &Bound<'py, PyAny>,
    order: usize,
    kernel: &str,
    solver: &str,
    eps: Option<f64>,
    support: Option<f64>,
) -> PyResult<Stencil> {
    let a = as_f64_array(py, points)?;
    let (n, dim) = match a.shape() {
        [n] => (*n, 1),
        [n, d] if (1..=3).contains(d) => (*n, *d),
        s => {
            return Err(PyValueError::new_err(format!(
                "points has shape {s:?}; give an array of shape (n, d) with d = 1, 2 or 3"
            )));
        }
    };
    if !(order == 1 || order == 2) {
        return Err(PyValueError::new_err(format!(
            "order must be 1 or 2, got {order}"
        )));
    }
    let kernel = KernelKind::parse(&kernel.replace('_', "-"))
        .map_err(|e| PyValueError::new_err(e.replace('-', "_")))?;
    let solver = SolverKind::parse(solver).map_err(PyValueError::new_err)?;
    let opts = StencilOptions {
        kernel,
        solver,
        epsilon: eps.map_or(Epsilon::Paper, Epsilon::Value),
        support,
    };
    let flat = a.readonly().as_slice()?.to_vec();
    debug_assert_eq!(flat.len(), n * dim);
    let inner = py.detach(|| build(&flat, dim, order, &opts)).map_err(err)?;
    Ok(Stencil {
        support: support_of(&inner),
        inner,
        dim,
        order,
    })
}

/// MLS gradients, Hessians and Laplacians on scattered points (Bilotta et al. 2011).
#[pymodule]
#[pyo3(name = "mlsph")]
fn mlsph_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(stencil, m)?)?;
    m.add_class::<Stencil>()?;
    m.add("StencilError", m.py().get_type::<StencilError>())?;
    Ok(())
}
