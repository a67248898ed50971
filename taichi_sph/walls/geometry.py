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


class MultiPolygon(Shape):
    """Several closed 2D loops as one solid (even-odd rule: a loop inside another is a
    hole): the section of a mesh cut by z = 0.  Negative inside."""

    def __init__(self, loops):
        self.loops = [np.asarray(p, float) for p in loops]

    def bounds(self):
        pts = np.concatenate(self.loops)
        return pts.min(axis=0), pts.max(axis=0)

    def closest(self, pts):
        pts = np.asarray(pts, float)
        a = np.concatenate(self.loops)
        b = np.concatenate([np.roll(p, -1, axis=0) for p in self.loops])
        q, d, _ = _closest_on_segments(pts, a, b)
        inside = np.zeros(len(pts), bool)
        for loop in self.loops:
            inside ^= Polygon(loop).closest(pts)[1] < 0.0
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
    """The shape of a validated primitive wall config (meshes: walls.build)."""
    if wall.shape == "box":
        return Box(wall.min, wall.max)
    if wall.shape == "plane":
        return Plane(wall.point, wall.normal)
    if wall.shape == "sphere":
        return Sphere(wall.center, wall.radius)
    if wall.shape == "cylinder":
        return Cylinder(wall.center, wall.axis, wall.radius, wall.length)
    if wall.shape == "polygon":
        return Polygon(wall.points)
    if wall.shape == "polyline":
        return Polyline(wall.points)
    raise ValueError(f"unknown wall shape {wall.shape!r}")


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    n = np.linalg.norm(v)
    if not np.isfinite(n) or n == 0.0:
        raise ValueError(f"a direction must be a finite non-zero vector, got {v.tolist()}")
    return v / n


def _perpendicular(a: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit 3-vector a, chosen deterministically."""
    # cross with the world axis least aligned with a: never close to parallel
    e = np.zeros(3)
    e[np.argmin(np.abs(a))] = 1.0
    u = np.cross(a, e)
    return u / np.linalg.norm(u)


class Sphere(Shape):
    """Circle (2D) or sphere (3D) of ``radius`` [m] about ``center`` [m]; negative inside.

    At the exact centre every surface point is nearest; +x is taken, so the answer
    is deterministic."""

    def __init__(self, center, radius):
        self.center = np.asarray(center, float)
        self.radius = float(radius)
        if not self.radius > 0.0:
            raise ValueError(f"sphere radius must be > 0 m, got {radius}")

    def bounds(self):
        return self.center - self.radius, self.center + self.radius

    def closest(self, pts):
        pts = np.asarray(pts, float)
        d = pts - self.center
        r = np.linalg.norm(d, axis=1)
        at_centre = r == 0.0
        direction = d / np.where(at_centre, 1.0, r)[:, None]
        direction[at_centre] = np.eye(pts.shape[1])[0]
        return self.center + self.radius * direction, r - self.radius


class Cylinder(Shape):
    """Solid circular cylinder with flat caps (3D): negative inside.

    ``center`` [m] is the midpoint of the axis segment, ``axis`` any non-zero vector
    (normalised here), ``radius`` [m], ``length`` [m] the full length between the caps.
    The closest point is exact on the side, the caps and the rim circles: in the
    (radial, axial) half-plane the solid is a rectangle, so it is a 2D box query."""

    def __init__(self, center, axis, radius, length):
        self.center = np.asarray(center, float)
        if self.center.shape != (3,):
            raise ValueError("a cylinder is 3D: center needs 3 components")
        self.axis = _unit(axis)
        self.radius = float(radius)
        self.length = float(length)
        if not (self.radius > 0.0 and self.length > 0.0):
            raise ValueError(f"cylinder radius and length must be > 0 m, got {radius}, {length}")
        self._u = _perpendicular(self.axis)  # radial direction used on the axis itself

    def bounds(self):
        # the caps are discs: per world axis k a disc of radius R normal to a spans
        # R * sqrt(1 - a_k^2) about its centre
        half = 0.5 * self.length * np.abs(self.axis) + self.radius * np.sqrt(np.clip(1.0 - self.axis**2, 0.0, None))
        return self.center - half, self.center + half

    def closest(self, pts):
        pts = np.asarray(pts, float)
        d = pts - self.center
        h = d @ self.axis  # axial coordinate
        radial = d - h[:, None] * self.axis
        # twice: near the axis the first pass leaves an axial round-off part comparable to
        # the radial part, which would tilt the direction e off the side
        radial -= (radial @ self.axis)[:, None] * self.axis
        rho = np.linalg.norm(radial, axis=1)
        on_axis = rho == 0.0
        e = radial / np.where(on_axis, 1.0, rho)[:, None]
        e[on_axis] = self._u
        half = 0.5 * self.length

        # outside: clamp to the rectangle [0, R] x [-L/2, L/2]
        rho_c = np.minimum(rho, self.radius)
        h_c = np.clip(h, -half, half)
        outside = (rho > self.radius) | (np.abs(h) > half)
        dist_out = np.hypot(rho - rho_c, h - h_c)

        # inside: the nearer of the side and the cap on the point's side (+cap at h = 0)
        to_side = self.radius - rho
        to_cap = half - np.abs(h)
        side_nearer = to_side <= to_cap
        rho_in = np.where(side_nearer, self.radius, rho)
        h_in = np.where(side_nearer, h, np.where(h >= 0.0, half, -half))

        rho_q = np.where(outside, rho_c, rho_in)
        h_q = np.where(outside, h_c, h_in)
        q = self.center + h_q[:, None] * self.axis + rho_q[:, None] * e
        phi = np.where(outside, dist_out, -np.minimum(to_side, to_cap))
        return q, phi


class TriangleMesh(Shape):
    """A 3D triangle mesh held on the host: ``vertices`` (V, 3) float64 [m], ``faces``
    (F, 3) int64, and ``closed`` (a watertight solid, negative inside) or an open surface.

    ``closest`` is exact: a bounding-sphere test over every triangle (O(N * F), cheap)
    leaves a few candidates per point for the exact point-triangle distance; meant for
    tests, seeding and info, not for voxelising a large mesh.  trimesh's own
    ``proximity.closest_point`` / ``contains`` need the optional ``rtree`` package, which
    is not a dependency, so the per-triangle query ``trimesh.triangles.closest_point`` is
    used and the sign of a closed mesh comes from the generalised winding number (exact
    for a watertight mesh of either orientation, no ray-casting edge cases)."""

    def __init__(self, vertices, faces, closed: bool):
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.closed = bool(closed)  # instance attribute: a mesh may be either
        if self.vertices.ndim != 2 or self.vertices.shape[1] != 3 or len(self.vertices) == 0:
            raise ValueError(f"mesh vertices must be a non-empty (V, 3) array, got shape {self.vertices.shape}")
        if self.faces.ndim != 2 or self.faces.shape[1] != 3 or len(self.faces) == 0:
            raise ValueError(f"mesh faces must be a non-empty (F, 3) array, got shape {self.faces.shape}")
        if not np.all(np.isfinite(self.vertices)):
            raise ValueError("mesh vertices must be finite")
        if self.faces.min() < 0 or self.faces.max() >= len(self.vertices):
            raise ValueError("mesh faces index vertices out of range")

    @classmethod
    def from_trimesh(cls, mesh, closed: bool | None = None) -> "TriangleMesh":
        """Wrap a ``trimesh.Trimesh``; ``closed`` defaults to its watertightness."""
        closed = bool(mesh.is_watertight) if closed is None else closed
        return cls(mesh.vertices, mesh.faces, closed)

    def bounds(self):
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def content_hash(self) -> str:
        """Hex sha256 of the mesh content, a cache key: a header with V, F and closed,
        then the vertices as little-endian float64 and the faces as little-endian int64,
        both in C order (the header keeps the vertex/face split unambiguous)."""
        import hashlib

        h = hashlib.sha256()
        h.update(f"TriangleMesh V={len(self.vertices)} F={len(self.faces)} closed={int(self.closed)}\n".encode())
        h.update(np.ascontiguousarray(self.vertices, dtype="<f8").tobytes())
        h.update(np.ascontiguousarray(self.faces, dtype="<i8").tobytes())
        return h.hexdigest()

    def closest(self, pts, chunk_pairs: int = 2_000_000):
        from trimesh.triangles import closest_point as closest_on_triangles

        pts = np.asarray(pts, float)
        tri = self.vertices[self.faces]  # (F, 3, 3)
        n_faces = len(tri)
        # each triangle's bounding sphere brackets its distance by |p - c| -+ r: only the
        # triangles whose lower bound is below the smallest upper bound can be the closest
        centre = tri.mean(axis=1)
        radius = np.max(np.linalg.norm(tri - centre[:, None, :], axis=2), axis=1)
        q = np.empty_like(pts)
        phi = np.empty(len(pts))
        step = max(1, chunk_pairs // n_faces)
        for s in range(0, len(pts), step):
            p = pts[s : s + step]
            dc = np.linalg.norm(p[:, None, :] - centre[None, :, :], axis=2)  # (n, F)
            upper = np.min(dc + radius, axis=1)
            pi, ti = np.nonzero(dc - radius <= upper[:, None])
            cand = closest_on_triangles(tri[ti], p[pi])
            d2 = np.sum((cand - p[pi]) ** 2, axis=1)
            order = np.lexsort((d2, pi))  # by point, nearest first
            first = order[np.r_[True, pi[order][1:] != pi[order][:-1]]]
            k = ti[first]
            q[s : s + step] = cand[first]
            dist = np.sqrt(d2[first])
            if self.closed:
                inside = np.abs(self.winding_number(p)) > 0.5
            else:
                # open surface: the side of the nearest face (+ on its normal's side), as
                # Polyline does; only interpolation uses it
                tk = tri[k]
                normal = np.cross(tk[:, 1] - tk[:, 0], tk[:, 2] - tk[:, 0])
                inside = np.einsum("ij,ij->i", p - q[s : s + step], normal) < 0.0
            phi[s : s + step] = np.where(inside, -dist, dist)
        return q, phi

    def winding_number(self, pts, chunk_pairs: int = 250_000) -> np.ndarray:
        """Generalised winding number at each point: the solid angle of all triangles
        over 4 pi (Van Oosterom & Strackee), +-1 inside a watertight mesh, 0 outside."""
        pts = np.asarray(pts, float)
        tri = self.vertices[self.faces]
        w = np.zeros(len(pts))
        step = max(1, chunk_pairs // len(tri))
        for s in range(0, len(pts), step):
            rel = tri[None, :, :, :] - pts[s : s + step, None, None, :]  # (n, F, 3 corners, 3)
            a, b, c = rel[:, :, 0], rel[:, :, 1], rel[:, :, 2]
            la, lb, lc = (np.linalg.norm(x, axis=2) for x in (a, b, c))
            det = np.sum(a * np.cross(b, c), axis=2)
            den = la * lb * lc + np.sum(a * b, axis=2) * lc + np.sum(b * c, axis=2) * la + np.sum(c * a, axis=2) * lb
            w[s : s + step] = np.sum(2.0 * np.arctan2(det, den), axis=1)
        return w / (4.0 * np.pi)
