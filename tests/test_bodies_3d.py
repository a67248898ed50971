"""A free sphere of relative density 0.5 floats half immersed (3D; taichi_sph/walls/bodies.py).

The acceptance criterion of free bodies in 3D: a sphere of radius R and density 500 kg/m3
in water settles with its centre on the free surface, |c_z - z_s| < 0.03 R (Archimedes: the
plane through the centre of a sphere cuts it in halves, so the displaced water weighs as much
as the sphere exactly when the centre is on the surface).

Set-up (the cheapest one found that passes; numbers below measured on the 2-core CPU
machine with another simulation on the cores):

- R = 0.05 m, element_size R/6, sound speed 8 m/s (~10 sqrt(g H); the sphere moves at a few
  cm/s), `wall_pressure_correction = true`.
- A cell 3R x 3R, periodic in x and y, over a floor plane, water 10 s0 deep: a square array
  of spheres 0.05 m apart, so that no side wall's element layer (docs/wall_layer.md: the top of the
  first file at a side wall stands ~0.15 s0 below the rest) enters the surface.
- The sphere starts with its centre on the top of the hydrostatic block; the lattice points
  within s0/2 of it are dropped. Only z is free (locked x, y, rx, ry, rz: the sphere cannot
  wander or spin; the heave is all that is measured).
- The free surface z_s: in each s0 x s0 column of the cell farther than 1.6 R from the
  sphere's axis (the cell's corners, > 3.6 s0 = 1.4 kernel radii from the sphere), the top
  element + s0/2 (the seeding's convention: the top layer stands s0/2 below the block's top,
  each element the centre of a cube of side s0); the median over those columns. At rest the
  surface is flat (no surface tension), so the corners give the level the sphere sees.
- c_z and z_s are sampled every 0.01 s and averaged over t = 0.6..1.2 s (the start's heave
  has died down by then: c_z varies by 0.4 % of R, std).

Measured (c_z - z_s) / R, same set-up (the water 10 s0 deep at R/5 and R/6, 12 and 13 s0 at
R/7 and R/8: ~0.08 m in all), averaged over t = 0.6..1.2 s; build + run on the 2-core machine,
which another simulation shared (so the times vary by up to 2x):

    element_size   wall_pressure_correction      plain model        build + 1.2 s
    R/5            +0.044                        -0.071             42-45 s
    R/6            +0.0225 (1.2..2.0 s: +0.017)  -0.041 (-0.044)    41-80 s
    R/7            +0.009                        -0.035             83-132 s
    R/8            +0.010                        -0.022             120-200 s

The plain model sits deeper, by 0.36, 0.25, 0.24, 0.18 s0 (as the 2D floating box: +2.9 % of
its draft); the correction, which treats the wall as a plane, holds the fluid off a convex
body slightly too much, by 0.22, 0.14, 0.06, 0.08 s0. Both drift slowly down over the run.
Other definitions of z_s move these figures by ~0.1-0.2 s0 (at R/6 with the correction: the
far field's hydrostatic pressure extrapolated to zero +0.008 R; the level of the fluid's
volume sum(m / rho) plus the sphere's immersed cap over the cell +0.04 R), which is why the
resolution matters.

Also checked at the end: no element within R of the centre (none inside the sphere), no
contact between the sphere and the floor over the whole run, and the fluid force on the
sphere averaged over the same window equals its weight within 2 %.
"""

import math

import numpy as np
import pytest

pytestmark = pytest.mark.validation  # one build + 1.2 s of 2 696 elements: 41 s, 79 s with the cores shared

R = 0.05                 # [m] sphere radius
S0 = R / 6               # [m] element size
CELL = 3 * R             # [m] periodic cell side (x and y)
DEPTH = 10 * S0          # [m] water depth: the sphere's bottom 4 s0 above the floor
RHO, RHO_BODY, G = 1000.0, 500.0, 9.81
SETTLE, END, SAMPLE = 0.6, 1.2, 0.01  # [s]
FAR = 1.6                # columns farther than FAR R from the sphere's axis give the surface
TOL = 0.03               # |c_z - z_s| < 0.03 R (the acceptance criterion)
FORCE_TOL = 0.02         # mean fluid force within 2 % of the weight

CASE = {
    "case": {"name": "floating_sphere_3d", "dimension": 3, "end_time": END, "output_interval": END},
    "domain": {"min": [0.0, 0.0, -0.02], "max": [CELL, CELL, DEPTH + 2 * R],
               "periodic": [True, True, False]},
    "fluid": {"density": RHO, "viscosity": 1e-3, "sound_speed": 8.0, "gravity": [0.0, 0.0, -G]},
    "method": {"element_size": S0, "artificial_viscosity": 0.05, "wall_pressure_correction": True},
    "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [CELL, CELL, DEPTH], "hydrostatic": True}],
    "walls": [
        {"name": "floor", "shape": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]},
        {"name": "ball", "shape": "sphere", "center": [CELL / 2, CELL / 2, DEPTH], "radius": R,
         "fluid_side": "outside",
         "motion": {"type": "free", "density": RHO_BODY, "locked": ["x", "y", "rx", "ry", "rz"]}},
    ],
}


def free_surface(x, axis_xy):
    """z_s [m]: the median over the s0 x s0 columns farther than FAR R from the axis of their
    top element's z, plus s0/2."""
    far = np.hypot(x[:, 0] - axis_xy[0], x[:, 1] - axis_xy[1]) > FAR * R
    cols = np.floor(x[far, :2] / S0).astype(np.int64)
    key = cols[:, 0] * 100_000 + cols[:, 1]
    order = np.lexsort((x[far, 2], key))  # by column, then height: each column's last is its top
    key, z = key[order], x[far, 2][order]
    last = np.r_[key[1:] != key[:-1], True]
    return float(np.median(z[last])) + 0.5 * S0


@pytest.fixture(scope="module")
def floated():
    from taichi_sph import Simulation

    sim = Simulation.from_dict(CASE, arch="cpu")
    ball = sim.bodies.bodies[0]
    floor = next(k for k, w in enumerate(sim.wall_geometry) if w.name == "floor")
    cz, zs, fz = [], [], []
    touched = 0
    t = 0.0
    while t < END - 1e-9:
        t += SAMPLE
        sim.run(until=t)
        touched = max(touched, int(sim.bodies.contacts[floor]), int(np.abs(ball.contact_force).max() > 0))
        if t > SETTLE + 1e-9:
            cz.append(ball.c[2])
            zs.append(free_surface(sim.positions(), ball.c[:2]))
            fz.append(ball.fluid_force[2])
    return {"sim": sim, "ball": ball, "cz": np.array(cz), "zs": np.array(zs), "fz": np.array(fz),
            "touched": touched}


def test_sphere_floats_half_immersed(floated):
    """|mean c_z - mean z_s| < 0.03 R over t = 0.6..1.2 s (measured +0.0225 R)."""
    err = (floated["cz"].mean() - floated["zs"].mean()) / R
    assert abs(err) < TOL, f"(c_z - z_s) / R = {err:+.4f}"


def test_sphere_has_settled(floated):
    """The heave has died out over the window: c_z varies by less than 1 % of R (std;
    measured 0.40 %)."""
    assert floated["cz"].std() < 0.01 * R, f"std(c_z) = {floated['cz'].std() / R:.4f} R"


def test_fluid_force_carries_the_weight(floated):
    """The mean vertical fluid force on the sphere over the window is its weight within 2 %
    (its mass from the density and 4/3 pi R^3; measured +0.43 %)."""
    ball = floated["ball"]
    assert ball.mass == pytest.approx(RHO_BODY * 4 / 3 * math.pi * R ** 3, rel=1e-12)
    assert floated["fz"].mean() == pytest.approx(ball.mass * G, rel=FORCE_TOL)


def test_no_element_inside_and_no_contact(floated):
    """At the end no element is within R of the centre (none inside the sphere; the nearest
    stand about h_n = s0/2 off its surface), no element was lost, and the sphere never touched
    the floor (no contact point, zero contact force)."""
    sim, ball = floated["sim"], floated["ball"]
    d = np.linalg.norm(sim.positions() - ball.c, axis=1)
    assert d.min() > R, f"nearest element {(d.min() - R) / S0:+.3f} s0 from the surface"
    assert sim.n_lost == 0
    assert floated["touched"] == 0
    np.testing.assert_array_equal(ball.contact_force, 0.0)
