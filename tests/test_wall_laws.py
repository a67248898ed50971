"""Wall laws (taichi_sph.walls.wall_laws), docs/walls.md eqs. (2-51)..(2-57).

- u_tau solves the smooth and the rough (Cebeci-Bradshaw) log law: relative residual < 1e-6
  (measured <= 1e-12: Newton stops at a relative step of 1e-6, and converges quadratically);
  the iteration cap is not reached from y+ = 11.3 to Re_d = 1e8 with k_s up to 10 d.
- Viscous sub-layer: laminar u_tau, turbulent shear = laminar shear (1e-6 relative); the two
  branches meet at y+_v (1e-4 relative); tau_w increases with U.
- Roughness shift: zero up to ks+ = 2.25, the fully rough formula above 90, continuous at both
  ends, analytic slope = finite difference; rough walls carry more shear.
- P-function (water: 37.38), T+ in both branches, y+_T (water 5.7, air 11.8); heat flux:
  conduction in the thermal sub-layer (1e-6), rho cp u_tau dT / T+ above it.
- The ti.func versions in one f64 Taichi kernel give the Python numbers to 1e-9 relative.

All reference values are written out with ``math`` here, not taken from the module.
"""

import math

import numpy as np
import pytest
import taichi as ti

from taichi_sph import backend
from taichi_sph.walls import wall_laws as wl

RHO, MU = 1000.0, 1e-3  # water [kg/m^3], [Pa s]
CP, K_WATER = 4182.0, 0.5975  # [J/(kg K)], [W/(m K)]: Pr = MU CP / K = 7.0
K_AIR_LIKE = MU * CP / 0.71  # same fluid with Pr = 0.71 (air's Prandtl number)
KAPPA, E = 0.4187, 9.793
C_S = 0.5


def log_law_residual(U, d, u, ks=0.0):
    """|U/u - (ln(E y+)/kappa - Delta B(ks+))| / (U/u), Delta B written out from the formula."""
    yp = RHO * u * d / MU
    ksp = RHO * u * ks / MU
    if ksp <= 2.25:
        shift = 0.0
    elif ksp <= 90.0:
        shift = math.log((ksp - 2.25) / 87.75 + C_S * ksp) / KAPPA * math.sin(0.4258 * (math.log(ksp) - 0.811))
    else:
        shift = math.log(1.0 + C_S * ksp) / KAPPA
    u_plus = U / u
    return abs(u_plus - (math.log(E * yp) / KAPPA - shift)) / u_plus


def u_for_re(re, d):
    """U [m/s] with Re_d = rho U d / mu = re."""
    return re * MU / (RHO * d)


# ---------------------------------------------------------------------------------------
# shear


# (Re_d, d): laminar y+ from 12 (just above y+_v) to 1e4
LOG_CASES = [(150.0, 1e-3), (1e3, 1e-3), (1e4, 1e-2), (1e5, 1e-3), (1e6, 1e-4), (1e7, 1e-2), (1e8, 1e-3)]


@pytest.mark.parametrize("re,d", LOG_CASES)
def test_u_tau_solves_smooth_log_law(re, d):
    U = u_for_re(re, d)
    u = wl.u_tau(U, d, RHO, MU)
    assert RHO * u * d / MU >= wl.Y_PLUS_VISCOUS
    assert log_law_residual(U, d, u) < 1e-6


@pytest.mark.parametrize("re,d", LOG_CASES)
@pytest.mark.parametrize("ks_over_d", [0.01, 0.1, 1.0, 10.0])
def test_u_tau_solves_rough_log_law(re, d, ks_over_d):
    U = u_for_re(re, d)
    u = wl.u_tau(U, d, RHO, MU, roughness=ks_over_d * d)
    assert log_law_residual(U, d, u, ks_over_d * d) < 1e-6


def test_rough_cases_cover_all_three_regimes():
    """The cases above reach smooth, transitional and fully rough ks+ (else they test less)."""
    ksp = [RHO * wl.u_tau(u_for_re(re, d), d, RHO, MU, roughness=f * d) * f * d / MU
           for re, d in LOG_CASES for f in (0.01, 0.1, 1.0, 10.0)]
    assert min(ksp) <= 2.25 and any(2.25 < k <= 90.0 for k in ksp) and max(ksp) > 90.0


def test_newton_converges_well_inside_the_cap():
    """y+ = 11.3 .. Re_d = 1e8, k_s = 0 .. 10 d.  Measured (float64): at most 13 steps smooth,
    18 with k_s = 10 d; the cap is NEWTON_ITERATIONS = 40."""
    worst = 0
    for ks_over_d in (0.0, 0.01, 1.0, 10.0):
        for d in (1e-4, 1e-2):
            for re in np.logspace(math.log10(11.3 ** 2), 8.0, 60):
                U = u_for_re(re, d)
                u, steps = wl._u_tau_newton(U, d, RHO, MU, KAPPA, E, wl.Y_PLUS_VISCOUS, ks_over_d * d)
                assert log_law_residual(U, d, u, ks_over_d * d) < 1e-6
                worst = max(worst, steps)
    assert worst <= 25 < wl.NEWTON_ITERATIONS


@pytest.mark.parametrize("re,d", [(1.0, 1e-3), (50.0, 1e-3), (120.0, 1e-2)])
def test_viscous_sublayer_is_laminar(re, d):
    U = u_for_re(re, d)
    u_lam = math.sqrt(MU * U / (RHO * d))
    assert RHO * u_lam * d / MU < wl.Y_PLUS_VISCOUS
    assert wl.u_tau(U, d, RHO, MU) == pytest.approx(u_lam, rel=1e-12)
    tau_t, u_t = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_turbulent")
    tau_l, u_l = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_laminar")
    assert tau_l == pytest.approx(MU * U / d, rel=1e-12)
    assert tau_t == pytest.approx(tau_l, rel=1e-6)
    assert u_t == pytest.approx(u_l, rel=1e-6)


def test_branches_meet_at_y_plus_v():
    """Laminar y+ just below / above 11.225: the log-law u_tau meets the laminar one (the
    defaults' fixed point is 11.2247, so the jump is ~1e-5 relative)."""
    d = 1e-3
    below = u_for_re(wl.Y_PLUS_VISCOUS ** 2 * (1.0 - 1e-9), d)
    above = u_for_re(wl.Y_PLUS_VISCOUS ** 2 * (1.0 + 1e-9), d)
    u_below, u_above = wl.u_tau(below, d, RHO, MU), wl.u_tau(above, d, RHO, MU)
    assert RHO * u_below * d / MU < wl.Y_PLUS_VISCOUS <= RHO * u_above * d / MU
    assert u_above == pytest.approx(u_below, rel=1e-4)


@pytest.mark.parametrize("ks", [0.0, 1e-4, 1e-2])
def test_shear_increases_with_speed(ks):
    d = 1e-3
    taus = [wl.wall_shear_stress(u_for_re(re, d), d, RHO, MU, "no_slip_turbulent", roughness=ks)[0]
            for re in np.logspace(0.0, 8.0, 400)]
    assert np.all(np.diff(taus) > 0.0)


def test_zero_speed_gives_zero_without_nan():
    for law in wl.LAW_CODES:
        tau, u = wl.wall_shear_stress(0.0, 1e-3, RHO, MU, law, roughness=1e-3)
        assert tau == 0.0 and u == 0.0
    assert wl.u_tau(0.0, 1e-3, RHO, MU) == 0.0


def test_free_slip_and_unknown_law():
    assert wl.wall_shear_stress(1.0, 1e-3, RHO, MU, "free_slip") == (0.0, 0.0)
    with pytest.raises(ValueError, match="unknown wall law 'slip'"):
        wl.wall_shear_stress(1.0, 1e-3, RHO, MU, "slip")


# ---------------------------------------------------------------------------------------
# roughness


def test_roughness_shift_regimes():
    for ksp in (0.0, 1.0, 2.25):
        assert wl.roughness_shift(ksp) == 0.0
    for ksp in (90.5, 200.0, 1e5):
        assert wl.roughness_shift(ksp) == pytest.approx(math.log(1.0 + C_S * ksp) / KAPPA, rel=1e-14)
    ksp = 20.0  # transitional, written out
    expected = math.log((ksp - 2.25) / 87.75 + C_S * ksp) / KAPPA * math.sin(0.4258 * (math.log(ksp) - 0.811))
    assert wl.roughness_shift(ksp) == pytest.approx(expected, rel=1e-14)


def test_roughness_shift_is_continuous():
    """Jumps measured: 8.4e-6 at ks+ = 2.25 (sin(0.4258 (ln 2.25 - 0.811)) = -3e-5, not 0) and
    ~1e-8 at 90 (the sine reaches 1 there); 1e-4 in Delta B is 1e-5 of a typical u+."""
    eps = 1e-9
    assert abs(wl.roughness_shift(2.25 + eps) - wl.roughness_shift(2.25)) < 1e-4
    assert abs(wl.roughness_shift(90.0 + eps) - wl.roughness_shift(90.0)) < 1e-4


@pytest.mark.parametrize("ksp", [3.0, 10.0, 50.0, 89.0, 91.0, 1e3])
def test_roughness_slope_matches_finite_difference(ksp):
    h = 1e-6 * ksp
    fd = (wl.roughness_shift(ksp + h) - wl.roughness_shift(ksp - h)) / (2.0 * h)
    assert wl._roughness_shift_slope(ksp, KAPPA) == pytest.approx(fd, rel=1e-6)


def test_hydraulically_smooth_roughness_changes_nothing():
    d, U = 1e-3, u_for_re(1e5, 1e-3)
    u_smooth = wl.u_tau(U, d, RHO, MU)
    ks = 2.0 * MU / (RHO * u_smooth)  # ks+ = 2 < 2.25 at the solution
    assert wl.u_tau(U, d, RHO, MU, roughness=ks) == u_smooth


@pytest.mark.parametrize("ks_over_d", [0.1, 1.0, 10.0])
def test_rough_wall_carries_more_shear(ks_over_d):
    d, U = 1e-3, u_for_re(1e5, 1e-3)
    smooth = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_turbulent")[0]
    rough = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_turbulent", roughness=ks_over_d * d)[0]
    assert rough > smooth


# ---------------------------------------------------------------------------------------
# heat


def p_by_hand(pr, pr_w=0.85):
    return (math.pi / 4.0) / math.sin(math.pi / 4.0) * math.sqrt(26.0 / KAPPA) * (pr / pr_w - 1.0) \
        * (pr_w / pr) ** 0.25


def test_p_function_water():
    """Water, Pr = 7, Pr_w = 0.85: P = 1.1107 * 7.8801 * 7.2353 * 0.5903 = 37.38."""
    p = wl.p_function(7.0, 0.85)
    assert p == pytest.approx(p_by_hand(7.0), rel=1e-12)
    assert abs(p - 37.38) < 0.1


def test_t_plus_branches_water():
    pr, ypt = 7.0, wl.thermal_sublayer_y_plus(7.0)
    assert wl.t_plus(3.0, pr, y_plus_t=ypt) == pytest.approx(21.0, rel=1e-14)
    expected = 0.85 * (math.log(E * 100.0) / KAPPA + p_by_hand(pr))
    assert wl.t_plus(100.0, pr) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("pr,expected,tol", [(7.0, 5.7, 0.05), (0.71, 11.8, 0.1)])
def test_thermal_sublayer_edge(pr, expected, tol):
    """Water y+_T = 5.70, air (Pr = 0.71, P = -1.51 < 0) 11.82: where the branches meet."""
    ypt = wl.thermal_sublayer_y_plus(pr)
    assert abs(ypt - expected) < tol
    log_branch = 0.85 * (math.log(E * ypt) / KAPPA + p_by_hand(pr))
    assert pr * ypt == pytest.approx(log_branch, rel=1e-10)
    assert wl.t_plus(ypt * (1 - 1e-9), pr) == pytest.approx(wl.t_plus(ypt, pr), rel=1e-6)


def test_air_p_is_negative():
    assert wl.p_function(0.71) == pytest.approx(p_by_hand(0.71), rel=1e-12) and wl.p_function(0.71) < 0.0


def test_no_thermal_sublayer_edge_raises():
    """Liquid metal (Pr = 0.01): P = -26, Pr y+ stays above the log branch everywhere."""
    with pytest.raises(ValueError, match="never meets"):
        wl.thermal_sublayer_y_plus(0.01)


@pytest.mark.parametrize("k", [K_WATER, K_AIR_LIKE])
def test_turbulent_heat_flux(k):
    pr = MU * CP / k
    ypt = wl.thermal_sublayer_y_plus(pr)
    dT, d = 5.0, 1e-3
    conduction = k * dT / d
    for law in ("free_slip", "no_slip_laminar"):
        assert wl.wall_heat_flux(dT, d, RHO, CP, k, MU, 0.3, law) == pytest.approx(conduction, rel=1e-14)
    # thermal sub-layer: y+ = 0.5 y+_T, and u_tau = 0 (no flow)
    for u in (0.5 * ypt * MU / (RHO * d), 0.0):
        q = wl.wall_heat_flux(dT, d, RHO, CP, k, MU, u, "no_slip_turbulent")
        assert q == pytest.approx(conduction, rel=1e-6)
    # log layer: y+ = 200
    u = 200.0 * MU / (RHO * d)
    t_plus = 0.85 * (math.log(E * 200.0) / KAPPA + p_by_hand(pr))
    q = wl.wall_heat_flux(dT, d, RHO, CP, k, MU, u, "no_slip_turbulent", y_plus_t=ypt)
    assert q == pytest.approx(RHO * CP * u * dT / t_plus, rel=1e-12)
    # the sub-layer formula written as (2-55) with T+ = Pr y+ is conduction: the identity
    u = 0.5 * ypt * MU / (RHO * d)
    assert RHO * CP * u * dT / (pr * RHO * u * d / MU) == pytest.approx(conduction, rel=1e-12)


def test_y_plus():
    assert wl.y_plus(0.05, 1e-3, RHO, MU) == pytest.approx(50.0, rel=1e-14)


# ---------------------------------------------------------------------------------------
# the same bodies inside a Taichi kernel

# U [m/s], d [m], roughness [m], dT [K], k [W/(m K)]
KERNEL_CASES = [
    (0.0, 1e-3, 0.0, 3.0, K_WATER),  # no flow
    (0.05, 1e-3, 0.0, 3.0, K_WATER),  # viscous sub-layer (Re_d 50)
    (1.0, 1e-3, 0.0, -2.0, K_WATER),  # log layer
    (2.0, 1e-2, 1e-4, 1.0, K_AIR_LIKE),  # transitional roughness
    (5.0, 1e-3, 1e-2, 4.0, K_AIR_LIKE),  # fully rough, k_s = 10 d
    (40.0, 2e-3, 0.0, 7.0, K_WATER),  # Re_d 8e4
]
N_OUT = 13


@pytest.fixture(scope="module")
def taichi_f64():
    previous = backend.precision()
    backend.init("cpu", "f64")
    yield
    backend.init("cpu", previous)


def python_row(U, d, ks, dT, k):
    pr = MU * CP / k
    ypt = wl.thermal_sublayer_y_plus(pr)
    tau_l, u_l = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_laminar")
    tau_t, u_t = wl.wall_shear_stress(U, d, RHO, MU, "no_slip_turbulent", roughness=ks)
    tau_f, u_f = wl.wall_shear_stress(U, d, RHO, MU, "free_slip")
    yp = wl.y_plus(u_t, d, RHO, MU)
    return [wl.u_tau(U, d, RHO, MU, roughness=ks), tau_l, u_l, tau_t, u_t, tau_f + u_f, yp,
            wl.roughness_shift(RHO * u_t * ks / MU), wl.p_function(pr), wl.t_plus(yp + 1.0, pr, y_plus_t=ypt),
            wl.wall_heat_flux(dT, d, RHO, CP, k, MU, u_l, "no_slip_laminar"),
            wl.wall_heat_flux(dT, d, RHO, CP, k, MU, u_t, "no_slip_turbulent", y_plus_t=ypt),
            wl.wall_heat_flux(dT, d, RHO, CP, k, MU, 0.0, "free_slip")]


def test_kernel_matches_python(taichi_f64):
    n = len(KERNEL_CASES)
    inp = ti.field(ti.f64, (n, 6))
    out = ti.field(ti.f64, (n, N_OUT))
    inp.from_numpy(np.array([[U, d, ks, dT, k, wl.thermal_sublayer_y_plus(MU * CP / k)]
                             for U, d, ks, dT, k in KERNEL_CASES]))

    @ti.kernel
    def run():
        for i in range(n):
            U, d, ks, dT, k, ypt = inp[i, 0], inp[i, 1], inp[i, 2], inp[i, 3], inp[i, 4], inp[i, 5]
            pr = MU * CP / k
            tau_l, u_l = wl.wall_shear_stress_func(U, d, RHO, MU, wl.NO_SLIP_LAMINAR, KAPPA, E, wl.Y_PLUS_VISCOUS, 0.0)
            tau_t, u_t = wl.wall_shear_stress_func(U, d, RHO, MU, wl.NO_SLIP_TURBULENT, KAPPA, E,
                                                   wl.Y_PLUS_VISCOUS, ks)
            tau_f, u_f = wl.wall_shear_stress_func(U, d, RHO, MU, wl.FREE_SLIP, KAPPA, E, wl.Y_PLUS_VISCOUS, 0.0)
            yp = wl.y_plus_func(u_t, d, RHO, MU)
            out[i, 0] = wl.u_tau_func(U, d, RHO, MU, KAPPA, E, wl.Y_PLUS_VISCOUS, ks)
            out[i, 1] = tau_l
            out[i, 2] = u_l
            out[i, 3] = tau_t
            out[i, 4] = u_t
            out[i, 5] = tau_f + u_f
            out[i, 6] = yp
            out[i, 7] = wl.roughness_shift_func(RHO * u_t * ks / MU, KAPPA)
            out[i, 8] = wl.p_function_func(pr, wl.WALL_PRANDTL, KAPPA, wl.VAN_DRIEST_A)
            out[i, 9] = wl.t_plus_func(yp + 1.0, pr, wl.WALL_PRANDTL, KAPPA, E, ypt)
            out[i, 10] = wl.wall_heat_flux_func(dT, d, RHO, CP, k, MU, u_l, wl.NO_SLIP_LAMINAR, wl.WALL_PRANDTL,
                                                KAPPA, E, ypt)
            out[i, 11] = wl.wall_heat_flux_func(dT, d, RHO, CP, k, MU, u_t, wl.NO_SLIP_TURBULENT,
                                                wl.WALL_PRANDTL, KAPPA, E, ypt)
            out[i, 12] = wl.wall_heat_flux_func(dT, d, RHO, CP, k, MU, 0.0, wl.FREE_SLIP, wl.WALL_PRANDTL,
                                                KAPPA, E, ypt)

    run()
    got = out.to_numpy()
    expected = np.array([python_row(*case) for case in KERNEL_CASES])
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-300)
    # the cases reach both sides of y+_v, of y+_T and all three roughness regimes
    assert got[:, 6].min() < wl.Y_PLUS_VISCOUS < got[:, 6].max()
    ksp = RHO * got[:, 4] * np.array([c[2] for c in KERNEL_CASES]) / MU
    assert np.any((ksp > 2.25) & (ksp <= 90.0)) and np.any(ksp > 90.0)
