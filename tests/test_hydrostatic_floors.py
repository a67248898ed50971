"""2D tanks at rest with a sloping and with a curved floor (one polygon wall each, fluid
inside, concave corners where floor and sides meet) against p = rho g (H - z), with the
near-wall pressure and moment corrections: on the vertical line x = 0.5 m from the first
layer above the floor (s0 / 2) to 3 s0 below the surface; means over t = 2..3 s, s0 = 0.02 m.

Measured (2-core CPU, f32), max |p - rho g (H - z)| / (rho g depth at the line):

| floor | plain pressure correction | pressure + moment correction (tested) |
|---|---|---|
| sloping, 11.3 deg | 3.21 % | 1.69 % |
| semicircle, R = 25 s0 | 13.7 % | 2.91 % |

Along an inclined wall the pair sum misses part of the pressure gradient along the wall
(the moment correction restores it); the aim of 1 % is not met."""

import copy
import math

import numpy as np
import pytest

from scipy.optimize import brentq

from tank_rest import G, RHO, settle

pytestmark = pytest.mark.validation  # two 3 s runs of ~2000 elements: ~2 x 50 s

PRESSURE_TOL = {"slope": 0.025, "curve": 0.035}  # measured 1.69 %, 2.91 % (table above)
LOAD_TOL = 0.005  # vertical load on the tank / weight - 1 (measured +0.04 %, +0.22 %)

S0, SURFACE = 0.02, 0.8  # m
BASE = {
    "case": {"name": "floor", "dimension": 2, "end_time": 3.0, "output_interval": 0.5},
    "domain": {"min": [-0.1, -0.1], "max": [1.1, 1.5]},
    "fluid": {"density": 1000.0, "viscosity": 1.0e-3, "sound_speed": 30.0, "gravity": [0.0, -9.81]},
    "method": {"element_size": S0, "artificial_viscosity": 0.05, "wall_pressure_correction": True,
               "wall_moment_correction": True},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [1.0, SURFACE], "hydrostatic": True}],
}


def tank(points):
    raw = copy.deepcopy(BASE)
    raw["walls"] = [{"name": "tank", "shape": "polygon", "fluid_side": "inside", "points": points,
                     "damping_factor": 1.0}]
    return raw


def profile(raw, floor_at_line, area_below):
    """(heights, (p - rho g (H - z)) / (rho g (H - floor)), load error): H the level at which
    the tank holds the water's volume sum m / rho_i (area_below(H) = that volume per metre;
    the seeding leaves out the lattice sites too close to a sloping or curved wall, so the
    water stands lower than the block it was seeded from)."""
    z = np.arange(floor_at_line + 0.5 * S0, SURFACE - 3 * S0 + 1e-9, S0)
    out = settle(raw, {"line": [0.5]}, {"line": z}, SURFACE, end=3.0, window=1.0)
    sim = out["sim"]
    volume = float(np.sum(sim.consts.mass / sim.densities()))
    h = brentq(lambda level: area_below(level) - volume, 0.3, 1.3)
    z = z[z <= h - 3 * S0]
    p = out["pressure"]["line"][:len(z)]
    return z, (p - RHO * G * (h - z)) / (RHO * G * (h - floor_at_line)), out["load"]


def test_sloping_floor():
    """Floor rising from y = 0 at x = 0 to 0.2 m at x = 1 m (11.3 deg)."""
    z, err, load = profile(tank([[0.0, 0.0], [1.0, 0.2], [1.0, 1.4], [0.0, 1.4]]), 0.1, lambda h: h - 0.1)
    assert np.abs(err).max() < PRESSURE_TOL["slope"], dict(zip(np.round(z, 3), np.round(err, 4)))
    assert abs(load) < LOAD_TOL


def test_curved_floor():
    """A semicircular floor of radius 0.5 m (64 segments) meeting vertical sides."""
    arc = [[0.5 + 0.5 * math.cos(a), 0.5 + 0.5 * math.sin(a)] for a in np.linspace(math.pi, 2 * math.pi, 65)]
    z, err, load = profile(tank(arc + [[1.0, 1.4], [0.0, 1.4]]), 0.0, lambda h: math.pi / 8 + (h - 0.5))
    assert np.abs(err).max() < PRESSURE_TOL["curve"], dict(zip(np.round(z, 3), np.round(err, 4)))
    assert abs(load) < LOAD_TOL
