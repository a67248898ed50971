"""Heat transfer: m c_p dT/dt = sum Q (docs/fluid.md (F-20), (F-21); docs/walls.md 2-55..2-57).

Three simulations (compiling one costs ~5-10 s on this CPU, so each holds several checks):

1. Single elements (no SPH neighbours), each resting under gravity on its own wall at
   d = s0/2 (critically damped spring), T0 = 350 K against T_w = 300 K, Pr = 2:
   - laminar wall, element at rest: T = T_w + (T0 - T_w) exp(-t / tau), tau = d m c_p /
     (k A) = s0^2 / (2 alpha) = 0.1 s; max error 1e-3 of T0 - T_w (measured 3.5e-4; explicit
     Euler on T at dt / tau = 1e-3 gives ~2e-4);
   - turbulent walls, elements sliding at y+ = 35 (log layer), 10 (between y+_T = 8.56 and
     y+_v = 11.225) and 5 (thermal sub-layer): Q equals A times the Python wall_heat_flux
     within 1e-4 (measured <= 1.7e-6), at the first force evaluation and at step 50 (y+ then
     28.8, 9.5, 4.8); in the sub-layer that is conduction k A dT / d.
2. Fluid at rest, s0 = 1 mm, water-like (k = 0.6, c_p = 4180, alpha = 1.435e-7 m2/s),
   viscosity 1e-4 Pa s and c = 1e-4 m/s so that the thermal limit 0.1 rho c_p h^2 / k =
   1.18 s sets the step (510 steps to 600 s), periodic x (10 s0 wide); three regions, each
   beyond the stored band of the others' walls:
   - a semi-infinite slab: wall at y = 0 held at T_s = 320 K, fluid at T_i = 300 K, 40 s0
     deep, free top: theta = (T - T_s)/(T_i - T_s) against erf(y / (2 sqrt(alpha t))) from
     cases/data/conduction_semi_infinite_erfc.csv, max error <= 0.02 at t = 100 s and 300 s
     (measured 0.0122 and 0.0075, both at the second layer, y = 1.5 s0); surface heat rate
     against k (T_s - T_i) / sqrt(pi alpha t) x width within 3 % (measured +0.85 %, +0.28 %);
   - a coarse heated plate (cases/heated_plate_2d.toml at 10 elements across): 310 K and
     290 K plates 10 mm apart, steady at 600 s (slowest mode e-folds in L^2/(pi^2 alpha) =
     71 s): profile within 2 % of dT of its least-squares line (measured 0.20 %), heat in =
     heat out within 2 % (0.04 %), against Fourier k dT / L x width = 12 W/m within 3 %
     (measured 12.220 in, 12.225 out: +1.8 %; the fitted line reaches T_w 0.07 s0 inside the
     fluid at both plates, i.e. its slope is 1.4 % steep);
   - an adiabatic channel (floor and lid adiabatic), lower half at 290 K, upper at 310 K:
     sum m c_p T constant within 1e-5 (measured 3.6e-8) while the lower half warms 290 -> 299 K.
   The blocks set their own `temperature` (305 K for the plate; the slab takes the fluid's
   initial_temperature): checked at t = 0.
3. cases/heated_channel_2d.toml for 0.5 s (4180 steps): the bottom wall's heat, summed
   over the run (trapezoid of sim.wall_heat() at every step), against the rise of
   sim.thermal_energy() within 1e-3; the adiabatic top wall's heat is exactly 0 at every
   step.  Measured: -2.7e-5 (trapezoid) and -1.6e-7 for the integrator's own sum dt Q, in
   f32.  Temperatures are stored relative to the fluid's initial temperature: before that,
   each step's ~4e-4 K increment was about 14 ulps of T = 300 K, its rounding was biased,
   and f32 lost 1.04 % of the heat.

Runtime ~30 s on 2 CPU cores (most of it compiling).
"""

import math
from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.validation import ENERGY_BALANCE_TOL, FOURIER_TOL, HEAT_IN_OUT_TOL, LINEAR_PROFILE_TOL
from taichi_sph.walls import wall_laws as wl

pytestmark = pytest.mark.validation  # five heat-transfer runs, 22-43 s each (baseline)

ROOT = Path(__file__).resolve().parents[1]

# --- 1: single elements ---------------------------------------------------------------
S0 = 0.01  # m
RHO, MU = 1000.0, 1.0  # kg/m3, Pa s
CP = 4180.0  # J/(kg K)
PR = 2.0  # Prandtl number: k = mu c_p / Pr
K = MU * CP / PR  # W/(m K): alpha = 5e-4 m2/s
G = 9.81
C = 30.0  # m/s: resting overlap 2.2e-6 m = 4.4e-4 d
DT = 1.0e-4  # s (limits: wall contact 1.15e-4, thermal 3.4e-2)
T_W, T_0 = 300.0, 350.0  # K
D = S0 / 2
A = S0  # m (2D: per m depth)
LANE = 10 * S0
TAU_T = D * RHO * S0 ** 2 * CP / (K * A)  # 0.1 s
T_END_1 = 0.2  # s
INSTANT_STEP = 50  # a step whose loads are compared (t = 5 ms: the y+ = 35 element is still at y+ ~ 30)
Y_PLUS_T = wl.thermal_sublayer_y_plus(PR)  # 8.56


def slide_speed(y_plus):
    """U [m/s] at which the element sits at y+ (log law above y+_v, u+ = y+ below)."""
    ut = y_plus * MU / (RHO * D)
    return ut * math.log(wl.LOG_LAW_E * y_plus) / wl.KAPPA if y_plus >= wl.Y_PLUS_VISCOUS else y_plus * ut


LANES = {"laminar": 0.0, "log": slide_speed(35.0), "between": slide_speed(10.0), "sub": slide_speed(5.0)}
NAMES = list(LANES)  # lane k: wall at y = k LANE


def _element(k, speed):
    y = k * LANE + D
    return {"min": [0.05 - S0 / 2, y - S0 / 2], "max": [0.05 + S0 / 2, y + S0 / 2], "initial_velocity": [speed, 0.0],
            "hydrostatic": False, "temperature": T_0}


def _heated(name, k):
    law = "no_slip_laminar" if name == "laminar" else "no_slip_turbulent"
    wall = {"name": name, "boundary_type": law, "damping_factor": 1.0,
            "thermal_boundary_type": "fixed_temperature", "temperature": T_W}
    if k == 0:
        return {**wall, "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]}
    return {**wall, "shape": "polyline", "points": [[-1.0, k * LANE], [1.2, k * LANE]]}


SINGLE = {
    "case": {"name": "thermal_single", "dimension": 2, "end_time": T_END_1, "output_interval": T_END_1},
    "domain": {"min": [0.0, -0.05], "max": [0.2, len(LANES) * LANE], "periodic": [True, False]},
    "fluid": {"density": RHO, "viscosity": MU, "sound_speed": C, "gravity": [0.0, -G], "specific_heat": CP,
              "thermal_conductivity": K, "initial_temperature": T_W},
    "thermal": {"enabled": True},
    "method": {"element_size": S0, "fixed_time_step": DT},
    "fluid_blocks": [_element(k, u) for k, u in enumerate(LANES.values())],
    "walls": [_heated(name, k) for k, name in enumerate(NAMES)],
}


def _by_lane(x):
    return np.argsort(np.round(x[:, 1] / LANE))


@pytest.fixture(scope="module")
def single():
    sim = Simulation.from_dict(SINGLE, arch="cpu")
    o = _by_lane(sim.positions())
    out = {"sim": sim, "warnings": list(sim.warnings), "heat0": sim.wall_heat(), "shear0": sim.wall_shear(),
           "T0": sim.temperatures()[o].astype(float)}
    t, temps = [0.0], [out["T0"]]
    clock = [0.0, 0.0]

    def record(s):
        clock[:] = [clock[1], s.time]
        o = _by_lane(s.positions())
        if s.steps % 10 == 0:
            t.append(s.time)
            temps.append(s.temperatures()[o].astype(float))
        if s.steps == INSTANT_STEP:
            dt = clock[1] - clock[0]
            # what this step's force evaluation saw: v(n+1/2) = v(n+1) - dt/2 a(n+1), T(n)
            out["instant"] = {
                "x": s.positions()[o].astype(float),
                "v_half": (s.velocities().astype(float) - 0.5 * dt * s.accelerations())[o],
                "T_before": (s.temperatures().astype(float) - dt * s.state.to_numpy("dTdt"))[o],
                "heat": s.wall_heat(), "shear": s.wall_shear()}

    sim.run(until=T_END_1, callback=record)
    out["t"], out["T"] = np.array(t), np.array(temps)
    return out


def test_single_element_cooled_by_a_laminar_wall(single):
    """No neighbours, fixed-temperature laminar wall at d = s0/2: Q = k A (T_w - T)/d, so
    T = T_w + (T0 - T_w) exp(-t k A / (d m c_p)); max error <= 1e-3 (T0 - T_w) over two
    time constants (measured 3.5e-4)."""
    k = NAMES.index("laminar")
    exact = T_W + (T_0 - T_W) * np.exp(-single["t"] / TAU_T)
    err = np.max(np.abs(single["T"][:, k] - exact)) / (T_0 - T_W)
    assert err <= 1e-3
    assert single["T"][-1, k] < T_W + 0.14 * (T_0 - T_W)  # e^-2 = 0.135: it did cool
    assert single["heat0"]["laminar"] == pytest.approx(K * A * (T_W - T_0) / D, rel=1e-5)
    assert not single["warnings"]


def _python_heat(dT, d, speed):
    """(Q [W/m] of A wall_heat_flux on a turbulent wall, u_tau [m/s]) for the Python wall laws."""
    ut = wl.u_tau(speed, d, RHO, MU)
    return A * wl.wall_heat_flux(dT, d, RHO, CP, K, MU, ut, "no_slip_turbulent"), ut


@pytest.mark.parametrize("name", ["log", "between", "sub"])
def test_turbulent_wall_heat_matches_the_wall_function(single, name):
    """Fixed-temperature turbulent wall, element sliding at U: Q = A rho c_p u_tau dT / T+
    (2-55..2-57) equals A wall_heat_flux(...) of taichi_sph.walls.wall_laws within 1e-4
    (measured <= 1.7e-6), at the first force evaluation (U0, T0) and at step 50
    (v(n+1/2), T(n): what that evaluation saw; y+ then 28.8, 9.5, 4.8).  y+ = 35 is in the
    log layer of both laws, y+ = 10 has the laminar u_tau but T+ on its log branch
    (y+_T = 8.56 < 10 < y+_v), and y+ = 5 is in the thermal sub-layer, where Q is
    conduction k A dT / d."""
    k = NAMES.index(name)
    q0, ut0 = _python_heat(T_W - T_0, D, LANES[name])
    assert single["shear0"][name]["u_tau"] == pytest.approx(ut0, rel=1e-5)
    assert single["heat0"][name] == pytest.approx(q0, rel=1e-4)
    y0 = single["shear0"][name]["y_plus"]
    conduction = K * A * (T_W - T_0) / D
    if name == "sub":
        assert y0 < Y_PLUS_T
        assert single["heat0"][name] == pytest.approx(conduction, rel=1e-4)
    else:
        assert y0 > Y_PLUS_T
        t_plus = wl.t_plus(y0, PR)
        assert t_plus == pytest.approx(wl.WALL_PRANDTL * (math.log(wl.LOG_LAW_E * y0) / wl.KAPPA
                                                         + wl.p_function(PR)), rel=1e-9)
        assert single["heat0"][name] == pytest.approx(RHO * CP * ut0 * A * (T_W - T_0) / t_plus, rel=1e-4)
        # above y+_T, T+ < Pr y+: the wall function carries more than conduction (x1.15 at y+ = 10, x3.5 at 35)
        assert abs(single["heat0"][name]) > 1.1 * abs(conduction)
    if name == "log":
        assert y0 > 30.0
    # a later step: the element has slowed down and cooled
    inst = single["instant"]
    d = inst["x"][k, 1] - k * LANE
    speed = abs(inst["v_half"][k, 0])
    dT = T_W - inst["T_before"][k]
    q1, ut1 = _python_heat(dT, d, speed)
    assert inst["shear"][name]["u_tau"] == pytest.approx(ut1, rel=1e-4)
    assert inst["heat"][name] == pytest.approx(q1, rel=1e-4)
    assert (inst["shear"][name]["y_plus"] > Y_PLUS_T) == (name != "sub")
    assert speed < 0.999 * LANES[name] and abs(dT) < abs(T_W - T_0)  # a different state


# --- 2: conduction at rest ---------------------------------------------------------------
S0C = 1e-3  # m
K_W, CP_W = 0.6, 4180.0  # W/(m K), J/(kg K)
ALPHA = K_W / (RHO * CP_W)  # 1.435e-7 m2/s
WIDTH = 10 * S0C  # periodic x
T_I, T_S = 300.0, 320.0  # K: slab initial, surface
SLAB = 40 * S0C
PLATE_Y, GAP = 60 * S0C, 10 * S0C  # hot plate at y = PLATE_Y, cold plate GAP above
T_HOT, T_COLD, T_PLATE0 = 310.0, 290.0, 305.0
BOX_Y, BOX_H = PLATE_Y + GAP + 20 * S0C, 20 * S0C  # adiabatic channel
T_LOW, T_HIGH = 290.0, 310.0
SLAB_TIMES = (100.0, 300.0)  # s
T_END_2 = 600.0  # s


def _block(y0, y1, temperature=None):
    b = {"min": [0.0, y0], "max": [WIDTH, y1], "hydrostatic": False}
    if temperature is not None:
        b["temperature"] = temperature
    return b


def _line(name, y, temperature=None):
    w = {"name": name, "shape": "polyline", "points": [[-1.0, y], [1.0, y]]}
    if temperature is not None:
        w.update(thermal_boundary_type="fixed_temperature", temperature=temperature)
    return w


AT_REST = {
    "case": {"name": "conduction", "dimension": 2, "end_time": T_END_2, "output_interval": T_END_2},
    "domain": {"min": [0.0, -5 * S0C], "max": [WIDTH, BOX_Y + BOX_H + 5 * S0C], "periodic": [True, False]},
    "fluid": {"density": RHO, "viscosity": 1e-4, "sound_speed": 1e-4, "gravity": [0.0, 0.0],
              "specific_heat": CP_W, "thermal_conductivity": K_W, "initial_temperature": T_I},
    "thermal": {"enabled": True},
    "method": {"element_size": S0C},
    "fluid_blocks": [_block(0.0, SLAB), _block(PLATE_Y, PLATE_Y + GAP, T_PLATE0),
                     _block(BOX_Y, BOX_Y + BOX_H / 2, T_LOW), _block(BOX_Y + BOX_H / 2, BOX_Y + BOX_H, T_HIGH)],
    "walls": [{"name": "surface", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0],
               "thermal_boundary_type": "fixed_temperature", "temperature": T_S},
              _line("hot", PLATE_Y, T_HOT), _line("cold", PLATE_Y + GAP, T_COLD),
              _line("box_floor", BOX_Y),
              {"name": "box_lid", "shape": "plane", "point": [0.0, BOX_Y + BOX_H], "normal": [0.0, -1.0]}],
}


@pytest.fixture(scope="module")
def at_rest():
    sim = Simulation.from_dict(AT_REST, arch="cpu")
    out = {"sim": sim, "limits": sim.info()["time_step_limits_s"], "dt": sim.time_step, "snap": {}}

    def snap():
        out["snap"][sim.time] = {"x": sim.positions().astype(float), "T": sim.temperatures().astype(float),
                                 "heat": sim.wall_heat()}

    snap()
    for t in SLAB_TIMES + (T_END_2 - 100.0, T_END_2):
        sim.run(until=t)
        snap()
    out["steps"] = sim.steps
    return out


def _region(s, lo, hi):
    y = s["x"][:, 1]
    return (y > lo) & (y < hi)


def _erf_table():
    """(eta, theta_erf) of the CSV: '#' comment lines, then a header row."""
    lines = [ln for ln in (ROOT / "cases/data/conduction_semi_infinite_erfc.csv").read_text().splitlines()
             if ln.strip() and not ln.startswith("#")]
    header = lines[0].split(",")
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    return rows[:, header.index("eta")], rows[:, header.index("theta_erf")]


def test_block_temperatures(at_rest):
    """[[fluid_blocks]] temperature sets each block's initial temperature; a block without
    one takes [fluid] initial_temperature (exact)."""
    s = at_rest["snap"][0.0]
    expect = [((-1.0, SLAB), T_I, 400), ((PLATE_Y, PLATE_Y + GAP), T_PLATE0, 100),
              ((BOX_Y, BOX_Y + BOX_H / 2), T_LOW, 100), ((BOX_Y + BOX_H / 2, BOX_Y + BOX_H), T_HIGH, 100)]
    n = 0
    for (lo, hi), temp, count in expect:
        r = _region(s, lo, hi)
        assert r.sum() == count
        assert np.all(s["T"][r] == temp)
        n += r.sum()
    assert n == at_rest["sim"].n_particles


def test_thermal_limit_sets_the_step(at_rest):
    """The step is the thermal limit 0.1 rho c_p h^2 / k (h = 1.3 s0): 1.18 s."""
    h = 1.3 * S0C
    lim = at_rest["limits"]
    assert lim["thermal"] == pytest.approx(0.1 * RHO * CP_W * h ** 2 / K_W, rel=1e-6)  # k, c_p: f32 fields
    assert at_rest["dt"] == pytest.approx(lim["thermal"], rel=1e-6)
    assert min(lim.values()) == lim["thermal"]


@pytest.mark.parametrize("t", SLAB_TIMES)
def test_semi_infinite_slab_follows_erfc(at_rest, t):
    """Wall at y = 0 held at T_s, fluid at T_i: theta = (T - T_s)/(T_i - T_s) =
    erf(y / (2 sqrt(alpha t))) (table interpolated), max error <= 0.02 at every element
    (measured 0.0122 at 100 s, 0.0075 at 300 s); the top of the slab, 40 s0 up, is still at
    T_i (the free surface is adiabatic by construction).  The surface heat rate is k (T_s -
    T_i) / sqrt(pi alpha t) over the width within 3 % (measured +0.85 %, +0.28 %)."""
    s = at_rest["snap"][t]
    r = _region(s, -1.0, SLAB)
    y, theta = s["x"][r, 1], (s["T"][r] - T_S) / (T_I - T_S)
    eta, table = _erf_table()
    depth = 2.0 * math.sqrt(ALPHA * t)
    assert SLAB > 3.0 * depth  # semi-infinite: theta(top) = erf(3) = 0.99998
    exact = np.interp(y / depth, eta, table)
    assert np.max(np.abs(theta - exact)) <= 0.02
    assert np.all(theta[y > 2.5 * depth] > 0.999)
    q_exact = K_W * (T_S - T_I) / math.sqrt(math.pi * ALPHA * t) * WIDTH
    assert s["heat"]["surface"] == pytest.approx(q_exact, rel=0.03)


def test_heated_plate_reaches_the_fourier_profile(at_rest):
    """Two fixed-temperature plates, gap L = 10 s0: at steady state (heat rates changed
    < 0.1 % over the last 100 s) the profile is linear (max deviation from its
    least-squares line < 2 % of dT, measured 0.20 %), heat in = heat out within 2 %
    (measured 0.04 %), both = k dT / L x width = 12 W/m within 3 % (measured +1.8 %)."""
    s, before = at_rest["snap"][T_END_2], at_rest["snap"][T_END_2 - 100.0]
    q_in, q_out = s["heat"]["hot"], -s["heat"]["cold"]
    assert q_in == pytest.approx(before["heat"]["hot"], rel=1e-3)
    assert q_out == pytest.approx(-before["heat"]["cold"], rel=1e-3)
    r = _region(s, PLATE_Y, PLATE_Y + GAP)
    y, temp = s["x"][r, 1] - PLATE_Y, s["T"][r]
    fit = np.polyfit(y, temp, 1)
    dT = T_HOT - T_COLD
    assert np.max(np.abs(np.polyval(fit, y) - temp)) < LINEAR_PROFILE_TOL * dT  # 2 %
    assert fit[0] == pytest.approx(-dT / GAP, rel=0.03)
    assert q_in == pytest.approx(q_out, rel=HEAT_IN_OUT_TOL)  # 2 %
    fourier = K_W * dT / GAP * WIDTH
    assert q_in == pytest.approx(fourier, rel=FOURIER_TOL)  # 3 %
    assert q_out == pytest.approx(fourier, rel=FOURIER_TOL)


def test_adiabatic_walls_conserve_thermal_energy(at_rest):
    """Between adiabatic walls (no heat: exactly 0) the element-element conduction only
    moves heat: sum m c_p T of the channel is constant within 1e-5 relative (measured
    3.6e-8, f32) at every snapshot while the cold half warms from 290 K by more than 5 K
    (measured to 299.0 K at 600 s)."""
    snaps = at_rest["snap"]
    mass = at_rest["sim"].mass

    def energy(s):
        return mass * CP_W * np.sum(s["T"][_region(s, BOX_Y, BOX_Y + BOX_H)])

    e0 = energy(snaps[0.0])
    for t, s in snaps.items():
        assert energy(s) == pytest.approx(e0, rel=1e-5), t
        assert s["heat"]["box_floor"] == 0.0 and s["heat"]["box_lid"] == 0.0
    end = snaps[T_END_2]
    low = end["T"][_region(end, BOX_Y, BOX_Y + BOX_H / 2)]
    high = end["T"][_region(end, BOX_Y + BOX_H / 2, BOX_Y + BOX_H)]
    assert low.mean() > T_LOW + 5.0
    assert high.mean() < T_HIGH - 5.0


# --- 3: the heated channel ---------------------------------------------------------------
CHANNEL_T = 0.5  # s


@pytest.fixture(scope="module")
def channel():
    sim = Simulation.from_file(ROOT / "cases/heated_channel_2d.toml", arch="cpu")
    e0 = sim.thermal_energy()
    rows = [(0.0, sim.wall_heat()["bottom"], sim.wall_heat()["top"])]

    def record(s):
        q = s.wall_heat()
        rows.append((s.time, q["bottom"], q["top"]))

    sim.run(until=CHANNEL_T, callback=record)
    r = np.array(rows)
    return {"t": r[:, 0], "bottom": r[:, 1], "top": r[:, 2], "e0": e0, "e1": sim.thermal_energy(),
            "T": sim.temperatures(), "y_plus": sim.wall_shear()["bottom"]["y_plus"]}


def test_heated_channel_energy_balance(channel):
    """Turbulent hot bottom wall (log layer, y+ ~ 29): the heat it gives, integrated over
    0.5 s with the trapezoid rule on the per-step wall_heat(), equals the rise of sum m c_p T
    within 1e-3 (measured -2.7e-5); the adiabatic top gives
    exactly nothing, every step."""
    assert channel["y_plus"] > wl.thermal_sublayer_y_plus(1e-3 * 4180.0 / 0.6)
    heat_in = np.trapezoid(channel["bottom"], channel["t"])
    rise = channel["e1"] - channel["e0"]
    assert heat_in > 0.0
    assert rise == pytest.approx(heat_in, rel=ENERGY_BALANCE_TOL)  # 1e-3
    assert np.all(channel["top"] == 0.0)
    assert channel["T"].max() > 300.5 and channel["T"].min() >= 300.0 - 1e-3


def test_heated_channel_energy_balance_is_exact(channel):
    """The integrator's own balance: T(n+1) = T(n) + dt (Q_pairs + Q_wall)/(m c_p), the pair
    terms antisymmetric, so the rise of sum m c_p T is sum over steps of dt Q_wall (the
    wall_heat() read after each step is the one that step used) to round-off (1e-5;
    measured 1.6e-7 in f32 with T stored relative to T_ref, 1.04 % without)."""
    dt = np.diff(channel["t"])
    heat_in = np.sum(dt * channel["bottom"][1:])
    assert channel["e1"] - channel["e0"] == pytest.approx(heat_in, rel=1e-5)


# The shipped heated plate (coarsened to 10 elements across) and heated channel (0.2 s) through
# the runner and `taichi-sph validate`: tests/test_verify.py, as `taichi-sph verify --quick`
# runs them (taichi_sph/study/verify.py QUICK), against the same criteria (taichi_sph/validation.py).
