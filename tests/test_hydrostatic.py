"""Hydrostatic tank (cases/hydrostatic_tank_2d.toml) against p = rho g (H - z).

The case settles for 2 s (critically damped wall contact, artificial viscosity 0.05),
then probes on the vertical line x = 0.5 m and the tank load are averaged over
t = 2..3 s, sampled every 0.01 s.  The shipped case uses the wall pressure correction;
the plain wall model of docs/walls.md (correction off) is run too, to pin down its known
near-floor excess.
"""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph.config import load
from taichi_sph.validation import LOAD_TOL, PLAIN_MODEL_FROM, PRESSURE_TOL, PRESSURE_TOP_S0, REST_SPEED_TOL

pytestmark = pytest.mark.validation  # two 3 s settling runs: 76 + 78 s (baseline)

CASE = Path(__file__).resolve().parents[1] / "cases" / "hydrostatic_tank_2d.toml"
RHO, G, H = 1000.0, 9.81, 1.0  # kg/m3, m/s2, initial depth [m]
Z = np.round(np.arange(0.0, 0.96, 0.05), 3)  # probe heights [m]
SETTLE, END, SAMPLE = 2.0, 3.0, 0.01  # s
REST_FROM = 2.5  # s: the fastest element's speed is averaged over the samples after this


@pytest.fixture(scope="module", params=[True, False], ids=["corrected", "plain"])
def settled(request):
    raw = load(CASE).raw
    raw["method"]["wall_pressure_correction"] = request.param
    raw["probes"] = [{"name": f"z{k}", "position": [0.5, float(z)], "quantity": "pressure"} for k, z in enumerate(Z)]
    sim = Simulation.from_dict(raw, arch="cpu")
    weight = sim.total_mass() * G
    lowest = np.inf
    pressure, load_y, speeds = [], [], []
    t = 0.0
    while t < END - 1e-9:
        t += SAMPLE
        sim.run(until=t)
        lowest = min(lowest, float(sim.positions()[:, 1].min()))
        if t > SETTLE:
            pressure.append([sim.probe_values()[f"z{k}"] for k in range(len(Z))])
            load_y.append(-sim.wall_forces()["tank"][1])
        if t > REST_FROM:
            speeds.append(float(np.linalg.norm(sim.velocities(), axis=1).max()))
    speed = float(np.mean(speeds))
    return {"sim": sim, "weight": weight, "p": np.mean(pressure, axis=0), "load": np.mean(load_y), "lowest": lowest,
            "max_speed": speed, "corrected": request.param}


def test_floor_carries_the_weight(settled):
    """Vertical load on the tank equals the fluid weight within 2 %."""
    assert settled["load"] == pytest.approx(settled["weight"], rel=LOAD_TOL)  # 2 %


def test_pressure_profile(settled):
    """Within 2 % of rho g H of rho g (H - z) from the floor to 3 s0 below the surface
    (measured worst: +1.64 % at z = 0.15 m).  The plain model meets that only from 0.2 m
    up; below, its wall layer carries an excess (measured +5.4 % at z = 0.05 m)."""
    p = settled["p"]
    exact = RHO * G * (H - Z)
    err = (p - exact) / (RHO * G * H)
    below_top = Z <= H - PRESSURE_TOP_S0 * 0.02  # 3 s0
    if settled["corrected"]:
        band = below_top
    else:
        band = below_top & (Z >= PLAIN_MODEL_FROM * H)  # 0.2 m
        # the excess the correction removes
        assert err[Z < PLAIN_MODEL_FROM * H].max() > PRESSURE_TOL, dict(zip(Z, np.round(err, 4)))
    assert np.all(np.abs(err[band]) < PRESSURE_TOL), dict(zip(Z[band], np.round(err[band], 4)))  # 2 %


def test_column_has_settled(settled):
    """At rest: the fastest element's speed, averaged over t = 2.5..3 s (an instant's maximum
    is the contact layer's rattle: with the plain wall model it ranged 1.1-2.3 % of sqrt(g H)
    over ten instants, and 3.2 % at t = 3 s in one run), below 3 % of sqrt(g H).  Measured
    mean: 1.26 % (corrected), 2.58 % (plain).  Without the hydrostatic correction of the
    density diffusion the column keeps moving at ~26 %."""
    assert settled["max_speed"] < REST_SPEED_TOL * np.sqrt(G * H)  # 3 %


def test_no_element_below_the_floor(settled):
    assert settled["lowest"] > 0.0


def test_mass_conserved(settled):
    """Element masses are constant, so the mass is conserved exactly while none is lost."""
    assert settled["sim"].n_lost == 0
