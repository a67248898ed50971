"""Wall distance fields: shapes voxelised with walls.sdf.voxelise and sampled by
walls.field.WallSet.sample inside a Taichi kernel (arch cpu, float32), against the exact
distance and normal of walls.geometry (numpy, float64) at seeded random points.

Conventions checked (field.py docstring): d is the distance on the fluid side, < 0 once
through a closed wall; n is the unit normal towards the fluid (for an open surface or a
plane with fluid on 'both' sides: towards the element's own side); hit = 0 (d = 0, n = 0)
outside the grid.

Tolerances (voxel V = s0/2 = 0.01 m, "near the surface" = |d| < 2 s0 = 4 V):
- linear fields (a plane; a box face where the voxel cell lies within the face's lateral
  extent; an axis-aligned box whose corners sit on voxel nodes): exact up to float32,
  |d - d_exact| < 1e-5 m and |n - n_exact| < 1e-4 (measured <= 1.4e-7 m and <= 1.1e-5);
- everything else: |d - d_exact| < 0.5 V near the surface and normals within 5 degrees, except
  points within one voxel of a ridge of the distance field (the bisector behind a concave
  corner, where the closest point jumps: second-nearest edge no more than 2 V farther than the
  nearest, with a different closest point), where neither the normal nor the interpolated
  distance is defined to that accuracy; off the voxel lattice the normal is also checked only
  >= 5 V from a vertex (1-5 V: up to ~14 deg * V / r, inherent to the method, see sdf.py);
- sign: d has the sign of the exact signed distance wherever |d_exact| > 0.5 V (measured: no
  wrong sign there; wrong signs do occur in 0.25-0.5 V by acute vertices).
"""

import copy

import numpy as np
import pytest
import taichi as ti

from conftest import TINY_CASE
from taichi_sph import backend
from taichi_sph.config import validate
from taichi_sph.walls.build import VOXEL_MARGIN_CELLS
from taichi_sph.walls.field import WallSet
from taichi_sph.walls.geometry import Box, Face, Plane, Polygon, Polyline, contact_surfaces
from taichi_sph.walls.sdf import grid_extent, voxelise

V = 0.01  # voxel [m]
S0 = 2 * V  # element size [m]
NEAR = 2 * S0  # "near the surface"
EXACT_D = 1e-5  # [m]
EXACT_N = 1e-4
N_MAX = 20000
SEED = 12345

# off-lattice vertices (the grid nodes are at multiples of V from the origin 0)
SQUARE = [[0.2031, 0.2047], [0.7963, 0.2047], [0.7963, 0.7958], [0.2031, 0.7958]]
TRIANGLE = [[0.2537, 0.3021], [0.7519, 0.3533], [0.4043, 0.7011]]
SEGMENT = [[0.3043, 0.4017], [0.7029, 0.6031]]


def _case_3d():
    return {
        "case": {"name": "t3", "dimension": 3, "end_time": 0.1, "output_interval": 0.05},
        "domain": {"min": [-0.05, -0.05, -0.05], "max": [0.45, 0.35, 0.3]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, 0.0, -9.81]},
        "method": {"element_size": S0},
        "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.1, 0.1, 0.1]}],
        "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.4, 0.3, 0.25]}],
    }


def _sim_grid(shape, cfg, wall):
    """The grid box the Simulation builds for this wall (walls/build.py), every brick kept."""
    radius = cfg.method.kernel_distance_factor * cfg.method.element_size
    reach = max(radius, max(wall.normal_distance_factor, wall.tangential_distance_factor) * cfg.method.element_size)
    margin = reach + VOXEL_MARGIN_CELLS * wall.voxel_size
    lo, hi = grid_extent(shape, cfg.domain.min, cfg.domain.max, margin)
    return voxelise(shape, lo, hi, wall.voxel_size)


def _surfaces_2d():
    unit = (np.zeros(2), np.ones(2))
    s = {
        "plane": (Plane([0.31, 0.42], [1.0, 2.0]), "outside", unit),
        "plane_both": (Plane([0.5, 0.5], [-1.0, 0.3]), "both", unit),
        "box_on_lattice": (Box([0.3, 0.35], [0.6, 0.55]), "outside", unit),
        "box_off_lattice": (Box([0.3033, 0.3517], [0.6029, 0.5521]), "outside", unit),
        "square_inside": (Polygon(SQUARE), "inside", unit),
        "square_outside": (Polygon(SQUARE), "outside", unit),
        "triangle_inside": (Polygon(TRIANGLE), "inside", unit),
        "triangle_outside": (Polygon(TRIANGLE), "outside", unit),
        "segment": (Polyline(SEGMENT), "both", unit),
    }
    return _with_tank_faces(s, validate(copy.deepcopy(TINY_CASE)))  # tank [0, 0.4]^2, s0 = 0.02, voxel 0.01


def _surfaces_3d():
    unit = (np.zeros(3), np.full(3, 0.5))
    s = {
        "plane": (Plane([0.21, 0.24, 0.26], [1.0, -2.0, 0.7]), "outside", unit),
        "box_on_lattice": (Box([0.15, 0.2, 0.1], [0.35, 0.3, 0.4]), "outside", unit),
    }
    return _with_tank_faces(s, validate(_case_3d()))


def _with_tank_faces(s, cfg):
    """Voxelise the shapes in `s`, then add the faces of the case's tank as Simulation builds them."""
    grids = {k: voxelise(shape, lo, hi, V) for k, (shape, _, (lo, hi)) in s.items()}
    tank = cfg.walls[0]
    for k, (face, side) in enumerate(contact_surfaces(tank)):
        name = f"tank_face{k}"
        s[name] = (face, side, None)
        grids[name] = _sim_grid(face, cfg, tank)
    return s, grids


class Field:
    """One WallSet holding every surface of one dimension, and a sampling kernel."""

    def __init__(self, dim, surfaces, grids):
        self.dim = dim
        self.names = list(surfaces)
        self.surfaces, self.grids = surfaces, grids
        self.walls = WallSet(dim, [grids[k] for k in self.names], [surfaces[k][1] for k in self.names],
                             list(range(len(self.names))), len(self.names), backend.real_dtype())
        self.x = ti.Vector.field(dim, ti.f32, N_MAX)
        self.d = ti.field(ti.f32, N_MAX)
        self.n = ti.Vector.field(dim, ti.f32, N_MAX)
        self.hit = ti.field(ti.i32, N_MAX)
        walls, x, d, n, hit = self.walls, self.x, self.d, self.n, self.hit

        @ti.kernel
        def run(w: ti.i32, count: ti.i32):
            for k in range(count):
                dk, nk, hk = walls.sample(w, x[k])
                d[k] = dk
                n[k] = nk
                hit[k] = hk

        self._run = run

    def sample(self, name, pts):
        pts = np.asarray(pts, np.float32)
        assert len(pts) <= N_MAX
        buf = np.zeros((N_MAX, self.dim), np.float32)
        buf[: len(pts)] = pts
        self.x.from_numpy(buf)
        self._run(self.names.index(name), len(pts))
        m = len(pts)
        return self.d.to_numpy()[:m].astype(float), self.n.to_numpy()[:m].astype(float), self.hit.to_numpy()[:m]

    def grid_box(self, name):
        g = self.grids[name]
        return g.origin, g.origin + V * (np.array(g.shape) - 1)


@pytest.fixture(scope="module")
def field2d():
    backend.init("cpu")
    return Field(2, *_surfaces_2d())


@pytest.fixture(scope="module")
def field3d():
    backend.init("cpu")
    return Field(3, *_surfaces_3d())


# --- exact answers ---------------------------------------------------------------------------------
def exact(shape, side, pts):
    """(d, n) the sampling should return: d on the fluid side (< 0 through a closed wall), n unit
    towards the fluid (own side for 'both')."""
    pts = np.asarray(pts, float)
    q, phi = shape.closest(pts)
    if isinstance(shape, (Plane, Face)):
        dist = np.abs(phi)  # distance to the (unbounded) plane of a face: what a contact with it sees
        normal = shape.normal if isinstance(shape, Plane) else np.eye(pts.shape[1])[shape.axis] * shape.normal_sign
        normal = np.broadcast_to(normal, pts.shape)
        if side == "both":
            return dist, np.sign(phi)[:, None] * normal
        return phi, normal  # fluid on the side the normal points to
    dist = np.linalg.norm(pts - q, axis=1)
    away = (pts - q) / np.maximum(dist, 1e-300)[:, None]  # from the surface to the point
    if side == "both":
        return dist, away
    s = np.sign(phi) if side == "outside" else -np.sign(phi)  # +1 on the fluid side
    return s * dist, s[:, None] * away


def _features(shape):
    """The flat pieces of a shape (edges / faces) as shapes, and its vertices."""
    if isinstance(shape, Box):
        dim = len(shape.lo)
        feats = [Face(shape.lo, shape.hi, a, m) for a in range(dim) for m in (False, True)]
        corners = np.array(np.meshgrid(*[[shape.lo[a], shape.hi[a]] for a in range(dim)], indexing="ij"))
        return feats, corners.reshape(dim, -1).T
    pts = shape.points
    ends = pts if isinstance(shape, Polygon) else pts[:-1]
    nxt = np.roll(pts, -1, axis=0) if isinstance(shape, Polygon) else pts[1:]
    return [Polyline([a, b]) for a, b in zip(ends, nxt)], np.asarray(pts)


def near_ridge(shape, pts):
    """Within about one voxel of a ridge of the distance field: the nearest and second-nearest
    flat pieces are less than 2 V apart in distance and have different closest points."""
    feats, _ = _features(shape)
    if len(feats) < 2:
        return np.zeros(len(pts), bool)
    qs, ds = [], []
    for f in feats:
        q, _ = f.closest(pts)  # a Face's closest point is on the face rectangle
        qs.append(q)
        ds.append(np.linalg.norm(pts - q, axis=1))
    qs, ds = np.array(qs), np.array(ds)
    order = np.argsort(ds, axis=0)
    rows = np.arange(len(pts))
    gap = ds[order[1], rows] - ds[order[0], rows]
    jump = np.linalg.norm(qs[order[0], rows] - qs[order[1], rows], axis=1)
    return (gap < 2 * V) & (jump > 1e-9)


def vertex_distance(shape, pts):
    _, verts = _features(shape)
    return np.min(np.linalg.norm(pts[:, None, :] - verts[None], axis=2), axis=1)


def _angles_deg(n, n_exact):
    return np.degrees(np.arccos(np.clip(np.sum(n * n_exact, axis=1), -1.0, 1.0)))


def _points(rng, field, name, n_uniform, n_near_vertices=0, spread=0.03):
    lo, hi = field.grid_box(name)
    pts = [rng.uniform(lo + 1e-3, hi - 1e-3, (n_uniform, field.dim))]
    shape = field.surfaces[name][0]
    if n_near_vertices and not isinstance(shape, (Plane, Face)):
        _, verts = _features(shape)
        pts.append(verts[rng.integers(0, len(verts), n_near_vertices)] + rng.normal(0, spread, (n_near_vertices, field.dim)))
    pts = np.vstack(pts)
    inside = np.all((pts > lo + 1e-3) & (pts < hi - 1e-3), axis=1)
    return pts[inside].astype(np.float32).astype(float)  # what the kernel sees


# --- linear fields: exact --------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_plane_is_exact(field2d, field3d, dim):
    """Oblique plane: the distance is linear, trilinear interpolation reproduces it exactly
    (measured |d - phi| <= 1.4e-7 m, |n - n_exact| <= 1.5e-7 more than 0.1 V from the plane)."""
    field = field2d if dim == 2 else field3d
    shape, side, _ = field.surfaces["plane"]
    x = _points(np.random.default_rng(SEED + dim), field, "plane", 6000)
    d, n, hit = field.sample("plane", x)
    d_ex, n_ex = exact(shape, side, x)
    assert np.all(hit == 1)
    assert np.abs(d - d_ex).max() < EXACT_D
    away = np.abs(d_ex) > 0.1 * V  # the normal of a float32 offset shorter than 1e-3 m is less precise
    assert np.abs(n - n_ex)[away].max() < EXACT_N
    assert np.all(np.sign(d[np.abs(d_ex) > 1e-5]) == np.sign(d_ex[np.abs(d_ex) > 1e-5]))  # solid side: d < 0


def test_plane_with_fluid_on_both_sides(field2d):
    shape, side, _ = field2d.surfaces["plane_both"]
    x = _points(np.random.default_rng(SEED), field2d, "plane_both", 4000)
    d, n, hit = field2d.sample("plane_both", x)
    d_ex, n_ex = exact(shape, side, x)
    assert np.all(hit == 1) and np.all(d >= 0)
    assert np.abs(d - d_ex).max() < EXACT_D
    away = d_ex > 0.1 * V
    assert np.abs(n - n_ex)[away].max() < EXACT_N
    _, phi = shape.closest(x)
    assert np.all(np.sign(n[away] @ shape.normal) == np.sign(phi[away]))  # towards the point's own side


def _tank_face_points(field, name, rng, rim_clearance):
    """Points near a tank face (both sides) whose lateral coordinates are inside the face by
    more than rim_clearance."""
    face = field.surfaces[name][0]
    dim = field.dim
    x = rng.uniform(face.lo - 0.05, face.hi + 0.05, (8000, dim))
    x[:, face.axis] = face.value + rng.uniform(-NEAR, NEAR, len(x))
    lateral = [a for a in range(dim) if a != face.axis]
    clear = np.min([np.minimum(x[:, a] - face.lo[a], face.hi[a] - x[:, a]) for a in lateral], axis=0)
    return x[clear > rim_clearance].astype(np.float32).astype(float)


@pytest.mark.parametrize("dim", [2, 3])
def test_tank_faces_are_exact_away_from_the_rim(field2d, field3d, dim):
    """A box tank (fluid inside) is split into faces (contact_surfaces); within the face's lateral
    extent, more than one voxel from its rim, each face is a plane: d = signed distance to the
    face plane (> 0 in the tank, < 0 through the wall), n = the inward face normal, both exact."""
    field = field2d if dim == 2 else field3d
    names = [k for k in field.names if k.startswith("tank_face")]
    assert len(names) == 2 * dim
    rng = np.random.default_rng(SEED + 10 * dim)
    for name in names:
        face, side, _ = field.surfaces[name]
        assert side == "outside"
        x = _tank_face_points(field, name, rng, rim_clearance=V)
        d, n, hit = field.sample(name, x)
        d_ex, n_ex = exact(face, side, x)
        assert np.all(hit == 1), name
        assert np.abs(d - d_ex).max() < EXACT_D, name
        away = np.abs(d_ex) > 0.1 * V
        assert np.abs(n - n_ex)[away].max() < EXACT_N, name
        # the inward normal: +e_axis on the min face, -e_axis on the max face
        assert np.allclose(n_ex[0], np.eye(dim)[face.axis] * (1.0 if face.value == face.lo[face.axis] else -1.0))
        assert np.all(d[d_ex < -0.1 * V] < 0), name  # through the wall


@pytest.mark.parametrize("dim", [2, 3])
def test_tank_face_normal_near_the_adjacent_wall(field2d, field3d, dim):
    """Inside the tank, within one voxel of the adjacent wall but at least one voxel from the
    corner: the face's normal should still be its plane normal (within 5 degrees)."""
    field = field2d if dim == 2 else field3d
    rng = np.random.default_rng(SEED + 20 * dim)
    worst = 0.0
    for name in [k for k in field.names if k.startswith("tank_face")]:
        face, side, _ = field.surfaces[name]
        x = _tank_face_points(field, name, rng, rim_clearance=0.0)
        lateral = [a for a in range(dim) if a != face.axis]
        clear = np.min([np.minimum(x[:, a] - face.lo[a], face.hi[a] - x[:, a]) for a in lateral], axis=0)
        d_ex, n_ex = exact(face, side, x)
        band = (clear < V) & (d_ex > 0) & (np.hypot(d_ex, clear) >= V)
        _, n, _ = field.sample(name, x[band])
        worst = max(worst, _angles_deg(n, n_ex[band]).max())
    assert worst < 5.0, f"normal off by {worst:.1f} deg"


# --- closed and open shapes ------------------------------------------------------------------------
CLOSED_2D = ["box_on_lattice", "box_off_lattice", "square_inside", "square_outside", "triangle_inside",
             "triangle_outside"]


def _check_shape(field, name, x, *, normal_vertex_clearance):
    shape, side, _ = field.surfaces[name]
    d, n, hit = field.sample(name, x)
    d_ex, n_ex = exact(shape, side, x)
    assert np.all(hit == 1)
    near = np.abs(d_ex) < NEAR
    ridge = near_ridge(shape, x)
    assert near.sum() > 1000
    # distance within half a voxel near the surface, off the ridges
    ok = near & ~ridge
    err = np.abs(d - d_ex)[ok]
    assert err.max() < 0.5 * V, f"{name}: distance off by {err.max():.2e} m"
    # normals within 5 degrees, off the ridges and the given distance from vertices
    far_v = vertex_distance(shape, x) >= normal_vertex_clearance
    ang = _angles_deg(n, n_ex)[ok & far_v]
    assert len(ang) > 500 and ang.max() < 5.0, f"{name}: normal off by {ang.max():.2f} deg"
    # sign: the side of the wall, wherever the exact distance is more than half a voxel
    sure = np.abs(d_ex) > 0.5 * V
    assert np.all(np.sign(d[sure]) == np.sign(d_ex[sure])), name
    if shape.closed and side != "both":
        assert (d_ex < -0.5 * V).sum() > 100  # the solid side was sampled: d < 0 there
    return d, n, d_ex, n_ex


@pytest.mark.parametrize("name", CLOSED_2D)
def test_closed_shapes_2d(field2d, name):
    """Box obstacle (fluid 'outside'), square and triangle polygons with fluid inside and outside.
    Measured off the ridges: distance error <= 0.39 V (triangle, by its acute vertices; 0.60 V
    on its ridges), 0.26 V (square), 0.20 V (box off the lattice), 0.15 V (box on it); normals
    <= 0.03 deg: everywhere for the box on the lattice; off the lattice only >= 5 V from a
    vertex, where every voxel cell near the surface sees one edge (1-5 V: up to 13 deg, see
    walls/sdf.py)."""
    x = _points(np.random.default_rng(SEED + CLOSED_2D.index(name)), field2d, name, 6000, 4000)
    clearance = 0.0 if name == "box_on_lattice" else 5 * V
    _check_shape(field2d, name, x, normal_vertex_clearance=clearance)


def test_box_on_lattice_convex_corner_normal_is_exact(field2d):
    """An axis-aligned box whose corners are voxel nodes: the offset field is linear in every
    voxel cell outside it, so the normal is exact there, also round the corners (sdf.py: 'exact
    ... for a convex edge').  The distance is not: with all cell corners outside, sample() uses
    the interpolated phi, and |x - corner| is not linear (measured error <= 0.15 V by a corner,
    <= 1e-7 m where the cell sees one face); normal error measured <= 1.1e-5, so it is held to the half voxel."""
    shape, side, _ = field2d.surfaces["box_on_lattice"]
    x = _points(np.random.default_rng(SEED + 77), field2d, "box_on_lattice", 2000, 4000, spread=0.02)
    _, phi = shape.closest(x)
    out = phi > 0.1 * V
    d, n, _ = field2d.sample("box_on_lattice", x[out])
    d_ex, n_ex = exact(shape, side, x[out])
    assert np.abs(d - d_ex).max() < 0.5 * V
    xo = x[out]
    outside_axes = (xo < shape.lo) | (xo > shape.hi)
    clear = np.where(outside_axes, np.inf, np.minimum(xo - shape.lo, shape.hi - xo))
    beside_face = (outside_axes.sum(axis=1) == 1) & (clear.min(axis=1) > V)  # the cell sees one face only
    assert beside_face.sum() > 500
    assert np.abs(d - d_ex)[beside_face].max() < EXACT_D
    assert np.abs(n - n_ex).max() < EXACT_N


def test_open_segment_both_sides(field2d):
    """A single segment with fluid on both sides: d > 0 everywhere (no solid side), |d - dist|
    < 0.5 V (measured 0.16 V), and the normal points to the element's own side of the segment.
    Within 5 degrees of the exact direction (from the closest point to the element) for points
    more than 5 V from the two ends (measured 0.03 deg; by the ends it errs like an off-lattice
    convex corner)."""
    shape, side, _ = field2d.surfaces["segment"]
    x = _points(np.random.default_rng(SEED + 5), field2d, "segment", 6000, 4000)
    d, n, hit = field2d.sample("segment", x)
    d_ex, n_ex = exact(shape, side, x)
    assert np.all(hit == 1)
    assert np.all(d > 0)
    near = d_ex < NEAR
    assert np.abs(d - d_ex)[near].max() < 0.5 * V
    a, b = np.array(SEGMENT)
    e = (b - a) / np.linalg.norm(b - a)
    left = np.array([-e[1], e[0]])
    t = (x - a) @ e
    beside = (t > 0) & (t < np.linalg.norm(b - a)) & (np.abs((x - a) @ left) > 1e-4)  # projects onto the segment
    own = np.sign((x - a) @ left)
    assert beside.sum() > 1000
    assert np.all(np.sign(n[beside] @ left) == own[beside]), "normal not towards the element's side"
    far_v = vertex_distance(shape, x) >= 5 * V
    ang = _angles_deg(n, n_ex)[near & far_v]
    assert len(ang) > 300 and ang.max() < 5.0


def test_box_obstacle_3d(field3d):
    """3D box obstacle with corners on voxel nodes: distance within 0.5 V near the surface off
    the ridges (measured 0.25 V), normals within 5 deg (measured 0.03 deg, edges and corners on
    the lattice), sign."""
    x = _points(np.random.default_rng(SEED + 3), field3d, "box_on_lattice", 8000, 4000)
    _check_shape(field3d, "box_on_lattice", x, normal_vertex_clearance=0.0)


# --- outside the grid ------------------------------------------------------------------------------
@pytest.mark.parametrize("dim", [2, 3])
def test_outside_the_grid_is_no_contact(field2d, field3d, dim):
    field = field2d if dim == 2 else field3d
    for name in field.names:
        lo, hi = field.grid_box(name)
        mid = 0.5 * (lo + hi)
        pts = []
        for a in range(dim):
            for value in (lo[a] - 0.25 * V, hi[a] + 0.25 * V, lo[a] - 10.0, hi[a] + 1e6):
                p = mid.copy()
                p[a] = value
                pts.append(p)
        pts.append(np.full(dim, np.nan))
        d, n, hit = field.sample(name, np.array(pts))
        assert np.all(hit == 0), name
        assert np.all(d == 0.0) and np.all(n == 0.0), name
        # and just inside the last cell: a hit
        d_in, _, hit_in = field.sample(name, [lo + 0.25 * V, hi - 0.25 * V])
        assert np.all(hit_in == 1), name
