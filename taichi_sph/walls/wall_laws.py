"""Wall laws: the law of the wall for the shear (2-52..2-54) and for the heat flux (2-55..2-57).

One implementation for the host and the kernels.  Each private body ``_name`` uses only
arithmetic, ``if``, bounded ``for`` loops and ``ti.log/sqrt/sin/cos/max/min/abs`` (which also
work on Python floats), so it runs as plain Python; ``name_func = ti.pyfunc(_name)`` is the
same body as a Taichi function.  ``ti.pyfunc`` is ``ti.func`` that may also be called from
Python scope: a body calls other bodies through their ``_func`` names, and that call has to work
in both scopes (a plain Python function called inside a kernel is only traced, so its ``if``
statements would be evaluated on Taichi expressions).  The public functions take defaults,
strings for the law and return Python floats.

Units: SI.  ``U`` tangential speed relative to the wall [m/s], ``d`` wall distance [m] (> 0, the
caller has already floored it: ``d_eff`` of docs/walls.md), ``rho`` density [kg/m^3], ``mu`` dynamic
viscosity [Pa s], ``cp`` [J/(kg K)], ``k`` thermal conductivity [W/(m K)], ``roughness`` the
equivalent sand-grain height ``k_s`` [m].

Shear, docs/walls.md (2-52)..(2-54), standard wall functions of Launder & Spalding (1974) with the
constants of Fluent 6 (``kappa = 0.4187``, ``E = 9.793``, ``y+_v = 11.225``)::

    y+ = rho u_tau d / mu,   u+ = U / u_tau
    u+ = y+                                        y+ <  y+_v   (viscous sub-layer)
    u+ = (1/kappa) ln(E y+) - Delta B(ks+)         y+ >= y+_v   (log layer)
    tau_w = rho u_tau^2                            [Pa]

Roughness shift of Cebeci & Bradshaw (1977), in the form Fluent uses, ``ks+ = rho u_tau k_s / mu``,
``C_s = 0.5``::

    Delta B = 0                                                           ks+ <= 2.25
    Delta B = (1/kappa) ln((ks+ - 2.25)/87.75 + C_s ks+) sin(0.4258 (ln ks+ - 0.811))
                                                                          2.25 < ks+ <= 90
    Delta B = (1/kappa) ln(1 + C_s ks+)                                   ks+ > 90

Laminar no-slip wall (2-51): ``tau_w = mu U / d``.  In the viscous sub-layer the turbulent law
gives the same stress (``u_tau^2 = mu U / (rho d)``).

Heat, (2-55)..(2-57), ``Pr = mu cp / k``, ``Pr_w`` the turbulent (wall) Prandtl number::

    q = k dT / d                                    laminar; turbulent with y+ < y+_T
    q = rho cp u_tau dT / T+                        turbulent, y+ >= y+_T      [W/m^2]
    T+ = Pr y+                                      y+ <  y+_T
    T+ = Pr_w ((1/kappa) ln(E y+) + P)              y+ >= y+_T
    P  = (pi/4)/sin(pi/4) sqrt(A/kappa) (Pr/Pr_w - 1) (Pr_w/Pr)^(1/4),   A = 26 (van Driest)

``dT = T_wall - T_element``, ``q`` positive into the element.  ``y+_T`` is where the two branches
of ``T+`` meet (:func:`thermal_sublayer_y_plus`, once per fluid); in the sub-layer the
turbulent flux is exactly conduction, since ``rho cp u_tau / (Pr y+) = k / d``.
"""

import math

import taichi as ti

# wall law codes: kernels take the int, config and host code the name (the registry)
from .law_registry import FREE_SLIP, LAW_CODES, NO_SLIP_LAMINAR, NO_SLIP_TURBULENT  # noqa: F401

# --- constants -----------------------------------------------------------------------------
# standard wall functions of Launder & Spalding (1974), Comput. Methods Appl. Mech. Eng. 3,
# 269-289, with the constants of the Fluent 6 User's Guide (eq. 12.10-1); see docs/walls.md (2-54)
KAPPA = 0.4187  # von Karman constant [-]
LOG_LAW_E = 9.793  # log-law constant E [-]; B = ln(E)/kappa = 5.449
Y_PLUS_VISCOUS = 11.225  # y+_v: u+ = y+ meets ln(E y+)/kappa here (fixed point 11.2247)
VAN_DRIEST_A = 26.0  # van Driest constant A in the P-function (2-57), smooth wall [-]
WALL_PRANDTL = 0.85  # turbulent Prandtl number at the wall Pr_w (Launder & Spalding; OpenFOAM Prt)
# Cebeci & Bradshaw (1977) sand-grain roughness, as in Fluent
ROUGHNESS_CONSTANT = 0.5  # C_s [-]
SMOOTH_KS_PLUS = 2.25  # ks+ at or below which the wall is hydraulically smooth
FULLY_ROUGH_KS_PLUS = 90.0  # ks+ above which the wall is fully rough
_TRANSITION_SPAN = FULLY_ROUGH_KS_PLUS - SMOOTH_KS_PLUS  # 87.75
# u_tau solver: Newton from the laminar value (bisection when a rough-wall step leaves the
# bracket).  Newton converges quadratically, so stopping at a relative step of 1e-6 leaves an
# error ~1e-12 (measured <= 1.0e-12 in float64), and float32 kernels, whose rounding noise in
# the step is ~1e-7 u, still meet the test.  Measured, float64, y+ = 11.3 to Re_d = 1e8, k_s
# from 0 to 10 d: at most 13 steps (smooth), 18 (k_s = 10 d); float32: 19, except on very rough
# walls (k_s >= d) where ~6 % of the cases run to the cap at a 4e-6 error.
NEWTON_ITERATIONS = 40
NEWTON_TOLERANCE = 1e-6  # stop when |Newton step| < NEWTON_TOLERANCE * u_tau


_P_PREFACTOR = (math.pi / 4.0) / math.sin(math.pi / 4.0)  # (pi/4)/sin(pi/4) = 1.1107 of (2-57)


# --- bodies: ti.func-able (scalars only, one return, floats initialised before branches) ---


def _roughness_shift(ks_plus, kappa):
    """Delta B(ks+) of the Cebeci-Bradshaw rough log law [-]."""
    shift = 0.0
    if ks_plus > FULLY_ROUGH_KS_PLUS:
        shift = ti.log(1.0 + ROUGHNESS_CONSTANT * ks_plus) / kappa
    elif ks_plus > SMOOTH_KS_PLUS:
        g = (ks_plus - SMOOTH_KS_PLUS) / _TRANSITION_SPAN + ROUGHNESS_CONSTANT * ks_plus
        shift = ti.log(g) / kappa * ti.sin(0.4258 * (ti.log(ks_plus) - 0.811))
    return shift


def _roughness_shift_slope(ks_plus, kappa):
    """d(Delta B)/d(ks+) [-], analytic, for the Newton iteration."""
    slope = 0.0
    if ks_plus > FULLY_ROUGH_KS_PLUS:
        slope = ROUGHNESS_CONSTANT / (kappa * (1.0 + ROUGHNESS_CONSTANT * ks_plus))
    elif ks_plus > SMOOTH_KS_PLUS:
        g = (ks_plus - SMOOTH_KS_PLUS) / _TRANSITION_SPAN + ROUGHNESS_CONSTANT * ks_plus
        dg = 1.0 / _TRANSITION_SPAN + ROUGHNESS_CONSTANT
        arg = 0.4258 * (ti.log(ks_plus) - 0.811)
        # ti.max: ks_plus > 2.25 here anyway; it stops Taichi warning of a division by zero when a
        # kernel passes roughness = 0.0 as a literal (the branch is dead, the constant folded)
        dsin = ti.cos(arg) * 0.4258 / ti.max(ks_plus, SMOOTH_KS_PLUS)
        slope = (dg / g * ti.sin(arg) + ti.log(g) * dsin) / kappa
    return slope


roughness_shift_func = ti.pyfunc(_roughness_shift)
roughness_shift_slope_func = ti.pyfunc(_roughness_shift_slope)


def _u_tau_newton(U, d, rho, mu, kappa, E, y_plus_v, roughness):
    """(u_tau [m/s], Newton steps taken) of the law of the wall (2-53)/(2-54).

    f(u) = U/u - ln(E rho d u / mu)/kappa + Delta B(rho u k_s / mu) = 0, bracketed by
    [u_lam/2, U]: f(u_lam/2) > 0, and u = U is u+ = 1.  A wall so rough that the shifted law has
    no root with u+ >= 1 (fully rough: k_s > E d / (C_s e^kappa) = 12.9 d) gets u_tau = U, i.e.
    tau_w = rho U^2.  Smooth: f is convex decreasing, so Newton from u_lam rises monotonically to
    the root; with roughness a step that leaves the bracket is replaced by bisection.
    """
    u_lam = ti.sqrt(mu * U / (rho * d))  # from u+ = y+
    u = u_lam
    steps = 0
    if rho * u_lam * d / mu >= y_plus_v:
        a = rho * d / mu  # y+ per unit u
        b = rho * roughness / mu  # ks+ per unit u
        lo = 0.5 * u_lam
        hi = 1.0 * U  # float even if a kernel passes an int
        for _ in range(NEWTON_ITERATIONS):
            steps += 1
            ks_plus = b * u
            f = U / u - ti.log(E * a * u) / kappa + roughness_shift_func(ks_plus, kappa)
            fp = -U / (u * u) - 1.0 / (kappa * u) + b * roughness_shift_slope_func(ks_plus, kappa)
            if f > 0.0:
                lo = u
            else:
                hi = u
            u_new = u
            if fp < 0.0:
                u_new = u - f / fp
            if fp >= 0.0 or u_new < lo or u_new > hi:
                u_new = 0.5 * (lo + hi)
            step = u_new - u
            u = u_new
            if ti.abs(step) < NEWTON_TOLERANCE * u:
                break
    return u, steps


u_tau_newton_func = ti.pyfunc(_u_tau_newton)


def _u_tau(U, d, rho, mu, kappa, E, y_plus_v, roughness):
    """Friction velocity u_tau [m/s] (2-53), laminar value below y+_v."""
    u, steps = u_tau_newton_func(U, d, rho, mu, kappa, E, y_plus_v, roughness)
    return u


def _y_plus(u_tau, d, rho, mu):
    """y+ = rho u_tau d / mu [-]."""
    return rho * u_tau * d / mu


def _p_function(Pr, Pr_w, kappa, A):
    """Sub-layer resistance P of Launder & Spalding (2-57) [-]; negative for Pr < Pr_w."""
    return _P_PREFACTOR * ti.sqrt(A / kappa) * (Pr / Pr_w - 1.0) * (Pr_w / Pr) ** 0.25


u_tau_func = ti.pyfunc(_u_tau)
y_plus_func = ti.pyfunc(_y_plus)
p_function_func = ti.pyfunc(_p_function)


def _t_plus(y_plus, Pr, Pr_w, kappa, E, y_plus_t):
    """Dimensionless temperature T+ (2-56) [-]."""
    t = 0.0
    if y_plus < y_plus_t:
        t = Pr * y_plus
    else:
        t = Pr_w * (ti.log(E * y_plus) / kappa + p_function_func(Pr, Pr_w, kappa, VAN_DRIEST_A))
    return t


t_plus_func = ti.pyfunc(_t_plus)


def _wall_shear_stress(U, d, rho, mu, law, kappa, E, y_plus_v, roughness):
    """(tau_w [Pa], u_tau [m/s]) for one element; law: FREE_SLIP, NO_SLIP_LAMINAR, NO_SLIP_TURBULENT."""
    tau = 0.0
    ut = 0.0
    if law == NO_SLIP_LAMINAR:
        tau = mu * U / d
        ut = ti.sqrt(tau / rho)
    elif law == NO_SLIP_TURBULENT:
        ut = u_tau_func(U, d, rho, mu, kappa, E, y_plus_v, roughness)
        tau = rho * ut * ut
    return tau, ut


def _wall_heat_flux(dT, d, rho, cp, k, mu, u_tau, law, Pr_w, kappa, E, y_plus_t):
    """Heat flux q [W/m^2] into the element, dT = T_wall - T_element [K] (2-55)."""
    q = k * dT / d  # conduction: free slip, laminar, and the thermal sub-layer
    if law == NO_SLIP_TURBULENT:
        yp = rho * u_tau * d / mu
        if yp >= y_plus_t:
            Pr = mu * cp / k
            q = rho * cp * u_tau * dT / t_plus_func(yp, Pr, Pr_w, kappa, E, y_plus_t)
    return q


wall_shear_stress_func = ti.pyfunc(_wall_shear_stress)
wall_heat_flux_func = ti.pyfunc(_wall_heat_flux)


# --- public host functions -------------------------------------------------------------------


def _law_code(law):
    if law not in LAW_CODES:
        raise ValueError(f"unknown wall law {law!r}; choose from {sorted(LAW_CODES)}")
    return LAW_CODES[law]


def roughness_shift(ks_plus, kappa=KAPPA):
    """Delta B of the rough log law for ks+ = rho u_tau k_s / mu [-]."""
    return float(_roughness_shift(float(ks_plus), float(kappa)))


def u_tau(U, d, rho, mu, kappa=KAPPA, E=LOG_LAW_E, y_plus_v=Y_PLUS_VISCOUS, roughness=0.0):
    """Friction velocity [m/s] for tangential speed U [m/s] at wall distance d [m]."""
    return float(_u_tau(float(U), float(d), float(rho), float(mu), float(kappa), float(E),
                        float(y_plus_v), float(roughness)))


def y_plus(u_tau, d, rho, mu):
    """y+ = rho u_tau d / mu [-]."""
    return float(_y_plus(float(u_tau), float(d), float(rho), float(mu)))


def p_function(Pr, Pr_w=WALL_PRANDTL, kappa=KAPPA, A=VAN_DRIEST_A):
    """P of (2-57) [-]; water (Pr = 7, Pr_w = 0.85): 37.38."""
    return float(_p_function(float(Pr), float(Pr_w), float(kappa), float(A)))


def thermal_sublayer_y_plus(Pr, Pr_w=WALL_PRANDTL, kappa=KAPPA, E=LOG_LAW_E):
    """y+_T where Pr y+ = Pr_w (ln(E y+)/kappa + P) (host only, float64); water Pr = 7: ~5.7.

    g(y) = Pr y - Pr_w (ln(E y)/kappa + P) is convex with its minimum at y* = Pr_w/(kappa Pr);
    the sub-layer edge is the root above y* (bisection).  ValueError when g(y*) >= 0: the two
    branches never cross (very low Pr, e.g. liquid metals, where P is strongly negative).
    """
    P = p_function(Pr, Pr_w, kappa)

    def g(y):
        return Pr * y - Pr_w * (math.log(E * y) / kappa + P)

    lo = Pr_w / (kappa * Pr)
    if g(lo) >= 0.0:
        raise ValueError(f"T+ = Pr y+ never meets the log law Pr_w (ln(E y+)/kappa + P) for Pr = {Pr}, "
                         f"Pr_w = {Pr_w} (P = {P:.4g}): no thermal sub-layer edge y+_T")
    hi = 2.0 * lo
    while g(hi) < 0.0:  # g grows linearly: a few doublings
        lo, hi = hi, 2.0 * hi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if g(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def t_plus(y_plus, Pr, Pr_w=WALL_PRANDTL, kappa=KAPPA, E=LOG_LAW_E, y_plus_t=None):
    """T+ of (2-56) [-]; y_plus_t None: :func:`thermal_sublayer_y_plus` of the same constants."""
    if y_plus_t is None:
        y_plus_t = thermal_sublayer_y_plus(Pr, Pr_w, kappa, E)
    return float(_t_plus(float(y_plus), float(Pr), float(Pr_w), float(kappa), float(E), float(y_plus_t)))


def wall_shear_stress(U, d, rho, mu, law="no_slip_laminar", kappa=KAPPA, E=LOG_LAW_E,
                      y_plus_v=Y_PLUS_VISCOUS, roughness=0.0):
    """(tau_w [Pa], u_tau [m/s]); law "free_slip", "no_slip_laminar" or "no_slip_turbulent"."""
    tau, ut = _wall_shear_stress(float(U), float(d), float(rho), float(mu), _law_code(law), float(kappa),
                                 float(E), float(y_plus_v), float(roughness))
    return float(tau), float(ut)


def wall_heat_flux(dT, d, rho, cp, k, mu, u_tau, law="no_slip_laminar", Pr_w=WALL_PRANDTL, kappa=KAPPA,
                   E=LOG_LAW_E, y_plus_t=None):
    """q [W/m^2] into the element for dT = T_wall - T_element [K]; y_plus_t None: computed from Pr."""
    code = _law_code(law)
    if y_plus_t is None:
        y_plus_t = thermal_sublayer_y_plus(mu * cp / k, Pr_w, kappa, E) if code == NO_SLIP_TURBULENT else 0.0
    return float(_wall_heat_flux(float(dT), float(d), float(rho), float(cp), float(k), float(mu), float(u_tau),
                                 code, float(Pr_w), float(kappa), float(E), float(y_plus_t)))
