"""Element-wall contact, docs/walls.md eqs. (2-49) and (2-50).

Normal force (2-49), a linear spring-dashpot that never pulls::

    h_n = f_n s0
    F_n = max(0, K (h_n - d) - C v_n) n      while d < h_n

Stiffness (2-50)::

    K = f_k rho_i c^2 s0^(D-2)               [N/m in 3D; N/m per m depth in 2D]

Damping (interpretation fixed in docs/walls.md): C = f_d 2 sqrt(m_i K), f_d the fraction of
critical damping.  ``stiffness`` is (2-50) for the host (info, tests); the ``ti.func`` is
what the solver runs.

Tangential force while d < h_t = f_t s0, opposing v_t = v_rel - (v_rel . n) n, U = |v_t|,
on the face area A = s0^(D-1), with d_eff = max(d, d_min):

    free slip            F_t = 0
    no slip laminar      F_t = -mu A v_t / d_eff                         (2-51)
    no slip turbulent    F_t = -rho u_tau^2 A v_t / U, u_tau from the law of the wall
                         (2-52..2-54, :mod:`.wall_laws`)
"""


import taichi as ti

from .wall_laws import NO_SLIP_TURBULENT, wall_shear_stress_func

SLIP_SPEED_FLOOR = 1e-30  # [m/s] below this U the direction of v_t is undefined: no force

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


@ti.func
def tangential_force(v_rel, n, d_eff, rho, mu, area, law, kappa, log_law_e, y_plus_v, roughness):
    """F_t of (2-51)/(2-52) on the element [N (3D), N/m (2D)], with the wall shear stress
    tau_w [Pa], u_tau [m/s] and dF_t/dU [N s/m] (the stiffness of the force against the slip
    speed: mu A / d_eff laminar, bounded by 2 tau_w A / U turbulent, as tau_w grows slower
    than U^2)."""
    v_t = v_rel - v_rel.dot(n) * n
    speed = v_t.norm()
    tau, u_tau = wall_shear_stress_func(speed, d_eff, rho, mu, law, kappa, log_law_e, y_plus_v, roughness)
    f = ti.Vector.zero(float, n.n)
    rate = mu * area / d_eff
    if speed > SLIP_SPEED_FLOOR:
        f = -(tau * area / speed) * v_t
        if law == NO_SLIP_TURBULENT:
            rate = ti.max(rate, 2.0 * tau * area / speed)
    return f, tau, u_tau, rate
