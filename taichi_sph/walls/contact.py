"""Element-wall contact, WALLS.md eqs. (2-49) and (2-50).

Normal force (2-49), a linear spring-dashpot that never pulls::

    h_n = f_n s0
    F_n = max(0, K (h_n - d) - C v_n) n      while d < h_n

Stiffness (2-50)::

    K = f_k rho_i c^2 s0^(D-2)               [N/m in 3D; N/m per m depth in 2D]

Damping (interpretation fixed in WALLS.md): C = f_d 2 sqrt(m_i K), f_d the fraction of
critical damping.  Free slip: no tangential force.  ``stiffness`` is (2-50) for the
host (info, tests); the ``ti.func`` is what the solver runs.
"""


import taichi as ti

def stiffness(stiffness_factor, density, sound_speed, element_size, dim):
    """K of eq. (2-50) [N/m (3D), N/m per m (2D)]."""
    return stiffness_factor * density * sound_speed ** 2 * element_size ** (dim - 2)


stiffness_func = ti.func(stiffness)  # the same formula inside kernels


@ti.func
def normal_force(d, n, v_rel, mass, k, damping_factor, h_n):
    """F_n of eq. (2-49) on the element [N (3D), N/m (2D)], along n."""
    f = ti.Vector.zero(float, n.n)
    if d < h_n:
        v_n = v_rel.dot(n)
        c = damping_factor * 2.0 * ti.sqrt(mass * k)
        f = ti.max(0.0, k * (h_n - d) - c * v_n) * n
    return f
