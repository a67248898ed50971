"""Smoothing kernels W(r, h) and dW/dr as Taichi functions, for D = 2 and 3.

Convention: ``grad_i W_ij = dW/dr(r_ij) * x_ij / r_ij`` with ``x_ij = x_i - x_j``.  On a
lattice of volume V = s0^D the moments are

    sum_j V W_ij = 1                       (zeroth moment)
    sum_j V x_ij (x) grad_i W_ij = -I      (first gradient moment)

Support radius R = kernel_distance_factor * s0 for every kernel; h = R / (support in h).
"""


import math

import taichi as ti

# name -> (support radius in units of h, normalisation sigma*h^D for D = 2, 3)
KERNEL_TABLE = {
    # Wendland (1995) C2; sigma from Dehnen & Aly (2012)
    "wendland": (2.0, {2: 7.0 / (4.0 * math.pi), 3: 21.0 / (16.0 * math.pi)}),
    # Monaghan & Lattanzio (1985) cubic B-spline
    "cubic": (2.0, {2: 10.0 / (7.0 * math.pi), 3: 1.0 / math.pi}),
    # Morris (1996) quintic spline
    "quintic": (3.0, {2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}),
}


@ti.data_oriented
class SmoothingKernel:
    """A kernel fixed at build time: name, dimension and support radius are constants."""

    def __init__(self, name: str, dim: int, support_radius: float):
        if name not in KERNEL_TABLE:
            raise ValueError(f"unknown kernel {name!r}; choose from {sorted(KERNEL_TABLE)}")
        support_q, sigmas = KERNEL_TABLE[name]
        self.name = name
        self.dim = dim
        self.radius = float(support_radius)
        self.h = self.radius / support_q
        self.sigma = sigmas[dim] / self.h ** dim

    @ti.func
    def w(self, r):
        """W(r) [1/m^D]."""
        q = r / self.h
        val = 0.0
        if ti.static(self.name == "wendland"):
            if q < 2.0:
                t = 1.0 - 0.5 * q
                val = self.sigma * t * t * t * t * (2.0 * q + 1.0)
        elif ti.static(self.name == "cubic"):
            if q < 1.0:
                val = self.sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
            elif q < 2.0:
                t = 2.0 - q
                val = self.sigma * 0.25 * t * t * t
        else:
            t3 = ti.max(3.0 - q, 0.0)
            t2 = ti.max(2.0 - q, 0.0)
            t1 = ti.max(1.0 - q, 0.0)
            val = self.sigma * (t3 ** 5 - 6.0 * t2 ** 5 + 15.0 * t1 ** 5)
        return val

    @ti.func
    def dw(self, r):
        """dW/dr [1/m^(D+1)], <= 0."""
        q = r / self.h
        val = 0.0
        if ti.static(self.name == "wendland"):
            if q < 2.0:
                t = 1.0 - 0.5 * q
                val = -5.0 * self.sigma / self.h * q * t * t * t
        elif ti.static(self.name == "cubic"):
            if q < 1.0:
                val = self.sigma / self.h * (-3.0 * q + 2.25 * q * q)
            elif q < 2.0:
                t = 2.0 - q
                val = -0.75 * self.sigma / self.h * t * t
        else:
            t3 = ti.max(3.0 - q, 0.0)
            t2 = ti.max(2.0 - q, 0.0)
            t1 = ti.max(1.0 - q, 0.0)
            val = -5.0 * self.sigma / self.h * (t3 ** 4 - 6.0 * t2 ** 4 + 15.0 * t1 ** 4)
        return val

    @ti.func
    def grad_factor(self, r):
        """(dW/dr) / r [1/m^(D+2)], so that grad_i W_ij = grad_factor(r) x_ij; avoids the
        division by r where the kernel allows (wendland, cubic inner branch)."""
        q = r / self.h
        val = 0.0
        if ti.static(self.name == "wendland"):
            if q < 2.0:
                t = 1.0 - 0.5 * q
                val = -5.0 * self.sigma / (self.h * self.h) * t * t * t
        elif ti.static(self.name == "cubic"):
            if q < 1.0:
                val = self.sigma / (self.h * self.h) * (-3.0 + 2.25 * q)
            elif q < 2.0:
                t = 2.0 - q
                val = -0.75 * self.sigma / self.h * t * t / r
        else:
            val = self.dw(r) / r
        return val

    @ti.kernel
    def _fill_w(self, r: ti.types.ndarray(), out: ti.types.ndarray()):
        for k in range(r.shape[0]):
            out[k] = self.w(r[k])

    @staticmethod
    def _on_host(fill, r):
        """Evaluate a fill kernel at the radii r (numpy in and out, float64 out)."""
        import numpy as np

        from .backend import numpy_real

        r = np.ascontiguousarray(r, dtype=numpy_real())
        out = np.zeros_like(r)
        fill(r, out)
        return out.astype(float)

    def w_host(self, r):
        """W at the radii r [m] (numpy in and out), by the same ti.func the solver uses."""
        return self._on_host(self._fill_w, r)

    @ti.kernel
    def _fill_grad_factor(self, r: ti.types.ndarray(), out: ti.types.ndarray()):
        for k in range(r.shape[0]):
            out[k] = self.grad_factor(r[k])

    def grad_factor_host(self, r):
        """(1/r) dW/dr at the radii r > 0 [m] (numpy in and out), by the solver's ti.func."""
        return self._on_host(self._fill_grad_factor, r)

    def lattice_second_moment(self, spacing: float, eta2: float) -> float:
        """sum_j V_j f(r_j) r_j^2 / (r_j^2 + eta2) x_j^2 over a square (cubic) lattice of
        `spacing` around an element at a lattice point: -1 for the continuous kernel; the
        discrete sum differs by a few per cent at R = 2.6 s0 (Wendland: 2D -0.963)."""
        import numpy as np

        n = int(np.ceil(self.radius / spacing))
        ax = np.arange(-n, n + 1) * spacing
        pts = np.stack(np.meshgrid(*[ax] * self.dim, indexing="ij"), -1).reshape(-1, self.dim)
        r = np.linalg.norm(pts, axis=1)
        keep = (r > 0) & (r < self.radius)
        pts, r = pts[keep], r[keep]
        f = self.grad_factor_host(r)
        return float(np.sum(f * r ** 2 / (r ** 2 + eta2) * pts[:, 0] ** 2) * spacing ** self.dim)

    def plane_integral(self, distances, samples: int = 2001):
        """W_plane(d): W integrated over a plane at distance d [1/m] (a line in 2D, a
        plane in 3D; trapezoidal in the in-plane radius).  Integrates to 1/2 over d."""
        import numpy as np

        out = []
        for d in np.asarray(distances, float):
            if d >= self.radius:
                out.append(0.0)
                continue
            s = np.linspace(0.0, np.sqrt(self.radius ** 2 - d * d), samples)
            w = self.w_host(np.sqrt(d * d + s * s))
            out.append(2.0 * np.trapezoid(w, s) if self.dim == 2 else 2.0 * np.pi * np.trapezoid(w * s, s))
        return np.array(out)
