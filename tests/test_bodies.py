"""Free rigid bodies ([walls.motion] type = "free"; taichi_sph/walls/bodies.py,
mass_properties.py, motion.FreeBody) against closed forms:

- mass properties of polygons (shoelace sums), circles, boxes, spheres, cylinders and
  triangle meshes (exact shapes to 1e-12 relative; an icosphere between its in- and
  circumscribed balls);
- bodies in the air far from the fluid (2D and 3D Simulations, one build each per module):
  free fall c0 + v0 t + g t^2 / 2 within 1e-6 relative (kick-drift-kick is exact for a
  constant force), rotation at the initial angular velocity, a late start_time, locked
  degrees of freedom that never move, a hinge (compound pendulum period within 1 %, the
  pivot fixed to 1e-9), a spring (period 2 pi sqrt(m/k) within 1 %, mean at rest length +
  m g / k);
- torque-free spin of a body driven directly (RigidBody.kick/drift): angular momentum kept
  within 1e-4 over 1000 steps;
- input errors: a one-line CaseError naming the key, and exit status 2 from the CLI.

The kinetic energy of a spin about a general axis checks that the rotation update is second
order (Omega from L at the half-turned pose), and the reactions of a turning hinged or locked
body that they are the momentum change of a whole step less the applied impulse.  The simulations (one build per fixture) are the `validation` tier; the rest
needs no Taichi kernel.
"""

import contextlib
import copy
import io
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest

from conftest import write_case
from taichi_sph.errors import CaseError
from taichi_sph.walls.bodies import RigidBody
from taichi_sph.walls.mass_properties import (box_properties, cylinder_properties, mesh_properties,
                                              polygon_properties, sphere_properties, wall_properties)
from taichi_sph.walls.motion import Motion

EXACT = 1e-12   # relative, closed-form mass properties (round-off only)
FALL = 1e-6     # relative, free fall (the acceptance criterion; measured ~1e-16)
PIVOT = 1e-9    # relative, distance centre of mass - hinge point (round-off of the rotations)
PERIOD = 0.01   # relative, pendulum and spring periods
G = 9.81


def rot2(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def quat_of_rotvec(v):
    v = np.asarray(v, float)
    th = float(np.linalg.norm(v))
    return np.concatenate([[math.cos(th / 2)], math.sin(th / 2) * v / th])


# =========================================================================== 1. mass properties
def test_polygon_square():
    """Square of side a at (x0, y0): area a^2, centroid its centre, polar moment a^4 / 6."""
    a, x0, y0 = 0.3, 1.2, -0.7
    sq = np.array([[x0, y0], [x0 + a, y0], [x0 + a, y0 + a], [x0, y0 + a]])
    area, c, j = polygon_properties([sq])
    assert area == pytest.approx(a * a, rel=EXACT)
    np.testing.assert_allclose(c, [x0 + a / 2, y0 + a / 2], rtol=EXACT)
    assert j == pytest.approx(a ** 4 / 6, rel=EXACT)


def _rect(x0, y0, w, h):
    """(area, centroid, polar moment about the centroid) of a w x h rectangle."""
    return w * h, np.array([x0 + w / 2, y0 + h / 2]), w * h * (w * w + h * h) / 12


def test_polygon_l_shape():
    """L = [0, 2] x [0, 1] plus [0, 1] x [1, 3]: sums of its two rectangles with the parallel
    axis theorem, to 1e-12."""
    ell = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 3], [0, 3]], float)
    parts = [_rect(0, 0, 2, 1), _rect(0, 1, 1, 2)]
    area = sum(p[0] for p in parts)
    c = sum(p[0] * p[1] for p in parts) / area
    j = sum(p[2] + p[0] * float((p[1] - c) @ (p[1] - c)) for p in parts)
    got = polygon_properties([ell])
    assert got[0] == pytest.approx(area, rel=EXACT)
    np.testing.assert_allclose(got[1], c, rtol=EXACT)
    assert got[2] == pytest.approx(j, rel=EXACT)
    # clockwise: the same
    got = polygon_properties([ell[::-1]])
    assert got[0] == pytest.approx(area, rel=EXACT) and got[2] == pytest.approx(j, rel=EXACT)
    np.testing.assert_allclose(got[1], c, rtol=EXACT)


@pytest.mark.parametrize("clockwise", [False, True])
def test_polygon_rotated_square(clockwise):
    """A square turned by 30 deg about a point: area and polar moment as unturned, centroid
    turned with it; either orientation of the loop (1e-12)."""
    a = 0.5
    sq = np.array([[0, 0], [a, 0], [a, a], [0, a]], float) - [0.1, 0.2]
    turned = sq @ rot2(math.radians(30)).T + [3.0, 1.0]
    if clockwise:
        turned = turned[::-1]
    area, c, j = polygon_properties([turned])
    assert area == pytest.approx(a * a, rel=EXACT)
    np.testing.assert_allclose(c, rot2(math.radians(30)) @ (np.array([a / 2, a / 2]) - [0.1, 0.2]) + [3.0, 1.0],
                               rtol=EXACT)
    assert j == pytest.approx(a ** 4 / 6, rel=EXACT)


def test_polygon_with_a_hole():
    """Square of side 2 with a centred square hole of side 1 (inner loop clockwise): area 3,
    polar moment (2^4 - 1^4) / 6 (1e-12)."""
    outer = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    inner = np.array([[0.5, 0.5], [0.5, 1.5], [1.5, 1.5], [1.5, 0.5]], float)
    area, c, j = polygon_properties([outer, inner])
    assert area == pytest.approx(3.0, rel=EXACT)
    np.testing.assert_allclose(c, [1.0, 1.0], rtol=EXACT)
    assert j == pytest.approx((16 - 1) / 6, rel=EXACT)


def test_polygon_without_area():
    with pytest.raises(ValueError):
        polygon_properties([np.array([[0, 0], [1, 0], [2, 0]], float)])


def _wall(shape, **keys):
    return NS(name="w", config=NS(shape=shape, **keys))


def test_wall_properties_2d():
    """Circle: pi r^2, polar pi r^4 / 2; box and polygon walls: as the square (1e-12)."""
    r = 0.07
    area, c, j = wall_properties(_wall("sphere", center=[0.3, 0.4], radius=r), 2)
    assert area == pytest.approx(math.pi * r * r, rel=EXACT)
    np.testing.assert_allclose(c, [0.3, 0.4], rtol=EXACT)
    assert j == pytest.approx(math.pi * r ** 4 / 2, rel=EXACT)
    area, c, j = wall_properties(_wall("box", min=[0.1, 0.2], max=[0.4, 0.3]), 2)
    assert area == pytest.approx(0.03, rel=EXACT)
    np.testing.assert_allclose(c, [0.25, 0.25], rtol=EXACT)
    assert j == pytest.approx(0.03 * (0.09 + 0.01) / 12, rel=EXACT)
    tri = [[0.0, 0.0], [3.0, 0.0], [0.0, 3.0]]  # right isosceles triangle, legs b: J_c = b^4 / 18
    area, c, j = wall_properties(_wall("polygon", points=tri), 2)
    assert area == pytest.approx(4.5, rel=EXACT)
    np.testing.assert_allclose(c, [1.0, 1.0], rtol=EXACT)
    assert j == pytest.approx(81 / 18, rel=EXACT)


def test_wall_properties_3d_primitives():
    """Box a x b x c: V/12 diag(b^2 + c^2, ...); sphere 2/5 V r^2; cylinder about a tilted
    axis: V r^2 / 2 along it, V (3 r^2 + L^2) / 12 across (1e-12)."""
    v, c, inertia = wall_properties(_wall("box", min=[0, 0, 0], max=[0.1, 0.2, 0.3]), 3)
    assert v == pytest.approx(0.006, rel=EXACT)
    np.testing.assert_allclose(c, [0.05, 0.1, 0.15], rtol=EXACT)
    np.testing.assert_allclose(inertia, 0.006 / 12 * np.diag([0.13, 0.10, 0.05]), rtol=EXACT, atol=0)
    r = 0.2
    v, c, inertia = wall_properties(_wall("sphere", center=[1, 2, 3], radius=r), 3)
    assert v == pytest.approx(4 / 3 * math.pi * r ** 3, rel=EXACT)
    np.testing.assert_allclose(inertia, 0.4 * v * r * r * np.eye(3), rtol=EXACT, atol=0)
    axis = np.array([1.0, 2.0, 2.0])
    r, length = 0.1, 0.5
    v, c, inertia = wall_properties(_wall("cylinder", center=[0, 0, 1], axis=list(axis), radius=r,
                                          length=length), 3)
    assert v == pytest.approx(math.pi * r * r * length, rel=EXACT)
    n = axis / 3.0
    perp = np.cross(n, [1.0, 0.0, 0.0])
    perp /= np.linalg.norm(perp)
    scale = v * r * r
    np.testing.assert_allclose(inertia @ n, 0.5 * v * r * r * n, rtol=0, atol=EXACT * scale)
    np.testing.assert_allclose(inertia @ perp, v * (3 * r * r + length ** 2) / 12 * perp, rtol=0, atol=EXACT * scale)
    np.testing.assert_allclose(inertia, inertia.T, rtol=0, atol=EXACT * scale)
    # the helpers directly (what wall_properties calls)
    assert box_properties([0, 0, 0], [1, 1, 1])[0] == pytest.approx(1.0, rel=EXACT)
    assert sphere_properties([0, 0, 0], 1.0)[0] == pytest.approx(4 / 3 * math.pi, rel=EXACT)
    assert cylinder_properties([0, 0, 0], [0, 0, 1], 1.0, 1.0)[2][2, 2] == pytest.approx(math.pi / 2, rel=EXACT)


def test_mesh_properties_box():
    """A trimesh box turned and moved: the box's closed form turned, R I R^T (1e-12)."""
    import trimesh

    from scipy.spatial.transform import Rotation

    size = np.array([0.1, 0.2, 0.3])
    tm = trimesh.creation.box(extents=size)
    rot = Rotation.from_rotvec([0.3, -0.5, 0.8]).as_matrix()
    verts = tm.vertices @ rot.T + [1.0, -2.0, 0.5]
    v, c, inertia = mesh_properties(verts, tm.faces)
    v_ref, _, i_ref = box_properties(-size / 2, size / 2)
    assert v == pytest.approx(v_ref, rel=EXACT)
    np.testing.assert_allclose(c, [1.0, -2.0, 0.5], rtol=EXACT)
    np.testing.assert_allclose(inertia, rot @ i_ref @ rot.T, rtol=0, atol=EXACT * np.abs(i_ref).max())
    # the other winding: the same
    v2, c2, i2 = mesh_properties(verts, tm.faces[:, ::-1])
    assert v2 == pytest.approx(v, rel=EXACT)
    np.testing.assert_allclose(i2, inertia, rtol=0, atol=EXACT * np.abs(i_ref).max())


def test_mesh_properties_icosphere():
    """An icosphere (vertices on the sphere of radius r) lies between the balls of radius
    r_in (its nearest face plane) and r: its volume within [4/3 pi r_in^3, 4/3 pi r^3], its
    moments within [8/15 pi r_in^5, 8/15 pi r^5]; by symmetry isotropic with the centroid at
    the centre (1e-12 of r, of the moment)."""
    import trimesh

    r = 0.3
    tm = trimesh.creation.icosphere(subdivisions=3, radius=r)
    v, c, inertia = mesh_properties(tm.vertices, tm.faces)
    tri = tm.vertices[tm.faces]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    r_in = float(np.abs(np.sum(normals * tri[:, 0], axis=1)).min())
    assert 0.99 * r < r_in < r
    assert 4 / 3 * math.pi * r_in ** 3 <= v <= 4 / 3 * math.pi * r ** 3
    moments = np.diag(inertia)
    assert np.all(8 / 15 * math.pi * r_in ** 5 <= moments) and np.all(moments <= 8 / 15 * math.pi * r ** 5)
    np.testing.assert_allclose(c, 0.0, atol=EXACT * r)
    np.testing.assert_allclose(inertia, moments.mean() * np.eye(3), rtol=0, atol=EXACT * moments.mean())


def _rigid_body(motion, dim, wall, outline, element_size=0.05):
    return RigidBody(0, wall, Motion.from_config(motion, dim, None, "case.toml", "body"), dim, element_size, outline)


def _box_outline(lo, hi):
    import trimesh

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    tm = trimesh.creation.box(extents=hi - lo)
    return tm.vertices + (lo + hi) / 2, tm.faces


def test_rigid_body_mass_and_centre_of_mass_shift():
    """mass given: density = m / V; a centre of mass moved by d from the centroid carries the
    inertia with the parallel axis theorem: 2D J + m |d|^2, 3D I + m (|d|^2 1 - d d^T) (1e-12)."""
    # 2D: a 0.2 x 0.1 box of 3 kg per m, centre of mass 0.03 m right and 0.01 m up of the centroid
    wall = _wall("box", min=[0.0, 0.0], max=[0.2, 0.1])
    sq = np.array([[0, 0], [0.2, 0], [0.2, 0.1], [0, 0.1]])
    outline = (sq, np.array([[0, 1], [1, 2], [2, 3], [3, 0]]))
    b = _rigid_body({"type": "free", "mass": 3.0, "center_of_mass": [0.13, 0.06]}, 2, wall, outline)
    assert b.mass == 3.0 and b.density == pytest.approx(3.0 / 0.02, rel=EXACT)
    assert b.inertia0 == pytest.approx(3.0 * (0.04 + 0.01) / 12 + 3.0 * (0.03 ** 2 + 0.01 ** 2), rel=EXACT)
    np.testing.assert_array_equal(b.c, [0.13, 0.06])
    # 3D
    lo, hi = [0, 0, 0], [0.1, 0.2, 0.3]
    wall = _wall("box", min=lo, max=hi)
    d = np.array([0.01, -0.02, 0.03])
    b = _rigid_body({"type": "free", "density": 500.0, "center_of_mass": list(np.array([0.05, 0.1, 0.15]) + d)},
                    3, wall, _box_outline(lo, hi))
    m = 500.0 * 0.006
    assert b.mass == pytest.approx(m, rel=EXACT)
    ref = m / 12 * np.diag([0.13, 0.10, 0.05]) + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    np.testing.assert_allclose(b.inertia0, ref, rtol=0, atol=EXACT * np.abs(ref).max())
    # an inertia given replaces the computed one
    b = _rigid_body({"type": "free", "density": 500.0, "inertia": [1.0, 2.0, 3.0]}, 3, wall, _box_outline(lo, hi))
    np.testing.assert_array_equal(b.inertia0, np.diag([1.0, 2.0, 3.0]))


# =========================================================================== 3. torque-free spin
SPIN_BOX = ([0.0, 0.0, 0.0], [0.1, 0.2, 0.3])  # three different sides: I1 > I2 > I3
SPIN_STEPS = 1000
SPIN_TURN = 0.01  # [rad] per step (bodies.MAX_ROTATION_PER_STEP, what a run takes at most)
L_TOL = 1e-4      # relative, angular momentum over 1000 steps
E_TOL = 1e-3      # relative, kinetic energy over 1000 steps


def _spin(omega0):
    """A box spinning free of loads, kick-drift-kick as BodySet.predict/correct do it:
    (body, L(t=0), E(t=0), L (n, 3), E (n,), omega (n, 3))."""
    b = _rigid_body({"type": "free", "density": 1000.0, "angular_velocity": list(omega0)}, 3,
                    _wall("box", min=SPIN_BOX[0], max=SPIN_BOX[1]), _box_outline(*SPIN_BOX))
    z = np.zeros(3)
    dt = SPIN_TURN / float(np.linalg.norm(omega0))
    L0, E0 = b.L.copy(), b.kinetic_energy()
    Ls, Es, ws = [], [], []
    for _ in range(SPIN_STEPS):
        b.set_loads(z, z, z, z, gravity=z)
        b.kick(dt / 2)
        b.drift(dt)
        b.set_loads(z, z, z, z, gravity=z)
        b.kick(dt / 2)
        Ls.append(b.L.copy())
        Es.append(b.kinetic_energy())
        ws.append(b.omega.copy())
    return b, L0, E0, np.array(Ls), np.array(Es), np.array(ws)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_spin_about_a_principal_axis(axis):
    """About each principal axis of the box (the intermediate one too: round-off grows by
    ~e^5 over the 10 rad turned): L and omega stay along the axis, |L| kept within 1e-4,
    omega = L / I_axis (1e-4)."""
    w0 = np.zeros(3)
    w0[axis] = 7.0
    b, L0, E0, Ls, Es, ws = _spin(w0)
    i_axis = b.inertia0[axis, axis]
    np.testing.assert_allclose(L0, i_axis * w0, rtol=EXACT)
    assert np.abs(Ls - L0).max() <= L_TOL * np.linalg.norm(L0)
    assert np.abs(ws - w0).max() <= L_TOL * 7.0
    assert np.abs(Es / E0 - 1).max() <= E_TOL
    # the box turned about the axis by omega t (1e-9 rad)
    t = SPIN_STEPS * SPIN_TURN / 7.0
    q = quat_of_rotvec(w0 * t)
    assert min(np.abs(b.q - q).max(), np.abs(b.q + q).max()) < 1e-9


def test_spin_about_a_general_axis_keeps_angular_momentum():
    """omega0 = (3, 5, 7) rad/s: omega precesses, but L (world) stays within 1e-4 of L0 and
    the body's L0 = I0 omega0."""
    w0 = np.array([3.0, 5.0, 7.0])
    b, L0, E0, Ls, Es, ws = _spin(w0)
    np.testing.assert_allclose(L0, b.inertia0 @ w0, rtol=EXACT)
    assert np.abs(np.linalg.norm(Ls, axis=1) / np.linalg.norm(L0) - 1).max() <= L_TOL
    assert np.abs(Ls - L0).max() <= L_TOL * np.linalg.norm(L0)
    assert np.abs(ws - w0).max() > 0.1 * np.linalg.norm(w0)  # it does precess: the test sees a real turn
    # omega = I(t)^-1 L at every step (the body's own consistency), 1e-12
    r = b.rotation
    np.testing.assert_allclose(r @ b.inertia0 @ r.T @ b.omega, b.L, rtol=EXACT, atol=EXACT * np.linalg.norm(L0))


def test_spin_about_a_general_axis_keeps_kinetic_energy():
    """Torque free: E = L . Omega / 2 is an invariant; within 1e-3 relative over 1000 steps."""
    _, _, E0, _, Es, _ = _spin(np.array([3.0, 5.0, 7.0]))
    assert np.abs(Es / E0 - 1).max() <= E_TOL


def test_hinge_reaction_of_a_steady_spin():
    """A box hinged about a vertical axis through a point off its centre of mass, gravity along
    the axis: it turns at a constant rate w and the hinge supplies -m g plus the centripetal
    force -m w^2 r (r from the axis to c), within 1e-3 of m w^2 |r|."""
    lo, hi = [0.0, 0.0, 0.0], [0.1, 0.2, 0.3]
    p = np.array([0.3, 0.1, 0.15])
    w = 5.0
    b = _rigid_body({"type": "free", "density": 1000.0, "angular_velocity": [0.0, 0.0, w],
                     "hinge": {"point": list(p), "axis": [0.0, 0.0, 1.0]}}, 3,
                    _wall("box", min=lo, max=hi), _box_outline(lo, hi))
    z, g, dt = np.zeros(3), np.array([0.0, 0.0, -G]), 1e-3
    for _ in range(100):
        b.set_loads(z, z, z, z, gravity=g)
        b.begin_step()
        start = b.c.copy()
        b.kick(dt / 2)
        b.drift(dt)
        b.set_loads(z, z, z, z, gravity=g)
        b.kick(dt / 2)
        b.end_step(dt)
    # the reaction of a step is its mean: the centripetal force at the step's middle
    r = 0.5 * (start + b.c) - p
    r[2] = 0.0
    assert b.omega == pytest.approx([0.0, 0.0, w], rel=EXACT)
    expected = -b.mass * g - b.mass * w * w * r
    np.testing.assert_allclose(b.reaction_force, expected, rtol=0, atol=1e-3 * b.mass * w * w * np.linalg.norm(r))


# =========================================================================== simulations in the air
def _history(sim, until, names):
    """Step `sim` to `until` [s]: {"t": (n+1,), "start": step start times (n,), name: {c, v,
    omega, angle, q, rf, rt}} with the state at t = 0 first."""
    bodies = {b.name: b for b in sim.bodies.bodies}
    out = {"t": [sim.time], "start": []}
    keys = {"c": "c", "v": "v", "omega": "omega", "angle": "angle", "q": "q", "rf": "reaction_force",
            "rt": "reaction_torque"}
    rows = {n: {k: [np.copy(getattr(bodies[n], a))] for k, a in keys.items()} for n in names}
    while sim.time < until:
        out["start"].append(sim.time)
        sim.step()
        out["t"].append(sim.time)
        for n in names:
            for k, a in keys.items():
                rows[n][k].append(np.copy(getattr(bodies[n], a)))
    out = {k: np.array(v) for k, v in out.items()}
    for n in names:
        out[n] = {k: np.array(v) for k, v in rows[n].items()}
        out[n]["body"] = bodies[n]
    return out


def _crossings(t, y):
    """Times where y crosses zero (linear interpolation)."""
    k = np.nonzero(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    return t[k] - y[k] * (t[k + 1] - t[k]) / (y[k + 1] - y[k])


def _period(t, y):
    """Mean period from the zero crossings of y (at least 6: 2.5 periods or more)."""
    tc = _crossings(t, y)
    assert len(tc) >= 6, f"{len(tc)} crossings"
    return 2 * (tc[-1] - tc[0]) / (len(tc) - 1), tc


AIR_2D = {
    "case": {"name": "air2", "dimension": 2, "end_time": 2.0, "output_interval": 1.0},
    "domain": {"min": [-0.05, -0.05], "max": [1.05, 2.05]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 5.0, "gravity": [0.0, -G]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.2, 0.1]}],
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [1.0, 2.0]}],
}
AIR_3D = {
    "case": {"name": "air3", "dimension": 3, "end_time": 2.0, "output_interval": 1.0},
    "domain": {"min": [-0.05, -0.05, -0.05], "max": [1.05, 1.05, 1.55]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 5.0, "gravity": [0.0, 0.0, -G]},
    "method": {"element_size": 0.05},
    "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.15, 0.15, 0.1]}],
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.5]}],
}
FALL_TIME = 0.2  # [s] the falling bodies drop 0.2 m


def _case(base, bodies):
    raw = copy.deepcopy(base)
    raw["walls"] += bodies
    return raw


def _build(raw):
    from taichi_sph import Simulation

    return Simulation.from_dict(raw, arch="cpu")


# --- 2D: free fall, late start, locks ------------------------------------------------------------
BALL_2D = {"name": "ball", "shape": "sphere", "center": [0.7, 1.5], "radius": 0.05, "fluid_side": "outside",
           "motion": {"type": "free", "density": 800.0, "velocity": [0.1, 0.2], "angular_velocity": 3.0}}
LATE_2D = {"name": "late", "shape": "polygon", "points": [[0.45, 1.0], [0.55, 1.0], [0.5, 1.08]],
           "fluid_side": "outside",
           "motion": {"type": "free", "density": 300.0, "velocity": [-0.2, 0.0], "start_time": 0.05}}
SLAB_2D = {"name": "slab", "shape": "box", "min": [0.3, 1.5], "max": [0.4, 1.56], "fluid_side": "outside",
           "motion": {"type": "free", "density": 500.0, "velocity": [0.0, 0.1],
                      "locked": ["x", "rz"]}}


@pytest.fixture(scope="module")
def fall_2d():
    sim = _build(_case(AIR_2D, [BALL_2D, LATE_2D, SLAB_2D]))
    h = _history(sim, FALL_TIME, ["ball", "late", "slab"])
    h["sim"] = sim
    return h


def _free_fall(c0, v0, g, t):
    t = np.asarray(t, float)[:, None]
    return np.asarray(c0) + np.asarray(v0) * t + 0.5 * np.asarray(g) * t * t


def _assert_fall(c, expected):
    """Relative to the distance fallen (not to |c|, which would be ~7x looser)."""
    fallen = np.linalg.norm(expected - expected[:1], axis=1)
    err = np.linalg.norm(c - expected, axis=1)[1:] / fallen[1:]
    assert err.max() <= FALL, f"relative error {err.max():.3g}"


@pytest.mark.validation  # the module's 2D air run (build + 0.2 s): 3 s, 8 s with a cold kernel cache
def test_free_fall_2d(fall_2d):
    """c = c0 + v0 t + g t^2 / 2 at every step (1e-6 relative), v = v0 + g t, angle = omega0 t
    (1e-12 relative), the mass from the density and the circle's area."""
    h, t = fall_2d["ball"], fall_2d["t"]
    assert h["body"].mass == pytest.approx(800.0 * math.pi * 0.05 ** 2, rel=EXACT)
    assert t[-1] >= FALL_TIME and len(t) > 100
    _assert_fall(h["c"], _free_fall([0.7, 1.5], [0.1, 0.2], [0.0, -G], t))
    np.testing.assert_allclose(h["v"], [0.1, 0.2] + np.outer(t, [0.0, -G]), rtol=0, atol=FALL)
    np.testing.assert_allclose(h["angle"], 3.0 * t, rtol=EXACT, atol=0)
    np.testing.assert_allclose(h["omega"], np.tile([0.0, 0.0, 3.0], (len(t), 1)), rtol=EXACT, atol=0)


@pytest.mark.validation  # the module's 2D air run (build + 0.2 s): 3 s, 8 s with a cold kernel cache
def test_start_time_holds_then_falls(fall_2d):
    """start_time = 0.05 s: the body rests at its place until the first step that starts at
    or after 0.05 s (t_r), then falls freely from there with its velocity (1e-6 relative)."""
    h, t, start = fall_2d["late"], fall_2d["t"], fall_2d["start"]
    t_r = start[start >= 0.05].min()
    assert t_r - 0.05 < np.diff(t).max()
    c0 = h["body"].c0
    np.testing.assert_allclose(c0, [0.5, (1.0 + 1.0 + 1.08) / 3], rtol=EXACT)  # the triangle's centroid
    held = t <= t_r
    np.testing.assert_array_equal(h["c"][held], np.tile(c0, (held.sum(), 1)))
    np.testing.assert_array_equal(h["v"][held & (t < t_r)], 0.0)
    _assert_fall(h["c"][~held], _free_fall(c0, [-0.2, 0.0], [0.0, -G], t[~held] - t_r))


@pytest.mark.validation  # the module's 2D air run (build + 0.2 s): 3 s, 8 s with a cold kernel cache
def test_locked_x_and_rotation_2d(fall_2d):
    """locked = ["x", "rz"] with an initial velocity (0, 0.1) (a locked component must start at
    zero: test_bad_free_motion_names_the_key): x and the angle are exactly their start values, vx = 0 and omega = 0 exactly, y falls
    freely from v0y = 0.1 (1e-6 relative); no load in x: the reaction is zero."""
    h, t = fall_2d["slab"], fall_2d["t"]
    c0 = np.array([0.35, 1.53])
    np.testing.assert_allclose(h["body"].c0, c0, rtol=EXACT)
    assert np.all(h["c"][:, 0] == h["c"][0, 0]) and h["c"][0, 0] == h["body"].c0[0]
    assert np.all(h["angle"] == 0.0) and np.all(h["omega"] == 0.0) and np.all(h["v"][:, 0] == 0.0)
    _assert_fall(h["c"], _free_fall(c0, [0.0, 0.1], [0.0, -G], t))
    np.testing.assert_allclose(h["rf"], 0.0, atol=1e-9 * h["body"].mass * G)


@pytest.mark.validation  # the module's 2D air run (build + 0.2 s): 3 s, 8 s with a cold kernel cache
def test_reset_goes_back_to_the_start(fall_2d):
    """sim.reset(): t = 0, every body at its start state (exactly), and the same steps again
    (exactly: the run is deterministic)."""
    sim, h = fall_2d["sim"], fall_2d
    sim.reset()
    assert sim.time == 0.0
    bodies = {b.name: b for b in sim.bodies.bodies}
    for n in ("ball", "late", "slab"):
        np.testing.assert_array_equal(bodies[n].c, h[n]["c"][0])
        np.testing.assert_array_equal(bodies[n].v, h[n]["v"][0])
        np.testing.assert_array_equal(bodies[n].omega, h[n]["omega"][0])
        assert bodies[n].angle == 0.0
    for k in range(1, 11):
        sim.step()
        assert sim.time == h["t"][k]
        for n in ("ball", "late", "slab"):
            np.testing.assert_array_equal(bodies[n].c, h[n]["c"][k])


# --- 3D: free fall, locks ----------------------------------------------------------------------
BALL_3D = {"name": "ball", "shape": "sphere", "center": [0.7, 0.7, 1.1], "radius": 0.1, "fluid_side": "outside",
           "motion": {"type": "free", "density": 800.0, "velocity": [0.1, -0.2, 0.3],
                      "angular_velocity": [1.0, 2.0, -3.0]}}
LOCK_INERTIA = [[0.010, 0.002, 0.001], [0.002, 0.012, -0.003], [0.001, -0.003, 0.015]]  # [kg m2], not principal
CRATE_3D = {"name": "crate", "shape": "box", "min": [0.2, 0.6, 1.0], "max": [0.3, 0.75, 1.2], "fluid_side": "outside",
            "motion": {"type": "free", "density": 500.0, "velocity": [0.0, 0.0, 0.1],
                       "angular_velocity": [0.0, 0.0, 3.0], "inertia": LOCK_INERTIA,
                       "locked": ["x", "y", "rx", "ry"]}}


@pytest.fixture(scope="module")
def fall_3d():
    sim = _build(_case(AIR_3D, [BALL_3D, CRATE_3D]))
    h = _history(sim, FALL_TIME, ["ball", "crate"])
    h["sim"] = sim
    return h


@pytest.mark.validation  # the module's 3D air run (build + 0.2 s): 3 s, 10 s with a cold kernel cache
def test_free_fall_3d(fall_3d):
    """A sphere: c = c0 + v0 t + g t^2 / 2 (1e-6 relative); isotropic inertia, so omega stays
    omega0 and the rotation is exp(omega0 t) (quaternion within 1e-9)."""
    h, t = fall_3d["ball"], fall_3d["t"]
    assert h["body"].mass == pytest.approx(800.0 * 4 / 3 * math.pi * 0.1 ** 3, rel=EXACT)
    assert len(t) > 50
    _assert_fall(h["c"], _free_fall([0.7, 0.7, 1.1], [0.1, -0.2, 0.3], [0.0, 0.0, -G], t))
    w0 = np.array([1.0, 2.0, -3.0])
    np.testing.assert_allclose(h["omega"], np.tile(w0, (len(t), 1)), rtol=0, atol=1e-9)
    q = np.array([quat_of_rotvec(w0 * tk) if tk > 0 else [1.0, 0, 0, 0] for tk in t])
    np.testing.assert_allclose(h["q"], q, rtol=0, atol=1e-9)


@pytest.mark.validation  # the module's 3D air run (build + 0.2 s): 3 s, 10 s with a cold kernel cache
def test_locked_3d(fall_3d):
    """locked = ["x", "y", "rx", "ry"], a full (non-principal) inertia, initial velocity and
    angular velocity along the free axes: x, y exactly their start, the rotation only about z
    (qx = qy = 0 exactly) at omega_z = 3 rad/s (angle within 1e-9 rad), z falls freely from
    v0z = 0.1 (1e-6 relative)."""
    h, t = fall_3d["crate"], fall_3d["t"]
    c0 = np.array([0.25, 0.675, 1.1])
    assert np.all(h["c"][:, :2] == h["c"][0, :2])
    np.testing.assert_allclose(h["c"][0], c0, rtol=EXACT)
    assert np.all(h["v"][:, :2] == 0.0) and np.all(h["omega"][:, :2] == 0.0)
    assert np.all(h["q"][:, 1:3] == 0.0)
    np.testing.assert_allclose(h["omega"][:, 2], 3.0, rtol=EXACT)
    angle = 2 * np.arctan2(h["q"][:, 3], h["q"][:, 0])
    np.testing.assert_allclose(angle, 3.0 * t, rtol=0, atol=1e-9)
    _assert_fall(h["c"], _free_fall(c0, [0.0, 0.0, 0.1], [0.0, 0.0, -G], t))


@pytest.mark.validation  # the module's 3D air run (build + 0.2 s): 3 s, 10 s with a cold kernel cache
def test_locked_3d_reaction_torque(fall_3d):
    """Omega held at (0, 0, w) with a non-principal inertia: the locks supply dL/dt = Omega x L
    (L = I(t) Omega), within 1e-2 of |Omega x L|."""
    h = fall_3d["crate"]
    b = h["body"]
    r = b.rotation
    L = r @ b.inertia0 @ r.T @ b.omega
    expected = np.cross(b.omega, L)
    np.testing.assert_allclose(b.reaction_torque, expected, rtol=0, atol=1e-2 * np.linalg.norm(expected))


# --- 2D: hinge and spring ----------------------------------------------------------------------
FLAP = {"w": 0.04, "h": 0.1, "density": 800.0}  # hinged at the middle of its top edge
SWING_OMEGA = 0.2  # [rad/s] initial: amplitude 0.2 / 11.9 = 0.017 rad
SPRING = {"k": 1500.0, "anchor": [0.2, 1.8], "rest": 0.28, "center": [0.2, 1.5], "r": 0.05, "density": 800.0}
SWING_TIME = 1.7  # [s] > 3 pendulum periods (0.528 s) and 4 spring periods (0.407 s)


def _flap(name, x, omega):
    w, hh = FLAP["w"], FLAP["h"]
    return {"name": name, "shape": "box", "min": [x - w / 2, 1.5 - hh], "max": [x + w / 2, 1.5],
            "fluid_side": "outside", "motion": {"type": "free", "density": FLAP["density"], "angular_velocity": omega,
                                                "hinge": {"point": [x, 1.5]}}}


SPRING_BALL = {"name": "bob", "shape": "sphere", "center": SPRING["center"], "radius": SPRING["r"],
               "fluid_side": "outside",
               "motion": {"type": "free", "density": SPRING["density"],
                          "spring": {"anchor": SPRING["anchor"], "stiffness": SPRING["k"],
                                     "rest_length": SPRING["rest"], "compression": True}}}


@pytest.fixture(scope="module")
def swing_2d():
    sim = _build(_case(AIR_2D, [_flap("flap", 0.5, SWING_OMEGA), _flap("rest", 0.8, 0.0), SPRING_BALL]))
    h = _history(sim, SWING_TIME, ["flap", "rest", "bob"])
    h["sim"] = sim
    return h


def _compound_period(m, i_c, l):
    return 2 * math.pi * math.sqrt((i_c + m * l * l) / (m * G * l))


@pytest.mark.validation  # the module's 2D hinge and spring run (build + 1.7 s): 7 s, 12 s cold
def test_hinge_2d_compound_pendulum(swing_2d):
    """A w x h flap hinged at the middle of its top edge: l = h/2, I_c = m (w^2 + h^2) / 12;
    small-amplitude period 2 pi sqrt((I_c + m l^2) / (m g l)) within 1 % (from the zero
    crossings of the angle over > 3 periods); amplitude omega0 / Omega within 1 %."""
    h, t = swing_2d["flap"], swing_2d["t"]
    b = h["body"]
    w, hh = FLAP["w"], FLAP["h"]
    m = FLAP["density"] * w * hh
    assert b.mass == pytest.approx(m, rel=EXACT)
    assert b.inertia0 == pytest.approx(m * (w * w + hh * hh) / 12, rel=EXACT)
    t_ref = _compound_period(m, b.inertia0, hh / 2)
    period, _ = _period(t, h["angle"])
    assert period == pytest.approx(t_ref, rel=PERIOD)
    amp = SWING_OMEGA * t_ref / (2 * math.pi)
    assert np.abs(h["angle"]).max() == pytest.approx(amp, rel=0.01)


@pytest.mark.validation  # the module's 2D hinge and spring run (build + 1.7 s): 7 s, 12 s cold
def test_hinge_2d_pivot_stays_and_reaction(swing_2d):
    """|c - p| = l at every step (1e-9 relative); the swinging flap's reaction is the weight's
    within m g theta0 (1 + theta0) x 2 (|a_c| <= l (theta'' + theta'^2)); a flap at rest
    at the bottom stays there and its hinge carries (0, m g) (1e-9 relative)."""
    p = np.array([0.5, 1.5])
    h = swing_2d["flap"]
    b = h["body"]
    lever = np.linalg.norm(h["c"] - p, axis=1)
    np.testing.assert_allclose(lever, FLAP["h"] / 2, rtol=PIVOT)
    theta0 = np.abs(h["angle"]).max()
    mg = b.mass * G
    np.testing.assert_allclose(h["rf"][1:], np.tile([0.0, mg], (len(lever) - 1, 1)), rtol=0,
                               atol=2 * mg * theta0 * (1 + theta0))
    # at rest: its centroid is 4e-16 m off the hinge's vertical (shoelace round-off), so it
    # creeps by ~1e-13 rad over the run; 1e-9 rad, 1e-12 m and 1e-9 m g allowed
    r = swing_2d["rest"]
    np.testing.assert_allclose(r["c"], np.tile(r["c"][0], (len(lever), 1)), rtol=0, atol=1e-12)
    assert np.abs(r["angle"]).max() <= 1e-9
    np.testing.assert_allclose(r["rf"][1:], np.tile([0.0, r["body"].mass * G], (len(lever) - 1, 1)), rtol=0,
                               atol=1e-9 * r["body"].mass * G)
    np.testing.assert_allclose(r["rt"][1:], 0.0, atol=1e-9 * r["body"].mass * G * FLAP["h"])


@pytest.mark.validation  # the module's 2D hinge and spring run (build + 1.7 s): 7 s, 12 s cold
def test_spring_2d(swing_2d):
    """A ball on a vertical spring (k, rest length l0, anchor above): period 2 pi sqrt(m/k)
    within 1 %, mean height anchor - l0 - m g / k within 1 % of m g / k (time mean over the
    whole periods from the first crossing of the midrange), no sideways motion
    and no rotation (exactly)."""
    h, t = swing_2d["bob"], swing_2d["t"]
    m = SPRING["density"] * math.pi * SPRING["r"] ** 2
    k = SPRING["k"]
    assert h["body"].mass == pytest.approx(m, rel=EXACT)
    y = h["c"][:, 1]
    mid = 0.5 * (y.max() + y.min())
    period, tc = _period(t, y - mid)
    assert period == pytest.approx(2 * math.pi * math.sqrt(m / k), rel=PERIOD)
    y_eq = SPRING["anchor"][1] - SPRING["rest"] - m * G / k
    sel = (t >= tc[0]) & (t <= tc[2 * ((len(tc) - 1) // 2)])  # whole periods
    ts, ys = t[sel], y[sel]
    mean = float(np.sum(0.5 * (ys[1:] + ys[:-1]) * np.diff(ts)) / (ts[-1] - ts[0]))
    assert abs(mean - y_eq) <= 0.01 * m * G / k
    assert abs(mid - y_eq) <= 0.01 * m * G / k
    # the amplitude: released at rest 0.02 m stretched, the equilibrium m g / k stretched
    assert 0.5 * (y.max() - y.min()) == pytest.approx(m * G / k - 0.02, rel=0.01)
    assert np.all(h["c"][:, 0] == SPRING["center"][0]) and np.all(h["angle"] == 0.0)


# --- 3D: a hinge about a horizontal, oblique axis --------------------------------------------------
HINGE_AXIS = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
PADDLE_3D = {"name": "paddle", "shape": "box", "min": [0.48, 0.48, 0.9], "max": [0.52, 0.52, 1.0],
             "fluid_side": "outside",
             "motion": {"type": "free", "density": 800.0, "angular_velocity": list(0.2 * HINGE_AXIS),
                        "hinge": {"point": [0.5, 0.5, 1.0], "axis": list(HINGE_AXIS)}}}


@pytest.fixture(scope="module")
def swing_3d():
    sim = _build(_case(AIR_3D, [PADDLE_3D]))
    h = _history(sim, SWING_TIME, ["paddle"])
    h["sim"] = sim
    return h


@pytest.mark.validation  # the module's 3D hinge run (build + 1.7 s): 4.5 s, 12 s cold
def test_hinge_3d_compound_pendulum(swing_3d):
    """A 0.04 x 0.04 x 0.1 box hinged at the centre of its top face about the horizontal axis
    (1, 1, 0)/sqrt 2: I about the axis through c = m (a^2 + h^2) / 12 (square section), l =
    h/2; period within 1 %; |c - p| = l (1e-9 relative); omega stays along the axis (1e-9);
    the reaction within 2 m g theta0 (1 + theta0) of the weight's."""
    h, t = swing_3d["paddle"], swing_3d["t"]
    b = h["body"]
    a, hh = 0.04, 0.1
    m = 800.0 * a * a * hh
    assert b.mass == pytest.approx(m, rel=EXACT)
    i_c = float(HINGE_AXIS @ b.inertia0 @ HINGE_AXIS)
    assert i_c == pytest.approx(m * (a * a + hh * hh) / 12, rel=EXACT)
    p = np.array([0.5, 0.5, 1.0])
    r = h["c"] - p
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), hh / 2, rtol=PIVOT)
    np.testing.assert_allclose(r @ HINGE_AXIS, 0.0, atol=PIVOT * hh)  # c turns in the plane across the axis
    # the angle from the vertical about the axis
    across = np.cross(HINGE_AXIS, [0.0, 0.0, 1.0])
    theta = np.arctan2(r @ across, -r[:, 2])
    period, _ = _period(t, theta)
    assert period == pytest.approx(_compound_period(m, i_c, hh / 2), rel=PERIOD)
    np.testing.assert_allclose(np.cross(h["omega"], HINGE_AXIS), 0.0, atol=1e-9)
    theta0 = np.abs(theta).max()
    mg = m * G
    np.testing.assert_allclose(h["rf"][1:], np.tile([0.0, 0.0, mg], (len(t) - 1, 1)), rtol=0,
                               atol=2 * mg * theta0 * (1 + theta0))


# =========================================================================== 7. input errors
SRC, WALL = "case.toml", "body"


def _error(cfg, dim=2) -> str:
    with pytest.raises(CaseError) as exc:
        Motion.from_config(cfg, dim, None, SRC, WALL)
    msg = str(exc.value)
    assert "\n" not in msg, msg
    assert msg.startswith(f"{SRC}: [[walls]] '{WALL}' motion"), msg
    return msg


FREE = {"type": "free", "density": 800.0}


@pytest.mark.parametrize("extra, drop, dim, key, words", [
    ({"mass": 1.0}, None, 2, "motion.density", ["got both", "mass"]),
    ({}, "density", 3, "motion.density", ["got neither", "mass"]),
    ({"hinge": {"point": [0.0, 0.0, 0.0], "axs": [1.0, 0.0, 0.0]}}, None, 3, "motion.hinge.axs",
     ["unknown key", "axis"]),
    ({"hinge": {"point": [0.0, 0.0], "axis": [1.0, 0.0, 0.0]}}, None, 2, "motion.hinge.axis", ["[0, 0, 1]"]),
    ({"locked": ["x"], "velocity": [0.1, 0.0]}, None, 2, "motion.locked", ["non-zero x component"]),
    ({"hinge": {"point": [0.0, 0.0]}, "velocity": [0.1, 0.0]}, None, 2, "motion.velocity", ["hinge"]),
    ({"hinge": {"axis": [1.0, 0.0, 0.0]}}, None, 3, "motion.hinge.point", ["missing"]),
    ({"locked": ["z"]}, None, 2, "motion.locked", ["x, y, rz", "'z'"]),
    ({"locked": ["x", "x"]}, None, 2, "motion.locked", ["once"]),
    ({"locked": ["x"], "hinge": {"point": [0.0, 0.0]}}, None, 2, "motion.hinge", ["not both"]),
    ({"inertia": [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, None, 3, "motion.inertia",
     ["positive definite"]),
    ({"inertia": [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]}, None, 3, "motion.inertia", ["symmetric"]),
    ({"inertia": [1.0, 0.0, 1.0]}, None, 3, "motion.inertia", ["positive definite"]),
    ({"inertia": -1.0}, None, 2, "motion.inertia", ["> 0"]),
    ({"spring": {"anchor": [0.0, 0.0], "stifness": 10.0}}, None, 2, "motion.spring.stifness", ["stiffness"]),
    ({"spring": {"anchor": [0.0, 0.0]}}, None, 2, "motion.spring.stiffness", ["missing"]),
    ({"friction": -0.1}, None, 2, "motion.friction", []),
])
def test_bad_free_motion_names_the_key(extra, drop, dim, key, words):
    cfg = dict(FREE, **extra)
    if drop:
        cfg.pop(drop)
    msg = _error(cfg, dim)
    assert f"motion{msg.split('motion', 1)[1]}".startswith(key), msg
    for word in words:
        assert word in msg, msg


BAD_WALLS = {  # a free body on a wall that is not closed with the fluid outside it
    "plane": {"name": "body", "shape": "plane", "point": [0.5, 1.0], "normal": [0.0, 1.0], "motion": FREE},
    "box_inside": {"name": "body", "shape": "box", "min": [0.6, 1.4], "max": [0.8, 1.6], "motion": FREE},
    "polyline": {"name": "body", "shape": "polyline", "points": [[0.6, 1.4], [0.8, 1.6]], "motion": FREE},
}


@pytest.mark.parametrize("name", sorted(BAD_WALLS))
def test_free_body_needs_a_closed_wall_with_the_fluid_outside(name):
    """Refused while the Simulation is built (before any kernel): a CaseError (the builder's
    WallInputError surfaces as one) naming the wall's motion, on one line."""
    raw = _case(AIR_2D, [copy.deepcopy(BAD_WALLS[name])])
    with pytest.raises(CaseError) as exc:
        _build(raw)
    msg = str(exc.value)
    assert "\n" not in msg and "[[walls]] #2 ('body') motion" in msg, msg


def test_cli_exits_2_with_the_message(tmp_path, monkeypatch):
    """`taichi-sph run CASE.toml` with both density and mass: exit status 2, one line on
    stderr naming the key, no traceback, no run directory."""
    from taichi_sph.cli import main

    body = copy.deepcopy(BALL_2D)
    body["motion"]["mass"] = 1.0
    path = write_case(tmp_path / "bad.toml", _case(AIR_2D, [body]))
    monkeypatch.chdir(tmp_path)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["run", path, "--arch", "cpu"])
    err = err.getvalue()
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("taichi-sph: error: ") and "Traceback" not in err, err
    assert "motion.density" in err and "got both" in err, err
    assert not (tmp_path / "runs").exists()


# --- momentum of fluid and body ----------------------------------------------------------
MOMENTUM_2D = {
    "case": {"name": "momentum", "dimension": 2, "end_time": 0.6, "output_interval": 0.1, "history_interval": 0.01},
    "domain": {"min": [-0.05, -0.05], "max": [1.05, 0.45]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 15.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [0.1, 0.1], "max": [0.3, 0.3], "initial_velocity": [1.0, 0.0], "hydrostatic": False}],
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.4]},
              {"name": "body", "shape": "box", "min": [0.4, 0.15], "max": [0.5, 0.25], "fluid_side": "outside",
               "motion": {"type": "free", "density": 1000.0}}],
}
MOMENTUM_TOL = 1e-6  # relative to the initial momentum: the issue asks 1 %; the coupling is exact up to
                     # f32 sums (measured 4e-8), so a tighter bound guards it


@pytest.mark.validation  # build + 0.6 s of a 100-element blob: ~8 s
def test_fluid_and_body_momentum_changes_by_the_tank_impulse():
    """Gravity off, a blob of water thrown at a free box in a closed tank: the momentum of
    fluid and box changes only by the impulse of the tank (trapezoidal sum of its load over
    the steps), within 1e-6 of the initial momentum (the issue's bound is 1 %; measured 4e-8 at
    s0 = 0.01 m)."""
    from taichi_sph.simulation import Simulation

    sim = Simulation.from_dict(copy.deepcopy(MOMENTUM_2D), arch="cpu")
    b = sim.bodies.bodies[0]

    def momentum():
        return sim.mass * sim.velocities().astype(float).sum(axis=0) + b.mass * b.v

    p0, impulse, f_prev = momentum(), np.zeros(2), sim.wall_forces()["tank"]
    while sim.time < MOMENTUM_2D["case"]["end_time"]:
        dt = sim.step()
        f = sim.wall_forces()["tank"]
        impulse -= 0.5 * dt * (f + f_prev)  # the tank's load is the force on it: minus that on the fluid
        f_prev = f
    assert b.v[0] > 0.1  # the blob did push the box
    err = np.linalg.norm(momentum() - p0 - impulse) / np.linalg.norm(p0)
    assert err < MOMENTUM_TOL, err


SINK_2D = {
    "case": {"name": "sink", "dimension": 2, "end_time": 1.0, "output_interval": 0.1, "history_interval": 0.01},
    "domain": {"min": [-0.05, -0.05], "max": [0.35, 0.35]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, -9.81]},
    "method": {"element_size": 0.01, "artificial_viscosity": 0.05},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.3, 0.1]}],
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.3, 0.3], "damping_factor": 1.0},
              {"name": "stone", "shape": "box", "min": [0.13, 0.15], "max": [0.17, 0.19], "fluid_side": "outside",
               "motion": {"type": "free", "density": 2500.0, "velocity": [0.3, 0.0]}}],
}


@pytest.mark.validation  # build + 1 s of 300 elements: ~7 s
def test_a_sinking_body_keeps_out_of_the_tank_and_the_fluid_out_of_it():
    """A stone (2.5 times the water's density) thrown into a shallow tank: it splashes in,
    sinks and settles; its surface points never get deeper into the tank wall than the
    contact reach h_n (measured: they stay 0.0067 m away, on the layer of elements under it),
    and no element is ever inside it (sampled every 50 steps)."""
    from taichi_sph.simulation import Simulation

    sim = Simulation.from_dict(copy.deepcopy(SINK_2D), arch="cpu")
    b, tank, stone = sim.bodies.bodies[0], sim.wall_geometry[0], sim.wall_geometry[1]
    reach = tank.config.normal_distance_factor * sim.element_size
    deepest, inside = np.inf, np.inf
    while sim.time < SINK_2D["case"]["end_time"]:
        sim.step()
        deepest = min(deepest, tank.own_frame_distance(b.world_points()).min())
        if sim.steps % 50 == 0:
            x = sim.positions().astype(float)
            inside = min(inside, stone.own_frame_distance((x - b.c) @ b.rotation + b.c0).min())
    assert b.c[1] < 0.05  # it did sink to the floor
    assert deepest > -reach, deepest
    assert inside > 0.0, inside


SLIDE_2D = {
    "case": {"name": "slide", "dimension": 2, "end_time": 0.6, "output_interval": 0.1, "history_interval": 0.01},
    "domain": {"min": [-0.05, -0.05], "max": [1.05, 0.35]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, -G]},
    "method": {"element_size": 0.01},
    "fluid_blocks": [{"min": [0.9, 0.0], "max": [1.0, 0.05]}],  # far away
    # bottom at the contact spring's rest under its weight: h_n - m g / (N K) = 0.005 - 0.0002 m
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.3]},
              {"name": "crate", "shape": "box", "min": [0.1, 0.0048], "max": [0.14, 0.0448], "fluid_side": "outside",
               "motion": {"type": "free", "density": 2500.0, "velocity": [1.0, 0.0], "friction": 0.3}}],
}
SLIDE_TOL = 0.01  # relative, sliding distance


@pytest.mark.validation  # build + 0.6 s: ~5 s
def test_a_crate_slides_to_rest_under_coulomb_friction():
    """A crate pushed along the floor at 1 m/s (no fluid near): it slides v0^2 / (2 mu g)
    (within 1 %; measured -0.11 %), then rests (|v| < 1e-3 m/s) with the floor carrying its
    weight (1e-3) and the friction force gone (1e-3 of m g); the floor's load is the reaction."""
    from taichi_sph.simulation import Simulation

    sim = Simulation.from_dict(copy.deepcopy(SLIDE_2D), arch="cpu")
    b = sim.bodies.bodies[0]
    x0 = b.c[0]
    sim.run(SLIDE_2D["case"]["end_time"])
    mu = SLIDE_2D["walls"][1]["motion"]["friction"]
    assert (b.c[0] - x0) == pytest.approx(1.0 / (2 * mu * G), rel=SLIDE_TOL)
    assert np.linalg.norm(b.v) < 1e-3
    weight = b.mass * G
    assert b.contact_force[1] == pytest.approx(weight, rel=1e-3)
    assert abs(b.contact_force[0]) < 1e-3 * weight
    tank = sim.wall_forces()["tank"]
    np.testing.assert_allclose(sim.bodies.wall_force[0], -b.contact_force, rtol=1e-12)
    assert tank[1] < -weight  # the floor carries the crate (and the distant water)


COLLISION_2D = {
    "case": {"name": "collision", "dimension": 2, "end_time": 0.3, "output_interval": 0.1, "history_interval": 0.01},
    "domain": {"min": [-0.05, -0.05], "max": [1.05, 0.45]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": 0.01},
    "fluid_blocks": [{"min": [0.9, 0.0], "max": [1.0, 0.05]}],  # far away
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.4]},
              {"name": "a", "shape": "sphere", "center": [0.3, 0.2], "radius": 0.05, "fluid_side": "outside",
               "motion": {"type": "free", "density": 800.0, "velocity": [0.5, 0.02]}},
              {"name": "b", "shape": "box", "min": [0.45, 0.16], "max": [0.53, 0.24], "fluid_side": "outside",
               "motion": {"type": "free", "density": 400.0, "velocity": [-0.3, 0.0]}}],
}


@pytest.mark.validation  # build + 0.3 s in air: ~5 s
def test_two_free_bodies_collide_with_their_momentum_kept():
    """Gravity off, a disc and a box thrown at each other in the air: they touch (through the
    disc's points against the box's field, once per pair), bounce apart, and the momentum of
    the two (linear, and angular about the origin) is kept to round-off (1e-9 of the initial),
    because the reaction of the contact moves the box."""
    from taichi_sph.simulation import Simulation

    sim = Simulation.from_dict(copy.deepcopy(COLLISION_2D), arch="cpu")
    a, b = sim.bodies.bodies

    def momenta():
        lin = a.mass * a.v + b.mass * b.v
        ang = sum(bd.mass * (bd.c[0] * bd.v[1] - bd.c[1] * bd.v[0]) + float(bd.inertia0) * bd.omega[2]
                  for bd in (a, b))
        return lin, ang

    lin0, ang0 = momenta()
    touched = False
    while sim.time < COLLISION_2D["case"]["end_time"]:
        sim.step()
        touched = touched or sim.wall_contacts()["b"] > 0
    lin, ang = momenta()
    assert touched and b.v[0] > a.v[0] and b.v[0] > 0.0  # they met and came apart, the box turned back
    np.testing.assert_allclose(lin, lin0, rtol=0, atol=1e-9 * np.linalg.norm(lin0))
    assert abs(ang - ang0) < 1e-9 * max(abs(ang0), np.linalg.norm(lin0))


@pytest.mark.validation  # one build: ~5 s
def test_light_body_warnings_and_step_limit():
    """A body of 0.002 of the water's density: warned about (below LIGHT_BODY_RATIO, measured
    unstable at 0.003), its step limit is 0.5 / (omega (1 + f_d)) of its mass against the fluid
    springs on its surface or against its contact springs, the smaller (1e-12), the step taken
    honours it, and a fixed step above it is warned about."""
    from taichi_sph.integrator import CONTACT_DENSITY_MARGIN
    from taichi_sph.simulation import Simulation
    from taichi_sph.walls.bodies import LIGHT_BODY_RATIO
    from taichi_sph.walls.contact import stiffness

    raw = copy.deepcopy(COLLISION_2D)
    raw["walls"] = raw["walls"][:2]
    raw["walls"][1]["motion"]["density"] = 2.0
    sim = Simulation.from_dict(raw, arch="cpu")
    b = sim.bodies.bodies[0]
    assert b.density / 1000.0 < LIGHT_BODY_RATIO
    assert any("'a' motion: a free body of 0.002 times the fluid's density" in w for w in sim.warnings)
    area = b.point_area.sum() / 0.01  # the surface in elements' faces
    k_fluid = stiffness(0.5, CONTACT_DENSITY_MARGIN * 1000.0, 10.0, 0.01, 2) * area  # the elements on it
    k_contact = 1.0 * stiffness(0.5, 1000.0, 10.0, 0.01, 2) * area  # its points against the tank, f_d = 0.5
    expected = min(0.5 / math.sqrt(k_fluid / b.mass), 0.5 / (math.sqrt(k_contact / b.mass) * 1.5))
    assert sim.bodies.static_limit(10.0) == pytest.approx(expected, rel=1e-12)
    assert sim.time_step <= expected * (1 + 1e-6)  # (the limit passes through the f32 kernel)
    assert any("limits the time step" in w for w in sim.warnings)
    raw["method"]["fixed_time_step"] = 2.0 * expected
    fixed = Simulation.from_dict(raw, arch="cpu")
    assert any("exceeds the free bodies' step limit" in w for w in fixed.warnings)


def test_a_free_body_on_a_periodic_axis_is_refused():
    """A free body must not move along a periodic axis (its field is not imaged across it)."""
    raw = copy.deepcopy(COLLISION_2D)
    raw["domain"]["periodic"] = [True, False]
    raw["walls"] = raw["walls"][1:2]
    raw["walls"][0]["motion"]["velocity"] = [0.0, 0.0]
    with pytest.raises(CaseError, match=r"motion\.locked: expected the periodic axes x locked"):
        from taichi_sph.config import validate
        validate(raw, "<dict>", None)
    raw["walls"][0]["motion"]["locked"] = ["x"]
    from taichi_sph.config import validate
    validate(raw, "<dict>", None)  # locked along x: accepted
