"""Generate the wall meshes of the shipped cases (small binary STL files, metres).

    python boundaries/make_meshes.py        # rewrites funnel.stl, paddle.stl, obstacle.stl, crate.stl here

- funnel.stl    open surface of revolution about the z axis (open top and bottom): a cone
                from r = 0.15 m at z = 0.35 m down to r = 0.03 m at z = 0.20 m, then a spout
                of r = 0.03 m down to z = 0.10 m. Used with fluid_side = "both".
- paddle.stl    closed flat blade 0.30 x 0.03 m (x, y), from z = -0.05 to 0.05 m, centred at the
                origin; 2D cases cut it at z = 0. (A convex blade: in the concave roots of a
                multi-bladed impeller one distance field gives one averaged contact, and the
                fluid trapped there gets squeezed; see the README's limitations.)
- obstacle.stl  closed cube of edge 0.1 m centred at the origin (placed and turned by the
                case's rotate/translate).
- crate.stl     closed box 0.12 x 0.12 x 0.08 m (x, y, z) centred at the origin with every edge
                bevelled at 45 deg by 0.01 m (the convex hull of the box's corners cut back
                along each edge: 6 faces, 12 bevels, 8 corner triangles, 44 triangles). Point
                symmetric about its centre, so at relative density 0.5 it floats with the centre
                on the waterline in any pose, upright with a draft of 0.04 m (half its height);
                wide enough (0.12 > sqrt(1.5) x 0.08 m) to float upright stably. The free body of
                cases/box_drop_3d.toml.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

HERE = Path(__file__).resolve().parent
FUNNEL_PROFILE = [(0.15, 0.35), (0.03, 0.20), (0.03, 0.10)]  # (r, z) [m]
FUNNEL_SECTIONS = 48  # around the axis
FUNNEL_RINGS_PER_SEGMENT = (6, 3)  # subdivisions of the cone and the spout
PADDLE_SPAN = 0.30  # [m] tip to tip
PADDLE_WIDTH = 0.03  # [m]
PADDLE_HEIGHT = 0.10  # [m] along z
OBSTACLE_EDGE = 0.10  # [m]
CRATE_EXTENTS = (0.12, 0.12, 0.08)  # [m] x, y, z
CRATE_BEVEL = 0.01  # [m] cut back from each edge along both faces


def funnel() -> trimesh.Trimesh:
    rings = [FUNNEL_PROFILE[0]]
    for (r0, z0), (r1, z1), n in zip(FUNNEL_PROFILE, FUNNEL_PROFILE[1:], FUNNEL_RINGS_PER_SEGMENT):
        for k in range(1, n + 1):
            t = k / n
            rings.append((r0 + t * (r1 - r0), z0 + t * (z1 - z0)))
    theta = np.linspace(0.0, 2 * np.pi, FUNNEL_SECTIONS, endpoint=False)
    verts = np.array([[r * np.cos(a), r * np.sin(a), z] for r, z in rings for a in theta])
    faces = []
    m = FUNNEL_SECTIONS
    for i in range(len(rings) - 1):
        for j in range(m):
            a, b = i * m + j, i * m + (j + 1) % m
            c, d = a + m, b + m
            faces += [[a, b, d], [a, d, c]]  # normals point inwards-up (either side is fluid)
    return trimesh.Trimesh(verts, np.array(faces), process=False)


def paddle() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[PADDLE_SPAN, PADDLE_WIDTH, PADDLE_HEIGHT])


def obstacle() -> trimesh.Trimesh:
    return trimesh.creation.box(extents=[OBSTACLE_EDGE] * 3)


def crate() -> trimesh.Trimesh:
    half = np.asarray(CRATE_EXTENTS) / 2
    inner = half - CRATE_BEVEL
    pts = []
    for sign in np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T:
        for axis in range(3):  # the corner cut back along the two edges that leave it across `axis`
            p = inner.copy()
            p[axis] = half[axis]
            pts.append(sign * p)
    return trimesh.convex.convex_hull(np.array(pts))


def main() -> None:
    for name, mesh in (("funnel", funnel()), ("paddle", paddle()), ("obstacle", obstacle()), ("crate", crate())):
        path = HERE / f"{name}.stl"
        mesh.export(path)
        print(f"{path.name}: {len(mesh.faces)} triangles, watertight {mesh.is_watertight}")


if __name__ == "__main__":
    main()
