"""The kernel support a wall cuts off, as a vector field on the wall's grid.

An element at x next to a solid misses the neighbours that would fill the solid part of its
kernel support.  Their pull on it, were they at the element's pressure, is

    F = 2 p_i m / rho_i  P(x),   P(x) = -int_solid grad_x W(x - y) dy   [1/m]

(the gradient of the solid's kernel-weighted volume fraction, pointing away from the solid).
For a plane at distance d, P = W_plane(d) n, the table of :mod:`.corrections`; in a corner,
an edge or by a curved or concave mesh it is not, and this module computes it from the
distance field itself: at every stored node within reach of the surface, rays in a fixed set
of directions run through the kernel support, the solid stretches along each ray are found
from the field (the crossing by linear interpolation), and

    P(x) = sum_rays  w_ray  omega  int_{solid along omega} W'(t) t^(D-1) dt

with the radial integral tabulated.  A wall made of several surfaces (a box tank's faces)
shares a solid point among the surfaces behind which it lies (1/count each), so that where
faces meet nothing is counted twice.  Open surfaces (fluid on both sides) have no solid and
keep the plane form.  The field lives in the wall's frame, like the distance grid, and moves
with it.
"""

import math
import time

import numpy as np
import taichi as ti

from ..backend import numpy_real
from .field import SIDE_CODE
from .sdf import ABSENT_NEGATIVE, BRICK

RAYS = {2: 64, 3: 12}  # 2D: directions per node; 3D: polar angles (times twice as many azimuths)
RAY_STEPS = 8  # samples of the field along a ray's kernel radius
SHARE_SPLITS = 4  # pieces of a solid stretch on which the share is evaluated
RADIAL_TABLE = 512  # intervals of the radial integral's table on [0, R]
FAR = 1.0e20  # [m] distance reported in a brick the grid does not store (its side is known)


def ray_directions(dim: int):
    """Unit vectors (N, D) of the ray set and their solid-angle weights (N,) [rad or sr]:
    2D evenly spaced angles; 3D Gauss-Legendre in cos(polar) times evenly spaced azimuths,
    a set symmetric under each axis' reflection (a wall's field has no spurious component
    across a symmetry plane)."""
    if dim == 2:
        n = RAYS[2]
        a = (np.arange(n) + 0.5) * 2.0 * math.pi / n
        return np.stack([np.cos(a), np.sin(a)], 1), np.full(n, 2.0 * math.pi / n)
    n_polar = RAYS[3]
    z, wz = np.polynomial.legendre.leggauss(n_polar)
    phi = (np.arange(2 * n_polar) + 0.5) * math.pi / n_polar
    zz, pp = np.meshgrid(z, phi, indexing="ij")
    r = np.sqrt(1.0 - zz ** 2)
    dirs = np.stack([r * np.cos(pp), r * np.sin(pp), zz], -1).reshape(-1, 3)
    weights = np.repeat(wz * math.pi / n_polar, 2 * n_polar)
    return np.ascontiguousarray(dirs), np.ascontiguousarray(weights)


def radial_table(kernel, dim: int) -> np.ndarray:
    """(RADIAL_TABLE + 1, 2) on [0, R]: int_0^t W'(s) s^(D-1) ds [1/m] (the field P) and
    int_0^t -W'(s) s^D ds [-] (the moment B)."""
    s = np.linspace(0.0, kernel.radius, 64 * RADIAL_TABLE + 1)
    s[0] = 1e-6 * kernel.radius
    dw = kernel.grad_factor_host(s) * s  # W'(s)
    out = []
    for f in (dw * s ** (dim - 1), -dw * s ** dim):
        out.append(np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(s))])[::64])
    return np.ascontiguousarray(np.stack(out, 1))


def plane_tables(kernel, dim: int, d: np.ndarray):
    """(P_n, B_nn, B_tt) of a plane at signed fluid distances d [m]: the same ray integrals
    over the polar angle (fine), for the nodes of flat surfaces."""
    table = radial_table(kernel, dim)
    t_grid = np.linspace(0.0, kernel.radius, RADIAL_TABLE + 1)
    theta = (np.arange(4096) + 0.5) * np.pi / 4096  # from the direction into the solid
    c = np.cos(theta)
    # solid-angle weight and the tangential moment's angular factor per polar angle
    if dim == 2:
        wgt, tang = np.full_like(theta, 2.0 * np.pi / 4096), np.sin(theta) ** 2
    else:
        wgt, tang = 2.0 * np.pi * np.sin(theta) * np.pi / 4096, 0.5 * np.sin(theta) ** 2
    out = np.zeros((len(d), 3))
    for k, dk in enumerate(np.asarray(d, float)):
        # along omega the fluid distance is dk - t c: solid where it is negative
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.where(c != 0.0, dk / c, np.inf)
        lo = np.where(c > 0.0, np.clip(cross, 0.0, kernel.radius), 0.0)
        hi = np.where(c > 0.0, kernel.radius, np.where(dk < 0.0, np.clip(cross, 0.0, kernel.radius), 0.0))
        lo = np.where((c <= 0.0) & (dk >= 0.0), 0.0, lo)
        g = [np.interp(hi, t_grid, table[:, j]) - np.interp(lo, t_grid, table[:, j]) for j in (0, 1)]
        out[k] = [-np.sum(wgt * c * g[0]), np.sum(wgt * c * c * g[1]), np.sum(wgt * tang * g[1])]
    return out[:, 0], out[:, 1], out[:, 2]


def stored_node_positions(grid) -> np.ndarray:
    """Wall-frame positions (n_nodes, D) of a VoxelGrid's stored nodes, in storage order."""
    dim = grid.dim
    bricks = np.array(grid.bricks)
    stored = np.flatnonzero(grid.slot >= 0)
    order = np.argsort(grid.slot[stored])
    lin = stored[order]
    bcoord = np.zeros((len(lin), dim), np.int64)
    rest = lin.copy()
    for a in range(dim):
        bcoord[:, a] = rest % bricks[a]
        rest //= bricks[a]
    local = np.array(list(np.ndindex(*([BRICK] * dim))))[:, ::-1]  # x fastest within a brick
    idx = (bcoord[:, None, :] * BRICK + local[None, :, :]).reshape(-1, dim)
    return grid.origin + grid.voxel * idx


def _kernels(dim: int):
    """The ray-casting kernel for dimension dim, built once per process: its arrays are
    arguments (ndarrays), so a new build does not compile it again."""
    if dim in _KERNELS:
        return _KERNELS[dim]
    corners = list(np.ndindex(*([2] * dim)))

    @ti.func
    def fluid_distance(node_phi: ti.template(), slot: ti.template(), origin: ti.template(), inv_voxel: ti.template(), nodes: ti.template(), bricks: ti.template(), first_node: ti.template(), first_brick: ti.template(), side: ti.template(), w, xl):
        """Fluid-side distance [m] from surface w at the wall-frame point xl, the grid
        continued past its edges (a face acts as its whole plane); +-FAR in a brick the
        grid does not store (it lies wholly on one side)."""
        base = ti.Vector([0] * dim)
        frac = ti.Vector([0.0] * dim, ti.f64)
        for a in ti.static(range(dim)):
            u = (xl[a] - origin[w, a]) * inv_voxel[w]
            fa = ti.min(ti.max(ti.floor(u), 0.0), nodes[w, a] - 2.0)
            base[a] = ti.cast(fa, ti.i32)
            frac[a] = ti.min(ti.max(u - fa, 0.0), 1.0)
        phi = ti.cast(0.0, ti.f64)
        code = 0
        for c in ti.static(corners):
            wgt = ti.cast(1.0, ti.f64)
            bl = 0
            ll = 0
            for a in ti.static(range(dim)):
                wgt *= frac[a] if ti.static(c[a] == 1) else 1.0 - frac[a]
            for a in ti.static(range(dim)):
                ax = ti.static(dim - 1 - a)
                idx = base[ax] + ti.static(c[ax])
                bl = bl * bricks[w, ax] + idx // BRICK
                ll = ll * BRICK + idx % BRICK
            sb = slot[first_brick[w] + bl]
            if sb < 0:
                code = sb
            else:
                phi += wgt * node_phi[first_node[w] + sb * ti.static(BRICK ** dim) + ll]
        if code != 0:
            phi = ti.select(code == ABSENT_NEGATIVE, -FAR, FAR)
        return side[w] * phi

    @ti.func
    def radial(table: ti.template(), radius, t):
        """(P, B) radial integrals from 0 to t."""
        u = ti.min(ti.max(t, 0.0) / radius, 1.0) * RADIAL_TABLE
        k = ti.min(ti.cast(ti.floor(u), ti.i32), RADIAL_TABLE - 1)
        f = u - k
        return ti.Vector([(1.0 - f) * table[k, c] + f * table[k + 1, c] for c in ti.static(range(2))], ti.f64)

    @ti.kernel
    def fill(w: ti.i32, first: ti.i32, count: ti.i32, pos: ti.types.ndarray(), out: ti.types.ndarray(),
             node_phi: ti.types.ndarray(), slot: ti.types.ndarray(), origin: ti.types.ndarray(),
             inv_voxel: ti.types.ndarray(), nodes: ti.types.ndarray(), bricks: ti.types.ndarray(),
             first_node: ti.types.ndarray(), first_brick: ti.types.ndarray(), side: ti.types.ndarray(),
             rays: ti.types.ndarray(), weight: ti.types.ndarray(), table: ti.types.ndarray(), radius: ti.f64,
             f0: ti.types.ndarray(), fa: ti.types.ndarray(), fb: ti.types.ndarray()):
        """P at the points pos of surface w into out (wall frame); its wall's surfaces are
        [first, first + count); f0, fa, fb: scratch (points, count) for their distances.  A ray is sampled every R /
        RAY_STEPS; between samples every surface's distance is taken as linear, which
        places w's crossing and the changes of the share (other surfaces crossed)."""
        dt = radius / RAY_STEPS
        for i in range(pos.shape[0]):
            x0 = ti.Vector([pos[i, a] for a in ti.static(range(dim))], ti.f64)
            for o in range(count):
                f0[i, o] = fluid_distance(node_phi, slot, origin, inv_voxel, nodes, bricks, first_node,
                                          first_brick, side, first + o, x0)
            own = w - first
            p = ti.Vector.zero(ti.f64, dim)
            b = ti.Matrix.zero(ti.f64, dim, dim)
            for r in range(rays.shape[0]):
                om = ti.Vector([rays[r, a] for a in ti.static(range(dim))], ti.f64)
                acc = ti.Vector([0.0, 0.0], ti.f64)
                for o in range(count):
                    fa[i, o] = f0[i, o]
                for k in range(RAY_STEPS):
                    t_a = k * dt
                    own_a = fa[i, own]
                    near = ti.cast(FAR, ti.f64)
                    for o in range(count):
                        near = ti.min(near, ti.abs(fa[i, o]))
                    if own_a >= radius - t_a:
                        break  # the rest of the ray cannot reach w's solid
                    if own_a < 0.0 and near >= radius - t_a:  # solid to the end, share fixed
                        behind = 0
                        for o in range(count):
                            if fa[i, o] < 0.0:
                                behind += 1
                        acc += (radial(table, radius, radius) - radial(table, radius, t_a)) / behind
                        break
                    t_b = t_a + dt
                    y = x0 + t_b * om
                    for o in range(count):
                        fb[i, o] = fluid_distance(node_phi, slot, origin, inv_voxel, nodes, bricks, first_node,
                                                  first_brick, side, first + o, y)
                    own_b = fb[i, own]
                    if own_a < 0.0 or own_b < 0.0:
                        lo = t_a
                        hi = t_b
                        if own_a >= 0.0:  # enters w's solid in this stretch
                            lo = t_a + dt * own_a / (own_a - own_b)
                        elif own_b >= 0.0:  # leaves it
                            hi = t_a + dt * own_a / (own_a - own_b)
                        if count == 1:
                            acc += radial(table, radius, hi) - radial(table, radius, lo)
                        else:  # the share 1 / (surfaces behind) on SHARE_SPLITS pieces of [lo, hi]
                            for m in range(SHARE_SPLITS):
                                s_lo = lo + (hi - lo) * m / SHARE_SPLITS
                                s_hi = lo + (hi - lo) * (m + 1) / SHARE_SPLITS
                                u = (0.5 * (s_lo + s_hi) - t_a) / dt
                                behind = 0
                                for o in range(count):
                                    if (1.0 - u) * fa[i, o] + u * fb[i, o] < 0.0:
                                        behind += 1
                                acc += (radial(table, radius, s_hi) - radial(table, radius, s_lo)) / ti.max(behind, 1)
                    for o in range(count):
                        fa[i, o] = fb[i, o]
                p += weight[r] * acc[0] * om
                b += weight[r] * acc[1] * om.outer_product(om)
            for a in ti.static(range(dim)):
                out[i, a] = p[a]
                for c in ti.static(range(dim)):
                    out[i, dim + dim * a + c] = b[a, c]

    _KERNELS[dim] = fill
    return fill


_KERNELS: dict = {}


def fill_kernel_volume(walls, surfaces, owners, kernel, dim: int) -> list[float]:
    """Fill ``walls.push`` and ``walls.moment`` (as differences from the plane's) for every
    surface with a solid side (surfaces: the builder's :class:`.build.Surface` list);
    returns the seconds each surface took.

    A flat surface (a plane, a box face) gets the plane's P and B at the nodes farther
    than a kernel radius from its wall's other surfaces; every other node within reach and
    not behind another of the wall's surfaces is ray-cast."""
    from .geometry import Face, Plane

    fill = _kernels(dim)
    grids = [sf.grid for sf in surfaces]
    starts = np.cumsum([0] + [g.n_nodes for g in grids[:-1]])
    arrays = dict(
        node_phi=np.ascontiguousarray(np.concatenate([g.phi for g in grids]), np.float64),
        slot=np.ascontiguousarray(np.concatenate([g.slot for g in grids]), np.int32),
        origin=np.ascontiguousarray([g.origin for g in grids], np.float64),
        inv_voxel=np.array([1.0 / g.voxel for g in grids], np.float64),
        nodes=np.array([g.shape for g in grids], np.int32),
        bricks=np.array([g.bricks for g in grids], np.int32),
        first_node=starts.astype(np.int32),
        first_brick=np.cumsum([0] + [len(g.slot) for g in grids[:-1]]).astype(np.int32),
        side=np.array([SIDE_CODE[sf.side] for sf in surfaces], np.int32))
    dirs, weight = ray_directions(dim)
    table = radial_table(kernel, dim)
    margin = 2.0 * max(sf.grid.voxel for sf in surfaces)
    plane_d = np.linspace(-margin, kernel.radius + margin, 2 * RADIAL_TABLE + 1)
    plane_p, plane_bn, plane_bt = plane_tables(kernel, dim, plane_d)
    push = np.zeros((walls.total_nodes, dim))
    moment = np.zeros((walls.total_nodes, dim, dim))
    seconds = [0.0] * len(surfaces)
    for w, (sf, owner) in enumerate(zip(surfaces, owners)):
        if sf.side == "both":
            continue
        t0 = time.perf_counter()
        margin = 2.0 * sf.grid.voxel  # nodes of the cells an element in reach interpolates from
        reach = kernel.radius + margin
        pos = stored_node_positions(sf.grid)
        d = sf.fluid_distance(pos)
        same = [k for k, o in enumerate(owners) if o == owner]
        others = [surfaces[k].fluid_distance(pos) for k in same if k != w]
        other = np.min(others, axis=0) if others else np.full(len(pos), np.inf)
        # elements stay on the fluid side of every surface (the spring), within a cell
        wanted = (d > -margin) & (d < reach) & (other > -margin)
        flat = np.zeros(len(pos), bool)
        if isinstance(sf.shape, (Face, Plane)):
            flat = wanted & (np.abs(other) > reach)
            n = _flat_normal(sf)
            at = starts[w] + np.flatnonzero(flat)
            push[at] = np.interp(d[flat], plane_d, plane_p)[:, None] * n
            nn = np.outer(n, n)
            moment[at] = (np.interp(d[flat], plane_d, plane_bt)[:, None, None] * (np.eye(dim) - nn)
                          + np.interp(d[flat], plane_d, plane_bn)[:, None, None] * nn)
        idx = np.flatnonzero(wanted & ~flat)
        if len(idx):
            out = np.zeros((len(idx), dim + dim * dim))
            scratch = [np.zeros((len(idx), len(same))) for _ in range(3)]
            fill(w, min(same), len(same), np.ascontiguousarray(pos[idx]), out, *arrays.values(),
                 dirs, weight, table, kernel.radius, *scratch)
            push[starts[w] + idx] = out[:, :dim]
            moment[starts[w] + idx] = out[:, dim:].reshape(-1, dim, dim)
        seconds[w] = time.perf_counter() - t0
    dtype = numpy_real()
    # stored as the difference from the plane at each node's own distance and normal, which
    # the solver evaluates exactly at the element's (:mod:`.corrections`)
    for w, sf in enumerate(surfaces):
        if sf.side == "both":
            continue
        at = slice(starts[w], starts[w] + sf.grid.n_nodes)
        d, n = node_distance_normal(sf)
        p_n, b_nn, b_tt = (np.interp(d, plane_d, t, right=0.0) for t in (plane_p, plane_bn, plane_bt))
        nn = n[:, :, None] * n[:, None, :]
        push[at] -= p_n[:, None] * n
        moment[at] -= b_tt[:, None, None] * (np.eye(dim) - nn) + b_nn[:, None, None] * nn
    walls.push.from_numpy(push.astype(dtype))
    walls.moment.from_numpy(moment.astype(dtype))
    return seconds


def node_distance_normal(sf):
    """Fluid-side distance [m] and unit normal of each stored node, as the solver's
    sampling gives them at the node (:meth:`.field.WallSet.sample`)."""
    g = sf.grid
    code = {"outside": 1.0, "inside": -1.0}[sf.side]
    s = code * np.where(g.phi >= 0.0, 1.0, -1.0)
    length = np.linalg.norm(g.offset, axis=1)
    n = -(s / np.maximum(length, 1e-30))[:, None] * g.offset
    return s * np.abs(g.phi), n


def _flat_normal(sf) -> np.ndarray:
    """Unit normal towards the fluid of a flat surface (a box face or a plane)."""
    from .geometry import Face

    if isinstance(sf.shape, Face):
        n = np.zeros(len(sf.shape.lo))
        n[sf.shape.axis] = sf.shape.normal_sign
    else:
        n = np.asarray(sf.shape.normal, float)
    return n * (1.0 if sf.side == "outside" else -1.0)
