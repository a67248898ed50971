"""3D hydrostatic tank (cases/hydrostatic_tank_3d.toml, 12 x 12 x 15 elements) against
p = rho g (H - z), with the near-wall pressure and moment corrections on: on a vertical line
through the centre, one a kernel radius from a side wall (mid-face) and one on the diagonal
half a kernel radius from two walls (by a vertical edge), from the first layer (s0 / 2) to
3 s0 below the surface; means over t = 1.2..1.5 s.

Measured (2-core CPU, f32), max |p - rho g (H - z)| / (rho g H):

| model | centre | mid-face | edge | load / weight - 1 |
|---|---|---|---|---|
| plain (corrections off) | 3.66 % | 10.5 % | 18.3 % | +0.06 % |
| pressure correction | 1.29 % | 6.46 % | 14.0 % | -0.19 % |
| pressure + moment correction (tested) | 1.28 % | 1.46 % | 2.37 % | 0.00 % |

The case's wall probes (gauges of a kernel radius on the walls), mean over the same window,
in units of rho g H (exact: floor 1, side wall at mid-depth 0.5):

| model | floor, centre | side wall, mid-face, z = H/2 |
|---|---|---|
| plain | 0.980 | 0.484 |
| pressure correction | 0.962 | 0.489 |
| pressure + moment correction (tested) | 0.937 | 0.5035 |

The floor gauge reads low although the floor carries the weight: the columns by the side
walls settle denser and load the floor there more, and the moment correction's reactions put
part of the weight on the side walls (docs/walls.md, wall probes).
"""

from pathlib import Path

import numpy as np
import pytest

from taichi_sph.config import load
from tank_rest import settle

pytestmark = pytest.mark.validation  # one 1.5 s run of 2160 elements: ~75 s

CASE = Path(__file__).resolve().parents[1] / "cases" / "hydrostatic_tank_3d.toml"
S0, H = 0.02, 0.3  # m
RADIUS = 2.6 * S0  # kernel radius [m]
Z = np.arange(0.5 * S0, H - 3 * S0 + 1e-9, S0)
LINES = {"centre": [0.12, 0.12], "face": [RADIUS / 2, 0.12], "edge": [RADIUS / 2, RADIUS / 2]}
TOL = {"centre": 0.015, "face": 0.02, "edge": 0.03}  # of rho g H; the aim is 1 %: not met by the edge
LOAD_TOL = 0.005


@pytest.fixture(scope="module")
def settled():
    raw = load(CASE).raw  # both corrections on
    return settle(raw, LINES, {k: Z for k in LINES}, H, end=1.5, window=0.3)


@pytest.mark.parametrize("line", sorted(LINES))
def test_pressure_profile(settled, line):
    err = settled["error"][line]
    assert np.abs(err).max() < TOL[line], dict(zip(np.round(Z, 3), np.round(err, 4)))


def test_floor_carries_the_weight(settled):
    assert abs(settled["load"]) < LOAD_TOL


RHO_G_H = 1000.0 * 9.81 * H  # Pa


def test_side_wall_gauge_reads_the_hydrostatic_pressure(settled):
    gauge = settled["means"]["wall_side_mid"] / RHO_G_H
    assert gauge == pytest.approx(0.5, abs=0.01)  # measured 0.5035
    # the element probe half a kernel radius off that wall (the "face" line) reads the same within 2 %
    face = settled["pressure"]["face"][np.argmin(np.abs(Z - 0.15))] / RHO_G_H
    assert gauge == pytest.approx(face, abs=0.02)


@pytest.mark.xfail(strict=True, reason="the floor gauge at the centre reads 0.937 rho g H (the weight is shared "
                                       "unevenly over the floor and onto the side walls): the aim is 1 %")
def test_floor_gauge_reads_rho_g_h(settled):
    assert settled["means"]["wall_floor_centre"] / RHO_G_H == pytest.approx(1.0, abs=0.01)
