"""Smoothing kernels (taichi_sph.kernels): lattice moments, continuous normalisation,
dW/dr against a finite difference of W, and the compact support.

W and dW/dr are evaluated by Taichi (arch cpu, f64 so that the finite difference and the
1e-6 quadrature are limited by the kernels, not by float32 rounding) on arrays of radii;
the sums and integrals are done in numpy.
"""

import itertools
import math

import numpy as np
import pytest
import taichi as ti

from taichi_sph import backend
from taichi_sph.kernels import KERNEL_TABLE, SmoothingKernel

S0 = 1.0  # lattice spacing [m]; V = S0^D
N_MAX = 8192  # radii per Taichi call

# (kernel, kernel_distance_factor); 2.6 is the schema default
CASES = [("wendland", 2.6), ("cubic", 2.6), ("quintic", 2.6), ("quintic", 3.0)]
DIMS = (2, 3)

# Lattice-sum tolerances.  Measured (f64) for the lattice centred on a particle and for the
# off-lattice point OFFSET below, max over both points, |sum V W - 1| / max|sum V x (x) gradW + I|:
#   wendland 2.6: 2D 1.05e-2 / 2.61e-2,  3D 9.5e-3 / 2.11e-2
#   cubic    2.6: 2D 2.7e-4  / 1.05e-2,  3D 2.7e-3 / 6.5e-3
#   quintic  2.6: 2D 1.8e-5  / 1.8e-3,   3D 1.3e-4 / 2.7e-3
#   quintic  3.0: 2D 6.3e-5  / 8.0e-4,   3D 2.0e-5 / 1.0e-3
# The tolerances are ~1.5x the worst measured value: a wrong sigma, h or support (all O(1)
# effects) fails them by orders of magnitude.
MOMENT_TOL = {  # (zeroth, first gradient)
    ("wendland", 2.6): (1.5e-2, 3.5e-2),
    ("cubic", 2.6): (4e-3, 1.5e-2),
    ("quintic", 2.6): (2e-4, 4e-3),
    ("quintic", 3.0): (1e-4, 1.5e-3),
}
OFFSET = np.array([0.3, 0.17, 0.41])  # an off-lattice evaluation point, in units of S0


@pytest.fixture(scope="module")
def evaluator():
    """evaluate(kernel, radii) -> (W, dW/dr) as numpy arrays, computed by Taichi."""
    backend.init("cpu", "f64")
    r = ti.field(ti.f64, N_MAX)
    w = ti.field(ti.f64, N_MAX)
    dw = ti.field(ti.f64, N_MAX)
    gf = ti.field(ti.f64, N_MAX)

    @ti.kernel
    def run(k: ti.template(), n: ti.i32):
        for i in range(n):
            w[i] = k.w(r[i])
            dw[i] = k.dw(r[i])
            gf[i] = k.grad_factor(r[i])

    def evaluate(k, radii, grad_factor=False):
        radii = np.asarray(radii, np.float64)
        assert radii.ndim == 1 and len(radii) <= N_MAX
        buf = np.zeros(N_MAX)
        buf[: len(radii)] = radii
        r.from_numpy(buf)
        run(k, len(radii))
        if grad_factor:
            return gf.to_numpy()[: len(radii)]
        return w.to_numpy()[: len(radii)], dw.to_numpy()[: len(radii)]

    return evaluate


_KERNELS = {}


def kernel(name, factor, dim):
    key = (name, factor, dim)
    if key not in _KERNELS:
        _KERNELS[key] = SmoothingKernel(name, dim, factor * S0)
    return _KERNELS[key]


def _lattice_displacements(dim, factor, x_i):
    """x_ij = x_i - x_j for the lattice points x_j = S0 * Z^D within the support of x_i."""
    m = int(math.ceil(factor)) + 2
    xj = S0 * np.array(list(itertools.product(range(-m, m + 1), repeat=dim)), float)
    xij = x_i - xj
    r = np.linalg.norm(xij, axis=1)
    keep = r < factor * S0 * 1.01  # a little beyond the support: W = 0 there anyway
    return xij[keep], r[keep]


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name,factor", CASES)
@pytest.mark.parametrize("centre", ["on_lattice", "off_lattice"])
def test_lattice_moments(evaluator, name, factor, dim, centre):
    k = kernel(name, factor, dim)
    x_i = np.zeros(dim) if centre == "on_lattice" else OFFSET[:dim] * S0
    xij, r = _lattice_displacements(dim, factor, x_i)
    w, dw = evaluator(k, r)
    vol = S0 ** dim
    tol0, tol1 = MOMENT_TOL[(name, factor)]

    m0 = vol * w.sum()  # includes j = i (r = 0) when centred on a particle
    assert abs(m0 - 1.0) < tol0, f"zeroth moment {m0:.6f}"

    safe_r = np.where(r > 0, r, 1.0)
    grad = np.where(r[:, None] > 0, dw[:, None] * xij / safe_r[:, None], 0.0)  # grad_i W_ij
    m1 = vol * np.einsum("ja,jb->ab", xij, grad)
    err = np.abs(m1 + np.eye(dim)).max()
    assert err < tol1, f"first gradient moment {m1}"
    # the off-diagonal terms vanish by symmetry on the lattice centred on a particle
    if centre == "on_lattice":
        assert np.abs(m1 - np.diag(np.diag(m1))).max() < 1e-12


def _gauss_radii(k, n_sub=8, order=20):
    """Gauss-Legendre nodes and weights on [0, R], split at every multiple of h (the
    kernels are polynomial between those breakpoints, so the rule is exact up to rounding)."""
    edges = [j * k.h for j in range(int(round(k.radius / k.h)) + 1)]
    if edges[-1] < k.radius:
        edges.append(k.radius)
    x, wts = np.polynomial.legendre.leggauss(order)
    rs, ws = [], []
    for a, b in zip(edges[:-1], edges[1:]):
        sub = np.linspace(a, b, n_sub + 1)
        for c, d in zip(sub[:-1], sub[1:]):
            rs.append(0.5 * (c + d) + 0.5 * (d - c) * x)
            ws.append(0.5 * (d - c) * wts)
    return np.concatenate(rs), np.concatenate(ws)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name,factor", CASES)
def test_continuous_normalisation(evaluator, name, factor, dim):
    """int W dV = 1 over the plane (2 pi r dr) / space (4 pi r^2 dr), to 1e-6.
    Measured |integral - 1| <= 5e-16 (the rule is exact for these piecewise polynomials)."""
    k = kernel(name, factor, dim)
    r, wq = _gauss_radii(k)
    w, _ = evaluator(k, r)
    shell = 2.0 * math.pi * r if dim == 2 else 4.0 * math.pi * r ** 2
    integral = np.sum(wq * shell * w)
    assert abs(integral - 1.0) < 1e-6, integral
    # and the derivative integrates back to W: int_0^R dW/dr dr = W(R) - W(0) = -W(0)
    _, dw = evaluator(k, r)
    w0, _ = evaluator(k, [0.0])
    assert abs(np.sum(wq * dw) + w0[0]) < 1e-6 * w0[0]


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name,factor", CASES)
def test_derivative_matches_finite_difference(evaluator, name, factor, dim):
    """dW/dr against the central difference (W(r+e) - W(r-e)) / 2e, e = 1e-5 h, on 2000 radii in
    (0, R).  Tolerance: 1e-4 relative, plus 1e-8 max|dW/dr| for radii where dW/dr itself goes
    to zero (r -> 0 and r -> R).  Measured: |FD - dW/dr| <= 3e-10 max|dW/dr| everywhere and
    <= 5e-8 |dW/dr| where |dW/dr| > 1e-3 max|dW/dr|, also across the spline knots r = h, 2h."""
    k = kernel(name, factor, dim)
    eps = 1e-5 * k.h
    r = np.linspace(0.0, k.radius, 2002)[1:-1]
    w_p, _ = evaluator(k, r + eps)
    w_m, _ = evaluator(k, r - eps)
    _, dw = evaluator(k, r)
    fd = (w_p - w_m) / (2 * eps)
    scale = np.abs(dw).max()
    assert np.all(np.abs(fd - dw) <= 1e-4 * np.abs(dw) + 1e-8 * scale), np.max(np.abs(fd - dw) / scale)
    assert np.all(dw <= 0.0), "dW/dr must be <= 0"
    _, dw0 = evaluator(k, [0.0])
    assert dw0[0] == 0.0


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name,factor", CASES)
def test_compact_support(evaluator, name, factor, dim):
    """W = dW/dr = 0 exactly for r >= R = factor * s0; W > 0 just inside; h = R / q_max."""
    k = kernel(name, factor, dim)
    support_q = KERNEL_TABLE[name][0]
    assert k.radius == pytest.approx(factor * S0, rel=1e-15)
    assert k.h == pytest.approx(k.radius / support_q, rel=1e-15)
    r_out = np.concatenate([[k.radius], np.linspace(k.radius, 3 * k.radius, 500)[1:]])
    w, dw = evaluator(k, r_out)
    assert np.all(w == 0.0) and np.all(dw == 0.0)
    w_in, dw_in = evaluator(k, [k.radius * (1 - 1e-3)])
    assert w_in[0] > 0.0 and dw_in[0] < 0.0


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("name,factor", CASES)
def test_grad_factor_is_dw_over_r(evaluator, name, factor, dim):
    """grad_factor(r) = (dW/dr) / r, what the solver multiplies x_ij by: equal to 1e-12 relative
    (plus 1e-12 of its largest value) on (0, R), zero beyond R, finite down to r = 1e-6 h.
    Measured relative difference <= 1.2e-15."""
    k = kernel(name, factor, dim)
    r = np.concatenate([k.h * np.array([1e-6, 1e-4]), np.linspace(0.0, 1.5 * k.radius, 3001)[1:]])
    _, dw = evaluator(k, r)
    gf = evaluator(k, r, grad_factor=True)
    want = dw / r
    assert np.all(np.isfinite(gf))
    assert np.all(np.abs(gf - want) <= 1e-12 * np.abs(want) + 1e-12 * np.abs(want).max())
    assert np.all(gf[r >= k.radius] == 0.0)


def test_unknown_kernel_name():
    with pytest.raises(ValueError, match="unknown kernel 'gauss'"):
        SmoothingKernel("gauss", 2, 1.0)


@pytest.mark.parametrize("dim", [2, 3])
def test_plane_integral_holds_half_the_kernel(dim):
    """W_plane(d), the kernel integrated over a plane at distance d (the wall pressure
    correction), integrates over 0 <= d <= R to 1/2: the half-space behind a wall through
    the centre holds half the kernel.  Measured 0.49999999 (2D), 0.4999998 (3D)."""
    import numpy as np

    from taichi_sph import backend
    from taichi_sph.kernels import SmoothingKernel

    backend.init("cpu", backend.precision())
    k = SmoothingKernel("wendland", dim, 2.6)
    d = np.linspace(0.0, 2.6, 401)
    wp = k.plane_integral(d)
    assert np.trapezoid(wp, d) == pytest.approx(0.5, abs=1e-5)
    assert np.all(np.diff(wp) <= 1e-12) and wp[-1] == 0.0  # decreasing to zero at R
