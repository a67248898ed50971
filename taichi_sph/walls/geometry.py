"""Wall shapes with exact closest-point queries, evaluated on the host with numpy.

Every shape answers ``closest(points) -> (closest_points, phi)`` for an (N, D) array:
``phi`` is the signed distance, negative inside a closed shape (box, polygon) or on the
back of a plane; for an open shape (polyline) it is signed by the side of the nearest
segment, which the sampling only uses to tell where the surface is crossed.
"""

from __future__ import annotations

import numpy as np


class Shape:
    closed = True

    def closest(self, pts: np.ndarray):
        raise NotImplementedError

    def bounds(self):
        """(lo, hi) of the surface, or None when it is unbounded (a plane)."""
        raise NotImplementedError


class Box(Shape):
    def __init__(self, lo, hi):
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)

    def bounds(self):
        return self.lo.copy(), self.hi.copy()

    def closest(self, pts):
        pts = np.asarray(pts, float)
        q = np.clip(pts, self.lo, self.hi)
        outside = np.any(pts != q, axis=1)
        phi = np.linalg.norm(pts - q, axis=1)
        # inside: project onto the nearest face
        to_lo = pts - self.lo
        to_hi = self.hi - pts
        face_d = np.concatenate([to_lo, to_hi], axis=1)
        k = np.argmin(face_d, axis=1)
        d_in = face_d[np.arange(len(pts)), k]
        dim = pts.shape[1]
        axis = k % dim
        q_in = pts.copy()
        rows = np.arange(len(pts))
        q_in[rows, axis] = np.where(k < dim, self.lo[axis], self.hi[axis])
        q = np.where(outside[:, None], q, q_in)
        phi = np.where(outside, phi, -d_in)
        return q, phi


class Plane(Shape):
    """Half-space solid behind the plane; phi > 0 on the side the normal points to."""

    def __init__(self, point, normal):
        self.point = np.asarray(point, float)
        n = np.asarray(normal, float)
        self.normal = n / np.linalg.norm(n)

    def bounds(self):
        return None

    def closest(self, pts):
        pts = np.asarray(pts, float)
        phi = (pts - self.point) @ self.normal
        return pts - phi[:, None] * self.normal, phi


class Face(Shape):
    """One face of an axis-aligned box: the plane x[axis] = value, phi > 0 on the side
    `normal_sign` points to.  Its bounds are the box's face; within its grid it acts as
    the whole plane (closest points are not clipped to the face, which would tilt the
    normal of elements by the adjacent face)."""

    def __init__(self, lo, hi, axis, at_max):
        self.lo = np.asarray(lo, float)
        self.hi = np.asarray(hi, float)
        self.axis = axis
        self.value = self.hi[axis] if at_max else self.lo[axis]
        self.normal_sign = -1.0 if at_max else 1.0  # towards the box interior

    def bounds(self):
        lo, hi = self.lo.copy(), self.hi.copy()
        lo[self.axis] = hi[self.axis] = self.value
        return lo, hi

    def closest(self, pts):
        pts = np.asarray(pts, float)
        q = pts.copy()
        q[:, self.axis] = self.value
        return q, self.normal_sign * (pts[:, self.axis] - self.value)


def _closest_on_segments(pts, a, b):
    """Closest points on the segments a[k]-b[k] (2D), the nearest segment per point,
    the distance, and the side of that segment's line (+1 left, -1 right)."""
    best_d2 = np.full(len(pts), np.inf)
    best_q = np.zeros_like(pts)
    side = np.ones(len(pts))
    for ak, bk in zip(a, b):
        e = bk - ak
        t = np.clip(((pts - ak) @ e) / (e @ e), 0.0, 1.0)
        q = ak + t[:, None] * e
        d2 = np.sum((pts - q) ** 2, axis=1)
        better = d2 < best_d2
        best_d2[better] = d2[better]
        best_q[better] = q[better]
        cross = e[0] * (pts[:, 1] - ak[1]) - e[1] * (pts[:, 0] - ak[0])
        side[better] = np.where(cross[better] >= 0.0, 1.0, -1.0)
    return best_q, np.sqrt(best_d2), side


class Polyline(Shape):
    """Open chain of 2D segments.  phi is signed by the side of the nearest segment
    (+ on its left); the sign only serves interpolation, contact treats both sides alike."""

    closed = False

    def __init__(self, points):
        self.points = np.asarray(points, float)

    def bounds(self):
        return self.points.min(axis=0), self.points.max(axis=0)

    def closest(self, pts):
        pts = np.asarray(pts, float)
        q, d, side = _closest_on_segments(pts, self.points[:-1], self.points[1:])
        return q, side * d


class Polygon(Polyline):
    """Closed 2D polygon (the last vertex joins the first): negative inside."""

    closed = True

    def closest(self, pts):
        pts = np.asarray(pts, float)
        a = self.points
        b = np.roll(self.points, -1, axis=0)
        q, d, _ = _closest_on_segments(pts, a, b)
        # even-odd ray crossing along +x
        inside = np.zeros(len(pts), bool)
        for ak, bk in zip(a, b):
            cond = (ak[1] > pts[:, 1]) != (bk[1] > pts[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                x_cross = ak[0] + (pts[:, 1] - ak[1]) * (bk[0] - ak[0]) / (bk[1] - ak[1])
            inside ^= cond & (pts[:, 0] < x_cross)
        return q, np.where(inside, -d, d)


def contact_surfaces(wall) -> list:
    """(shape, fluid_side) pairs that make up a wall's contact.

    A box holding fluid inside is split into its faces, so that an element in a
    concave corner touches both faces, as a DEM element would; every other wall is
    one surface (a single distance field has one closest point, right for convex
    corners, averaged in concave ones)."""
    if wall.shape == "box" and wall.fluid_side == "inside":
        dim = len(wall.min)
        return [(Face(wall.min, wall.max, a, at_max), "outside") for a in range(dim) for at_max in (False, True)]
    return [(make_shape(wall), wall.fluid_side)]


def make_shape(wall) -> Shape:
    """The shape of a validated wall config."""
    if wall.shape == "box":
        return Box(wall.min, wall.max)
    if wall.shape == "plane":
        return Plane(wall.point, wall.normal)
    if wall.shape == "polygon":
        return Polygon(wall.points)
    if wall.shape == "polyline":
        return Polyline(wall.points)
    raise ValueError(f"unknown wall shape {wall.shape!r}")
