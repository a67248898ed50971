"""No-slip walls on single elements, docs/walls.md (2-51)..(2-54), against closed forms.

A lone element has no SPH neighbours, so only gravity and its wall act on it.  Gravity
presses it down onto a critically damped wall spring (f_d = 1): it rests at
d = h_n - m g / K = s0/2 - 2.2e-6 m (c = 30 m/s; 4.4e-4 of d), so d stays s0/2 while it
slides (without gravity an undamped contact kicks the element off the wall: it drifted
0.3 % away in 0.1 s).  Along the wall, with A = s0^(D-1), m = rho s0^D, d = s0/2:

- laminar (2-51): m dU/dt = -mu A U / d, so U = U0 exp(-t / tau), tau = d m / (mu A)
  = s0^2 / (2 nu) = 0.05 s here (nu = 1e-3 m2/s, s0 = 1 cm);
- turbulent (2-52..2-54): m dU/dt = -rho u_tau(U)^2 A, integrated with scipy's solve_ivp
  on the Python u_tau of taichi_sph.walls.wall_laws;
- a plane sliding along itself at V drags an element at rest: U_rel = V exp(-t / tau);
- free slip: no tangential force at all;
- d_eff = max(d, 0.25 s0): an element pushed to d = 0.1 s0 feels the shear at 0.25 s0.

Several walls share one simulation (compiling one costs ~10 s on this CPU): the sliding
plane at y = 0, then open polylines (both sides fluid) 10 s0 apart; each element is farther
than a kernel radius from every other element and beyond the stored band of the other
walls.  The laminar and the turbulent sub-layer element sit side by side on two halves of
one line, so they see the same wall distance (a separate lane differed by 4e-5 in d, i.e.
8e-5 in U: too much for a 1e-5 comparison).  The step is fixed at 5e-5 s, well below the
limits (wall contact 1.2e-4 s, wall shear 2.5e-2 s); the kick-drift-kick update of
m dU/dt = -lambda U is explicit Euler on the half-step velocities, whose error
lambda t (lambda dt) / 2 is 0.1 % at t = 0.1 s for the laminar walls, and the resting
overlap adds lambda t 4.4e-4 = 0.09 %.

Measured (f32, CPU): laminar 2D max |U/U_exact - 1| = 0.19 %, 3D 0.19 % (both elements);
sliding 0.19 %; turbulent (y+ 35 -> 6.4, through y+_v = 11.225 at t = 0.045 s) 0.23 %;
turbulent in the sub-layer against laminar 3e-7; free slip 1.5e-8 (one ulp); wall
reaction against mu A U/d 1e-6 and against -m (a - g) 3e-8; distance floor 1.4e-7.
Runtime ~11 s with Taichi's offline cache warm, ~20 s cold (two builds).
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from taichi_sph import Simulation
from taichi_sph.walls.wall_laws import Y_PLUS_VISCOUS, u_tau, wall_shear_stress, y_plus

pytestmark = pytest.mark.validation  # sliding-element runs in 2D and 3D: 74 s (baseline)

S0 = 0.01  # m
RHO, MU = 1000.0, 1.0  # kg/m3, Pa s: nu = 1e-3 m2/s
G = 9.81  # m/s2, pressing the elements onto their walls
C = 30.0  # m/s: K = 0.5 rho c^2 s0^(D-2), resting overlap g m/K = 2.2e-6 m
DT = 5.0e-5  # s
T_END = 0.1  # s: two laminar relaxation times
U0 = 0.1  # m/s: y+ = 0.7, well inside the viscous sub-layer
V_WALL = 0.1  # m/s: the sliding plane
LANE = 10 * S0  # m between the walls of the 2D case
D = S0 / 2
TAU_LAM = D * RHO * S0 ** 2 / (MU * S0)  # 2D and 3D alike: s0^2 / (2 nu) = 0.05 s
RECORD_EVERY = 20  # steps


def log_layer_speed(y_plus_0):
    """U [m/s] whose u_tau puts the element at y+ = y_plus_0 in the log layer."""
    ut = y_plus_0 * MU / (RHO * D)
    return ut * math.log(9.793 * y_plus_0) / 0.4187


U_LOG = log_layer_speed(35.0)  # 97.6 m/s (Re_d = 490)


def block(centre, velocity):
    """One element at `centre`."""
    return {"min": [c - S0 / 2 for c in centre], "max": [c + S0 / 2 for c in centre],
            "initial_velocity": list(velocity), "hydrostatic": False}


def line(name, y, law, x0=-1.0, x1=1.2):
    """A horizontal open polyline at height y, across the periodic domain unless cut."""
    return {"name": name, "shape": "polyline", "points": [[x0, y], [x1, y]], "boundary_type": law,
            "damping_factor": 1.0}


# the 2D case: lane k is the wall at y = k LANE; elements sorted by (lane, x)
ELEMENTS_2D = ["sliding", "laminar", "turb_sub", "turb_log", "free"]
CASE_2D = {
    "case": {"name": "no_slip_2d", "dimension": 2, "end_time": T_END, "output_interval": T_END},
    "domain": {"min": [0.0, -0.05], "max": [0.2, 4 * LANE], "periodic": [True, False]},
    "fluid": {"density": RHO, "viscosity": MU, "sound_speed": C, "gravity": [0.0, -G]},
    "method": {"element_size": S0, "fixed_time_step": DT},
    "fluid_blocks": [block([0.05, D], [0.0, 0.0]),
                     block([0.05, LANE + D], [U0, 0.0]), block([0.15, LANE + D], [U0, 0.0]),
                     block([0.05, 2 * LANE + D], [U_LOG, 0.0]),
                     block([0.05, 3 * LANE + D], [U0, 0.0])],
    "walls": [{"name": "sliding", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0],
               "boundary_type": "no_slip_laminar", "damping_factor": 1.0,
               "motion": {"type": "translation", "velocity": [V_WALL, 0.0]}},
              # two halves of one line, laminar under x < 0.1, turbulent under x > 0.1
              line("laminar", LANE, "no_slip_laminar", x1=0.1),
              line("turb_sub", LANE, "no_slip_turbulent", x0=0.1),
              line("turb_log", 2 * LANE, "no_slip_turbulent"),
              line("free", 3 * LANE, "free_slip")],
}
WALL_Y_2D = {"sliding": 0.0, "laminar": LANE, "turb_sub": LANE, "turb_log": 2 * LANE, "free": 3 * LANE}

DIAGONAL = np.array([0.6, 0.0, 0.8])  # the second 3D element slides along this direction
CASE_3D = {
    "case": {"name": "no_slip_3d", "dimension": 3, "end_time": T_END, "output_interval": T_END},
    "domain": {"min": [-0.1, -0.05, -0.1], "max": [0.1, 0.1, 0.1]},
    "fluid": {"density": RHO, "viscosity": MU, "sound_speed": C, "gravity": [0.0, -G, 0.0]},
    "method": {"element_size": S0, "fixed_time_step": DT},
    "fluid_blocks": [block([-0.05, D, 0.0], [U0, 0.0, 0.0]), block([0.05, D, 0.0], list(U0 * DIAGONAL))],
    "walls": [{"name": "floor", "shape": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0],
               "boundary_type": "no_slip_laminar", "damping_factor": 1.0}],
}


def _order_2d(x):
    return np.lexsort((x[:, 0], np.round(x[:, 1] / LANE)))


def _order_3d(x):
    return np.argsort(x[:, 0])


def _run(raw, order):
    """Build, record the first force evaluation, run to T_END recording every few steps,
    then read the last step's loads.  Histories are sorted by `order`."""
    sim = Simulation.from_dict(raw, arch="cpu")
    out = {"sim": sim, "mass": sim.mass, "warnings": list(sim.warnings)}
    o = order(sim.positions())
    out["v0"] = sim.velocities()[o]
    out["a0"] = sim.accelerations()[o]
    out["shear0"] = sim.wall_shear()
    t, xs, vs = [0.0], [sim.positions()[o]], [sim.velocities()[o]]
    clock = [0.0, 0.0]  # the times before and after the latest step

    def record(s):
        clock[:] = [clock[1], s.time]
        if s.steps % RECORD_EVERY == 0:
            x = s.positions()
            k = order(x)
            t.append(s.time)
            xs.append(x[k])
            vs.append(s.velocities()[k])

    sim.run(until=T_END, callback=record)
    out["t"], out["x"], out["v"] = np.array(t), np.array(xs, float), np.array(vs, float)
    o = order(sim.positions())
    out["last_dt"] = clock[1] - clock[0]  # run() may split its last two steps evenly
    out["x_end"] = sim.positions()[o].astype(float)
    out["v_end"] = sim.velocities()[o].astype(float)
    out["a_end"] = sim.accelerations()[o].astype(float)
    out["forces"] = sim.wall_forces()
    out["shear"] = sim.wall_shear()
    out["y_plus"] = sim.y_plus()[o]
    return out


@pytest.fixture(scope="module")
def run2d():
    return _run(CASE_2D, _order_2d)


@pytest.fixture(scope="module")
def run3d():
    out = _run(CASE_3D, _order_3d)
    sim = out["sim"]
    # distance floor: place the first element at d = 0.1 s0, then at 0.4 s0, and evaluate the
    # forces there (the velocity is the current one; nothing else moves)
    floors = {}
    for frac in (0.1, 0.4):
        x = sim.positions()
        k = _order_3d(x)[0]
        x[k, 1] = frac * S0
        sim.state.x.from_numpy(x)
        sim.evaluate()
        o = _order_3d(sim.positions())
        floors[frac] = {"d": float(sim.positions()[o][0, 1]), "v": sim.velocities()[o][0].astype(float),
                        "a": sim.accelerations()[o][0].astype(float)}
    out["floors"] = floors
    return out


def _wall_distance_2d(run, name, which="x"):
    k = ELEMENTS_2D.index(name)
    y = run[which][..., k, 1] if which == "x" else run[which][k, 1]
    return y - WALL_Y_2D[name]


def test_elements_stay_at_half_a_spacing(run2d, run3d):
    """Every element rests on its own wall at d = s0/2 - m g/K (within 1e-3 of s0/2) all
    run long: the decay rates below use d = s0/2.  Each wall holds its one element
    (contacts), and no element sees another's wall."""
    for name in ELEMENTS_2D:
        d = _wall_distance_2d(run2d, name)
        assert np.all(np.abs(d / D - 1) < 1e-3), name
    assert np.all(np.abs(run3d["x"][:, :, 1] / D - 1) < 1e-3)
    contacts = run2d["sim"].wall_contacts()
    assert contacts == {name: 1 for name in ELEMENTS_2D}
    assert run3d["sim"].wall_contacts() == {"floor": 2}
    assert not run2d["warnings"] and not run3d["warnings"]


def test_laminar_decay_2d(run2d):
    """2D: U(t) = U0 exp(-t mu A / (d m)), A = s0, m = rho s0^2, d = s0/2, within 1 %
    (measured 0.19 %) over two relaxation times."""
    k = ELEMENTS_2D.index("laminar")
    exact = U0 * np.exp(-run2d["t"] / TAU_LAM)
    assert np.allclose(run2d["v"][:, k, 0], exact, rtol=1e-2, atol=0.0)
    assert run2d["v"][-1, k, 0] < 0.14 * U0  # it did decay: e^-2 = 0.135


def test_laminar_decay_3d_along_any_tangential_direction(run3d):
    """3D: the same law with A = s0^2, m = rho s0^3 (same tau = s0^2 / (2 nu)), within 1 %
    (measured 0.19 %), for an element sliding along x and one along (0.6, 0, 0.8): the
    force opposes v_t, so the direction stays (1e-6)."""
    exact = U0 * np.exp(-run3d["t"] / TAU_LAM)
    v = run3d["v"]
    assert np.allclose(v[:, 0, 0], exact, rtol=1e-2, atol=0.0)
    speed = np.linalg.norm(v[:, 1, [0, 2]], axis=1)
    assert np.allclose(speed, exact, rtol=1e-2, atol=0.0)
    direction = v[:, 1, [0, 2]] / speed[:, None]
    assert np.allclose(direction, DIAGONAL[[0, 2]], atol=1e-6)
    assert np.all(np.abs(v[:, 0, 2]) < 1e-9 * U0)


def _half_step_velocity(run):
    """v(n+1/2) = v(n+1) - dt/2 a(n+1): the velocity the last force evaluation saw."""
    return run["v_end"] - 0.5 * run["last_dt"] * run["a_end"]


@pytest.mark.parametrize("dim", [2, 3])
def test_wall_reaction_and_shear_report(run2d, run3d, dim):
    """At the last step: the force on the wall is minus the wall's force on the element,
    -m (a - g), and its tangential part is mu A U / d (U: the half-step velocity the forces
    saw, d: the element's height), both within 1e-4 relative (measured 1e-6, 3e-8).  wall_shear
    reports tau = mu U / d, u_tau = sqrt(tau / rho) and y+ = rho u_tau d / mu (1e-4)."""
    run, name, k = (run2d, "laminar", ELEMENTS_2D.index("laminar")) if dim == 2 else (run3d, "floor", None)
    m = run["mass"]
    g = np.zeros(dim)
    g[1] = -G
    vh = _half_step_velocity(run)
    a = run["a_end"]
    if dim == 2:
        d = run["x_end"][k, 1] - LANE
        on_wall = -m * (a[k] - g)
        tangential = np.array([MU * S0 * vh[k, 0] / d])
        speed = abs(vh[k, 0])
    else:
        d = run["x_end"][:, 1]
        on_wall = -m * (a - g).sum(axis=0)
        vt = vh[:, [0, 2]]
        tangential = (MU * S0 ** 2 * vt / d[:, None]).sum(axis=0)
        speed = np.linalg.norm(vt, axis=1)
    force = run["forces"][name]
    scale = np.linalg.norm(force)
    assert np.allclose(force, on_wall, rtol=0.0, atol=1e-4 * scale)
    assert np.allclose(force[[0] if dim == 2 else [0, 2]], tangential, rtol=1e-4, atol=0.0)
    tau = np.mean(MU * speed / d)
    rep = run["shear"][name]
    assert rep["shear"] == pytest.approx(tau, rel=1e-4)
    assert rep["u_tau"] == pytest.approx(np.mean(np.sqrt(MU * speed / d / RHO)), rel=1e-4)
    assert rep["y_plus"] == pytest.approx(np.mean(RHO * np.sqrt(MU * speed / d / RHO) * d / MU), rel=1e-4)
    assert rep["contacts"] == (1 if dim == 2 else 2)
    # the library's laminar stress is the same formula
    s_1, d_1 = float(np.atleast_1d(speed)[0]), float(np.atleast_1d(d)[0])
    assert wall_shear_stress(s_1, d_1, RHO, MU)[0] == pytest.approx(MU * s_1 / d_1, rel=1e-12)


def test_turbulent_decay_matches_the_log_law_ode(run2d):
    """No slip turbulent from the log layer through the sub-layer switch: m dU/dt =
    -rho u_tau(U)^2 A, solve_ivp (rtol 1e-10) on the Python u_tau with d = s0/2, within 1 %
    (measured 0.23 %).  The first force evaluation reports y+ = 35 and the Python u_tau
    (1e-5); y+ ends at 6.4, below y+_v = 11.225."""
    k = ELEMENTS_2D.index("turb_log")
    sh0 = run2d["shear0"]["turb_log"]
    assert sh0["y_plus"] > 30.0
    assert sh0["u_tau"] == pytest.approx(u_tau(U_LOG, D, RHO, MU), rel=1e-5)
    assert sh0["shear"] == pytest.approx(RHO * u_tau(U_LOG, D, RHO, MU) ** 2, rel=1e-5)
    assert run2d["a0"][k, 0] == pytest.approx(-RHO * u_tau(U_LOG, D, RHO, MU) ** 2 * S0 / run2d["mass"], rel=1e-5)

    def rate(t, u):
        return [-RHO * u_tau(u[0], D, RHO, MU) ** 2 * S0 / (RHO * S0 ** 2)]

    t = run2d["t"]
    sol = solve_ivp(rate, (0.0, T_END), [U_LOG], rtol=1e-10, atol=1e-12, dense_output=True)
    exact = sol.sol(t)[0]
    assert np.allclose(run2d["v"][:, k, 0], exact, rtol=1e-2, atol=0.0)
    y_end = run2d["shear"]["turb_log"]["y_plus"]
    assert y_end < Y_PLUS_VISCOUS
    assert y_end == pytest.approx(y_plus(u_tau(exact[-1], D, RHO, MU), D, RHO, MU), rel=1e-2)


def test_turbulent_wall_in_the_sublayer_is_laminar(run2d):
    """At y+ < y+_v the turbulent law is the laminar one: the turbulent and the laminar
    element, started alike on the two halves of one line, decay alike within 1e-5
    relative over the whole run (measured 3e-7), and y+ stays ~0.7 or less."""
    lam = run2d["v"][:, ELEMENTS_2D.index("laminar"), 0]
    turb = run2d["v"][:, ELEMENTS_2D.index("turb_sub"), 0]
    assert np.allclose(turb, lam, rtol=1e-5, atol=0.0)
    assert run2d["shear0"]["turb_sub"]["y_plus"] < 1.0
    assert run2d["shear0"]["turb_sub"]["shear"] == pytest.approx(run2d["shear0"]["laminar"]["shear"], rel=1e-5)


def test_sliding_plane_drags_the_element(run2d):
    """An element at rest on a plane sliding along itself at V: the shear acts on the
    velocity relative to the wall, U_rel = V - u = V exp(-t / tau), within 1 % (measured
    0.19 %); the wall is held back by the element (force on it along -x)."""
    k = ELEMENTS_2D.index("sliding")
    u = run2d["v"][:, k, 0]
    exact = V_WALL * np.exp(-run2d["t"] / TAU_LAM)
    assert np.allclose(V_WALL - u, exact, rtol=1e-2, atol=0.0)
    assert run2d["a0"][k, 0] == pytest.approx(MU * S0 * V_WALL / (D * run2d["mass"]), rel=1e-4)
    assert run2d["forces"]["sliding"][0] < 0.0
    assert np.all(np.abs(_wall_distance_2d(run2d, "sliding") / D - 1) < 1e-3)  # the plane stays put


def test_free_slip_keeps_the_tangential_velocity(run2d):
    """Free slip: the element slides on (held by the wall spring against gravity) with its
    tangential velocity unchanged to 1e-6 (measured 1.5e-8)."""
    k = ELEMENTS_2D.index("free")
    assert np.allclose(run2d["v"][:, k, 0], U0, rtol=1e-6, atol=0.0)
    assert run2d["forces"]["free"][1] == pytest.approx(-run2d["mass"] * G, rel=1e-3)
    assert abs(run2d["forces"]["free"][0]) < 1e-9 * run2d["mass"] * G
    assert run2d["shear"]["free"]["shear"] == 0.0


def test_distance_floor(run3d):
    """An element placed at d = 0.1 s0 feels the shear at d_eff = 0.25 s0, a_t = -mu A U /
    (0.25 s0 m) (not the 2.5 times larger value at d), within 1 % (measured 1.4e-7); at
    d = 0.4 s0 the floor does not act: a_t = -mu A U / (0.4 s0 m)."""
    m = run3d["mass"]
    for frac, d_eff in ((0.1, 0.25 * S0), (0.4, 0.4 * S0)):
        fl = run3d["floors"][frac]
        assert fl["d"] == pytest.approx(frac * S0, rel=1e-5)
        assert fl["v"][0] > 0.1 * U0
        expected = -MU * S0 ** 2 * fl["v"][[0, 2]] / (d_eff * m)
        assert fl["a"][[0, 2]] == pytest.approx(expected, rel=1e-2, abs=1e-12)
