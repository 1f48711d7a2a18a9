"""Tests of the mlsph Python module.

Tolerances: order-2 MLS reproduces quadratic fields exactly, so the only error is round-off. The
stencil weights scale like 1/h (gradient) and 1/h^2 (second derivatives) and each sums ~30
(2D) to ~140 (3D) terms of size |u| ~ 1, so in f64 the round-off is about
n_nb * eps_M * |u| / h^k: ~1e-13 / h for gradients and ~1e-13 / h^2 for second derivatives
(h ~ 0.05-0.2 here). We assert 1e-10 for gradients and 1e-8 for second derivatives, well above
that bound and many orders below any truncation error (the trig field's errors are ~1e-3).
"""

import numpy as np
import pytest

import mlsph


def jittered(n, dim, seed=1):
    """n^dim points, one per cell of the unit box, each moved by up to 25 % of the spacing."""
    rng = np.random.default_rng(seed)
    axes = [(np.arange(n) + 0.5) / n] * dim
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    return grid + rng.uniform(-0.25, 0.25, grid.shape) / n


def quadratic(points):
    """u = c + g.x + x^T H x / 2 with fixed coefficients; returns u, grad u, Hessian."""
    dim = points.shape[1]
    rng = np.random.default_rng(42 + dim)
    g = rng.uniform(-2, 2, dim)
    a = rng.uniform(-2, 2, (dim, dim))
    hess = a + a.T
    u = 0.5 + points @ g + 0.5 * np.einsum("ni,ij,nj->n", points, hess, points)
    grad = g + points @ hess
    return u, grad, np.broadcast_to(hess, (len(points), dim, dim))


@pytest.mark.parametrize("dim,n", [(1, 200), (2, 30), (3, 9)])
def test_order2_is_exact_on_quadratics(dim, n):
    pts = jittered(n, dim)
    st = mlsph.stencil(pts, order=2)
    u, grad, hess = quadratic(pts)
    assert st.n_points == len(pts) and st.dim == dim and st.order == 2
    np.testing.assert_allclose(st.gradient(u), grad, rtol=0, atol=1e-10)
    np.testing.assert_allclose(st.hessian(u), hess, rtol=0, atol=1e-8)
    np.testing.assert_allclose(st.laplacian(u), np.trace(hess, axis1=1, axis2=2), rtol=0, atol=1e-8)


def test_order1_is_exact_on_linear_fields_and_has_no_laplacian():
    pts = jittered(25, 2)
    st = mlsph.stencil(pts, order=1, solver="jacobi", kernel="cubic_spline")
    u = 1.0 + 3.0 * pts[:, 0] - 2.0 * pts[:, 1]
    np.testing.assert_allclose(st.gradient(u), np.tile([3.0, -2.0], (len(pts), 1)), rtol=0, atol=1e-10)
    with pytest.raises(mlsph.StencilError, match="order-2"):
        st.laplacian(u)


def test_divergence():
    pts = jittered(20, 2)
    st = mlsph.stencil(pts)
    v = np.stack([pts[:, 0] ** 2, pts[:, 0] * pts[:, 1]], axis=1)  # div v = 2x + x = 3x
    np.testing.assert_allclose(st.divergence(v), 3.0 * pts[:, 0], rtol=0, atol=1e-10)


def test_csr_times_u_is_the_operator():
    """The sparse matrix (row = target, column = source) reproduces the operators: the two sum
    the same terms in another order, so they agree to a relative 1e-12 of the row's scale."""
    pts = jittered(24, 2, seed=3)
    st = mlsph.stencil(pts)
    u = np.sin(np.pi * pts[:, 0]) * np.cos(np.pi * pts[:, 1])
    want = {
        "x": st.gradient(u)[:, 0],
        "y": st.gradient(u)[:, 1],
        "xx": st.hessian(u)[:, 0, 0],
        "xy": st.hessian(u)[:, 0, 1],
        "laplacian": st.laplacian(u),
    }
    for name, w in want.items():
        data, indices, indptr, shape = st.csr(name)
        assert shape == (len(pts), len(pts))
        got = np.array([data[indptr[i]:indptr[i + 1]] @ u[indices[indptr[i]:indptr[i + 1]]] for i in range(len(pts))])
        scale = np.array([np.abs(data[indptr[i]:indptr[i + 1]]).sum() for i in range(len(pts))])
        assert np.all(np.abs(got - w) <= 1e-12 * scale * np.abs(u).max()), name
        # Constants are in the kernel: every row sums to zero.
        rowsum = np.add.reduceat(data, indptr[:-1])
        assert np.all(np.abs(rowsum) <= 1e-12 * scale), name


def test_to_scipy_matches_gradient():
    sp = pytest.importorskip("scipy.sparse")
    pts = jittered(9, 3, seed=5)
    st = mlsph.stencil(pts)
    u = np.exp(-np.sum((pts - 0.45) ** 2, axis=1) / 0.09)
    a = st.to_scipy("z")
    assert sp.issparse(a) and a.shape == (len(pts), len(pts))
    scale = abs(a).sum(axis=1).A1
    assert np.all(np.abs(a @ u - st.gradient(u)[:, 2]) <= 1e-12 * scale * np.abs(u).max())
    d = st.to_scipy("divergence")
    assert d.shape == (len(pts), 3 * len(pts))
    v = np.stack([u, 2 * u, 3 * u], axis=1)
    scale = abs(d).sum(axis=1).A1
    assert np.all(np.abs(d @ v.reshape(-1) - st.divergence(v)) <= 1e-12 * scale * 3 * np.abs(u).max())


def test_same_numbers_as_the_rust_api():
    """The 9 x 9 lattice of the crate's doc example (src/lib.rs), whose Rust assertions are the
    gradient (0, 0) and the Laplacian 2 of u = x^2 + 3xy at the corner, with h = 0.16."""
    pts = np.array([[(k % 9) * 0.1, (k // 9) * 0.1] for k in range(81)])
    u = pts[:, 0] ** 2 + 3 * pts[:, 0] * pts[:, 1]
    st = mlsph.stencil(pts, support=0.16)
    assert st.support == 0.16
    assert np.all(np.abs(st.gradient(u)[0]) < 1e-10)
    assert abs(st.laplacian(u)[0] - 2.0) < 1e-9


def test_bad_input_names_what_to_change():
    pts = jittered(10, 2)
    st = mlsph.stencil(pts)
    with pytest.raises(ValueError, match=r"shape \(100,\)"):
        st.gradient(np.zeros(99))
    with pytest.raises(ValueError, match=r"shape \(n, d\)"):
        mlsph.stencil(np.zeros((10, 4)))
    with pytest.raises(ValueError, match="wendland_c2"):
        mlsph.stencil(pts, kernel="gauss")
    with pytest.raises(ValueError, match="ldlt"):
        mlsph.stencil(pts, solver="qr")
    with pytest.raises(ValueError, match="unknown component"):
        st.csr("w")
    # A support so small that point 0 has fewer neighbours than the 5 basis terms: the error
    # names the point.
    with pytest.raises(mlsph.StencilError, match="particle 0"):
        mlsph.stencil(pts, support=0.03)


def test_the_gil_is_released_while_building():
    """While one thread builds a large stencil, another keeps running Python: the longest pause
    the spinning main thread sees is far shorter than the build (with the GIL held it would be
    the whole build)."""
    import threading
    import time

    pts = jittered(300, 2, seed=9)  # 90 000 points: ~0.1-0.3 s
    span = {}

    def build():
        t0 = time.perf_counter()
        mlsph.stencil(pts)
        span["build"] = time.perf_counter() - t0

    t = threading.Thread(target=build)
    t.start()
    last, gap = time.perf_counter(), 0.0
    while t.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    t.join()
    assert gap < 0.5 * span["build"], f"longest pause {gap:.3f} s during a {span['build']:.3f} s build"


def test_the_default_support_grows_where_a_point_cannot_be_fitted():
    """A uniform random cloud (numpy seed 4) where the default support, 1.6 times the mean
    spacing, leaves point 477 at an edge with 4 neighbours for the 5 basis terms: given
    explicitly, that support stops LDLᵀ there; by default the point (and any other the support
    cannot fit) gets a larger support of its own, listed in `enlarged`, and its row is exact
    for quadratics, within the module's tolerances (measured: 3e-14 and 4e-12)."""
    pts = np.random.default_rng(4).random((10_000, 2))
    st = mlsph.stencil(pts)
    points = [i for i, _ in st.enlarged]
    assert 477 in points
    assert all(h > st.support for _, h in st.enlarged)
    with pytest.raises(mlsph.StencilError, match="particle 477"):
        mlsph.stencil(pts, support=st.support)
    given = mlsph.stencil(pts, support=st.support, solver="auto")
    assert given.enlarged == [] and given.fallbacks >= 1
    auto = mlsph.stencil(pts, solver="auto")
    assert auto.fallbacks == 0 and auto.enlarged == st.enlarged
    u, grad, hess = quadratic(pts)
    assert np.abs(st.gradient(u)[points] - grad[points]).max() < 1e-10
    assert np.abs(st.hessian(u)[points] - hess[points]).max() < 1e-8
