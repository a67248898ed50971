"""Wall pressure gauges: the mean normal push of the fluid on a patch of a wall.

A wall probe is a flat gauge face: the part of its wall's surface within ``radius`` of
the probe point whose normal (towards the fluid) is within 60 degrees of the surface normal
there.  Its
reading is

    p = sum_c (F_c . n_c) / A

over the element-wall contacts c of that wall whose contact point x_i - d n lies on the
patch (force F_c on the element, normal n_c towards the fluid: the spring (2-49) and, with
``wall_pressure_correction``, the cut-off neighbours' push), A the patch's area (2D: its
length, per metre of depth).  This is the per-face ``pressure`` of the wall-load maps,
averaged over the faces of the patch by area, read every history interval.  A dry gauge
reads 0.  The moment correction's reaction (docs/walls.md (C-4)) is not in it, as it is
not in the load maps.
"""

import math

import numpy as np
import taichi as ti

from ..backend import numpy_real

FACING = 0.5  # cos 60 deg: a face or contact belongs to the gauge when its normal is this close to the gauge's
STEP_FRACTION = 0.05  # of the radius: how far off a face its fluid side is looked for
SUBDIVISIONS_PER_RADIUS = 40  # triangles are cut into pieces r/40 across to measure the patch area
MAX_SUBDIVISIONS = 2000


def _face_distances(points, cells, position):
    """Distance [m] from `position` to each outline face (segments in 2D, triangles in 3D)."""
    p = np.asarray(position, float)
    if cells.shape[1] == 2:
        a, b = points[cells[:, 0]], points[cells[:, 1]]
        e = b - a
        t = np.clip(np.sum((p - a) * e, axis=1) / np.maximum(np.sum(e * e, axis=1), 1e-300), 0.0, 1.0)
        return np.linalg.norm(a + t[:, None] * e - p, axis=1)
    from trimesh.triangles import closest_point

    q = closest_point(points[cells], np.repeat(p[None], len(cells), axis=0))
    return np.linalg.norm(q - p, axis=1)


def _segment_length_within(a, b, centre, radius):
    """Length of each segment a-b (S, 2) inside the circle (exact)."""
    e = b - a
    ee = np.sum(e * e, axis=1)
    f = a - centre
    # |f + t e|^2 = r^2: t = (-f.e +- sqrt((f.e)^2 - ee (f.f - r^2))) / ee
    fe = np.sum(f * e, axis=1)
    disc = fe * fe - ee * (np.sum(f * f, axis=1) - radius * radius)
    root = np.sqrt(np.maximum(disc, 0.0))
    safe = np.maximum(ee, 1e-300)
    t0 = np.clip((-fe - root) / safe, 0.0, 1.0)
    t1 = np.clip((-fe + root) / safe, 0.0, 1.0)
    return np.where(disc > 0.0, (t1 - t0) * np.sqrt(ee), 0.0)


def _triangle_area_within(tri, centre, radius):
    """Area of the triangle (3, 3) inside the ball, from its n^2 congruent pieces' centroids."""
    a, e1, e2 = tri[0], tri[1] - tri[0], tri[2] - tri[0]
    size = max(np.linalg.norm(e1), np.linalg.norm(e2), np.linalg.norm(tri[2] - tri[1]))
    n = int(min(MAX_SUBDIVISIONS, max(1, math.ceil(size * SUBDIVISIONS_PER_RADIUS / radius))))
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    up = (i + j) <= n - 1
    down = (i + j) <= n - 2
    centroids = np.concatenate([
        a + ((i[up] + 1 / 3)[:, None] * e1 + (j[up] + 1 / 3)[:, None] * e2) / n,
        a + ((i[down] + 2 / 3)[:, None] * e1 + (j[down] + 2 / 3)[:, None] * e2) / n])
    inside = np.count_nonzero(np.sum((centroids - centre) ** 2, axis=1) <= radius * radius)
    return 0.5 * np.linalg.norm(np.cross(e1, e2)) * inside / (n * n)


def _towards_fluid(side_distance, points, normals, step):
    """Each unit normal (M, D) at its point turned towards the fluid (side_distance: the
    wall's fluid-side distance of points); 0 where both sides are fluid (an open surface)."""
    ahead = side_distance(points + step * normals)
    behind = side_distance(points - step * normals)
    return np.sign(ahead - behind)[:, None] * normals


def patch(points, cells, position, radius, side_distance=None):
    """(area [m2; 2D: m], unit normal towards the fluid, distance [m] from `position` to the
    surface, signed) of the gauge face at `position` on the outline (points (P, D), cells
    (F, 2|3)).  side_distance: the wall's fluid-side distance of points in the outline's
    frame (``Wall.own_frame_distance``); with it the faces that look away from the gauge's
    fluid (the back of a thin plate, the far wall of a narrow gap) are not on the patch.
    signed is False where the fluid is on both sides (or no side_distance is given): then
    faces and contacts facing either way count."""
    points = np.asarray(points, float)
    cells = np.asarray(cells, np.int64)
    centre = np.asarray(position, float)
    if cells.shape[1] == 2:
        a, b = points[cells[:, 0]], points[cells[:, 1]]
        e = b - a
        fn = np.stack([-e[:, 1], e[:, 0]], axis=1)
        mid = 0.5 * (a + b)
    else:
        tri = points[cells]
        fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        mid = tri.mean(axis=1)
    fn = fn / np.maximum(np.linalg.norm(fn, axis=1), 1e-300)[:, None]
    dist = _face_distances(points, cells, centre)
    nearest = int(np.argmin(dist))
    distance, normal = float(dist[nearest]), fn[nearest]
    near = np.nonzero(dist <= radius)[0]
    step = STEP_FRACTION * radius
    signed = False
    if side_distance is not None:
        oriented = _towards_fluid(side_distance, centre[None], normal[None], step)[0]
        if np.any(oriented != 0.0):
            normal, signed = oriented, True
    if signed:
        facing = _towards_fluid(side_distance, mid[near], fn[near], step) @ normal >= FACING
    else:
        facing = np.abs(fn[near] @ normal) >= FACING
    near = near[facing]
    if cells.shape[1] == 2:
        area = float(np.sum(_segment_length_within(a[near], b[near], centre, radius)))
    else:
        area = float(sum(_triangle_area_within(tri[k], centre, radius) for k in near))
    return area, normal, distance, signed


@ti.data_oriented
class WallProbeSet:
    """The wall probes of a run: their patches (host) and the gather of the contacts on them
    (device), read by :meth:`sample`."""

    def __init__(self, configs, wall_index, patches, interaction, state, walls_host, real):
        """configs: the [[wall_probes]] entries; wall_index: per probe its wall's index;
        patches: per probe (area, normal, distance, signed) of :func:`patch`, in the wall's own
        frame."""
        self.configs = tuple(configs)
        self.n = len(self.configs)
        self.dim = state.dim
        self.state = state
        self.interaction = interaction
        self.walls_host = walls_host
        self.wall_of = np.asarray(wall_index, np.int32)
        self.area = np.array([a for a, _, _, _ in patches], float)
        self.centre0 = np.array([c.position for c in self.configs], float).reshape(self.n, self.dim)
        self.normal0 = np.array([n for _, n, _, _ in patches], float).reshape(self.n, self.dim)
        self.radius = np.array([c.radius for c in self.configs], float)
        n = max(1, self.n)
        self.centre = ti.Vector.field(self.dim, real, n)  # where the patch is now [m]
        self.normal = ti.Vector.field(self.dim, real, n)
        self.wall = ti.field(ti.i32, n)
        self.signed = ti.field(ti.i32, n)  # 1: only contacts whose normal faces the gauge's way
        self.radius2 = ti.field(real, n)
        self.reach2 = ti.field(real, n)  # elements beyond this from the centre cannot touch the patch
        self.push = ti.field(real, n)  # sum of F . n over the patch's contacts [N; 2D N/m]
        if self.n:
            self.wall.from_numpy(self.wall_of)
            self.signed.from_numpy(np.array([int(sg) for _, _, _, sg in patches], np.int32))
            self.radius2.from_numpy((self.radius ** 2).astype(numpy_real()))
            reach = self.radius + interaction.kernel.radius
            self.reach2.from_numpy((reach ** 2).astype(numpy_real()))

    @ti.kernel
    def _gather(self, half_dt: float):
        for k in range(self.n):
            self.push[k] = 0.0
        st = self.state
        walls = self.interaction.walls
        for i in range(st.n_active[None]):
            near = 0
            for k in range(self.n):
                if (st.x[i] - self.centre[k]).norm_sqr() < self.reach2[k]:
                    near = 1
            if ti.static(st.zoned):
                if st.zone[i] >= 0:  # an open boundary's buffer: the walls leave it alone
                    near = 0
            if near:
                v_half = st.v[i] - half_dt * st.a[i]
                if ti.static(st.history):  # the Verlet integrator's forces saw v(n-1)
                    v_half = st.v_prev[i]
                for surface in range(walls.n_surfaces):
                    w = walls.owner[surface]
                    c = self.interaction.contact(i, surface, v_half)
                    if c.force.norm_sqr() > 0.0:
                        point = st.x[i] - c.d * c.n
                        for k in range(self.n):
                            facing = c.n.dot(self.normal[k])
                            if self.signed[k] == 0:
                                facing = ti.abs(facing)
                            if self.wall[k] == w and (point - self.centre[k]).norm_sqr() <= self.radius2[k] \
                                    and facing >= FACING:
                                self.push[k] += c.force.dot(c.n)

    def sample(self, t: float, half_dt: float) -> dict:
        """{probe name: pressure on its patch [Pa]} at time t [s] (the state's last step, whose
        forces saw v - half_dt a, or v_prev with the Verlet integrator)."""
        if not self.n:
            return {}
        poses = self.walls_host.current_poses() or self.walls_host.poses(t)
        rot, trans = poses[0][self.wall_of], poses[1][self.wall_of]
        self.centre.from_numpy((np.einsum("kab,kb->ka", rot, self.centre0) + trans).astype(numpy_real()))
        self.normal.from_numpy(np.einsum("kab,kb->ka", rot, self.normal0).astype(numpy_real()))
        self._gather(half_dt)
        push = self.push.to_numpy().astype(float)
        return {c.name: push[k] / self.area[k] for k, c in enumerate(self.configs)}

    def columns(self) -> list[str]:
        return [c.name for c in self.configs]
