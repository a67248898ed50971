"""Volume, centroid and inertia of a closed wall (host side, numpy), for free bodies.

Per unit density, in the wall's own frame (the geometry as written): 3D volume [m3] and
inertia tensor about the centroid [m5] (times a density [kg/m3]: kg m2); 2D the section's
area [m2] and polar second moment about the centroid [m4] (per m depth, about z).

Primitives are exact (a 2D box or polygon by the shoelace sums, a circle, a 3D box, sphere
or cylinder in closed form); a 3D mesh through trimesh's mass properties (it must be
watertight), a 2D mesh section through the shoelace sums of its loops.
"""

from __future__ import annotations

import math

import numpy as np


def _inside(point, loop) -> bool:
    """Whether `point` is inside the closed `loop` (even-odd ray crossing)."""
    x, y = point
    p = np.asarray(loop, float)
    q = np.roll(p, -1, axis=0)
    crosses = (p[:, 1] > y) != (q[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = p[:, 0] + (y - p[:, 1]) * (q[:, 0] - p[:, 0]) / (q[:, 1] - p[:, 1])
    return bool(np.count_nonzero(crosses & (xs > x)) % 2)


def polygon_properties(loops) -> tuple[float, np.ndarray, float]:
    """(area [m2], centroid (2,) [m], polar second moment about the centroid [m4]) of the
    region bounded by closed, non-crossing loops (each (K, 2), either orientation): a loop
    inside an odd number of the others is a hole (a 2D mesh section's loops all run
    counter-clockwise, so the orientation cannot tell)."""
    loops = [np.asarray(pts, float) for pts in loops]
    area = 0.0
    first = np.zeros(2)
    polar = 0.0
    for k, p in enumerate(loops):
        q = np.roll(p, -1, axis=0)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        depth = sum(_inside(p[0], other) for j, other in enumerate(loops) if j != k)
        sign = (1.0 if cross.sum() > 0 else -1.0) * (-1.0 if depth % 2 else 1.0)  # region +, hole -
        area += sign * 0.5 * cross.sum()
        first += sign * (cross[:, None] * (p + q)).sum(axis=0) / 6.0
        polar += sign * (cross * (p[:, 0] ** 2 + p[:, 0] * q[:, 0] + q[:, 0] ** 2
                                  + p[:, 1] ** 2 + p[:, 1] * q[:, 1] + q[:, 1] ** 2)).sum() / 12.0
    if not area > 0.0:
        raise ValueError("the outline encloses no area")
    c = first / area
    return area, c, polar - area * float(c @ c)


def box_properties(lo, hi) -> tuple[float, np.ndarray, np.ndarray]:
    """3D box: (volume, centroid, inertia tensor per unit density about the centroid)."""
    size = np.asarray(hi, float) - np.asarray(lo, float)
    v = float(np.prod(size))
    a2 = size ** 2
    return v, 0.5 * (np.asarray(lo, float) + np.asarray(hi, float)), v / 12.0 * np.diag(
        [a2[1] + a2[2], a2[0] + a2[2], a2[0] + a2[1]])


def sphere_properties(center, radius) -> tuple[float, np.ndarray, np.ndarray]:
    v = 4.0 / 3.0 * math.pi * radius ** 3
    return v, np.asarray(center, float), 0.4 * v * radius ** 2 * np.eye(3)


def cylinder_properties(center, axis, radius, length) -> tuple[float, np.ndarray, np.ndarray]:
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    v = math.pi * radius ** 2 * length
    axial, perp = 0.5 * v * radius ** 2, v * (3.0 * radius ** 2 + length ** 2) / 12.0
    return v, np.asarray(center, float), perp * np.eye(3) + (axial - perp) * np.outer(a, a)


def mesh_properties(vertices, faces) -> tuple[float, np.ndarray, np.ndarray]:
    """A watertight triangle mesh (either winding): trimesh's integrals."""
    import trimesh

    tm = trimesh.Trimesh(np.asarray(vertices, float), np.asarray(faces, np.int64), process=False)
    if tm.volume < 0:
        tm.invert()
    return float(tm.volume), np.asarray(tm.center_mass, float), np.asarray(tm.moment_inertia, float)


def wall_properties(wall, dim: int):
    """(volume [m3] or area [m2], centroid (D,) [m], inertia per unit density: 3D (3, 3)
    [m5], 2D a float [m4]) of a prepared closed wall (:class:`.build.Wall`)."""
    w = wall.config
    if dim == 2:
        if w.shape == "sphere":
            a = math.pi * w.radius ** 2
            return a, np.asarray(w.center, float), 0.5 * a * w.radius ** 2
        if w.shape == "box":
            (x0, y0), (x1, y1) = w.min, w.max
            loops = [np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]])]
        elif w.shape == "polygon":
            loops = [np.asarray(w.points, float)]
        else:
            loops = [np.asarray(c, float) for c, closed in wall.chains if closed]
        return polygon_properties(loops)
    if w.shape == "box":
        return box_properties(w.min, w.max)
    if w.shape == "sphere":
        return sphere_properties(w.center, w.radius)
    if w.shape == "cylinder":
        return cylinder_properties(w.center, w.axis, w.radius, w.length)
    return mesh_properties(wall.mesh.vertices, wall.mesh.faces)


def body_properties(wall, spec, dim: int):
    """(volume [m3] (2D m2), mass [kg] (2D kg/m), centre of mass c0 (D,) [m], inertia about
    c0: 3D (3, 3) [kg m2], 2D a float [kg m2/m]) of a free body: its closed wall's geometry
    with the motion keys `spec` (:class:`.motion.FreeBody`: density or mass, optional
    center_of_mass and inertia)."""
    volume, centroid, unit_inertia = wall_properties(wall, dim)
    mass = spec.mass if spec.mass is not None else spec.density * volume
    inertia = unit_inertia * (mass / volume)
    c0 = centroid.copy() if spec.center_of_mass is None else np.asarray(spec.center_of_mass, float)
    shift = c0 - centroid  # the centroid's inertia carried to the centre of mass (parallel axes)
    if dim == 2:
        inertia = inertia + mass * float(shift @ shift)
    else:
        inertia = inertia + mass * (float(shift @ shift) * np.eye(3) - np.outer(shift, shift))
    return volume, mass, c0, (spec.inertia if spec.inertia is not None else inertia)
