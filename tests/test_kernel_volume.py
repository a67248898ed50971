"""The cut-off kernel field P of the near-wall pressure correction (taichi_sph/walls/kernel_volume.py)
against a brute-force quadrature of -int_solid grad W over a fine lattice, with the solid
shared among a wall's surfaces as the field shares it (1 / number of surfaces behind)."""

import copy

import numpy as np
import pytest

from conftest import CASE_3D, TINY_CASE
from taichi_sph import Simulation
from taichi_sph.walls.kernel_volume import node_distance_normal, plane_tables, stored_node_positions

LATTICE = 40  # brute-force points per kernel radius
P_TOL = 0.03  # of W_plane(s0 / 2), the push at the spring's reach.  Measured worst: tank corner
              # 1.5 %, block edge 1.5 %, 2D concave corner 2.4 %, sphere of radius 1.6 s0 2.8 %
              # (the rays see the distance trilinear on voxels of s0 / 2), between nodes at a
              # tank corner 2.5 % (the field bends on the scale of s0)


def lattice(kernel, dim):
    """(spacing q [m], offsets x - y (N, D) [m] within the kernel radius, (1/r) dW/dr there)."""
    q = kernel.radius / LATTICE
    ax = np.arange(-LATTICE, LATTICE + 1) * q
    off = np.stack(np.meshgrid(*[ax] * dim, indexing="ij"), -1).reshape(-1, dim)
    r = np.linalg.norm(off, axis=1)
    keep = (r > 0) & (r < kernel.radius)
    return q, off[keep], kernel.grad_factor_host(r[keep])


def surface_field(sim, wall, surface):
    """(Surface, its grid, its slice of the stored P differences, its slice start)."""
    geometry = sim.walls.geometry
    flat = [s for w in geometry for s in w.surfaces]
    k = flat.index(geometry[wall].surfaces[surface])
    start = sum(s.grid.n_nodes for s in flat[:k])
    grid = flat[k].grid
    return flat[k], grid, sim.walls.device.push.to_numpy()[start:start + grid.n_nodes], start


def reference(sim, wall, surface, x):
    """-sum over the lattice of share(y) grad_x W(x - y) dV at the points x (N, D)."""
    dim = x.shape[1]
    q, off, gf = lattice(sim.kernel, dim)
    surfaces = sim.walls.geometry[wall].surfaces
    out = []
    for xi in x:
        y = xi - off  # x - y = off
        own = np.clip(0.5 - surfaces[surface].fluid_distance(y) / q, 0.0, 1.0)
        behind = sum(np.clip(0.5 - s.fluid_distance(y) / q, 0.0, 1.0) for s in surfaces)
        share = np.where(own > 0, own / np.maximum(behind, 1.0), 0.0)
        out.append(-np.sum((share * gf)[:, None] * off, axis=0) * q ** dim)
    return np.array(out)


def field_at_nodes(sim, wall, surface):
    """(positions, P) of the stored nodes of one surface: the stored difference plus the
    plane's at the node's distance and normal, as the solver adds them."""
    sf, grid, push, _ = surface_field(sim, wall, surface)
    d, n = node_distance_normal(sf)
    plane = plane_tables(sim.kernel, grid.dim, np.clip(d, 0.0, None))[0] * (d < sim.kernel.radius)
    return stored_node_positions(grid), push + plane[:, None] * n


def pick(pos, mask, n=6, seed=1):
    idx = np.flatnonzero(mask)
    return idx[np.random.default_rng(seed).choice(len(idx), min(n, len(idx)), replace=False)]


def check(sim, wall, surface, mask_of, n=6):
    pos, push = field_at_nodes(sim, wall, surface)
    sel = pick(pos, mask_of(pos), n)
    assert len(sel) > 0
    ref = reference(sim, wall, surface, pos[sel])
    scale = sim.kernel.plane_integral([0.5 * sim.consts.element_size])[0]
    err = np.linalg.norm(push[sel] - ref, axis=1) / scale
    assert err.max() < P_TOL, (pos[sel], push[sel], ref, err)
    return err.max()


@pytest.fixture(scope="module")
def tank_3d():
    raw = copy.deepcopy(CASE_3D)
    raw["domain"] = {"min": [0.0, 0.0, 0.0], "max": [0.6, 0.6, 0.6]}
    raw["fluid_blocks"] = [{"min": [0.1, 0.1, 0.1], "max": [0.3, 0.3, 0.3]}]
    raw["walls"] = [{"name": "tank", "shape": "box", "min": [0.1, 0.1, 0.1], "max": [0.5, 0.5, 0.5]},
                    {"name": "ball", "shape": "sphere", "center": [0.3, 0.3, 0.3], "radius": 0.08,
                     "fluid_side": "outside"},
                    {"name": "block", "shape": "box", "min": [0.36, 0.12, 0.12], "max": [0.48, 0.2, 0.2],
                     "fluid_side": "outside"}]
    raw["method"]["wall_pressure_correction"] = True
    return Simulation.from_dict(raw, arch="cpu")


def test_corner_of_a_tank(tank_3d):
    """A face's share next to the corner where three faces meet."""
    s0 = tank_3d.consts.element_size
    r = tank_3d.kernel.radius

    def corner(p):
        d = p - 0.1
        return np.all((d > 0.5 * s0) & (d < r), axis=1)

    check(tank_3d, 0, 0, corner)


def test_faces_share_without_double_counting(tank_3d):
    """Summed over the tank's faces, the field by an edge and in the corner is the whole
    exterior's, each solid point counted once (the faces' planes alone would count the
    quarter and eighth spaces behind two and three faces twice and three times)."""
    s0 = tank_3d.consts.element_size
    x = np.array([[0.1 + 0.6 * s0, 0.1 + 0.9 * s0, 0.3], [0.1 + 0.7 * s0, 0.1 + 0.8 * s0, 0.1 + 1.1 * s0]])
    faces = len(tank_3d.walls.geometry[0].surfaces)
    total = sum(interpolated(tank_3d, 0, k, x) for k in range(faces))
    whole = reference_union(tank_3d, x)
    scale = tank_3d.kernel.plane_integral([0.5 * s0])[0]
    assert np.linalg.norm(total - whole, axis=1).max() < P_TOL * scale, (total, whole)
    planes = sum(tank_3d.kernel.plane_integral(x[:, a] - 0.1)[:, None] * np.eye(3)[a] for a in range(3))
    assert np.linalg.norm(planes - whole, axis=1).max() > 5 * P_TOL * scale  # what is avoided


def interpolated(sim, wall, surface, x):
    """P of one surface at the points x as the solver has it: the plane's at the point's
    distance and normal plus the stored difference, trilinear in the nodes."""
    sf, grid, push, _ = surface_field(sim, wall, surface)
    q, phi = sf.shape.closest(x)  # the faces' exact distance and normal
    d = phi if sf.side == "outside" else -phi
    n = np.where(d[:, None] >= 0, 1.0, -1.0) * (x - q) / np.maximum(np.linalg.norm(x - q, axis=1), 1e-30)[:, None]
    plane = plane_tables(sim.kernel, grid.dim, np.clip(d, 0.0, None))[0] * (d < sim.kernel.radius)
    u = (x - grid.origin) / grid.voxel
    base = np.floor(u).astype(np.int64)
    inside = np.all((base >= 0) & (base < np.array(grid.shape) - 1), axis=1)  # else far from the face
    base = np.clip(base, 0, np.array(grid.shape) - 2)
    frac = u - base
    out = np.zeros_like(x)
    for corner in np.ndindex(*([2] * x.shape[1])):
        c = np.array(corner)
        idx = grid.node_index(base + c)
        stored = inside & (idx >= 0)
        out += np.where(stored, np.prod(np.where(c == 1, frac, 1.0 - frac), axis=1), 0.0)[:, None] \
            * push[np.maximum(idx, 0)]
    return out + np.where(inside[:, None], plane[:, None] * n, 0.0)


def reference_union(sim, x):
    """-int grad W over the tank's exterior (no sharing) at the points x."""
    dim = x.shape[1]
    q, off, gf = lattice(sim.kernel, dim)
    out = []
    for xi in x:
        y = xi - off
        chi = -sim.walls.geometry[0].own_frame_distance(y)  # > 0 outside the tank
        chi = np.clip(0.5 + chi / q, 0.0, 1.0)
        out.append(-np.sum((chi * gf)[:, None] * off, axis=0) * q ** dim)
    return np.array(out)


def test_flat_edge_of_a_polygon_is_the_plane():
    """Ray-cast on a 2D polygon (one surface): mid-edge, the plane's W_plane(d) n within
    0.2 % (measured 0.02 %), no tangential part."""
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"].append({"name": "slab", "shape": "polygon", "fluid_side": "outside",
                         "points": [[0.0, 0.0], [0.4, 0.0], [0.4, 0.05], [0.0, 0.05]]})
    raw["method"]["wall_pressure_correction"] = True
    sim = Simulation.from_dict(raw, arch="cpu")
    pos, push = field_at_nodes(sim, 1, 0)
    s0 = sim.consts.element_size
    d = pos[:, 1] - 0.05
    mid = (np.abs(pos[:, 0] - 0.2) < 0.02) & (d > 0.5 * s0) & (d < sim.kernel.radius)
    assert mid.sum() >= 3
    exact = sim.kernel.plane_integral(d[mid])
    scale = sim.kernel.plane_integral([0.5 * s0])[0]
    assert np.abs(push[mid, 1] - exact).max() < 0.002 * scale
    assert np.abs(push[mid, 0]).max() < 0.002 * scale


def test_sphere(tank_3d):
    """A convex curved wall of radius 1.6 s0."""
    s0 = tank_3d.consts.element_size

    def near(p):
        d = np.linalg.norm(p - 0.3, axis=1) - 0.08
        return (d > 0.5 * s0) & (d < tank_3d.kernel.radius)

    check(tank_3d, 1, 0, near)


def test_block_edge(tank_3d):
    """By a convex edge of the block, where the solid is a quarter of the space."""
    s0 = tank_3d.consts.element_size

    def edge(p):
        return (p[:, 0] > 0.48 + 0.5 * s0) & (p[:, 0] < 0.48 + 1.5 * s0) & (p[:, 2] > 0.2 + 0.5 * s0) \
            & (p[:, 2] < 0.2 + 1.5 * s0) & (np.abs(p[:, 1] - 0.16) < 0.02)

    check(tank_3d, 2, 0, edge)


def test_concave_corner_of_a_polygon():
    """2D: an L-shaped step floor (one polygon surface, concave corner)."""
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"].append({"name": "step", "shape": "polygon", "fluid_side": "outside",
                         "points": [[0.0, 0.0], [0.4, 0.0], [0.4, 0.05], [0.2, 0.05], [0.2, 0.15], [0.0, 0.15]]})
    raw["method"]["wall_pressure_correction"] = True
    sim = Simulation.from_dict(raw, arch="cpu")
    s0 = sim.consts.element_size

    def concave(p):
        return (p[:, 0] > 0.2 + 0.3 * s0) & (p[:, 0] < 0.2 + 2 * s0) & (p[:, 1] > 0.05 + 0.3 * s0) \
            & (p[:, 1] < 0.05 + 2 * s0)

    check(sim, 1, 0, concave)


def test_moment_at_a_corner(tank_3d):
    """The cut-off moment B (the moment correction's) at nodes by the tank's corner against
    the same quadrature of int share (x - y) (x) (-grad_x W) dy, within 3 % of B_nn(s0 / 2)."""
    s0 = tank_3d.consts.element_size
    r = tank_3d.kernel.radius
    geometry = tank_3d.walls.geometry
    sf, _, _, start = surface_field(tank_3d, 0, 0)
    pos = stored_node_positions(sf.grid)
    d, n = node_distance_normal(sf)
    _, b_nn, b_tt = plane_tables(tank_3d.kernel, 3, np.clip(d, 0.0, None))
    nn = n[:, :, None] * n[:, None, :]
    moment = tank_3d.walls.device.moment.to_numpy()[start:start + sf.grid.n_nodes] \
        + (b_tt * (d < r))[:, None, None] * (np.eye(3) - nn) + (b_nn * (d < r))[:, None, None] * nn
    rel = pos - 0.1
    sel = pick(pos, np.all((rel > 0.5 * s0) & (rel < r), axis=1))
    q, off, gf = lattice(tank_3d.kernel, 3)
    scale = plane_tables(tank_3d.kernel, 3, np.array([0.5 * s0]))[1][0]
    for i in sel:
        y = pos[i] - off
        own = np.clip(0.5 - sf.fluid_distance(y) / q, 0.0, 1.0)
        behind = sum(np.clip(0.5 - s.fluid_distance(y) / q, 0.0, 1.0) for s in geometry[0].surfaces)
        share = np.where(own > 0, own / np.maximum(behind, 1.0), 0.0)
        ref = -np.einsum("n,na,nb->ab", share * gf, off, off) * q ** 3
        assert np.abs(moment[i] - ref).max() < 0.03 * scale, (pos[i], moment[i], ref)
