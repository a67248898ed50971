"""One element against a wall: eqs. (2-49)/(2-50) against the spring-dashpot closed form.

A lone element has no SPH neighbours, so only gravity and the wall act on it and its
density stays rho0: the wall spring is K = f_k rho0 c^2 s0^(D-2), the dashpot
C = f_d 2 sqrt(m K), and the overlap delta = h_n - d obeys

    delta'' + 2 zeta omega delta' + omega^2 delta = g,   omega^2 = K/m, zeta = f_d

while the clipped force K delta + C delta' stays positive.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from taichi_sph import Simulation
from taichi_sph.walls.contact import stiffness

pytestmark = pytest.mark.validation  # single-element contact runs, 13-22 s each (baseline)

S0 = 0.01  # m
C = 10.0  # m/s
G = 9.81  # m/s2
FK = 0.5
FN = 0.5


FLOORS_2D = {  # floor shapes with their surface at y = 0 under the element
    "plane": {"shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]},
    "box": {"shape": "box", "min": [-0.15, 0.0], "max": [0.15, 0.4]},  # a tank: split into faces
    "polyline": {"shape": "polyline", "points": [[-0.15, 0.3], [-0.15, 0.0], [0.15, 0.0], [0.15, 0.3]]},
    "polygon": {"shape": "polygon", "points": [[-0.15, 0.0], [0.15, 0.0], [0.15, 0.4], [-0.15, 0.4]],
                "fluid_side": "inside"},
}


def single_element_case(dim, height, damping_factor, velocity, floor="plane"):
    """One element at `height` [m] above a floor (a plane, or another shape in 2D), moving at
    `velocity` [m/s] along -y."""
    lo = [-0.2] * dim
    hi = [0.2] * dim
    hi[1] = 0.5
    centre = [0.0] * dim
    centre[1] = height
    gravity = [0.0] * dim
    gravity[1] = -G
    v0 = [0.0] * dim
    v0[1] = -velocity
    return {
        "case": {"name": "one_element", "dimension": dim, "end_time": 1.0, "output_interval": 1.0},
        "domain": {"min": lo, "max": hi},
        "fluid": {"density": 1000.0, "viscosity": 0.0, "sound_speed": C, "gravity": gravity},
        "method": {"element_size": S0, "fixed_time_step": 4.0e-5},
        "fluid_blocks": [{"min": [c - S0 / 2 for c in centre], "max": [c + S0 / 2 for c in centre],
                          "initial_velocity": v0, "hydrostatic": False}],
        "walls": [{"name": "floor", **(FLOORS_2D[floor] if dim == 2 else
                                       {"shape": "plane", "point": [0.0] * dim, "normal": [0.0, 1.0, 0.0]}),
                   "stiffness_factor": FK, "damping_factor": damping_factor, "normal_distance_factor": FN}],
    }


def closed_form_rebound(v_in, omega, zeta, g, h_n):
    """Outgoing speed [m/s] where the element is back at d = h_n, for the clipped
    spring-dashpot with gravity, entering at speed v_in."""
    wd = omega * math.sqrt(1.0 - zeta ** 2)
    a = -g / omega ** 2
    b = (v_in + zeta * omega * a) / wd

    def overlap(t):
        return g / omega ** 2 + math.exp(-zeta * omega * t) * (a * math.cos(wd * t) + b * math.sin(wd * t))

    def overlap_rate(t):
        e = math.exp(-zeta * omega * t)
        return e * ((-zeta * omega * a + wd * b) * math.cos(wd * t) + (-zeta * omega * b - wd * a) * math.sin(wd * t))

    def force(t):  # per unit mass
        return omega ** 2 * overlap(t) + 2 * zeta * omega * overlap_rate(t)

    # the first zero of the force: scan for the sign change, then refine
    ts = np.linspace(1e-9, 2 * math.pi / wd, 2001)
    k = int(np.argmax([force(t) <= 0.0 for t in ts]))
    t_end = brentq(force, ts[k - 1], ts[k])
    d_end, v_end = overlap(t_end), -overlap_rate(t_end)  # still overlapping, moving out
    # ballistic under gravity from overlap d_end back to overlap 0
    return math.sqrt(v_end ** 2 - 2.0 * g * d_end)


@pytest.mark.parametrize("dim,floor", [(2, "plane"), (3, "plane"), (2, "box"), (2, "polyline"), (2, "polygon")])
def test_resting_element_overlap_and_wall_load(dim, floor):
    """At rest the overlap is m g / K (2-50) and the wall carries the element's weight,
    whatever the wall's shape (each is a distance grid with its own closest points)."""
    sim = Simulation.from_dict(single_element_case(dim, FN * S0, 1.0, 0.0, floor), arch="cpu")
    k = stiffness(FK, 1000.0, C, S0, dim)
    assert sim.wall_stiffness("floor") == pytest.approx(k)
    omega = math.sqrt(k / sim.mass)
    sim.run(until=10 * 2 * math.pi / omega)  # critically damped: settled after a few periods
    d = sim.positions()[0, 1]
    overlap = FN * S0 - d
    assert overlap == pytest.approx(sim.mass * G / k, rel=1e-3)
    force = sim.wall_forces()["floor"]
    assert force[1] == pytest.approx(-sim.mass * G, rel=1e-3)  # pushed down by the element
    assert np.allclose(force[[0] + list(range(2, dim))], 0.0, atol=1e-9)


@pytest.mark.parametrize("damping_factor", [0.0, 0.3])
def test_rebound_matches_spring_dashpot(damping_factor):
    """Restitution of a falling element against the clipped spring-dashpot closed form."""
    dim = 2
    v_drop = 0.5  # m/s at the start, 0.2 s0 above the contact distance
    sim = Simulation.from_dict(single_element_case(dim, (FN + 0.2) * S0, damping_factor, v_drop), arch="cpu")
    h_n = FN * S0
    k = stiffness(FK, 1000.0, C, S0, dim)
    omega = math.sqrt(k / sim.mass)
    y_prev, v_prev = sim.positions()[0, 1], sim.velocities()[0, 1]
    v_in = v_out = None
    max_overlap = 0.0
    while v_out is None:
        sim.step()
        y, v = sim.positions()[0, 1], sim.velocities()[0, 1]
        max_overlap = max(max_overlap, h_n - y)
        if v_in is None and y_prev >= h_n > y:
            # entering: ballistic from the last free position (the dashpot force jumps
            # on at contact, so the step that crosses already feels it)
            v_in = math.sqrt(v_prev ** 2 + 2.0 * G * (y_prev - h_n))
        elif v_in is not None and y_prev < h_n <= y:
            v_out = v_prev + (v - v_prev) * (h_n - y_prev) / (y - y_prev)
        y_prev, v_prev = y, v
        assert sim.time < 0.1, "the element never left the wall"
    expected = closed_form_rebound(v_in, omega, damping_factor, G, h_n)
    assert v_in == pytest.approx(math.sqrt(v_drop ** 2 + 2 * G * 0.2 * S0), rel=1e-3)
    assert v_out == pytest.approx(expected, rel=5e-3)
    if damping_factor == 0.0:
        # undamped: the peak overlap is g/w^2 + sqrt((g/w^2)^2 + (v_in/w)^2)
        peak = G / omega ** 2 + math.sqrt((G / omega ** 2) ** 2 + (v_in / omega) ** 2)
        assert max_overlap == pytest.approx(peak, rel=5e-3)
    else:
        assert v_out < 0.7 * v_in  # real dissipation, not a rounding effect
