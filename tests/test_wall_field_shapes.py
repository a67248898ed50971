"""3D wall distance fields at the simulation's narrow band, sampled through the Taichi kernel.

Shapes are voxelised as the simulation does it (walls.build: grid box = the surface's bounds
grown by the reach + VOXEL_MARGIN_CELLS voxels, band = walls.build.band_width), with voxel
V = 0.01 m, element size s0 = 0.02 m, kernel reach 2.6 s0 = 0.052 m, so band = reach + 2 V =
0.072 m.  Primitives go through walls.sdf.voxelise, meshes through walls.sdf.voxelise_mesh.
The fields are sampled by walls.field.WallSet.sample in a kernel (arch cpu, float32; the
`Field` helper of tests/test_wall_field.py) at seeded random points within 2 s0 of the
surface and compared with the analytic answer (numpy, float64) for the float32-rounded points
the kernel sees.

Conventions (field.py): d is the distance on the fluid side, < 0 through a closed wall; n is
the unit normal towards the fluid (side 'both': towards the element's own side); hit = 0,
d = 0, n = 0 outside the stored band or the grid.

Tolerances (each test states the values measured with Taichi 1.7.4 CPU, numpy 2):
- distance |d - d_exact| < 0.5 V near the surface (meshes of curved shapes: + the facet
  sagitta, since the mesh is not the analytic surface);
- sign of d correct wherever |d_exact| > 0.5 V (+ sagitta);
- normals within 5 degrees of the analytic one, checked only where |d_exact| >= 0.1 V: on a
  curved surface the cell's corners lie on both sides there, the interpolated offset is a
  difference of nearly opposite vectors whose length ~ |d| while the curvature of the offset
  field leaves a residual ~ V^2 / (8 radius) that does not shrink with d, so the direction
  is undefined as d -> 0 (measured on the sphere: 2.7 deg at 0.1-0.2 V, 8 deg at 0.03-0.1 V,
  58 deg below 0.03 V; a flat face has no such residual: 0.03 deg on the box mesh's faces);
- ridges (as in tests/test_wall_field.py): within about one voxel of a ridge of the distance
  field (the medial surface behind a convex edge, inside the solid, where the closest point
  jumps from one face to the other: distances to the two faces within 2 V) neither the normal
  nor the interpolated distance is defined to that accuracy, so they are excluded;
  outside a convex edge the field is smooth but, off the lattice, the offset field bends inside
  a voxel cell and the normal errs by up to ~14 deg * V / r at a distance r from the edge
  (walls/sdf.py), so normals are checked only >= 5 V from edges, as for vertices there.
"""

from types import SimpleNamespace

import numpy as np
import pytest
import trimesh

from taichi_sph import backend
from taichi_sph.walls.build import VOXEL_MARGIN_CELLS, band_width
from taichi_sph.walls.geometry import Box, Cylinder, Sphere, TriangleMesh
from taichi_sph.walls.sdf import BRICK, ABSENT_NEGATIVE, ABSENT_POSITIVE, grid_extent, voxelise, voxelise_mesh
from test_wall_field import Field, _angles_deg, exact

V = 0.01  # voxel [m]
S0 = 2 * V  # element size [m]
REACH = 2.6 * S0  # kernel support radius (kernel_distance_factor 2.6) = the contact reach [m]
MARGIN = REACH + VOXEL_MARGIN_CELLS * V  # grid box margin (build.prepare_walls) [m]
BAND = band_width(SimpleNamespace(voxel_size=V), REACH)  # stored half-width (build.voxelise_walls) [m]
NEAR = 2 * S0  # "near the surface" [m]
DOMAIN = (np.zeros(3), np.ones(3))  # every shape lies inside it, so no grid is clipped
SEED = 2024
N_NORMAL_MIN_D = 0.1 * V  # normals are checked where |d_exact| >= this (module docstring)
HOST_D = 1e-5  # [m] sample_host vs kernel
CELL_DIAG = np.sqrt(3.0) * V
BRICK_DIAG = np.sqrt(3.0) * (BRICK - 1) * V

# off-lattice placements (nodes sit at the grid box's corner + multiples of V; these are not
# multiples of V from any of the corners)
SPHERE_C = np.array([0.5031, 0.4977, 0.5013])
SPHERE_R = 0.2
CYL_C = np.array([0.5023, 0.4968, 0.5041])
CYL_AXIS = np.array([0.3, -0.2, 1.0]) / np.linalg.norm([0.3, -0.2, 1.0])
CYL_R, CYL_L = 0.12, 0.3
BOX_C = np.array([0.5037, 0.4981, 0.5012])
BOX_HALF = np.array([0.15, 0.1, 0.125])
BOX_AXIS = np.array([1.0, 2.0, 3.0]) / np.linalg.norm([1.0, 2.0, 3.0])
BOX_ROT = trimesh.transformations.rotation_matrix(np.radians(30.0), BOX_AXIS)[:3, :3]  # x_world = ROT x_box + C
PLATE_C = np.array([0.5027, 0.4973, 0.5019])
PLATE_N = np.array([0.3, -0.4, 1.0]) / np.linalg.norm([0.3, -0.4, 1.0])
PLATE_HALF = 0.15  # half side of the square [m]


def _frame(normal):
    e1 = np.cross(normal, [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


PLATE_E1, PLATE_E2 = _frame(PLATE_N)


def _icosphere():
    tm = trimesh.creation.icosphere(subdivisions=4, radius=SPHERE_R)
    tm.vertices += SPHERE_C
    return TriangleMesh.from_trimesh(tm)


def _box_mesh():
    tm = trimesh.creation.box(extents=2 * BOX_HALF)
    tm.vertices = tm.vertices @ BOX_ROT.T + BOX_C
    return TriangleMesh.from_trimesh(tm)


def _plate_mesh():
    corners = [PLATE_C + PLATE_HALF * (a * PLATE_E1 + b * PLATE_E2) for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]]
    return TriangleMesh(np.array(corners), np.array([[0, 1, 2], [0, 2, 3]]), closed=False)


def _box(shape):
    return grid_extent(shape, *DOMAIN, MARGIN)


def _sagitta_and_tilt(mesh):
    """Facet sagitta [m] (how far the facets dip below the circumscribed sphere: R minus the
    smallest facet-plane distance from the centre) and the facet tilt [deg] (largest angle
    between a facet's normal and the radial direction at its vertices)."""
    tri = mesh.vertices[mesh.faces] - SPHERE_C
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    plane = np.abs(np.einsum("ij,ij->i", nrm, tri[:, 0]))
    radial = tri / np.linalg.norm(tri, axis=2)[:, :, None]
    tilt = np.degrees(np.arccos(np.clip(np.abs(np.einsum("ijk,ik->ij", radial, nrm)), -1.0, 1.0)))
    return SPHERE_R - plane.min(), tilt.max()


@pytest.fixture(scope="module")
def shapes():
    """One WallSet with every surface (Field of test_wall_field)."""
    backend.init("cpu")
    sphere = Sphere(SPHERE_C, SPHERE_R)
    cyl = Cylinder(CYL_C, CYL_AXIS, CYL_R, CYL_L)
    ico, box, plate = _icosphere(), _box_mesh(), _plate_mesh()
    assert ico.closed and box.closed and not plate.closed
    g_sphere = voxelise(sphere, *_box(sphere), V, BAND)
    grids = {
        "sphere_out": g_sphere,
        "sphere_in": g_sphere,
        "cylinder": voxelise(cyl, *_box(cyl), V, BAND),
        "icosphere": voxelise_mesh(ico, *_box(ico), V, BAND)[0],
        "box_mesh": voxelise_mesh(box, *_box(box), V, BAND)[0],
        "plate": voxelise_mesh(plate, *_box(plate), V, BAND)[0],
    }
    surfaces = {
        "sphere_out": (sphere, "outside", None),
        "sphere_in": (sphere, "inside", None),
        "cylinder": (cyl, "outside", None),
        "icosphere": (ico, "outside", None),
        "box_mesh": (box, "outside", None),
        "plate": (plate, "both", None),
    }
    return Field(3, surfaces, grids)


def _f32(x):
    return np.asarray(x, np.float32).astype(float)  # what the kernel sees


def _shell_points(rng, n):
    """Points within NEAR of the sphere (radius R +- NEAR, uniform directions)."""
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    return _f32(SPHERE_C + u * (SPHERE_R + rng.uniform(-NEAR, NEAR, n))[:, None])


def _near_points(rng, field, name, signed_distance, n):
    """n uniform points of the grid box within NEAR of the surface (rejection sampling)."""
    lo, hi = field.grid_box(name)
    out = []
    while sum(len(p) for p in out) < n:
        x = _f32(rng.uniform(lo + 1e-3, hi - 1e-3, (20 * n, 3)))
        out.append(x[np.abs(signed_distance(x)) < NEAR])
    return np.vstack(out)[:n]


def _check_sign(d, d_ex, threshold):
    sure = np.abs(d_ex) > threshold
    wrong = sure & (np.sign(d) != np.sign(d_ex))
    assert not wrong.any(), f"{wrong.sum()} wrong signs, |d_exact| up to {np.abs(d_ex[wrong]).max():.2e} m"


# --- sphere primitive --------------------------------------------------------------------------
@pytest.mark.parametrize("side", ["outside", "inside"])
def test_sphere_primitive(shapes, side):
    """Sphere r = 0.2 m, centre off the lattice, fluid outside / inside (one grid, both sides),
    4000 points within 2 s0 of the surface.  Measured (both sides alike, the field is the same):
    |d - d_exact| <= 0.015 V (tolerance 0.5 V); no wrong sign with |d_exact| > 0.5 V (3 wrong
    ones, all within 6.7e-5 m of the surface); normals <= 2.7 deg where |d_exact| >= 0.1 V
    (tolerance 5 deg) and <= 0.57 deg beyond 0.5 V (tolerance 1 deg)."""
    name = f"sphere_{'out' if side == 'outside' else 'in'}"
    shape = shapes.surfaces[name][0]
    x = _shell_points(np.random.default_rng(SEED), 4000)
    d, n, hit = shapes.sample(name, x)
    d_ex, n_ex = exact(shape, side, x)
    assert np.all(hit == 1)
    assert (d_ex < -0.5 * V).sum() > 1000 and (d_ex > 0.5 * V).sum() > 1000  # both sides of the wall sampled
    err = np.abs(d - d_ex).max()
    assert err < 0.5 * V, f"distance off by {err / V:.3f} V"
    _check_sign(d, d_ex, 0.5 * V)
    ang = _angles_deg(n, n_ex)
    m = np.abs(d_ex) >= N_NORMAL_MIN_D
    assert m.sum() > 3500 and ang[m].max() < 5.0, f"normal off by {ang[m].max():.2f} deg"
    far = np.abs(d_ex) >= 0.5 * V
    assert ang[far].max() < 1.0, f"normal off by {ang[far].max():.2f} deg beyond 0.5 V"


# --- cylinder primitive ------------------------------------------------------------------------
def _cylinder_coords(x):
    """(rho, h): distance from the axis and axial coordinate [m]."""
    r = x - CYL_C
    h = r @ CYL_AXIS
    return np.linalg.norm(r - h[:, None] * CYL_AXIS, axis=1), h


def test_cylinder_primitive(shapes):
    """Cylinder r = 0.12 m, length 0.3 m, axis (0.3, -0.2, 1) tilted, centre off the lattice,
    fluid outside; 8000 uniform points within 2 s0 of the surface (both sides).

    Exclusions (module docstring): the rim ridge inside the solid (the conical medial surface
    where the distances to the side and to the cap are within 2 V: the closest point jumps
    between them there, ~1 V either side of it) for distance and normal; outside, points within
    5 V of the rim circle for the normal (a convex edge off the lattice: the offset field bends
    inside a cell, ~14 deg * V / r).  Measured: |d - d_exact| <= 0.20 V off the ridge (0.40 V on
    it; tolerance 0.5 V); no wrong sign with |d_exact| > 0.5 V (12 wrong ones, within 0.19 V);
    normals <= 3.8 deg where |d_exact| >= 0.1 V (tolerance 5 deg; the largest at 0.1-0.2 V from
    the curved side, radius 0.12 m, see the module docstring) and <= 0.84 deg beyond 0.5 V
    (tolerance 1 deg); on the ridge up to 117 deg; outside at 1-2 / 2-3 / 3-5 V from the rim up
    to 10.8 / 4.4 / 3.5 deg, held to 15 deg * V / r at r >= 1 V from the rim for |d_exact| >= 0.5 V
    (measured 12.7 deg * V / r)."""
    shape = shapes.surfaces["cylinder"][0]
    x = _near_points(np.random.default_rng(SEED + 1), shapes, "cylinder", lambda p: shape.closest(p)[1], 8000)
    d, n, hit = shapes.sample("cylinder", x)
    d_ex, n_ex = exact(shape, "outside", x)
    assert np.all(hit == 1)
    rho, h = _cylinder_coords(x)
    to_side, to_cap = CYL_R - rho, 0.5 * CYL_L - np.abs(h)
    inside = d_ex < 0
    ridge = inside & (np.abs(to_side - to_cap) < 2 * V)
    rim = np.hypot(rho - CYL_R, np.abs(h) - 0.5 * CYL_L)  # distance from the rim circles
    assert inside.sum() > 2000 and ridge.sum() > 200 and (~inside & (rim < 5 * V)).sum() > 200

    err = np.abs(d - d_ex)[~ridge].max()
    assert err < 0.5 * V, f"distance off by {err / V:.3f} V"
    _check_sign(d, d_ex, 0.5 * V)

    ang = _angles_deg(n, n_ex)
    checked = ~ridge & ~(~inside & (rim < 5 * V)) & (np.abs(d_ex) >= N_NORMAL_MIN_D)
    assert checked.sum() > 4000 and ang[checked].max() < 5.0, f"normal off by {ang[checked].max():.2f} deg"
    far = checked & (np.abs(d_ex) >= 0.5 * V)
    assert ang[far].max() < 1.0, f"normal off by {ang[far].max():.2f} deg beyond 0.5 V"
    by_rim = ~inside & (rim >= V) & (rim < 5 * V) & (np.abs(d_ex) >= 0.5 * V)
    assert by_rim.sum() > 200
    assert np.all(ang[by_rim] < 15.0 * V / rim[by_rim]), f"{(ang[by_rim] * rim[by_rim] / V).max():.1f} deg V / r"


# --- icosphere mesh -----------------------------------------------------------------------------
def test_icosphere_mesh_against_the_analytic_sphere(shapes):
    """trimesh icosphere, 4 subdivisions (5120 facets), r = 0.2 m, voxelise_mesh (signed), at the
    sphere test's 4000 points, against the analytic sphere.  The facets lie inside the sphere by
    up to the sagitta s = R - (smallest facet-plane distance from the centre) = 2.28e-4 m
    (0.023 V), and a facet's normal is tilted from the radial direction by up to its angular
    half-size, tilt = 2.73 deg (at its vertices).  Measured: |d - d_exact| <= 0.034 V
    (tolerance 0.5 V + s); no wrong sign with |d_exact| > 0.5 V + s (11 wrong ones, within
    2.5e-4 m); normals <= 1.9 deg where |d_exact| >= 0.5 V (tolerance tilt + 0.5 deg: the exact
    mesh normal is within the tilt of the radial one, the field's interpolation adds <= 0.6 deg
    there, as on the sphere primitive; 2.35 deg measured with other seeds), <= 7.8 deg at
    0.1-0.5 V (tolerance 10 deg: the mixed-sign cells' residual of the module docstring, 2.7 deg
    on the sphere primitive at these points, grows at the facets' edges, where the offsets of
    nodes inside the solid jump between neighbouring facets: against the exact mesh normal the
    field errs by up to 9.8 deg at 0.1-0.2 V, 5.9 deg at 0.2-0.3 V; up to 62 deg below 0.1 V)."""
    mesh = shapes.surfaces["icosphere"][0]
    sag, tilt = _sagitta_and_tilt(mesh)
    assert 1e-4 < sag < 0.05 * V and 2.0 < tilt < 3.0  # what the tolerances below assume
    x = _shell_points(np.random.default_rng(SEED), 4000)
    d, n, hit = shapes.sample("icosphere", x)
    d_ex, n_ex = exact(Sphere(SPHERE_C, SPHERE_R), "outside", x)
    assert np.all(hit == 1)
    err = np.abs(d - d_ex).max()
    assert err < 0.5 * V + sag, f"distance off by {err / V:.3f} V"
    _check_sign(d, d_ex, 0.5 * V + sag)
    assert (d_ex < -0.5 * V - sag).sum() > 1000  # the inside was sampled: d < 0 there
    ang = _angles_deg(n, n_ex)
    far = np.abs(d_ex) >= 0.5 * V
    mid = (np.abs(d_ex) >= N_NORMAL_MIN_D) & ~far
    assert far.sum() > 3000 and mid.sum() > 300
    assert ang[far].max() < tilt + 0.5, f"normal off by {ang[far].max():.2f} deg beyond 0.5 V"
    assert ang[mid].max() < 10.0, f"normal off by {ang[mid].max():.2f} deg at 0.1-0.5 V"


# --- rotated box mesh --------------------------------------------------------------------------
def _box_frame(x):
    return (x - BOX_C) @ BOX_ROT  # world -> box frame (ROT orthonormal)


def _box_edge_distance(L):
    """Distance [m] from box-frame points L to the nearest of the box's 12 edges."""
    out = np.full(len(L), np.inf)
    for k in range(3):
        i, j = [a for a in range(3) if a != k]
        along = np.maximum(np.abs(L[:, k]) - BOX_HALF[k], 0.0)
        for si in (-1, 1):
            for sj in (-1, 1):
                r = np.stack([L[:, i] - si * BOX_HALF[i], L[:, j] - sj * BOX_HALF[j], along], axis=1)
                out = np.minimum(out, np.linalg.norm(r, axis=1))
    return out


def test_rotated_box_mesh(shapes):
    """trimesh box 0.3 x 0.2 x 0.25 m turned 30 deg about (1, 2, 3), centre off the lattice,
    voxelise_mesh (signed), 6000 points within 2 s0 of the surface.  Reference: the exact box
    distance in its frame (walls.geometry.Box), which TriangleMesh.closest reproduces (checked,
    <= 1e-12 m).  Ridge (module docstring): inside, where the two nearest face planes are within
    2 V; normals also only >= 5 V from every edge.  Measured: |d - d_exact| <= 0.21 V off the
    ridge (0.35 V on it; tolerance 0.5 V); no wrong sign with |d_exact| > 0.5 V (9 wrong ones,
    within 0.13 V); normals <= 0.027 deg off the ridge and >= 5 V from the edges (tolerance 5 deg;
    there every cell sees one face and the field is linear: |d - d_exact| <= 3.9e-8 m, tolerance
    1e-5 m); outside an edge at 1-2 / 2-3 / 3-5 V up to 10.9 / 5.1 / 4.4 deg, as by an
    off-lattice vertex."""
    mesh = shapes.surfaces["box_mesh"][0]
    box = Box(-BOX_HALF, BOX_HALF)
    x = _near_points(np.random.default_rng(SEED + 2), shapes, "box_mesh", lambda p: box.closest(_box_frame(p))[1], 6000)
    L = _box_frame(x)
    d_ex, n_box = exact(box, "outside", L)
    n_ex = n_box @ BOX_ROT.T
    q_mesh, phi_mesh = mesh.closest(x)
    q_box, _ = box.closest(L)
    assert np.abs(phi_mesh - d_ex).max() < 1e-12
    assert np.abs(q_mesh - (q_box @ BOX_ROT.T + BOX_C)).max() < 1e-12

    d, n, hit = shapes.sample("box_mesh", x)
    assert np.all(hit == 1)
    gaps = np.sort(BOX_HALF - np.abs(L), axis=1)  # inside: distances to the three nearest face planes
    inside = d_ex < 0
    ridge = inside & (gaps[:, 1] - gaps[:, 0] < 2 * V)
    assert inside.sum() > 1500 and ridge.sum() > 300
    err = np.abs(d - d_ex)[~ridge].max()
    assert err < 0.5 * V, f"distance off by {err / V:.3f} V"
    _check_sign(d, d_ex, 0.5 * V)
    flat = ~ridge & (_box_edge_distance(L) >= 5 * V)
    ang = _angles_deg(n, n_ex)
    checked = flat & (np.abs(d_ex) >= N_NORMAL_MIN_D)
    assert checked.sum() > 2000 and ang[checked].max() < 5.0, f"normal off by {ang[checked].max():.2f} deg"
    assert np.abs(d - d_ex)[flat].max() < 1e-5


# --- open plate ---------------------------------------------------------------------------------
def test_open_plate_both_sides(shapes):
    """Square plate 0.3 m (2 triangles), normal (0.3, -0.4, 1) tilted, centre off the lattice,
    open mesh (unsigned voxelise_mesh), fluid on 'both' sides; 6000 points within 2 s0 of it.
    Measured: d >= 2.2e-5 m > 0 everywhere (no solid side); where the point projects onto the
    plate >= 1 V inside its rim: |d - dist| <= 1.6e-7 m (the field is linear there; tolerance
    0.5 V) and n . (own side normal) >= 0.99994 (0.63 deg; tolerance cos 5 deg), also at the
    69 points closer than 0.1 V to the plate (a flat wall has no curvature residual); within
    1 V of the rim and beyond it |d - dist| <= 0.15 V (held to 0.5 V too), while the normal
    turns round the rim (not checked)."""
    mesh = shapes.surfaces["plate"][0]
    rng = np.random.default_rng(SEED + 3)
    u = rng.uniform(-PLATE_HALF - NEAR, PLATE_HALF + NEAR, (6000, 2))
    x = _f32(PLATE_C + u[:, :1] * PLATE_E1 + u[:, 1:] * PLATE_E2 + rng.uniform(-NEAR, NEAR, (6000, 1)) * PLATE_N)
    _, phi = mesh.closest(x)
    dist = np.abs(phi)
    x, dist = x[dist < NEAR], dist[dist < NEAR]
    d, n, hit = shapes.sample("plate", x)
    assert np.all(hit == 1)
    assert np.all(d >= 0.0), f"d < 0 at {np.sum(d < 0)} points"
    h = (x - PLATE_C) @ PLATE_N
    lateral = np.abs((x - PLATE_C) @ np.stack([PLATE_E1, PLATE_E2], axis=1)).max(axis=1)
    inner = (lateral < PLATE_HALF - V) & (np.abs(h) > 1e-6)
    assert inner.sum() > 3000 and (inner & (np.abs(h) < 0.1 * V)).sum() > 50
    err = np.abs(d - dist)[inner].max()
    assert err < 0.5 * V, f"distance off by {err / V:.3f} V"
    own = np.sign(h)[:, None] * PLATE_N  # the exact normal of the element's side
    dots = np.sum(n * own, axis=1)[inner]
    assert dots.min() > np.cos(np.radians(5.0)), f"normal off by {np.degrees(np.arccos(dots.min())):.2f} deg"
    assert np.abs(d - dist).max() < 0.5 * V  # also by the rim


# --- band, grid and host sampling ---------------------------------------------------------------
@pytest.mark.parametrize("name", ["sphere_out", "icosphere"])
def test_beyond_the_band_is_no_force(shapes, name):
    """Uniform points of the sphere's / icosphere's grid box farther than the band (0.072 m)
    from the surface.  Bricks of 4^3 nodes are kept whole when one node is within the band, so
    a point up to band + brick diagonal + cell diagonal (0.141 m) may still be in stored cells:
    there it must get the right distance (no contact: d > band - 0.5 V > reach), beyond that hit
    must be 0.  Never NaN.  Measured (9483 points, 1264 of the 3078 beyond 0.141 m inside the
    sphere): 14 % of the points beyond the band are hits, all within 0.112 m of the surface and
    with |d - d_exact| <= 0.023 V (sphere), 0.042 V (icosphere, including the sagitta); every
    point beyond 0.141 m has hit = 0, d = 0, n = 0."""
    grid = shapes.grids[name]
    lo, hi = shapes.grid_box(name)
    rng = np.random.default_rng(SEED + 4)
    u = rng.normal(size=(3000, 3))
    core = SPHERE_C + u / np.linalg.norm(u, axis=1)[:, None] * (0.08 * rng.uniform(0, 1, (3000, 1)) ** (1 / 3))
    x = _f32(np.vstack([rng.uniform(lo + 1e-3, hi - 1e-3, (12000, 3)), core]))  # the box, and the inner ball r < 0.08 m
    _, phi = Sphere(SPHERE_C, SPHERE_R).closest(x)
    x, phi = x[np.abs(phi) > BAND], phi[np.abs(phi) > BAND]
    d, n, hit = shapes.sample(name, x)
    assert np.all(np.isfinite(d)) and np.all(np.isfinite(n))
    hits = hit == 1
    assert 0.05 < hits.mean() < 0.5  # some stored cells lie beyond the band, most points do not
    err = np.abs(d - phi)[hits].max()
    assert err < 0.5 * V, f"distance beyond the band off by {err / V:.3f} V"
    assert np.all(np.abs(d[hits]) > REACH) and np.all(np.sign(d[hits]) == np.sign(phi[hits]))
    beyond = np.abs(phi) > BAND + BRICK_DIAG + CELL_DIAG
    assert beyond.sum() > 1500 and (phi[beyond] < 0).sum() > 500  # both sides of the wall
    assert np.all(hit[beyond] == 0) and np.all(d[beyond] == 0) and np.all(n[beyond] == 0)
    # the host sampling agrees on which cells are stored, and on the side of the absent ones
    ph, state = grid.sample_host(x)
    assert np.array_equal(state == 1, hits)
    assert np.all(np.isposinf(ph[state == ABSENT_POSITIVE])) and np.all(phi[state == ABSENT_POSITIVE] > 0)
    assert np.all(np.isneginf(ph[state == ABSENT_NEGATIVE])) and np.all(phi[state == ABSENT_NEGATIVE] < 0)
    assert (state == ABSENT_NEGATIVE).sum() > 500 and (state == ABSENT_POSITIVE).sum() > 500


@pytest.mark.parametrize("name", ["sphere_out", "cylinder", "icosphere", "box_mesh", "plate"])
def test_outside_the_grid_is_no_contact(shapes, name):
    """Points a quarter voxel beyond each face of the grid box, far away, and NaN: hit = 0,
    d = 0, n = 0, and sample_host says 'outside the grid' (state 0).  A quarter voxel inside
    two opposite corners of the box and at its middle the point is in the grid (state != 0),
    and the kernel reports a hit exactly where the host finds all cell corners stored."""
    lo, hi = shapes.grid_box(name)
    mid = 0.5 * (lo + hi)
    pts = []
    for a in range(3):
        for value in (lo[a] - 0.25 * V, hi[a] + 0.25 * V, lo[a] - 10.0, hi[a] + 1e6):
            p = mid.copy()
            p[a] = value
            pts.append(p)
    pts.append(np.full(3, np.nan))
    d, n, hit = shapes.sample(name, np.array(pts))
    assert np.all(hit == 0) and np.all(d == 0.0) and np.all(n == 0.0)
    _, state = shapes.grids[name].sample_host(np.array(pts[:-1]))
    assert np.all(state == 0)
    # just inside the box: the kernel and the host agree on stored / not stored
    inner = _f32([lo + 0.25 * V, hi - 0.25 * V, mid])
    _, _, hit_in = shapes.sample(name, inner)
    _, state_in = shapes.grids[name].sample_host(inner)
    assert np.array_equal(hit_in == 1, state_in == 1) and np.all(state_in != 0)


def test_sphere_band_storage_and_host_sampling(shapes):
    """The sphere's grid (56^3 nodes) stores 4^3-node bricks with a node within the band only.
    Measured: 103040 of 175616 nodes stored (0.587 of the dense grid: the grid box is the
    sphere's bounds + 0.072 m, so the band is a large part of it; tolerance < 0.65); every
    node within the band is stored, every stored node lies within band + brick diagonal of the
    surface, and every absent brick is marked with its side.  VoxelGrid.sample_host agrees
    with the kernel's distance at the 1083 of the 4000 sphere-test points where all cell
    corners are on the fluid side (|d_exact| > cell diagonal): measured 5.7e-8 m (tolerance
    1e-5 m)."""
    grid = shapes.grids["sphere_out"]
    ratio = grid.n_nodes / grid.n_grid_nodes
    assert grid.n_grid_nodes == 56 ** 3 and ratio < 0.65, ratio
    nodes = grid.node_positions()
    idx = np.round((nodes - grid.origin) / V).astype(np.int64)
    k = grid.node_index(idx)
    _, phi = Sphere(SPHERE_C, SPHERE_R).closest(nodes)
    stored = k >= 0
    assert np.all(stored[np.abs(phi) <= BAND])
    assert np.all(np.abs(phi[stored]) <= BAND + BRICK_DIAG + 1e-9)
    assert np.all(phi[k == ABSENT_POSITIVE] > BAND) and np.all(phi[k == ABSENT_NEGATIVE] < -BAND)
    assert stored.sum() == grid.n_nodes  # no padding nodes: 56 = 14 bricks of 4
    assert np.abs(grid.phi[k[stored]] - phi[stored]).max() < 1e-12  # the primitive's exact distance

    x = _shell_points(np.random.default_rng(SEED), 4000)
    d, _, hit = shapes.sample("sphere_out", x)
    ph, state = grid.sample_host(x)
    assert np.all(state == 1) and np.all(hit == 1)
    _, phi_x = Sphere(SPHERE_C, SPHERE_R).closest(x)
    one_side = phi_x > CELL_DIAG
    assert one_side.sum() > 1000
    assert np.abs(ph[one_side] - d[one_side]).max() < HOST_D


# --- mesh cache -------------------------------------------------------------------------------------
def _cache_mesh(shift=0.0):
    tm = trimesh.creation.box(extents=[0.2, 0.15, 0.1])
    tm.vertices += [0.5013, 0.4987, 0.5021]
    v = np.array(tm.vertices)
    v[0] += shift
    return TriangleMesh(v, np.array(tm.faces), closed=True)


def _cache_args(mesh, voxel=V):
    lo, hi = grid_extent(mesh, *DOMAIN, MARGIN)
    return lo, hi, voxel, BAND


def _same_grid(a, b):
    assert a.shape == b.shape and a.bricks == b.bricks and a.voxel == b.voxel
    assert np.array_equal(a.origin, b.origin)
    assert np.array_equal(a.slot, b.slot)
    assert np.array_equal(a.offset, b.offset)
    # what the float32 kernels read is the same ...
    assert np.array_equal(a.phi.astype(np.float32), b.phi.astype(np.float32))
    # ... and so is every stored value
    diff = a.phi != b.phi
    assert not diff.any(), (f"phi differs at {diff.sum()} of {len(a.phi)} nodes, e.g. {float(a.phi[diff][0])!r} vs "
                            f"{float(b.phi[diff][0])!r} ({a.phi.dtype} vs {b.phi.dtype})")


def test_mesh_cache_hit(shapes, tmp_path):
    """voxelise_mesh twice with the same cache folder: the second is read from it (cached =
    True, one file) and is the same grid: slot, offset and phi arrays equal."""
    mesh = _cache_mesh()
    g1, c1 = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    g2, c2 = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    assert (c1, c2) == (False, True)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    _same_grid(g1, g2)


def test_mesh_cache_misses_on_other_voxel_or_mesh(shapes, tmp_path):
    """A different voxel size, or the mesh with one vertex moved by 1 mm (same grid box: only the
    mesh content differs), is not served from the cache (cached = False, a new file each), and
    the moved vertex changes the field; the moved mesh's own entry is then a hit."""
    mesh = _cache_mesh()
    g0, c0 = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    g1, c1 = voxelise_mesh(mesh, *_cache_args(mesh, voxel=0.011), cache_dir=tmp_path)
    moved = _cache_mesh(shift=1e-3)  # a corner moved inwards: the bounds, so the grid box, stay the same
    assert np.array_equal(_cache_args(moved)[0], _cache_args(mesh)[0])
    assert np.array_equal(_cache_args(moved)[1], _cache_args(mesh)[1])
    g2, c2 = voxelise_mesh(moved, *_cache_args(moved), cache_dir=tmp_path)
    assert (c0, c1, c2) == (False, False, False)
    assert len(list(tmp_path.glob("*.npz"))) == 3
    assert g1.voxel == 0.011 and g1.shape != g0.shape
    assert g2.shape == g0.shape and np.abs(g2.phi - g0.phi).max() > 1e-4
    _, c3 = voxelise_mesh(moved, *_cache_args(moved), cache_dir=tmp_path)
    assert c3


CORRUPT = {
    "garbage": lambda raw: b"not a cache file",
    "empty": lambda raw: b"",
    "truncated": lambda raw: raw[: len(raw) // 2],
    "bit_flip": lambda raw: raw[:100] + bytes([raw[100] ^ 0xFF]) + raw[101:],
}


@pytest.mark.parametrize("kind", list(CORRUPT))
def test_corrupt_cache_is_rebuilt(shapes, tmp_path, kind):
    """A corrupt cache file (non-zip bytes, empty, cut in half, one byte flipped) is rebuilt:
    cached = False, the same grid as built fresh, and the file rewritten so that the next call
    reads it (cached = True)."""
    mesh = _cache_mesh()
    fresh, _ = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    (path,) = tmp_path.glob("*.npz")
    raw = path.read_bytes()
    path.write_bytes(CORRUPT[kind](raw))
    rebuilt, cached = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    assert not cached
    _same_grid(fresh, rebuilt)
    again, cached = voxelise_mesh(mesh, *_cache_args(mesh), cache_dir=tmp_path)
    assert cached and np.array_equal(again.slot, fresh.slot) and np.array_equal(again.offset, fresh.offset)
