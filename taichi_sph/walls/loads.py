"""Contact loads mapped onto a wall's faces (host side, for the wall-load files).

Each element-wall contact (point on the surface, normal towards the fluid, force on the
wall) is given to the face nearest its contact point: triangles in 3D, segments of the
outline in 2D (per metre of depth).  Per face: ``force`` [N] (2D: N/m), ``pressure``
[Pa] = -(force . n) / area (a push on the wall is positive), ``shear`` [Pa] = the
tangential part of force / area, and the number of ``contacts``.
"""

from __future__ import annotations

import numpy as np

CANDIDATE_FACES = 16  # nearest centroids checked exactly for the closest triangle
CHUNK = 4096  # contacts per block in the brute-force 2D search
LARGE_FACTOR = 4.0  # a triangle over 4x the median size is tested against every contact
MAX_LARGE = 256  # at most this many such triangles (the largest); the rest are searched by ball


def _nearest_segment(pts2, a, b):
    best = np.zeros(len(pts2), np.int64)
    for s in range(0, len(pts2), CHUNK):
        p = pts2[s:s + CHUNK, None, :]
        e = b - a
        t = np.clip(np.sum((p - a) * e, axis=2) / np.maximum(np.sum(e * e, axis=1), 1e-300), 0.0, 1.0)
        q = a + t[..., None] * e
        best[s:s + CHUNK] = np.argmin(np.sum((p - q) ** 2, axis=2), axis=1)
    return best


def _nearest_triangle(pts, vertices, faces):
    """Index of the triangle nearest each point: the nearest centroids' triangles tested
    exactly, then every triangle whose centroid ball could still hold a nearer point."""
    from scipy.spatial import cKDTree
    from trimesh.triangles import closest_point

    tri = vertices[faces]
    centroid = tri.mean(axis=1)
    radius = np.max(np.linalg.norm(tri - centroid[:, None, :], axis=2), axis=1)  # per triangle
    # large triangles (CAD meshes mix them with tiny ones) are tested against every point;
    # the ball search below then only needs the small ones' radius
    large = np.nonzero(radius > LARGE_FACTOR * np.median(radius))[0]
    if len(large) > MAX_LARGE:
        large = large[np.argsort(radius[large])[-MAX_LARGE:]]
    small = np.setdiff1d(np.arange(len(faces)), large)
    best = np.zeros(len(pts), np.int64)
    best_d2 = np.full(len(pts), np.inf)

    def consider(cands, which):  # cands (M,) triangle ids for the points `which`
        q = closest_point(tri[cands], pts[which])
        d2 = np.sum((pts[which] - q) ** 2, axis=1)
        better = d2 < best_d2[which]
        best[which[better]] = cands[better]
        best_d2[which[better]] = d2[better]

    every = np.arange(len(pts))
    for t in large:
        consider(np.full(len(pts), t), every)
    if len(small):
        tree = cKDTree(centroid[small])
        k = min(CANDIDATE_FACES, len(small))
        dk, cand = tree.query(pts, k=k)
        dk = np.asarray(dk).reshape(len(pts), k)
        cand = small[np.asarray(cand).reshape(len(pts), k)]
        for j in range(k):
            consider(cand[:, j], every)
        # a nearer small triangle has its centroid within (best distance + its radius)
        reach = np.max(radius[small])
        for i in (np.nonzero(dk[:, -1] < np.sqrt(best_d2) + reach)[0] if k < len(small) else []):
            near = small[np.asarray(tree.query_ball_point(pts[i], np.sqrt(best_d2[i]) + reach), np.int64)]
            if len(near):
                q = closest_point(tri[near], np.repeat(pts[i][None], len(near), axis=0))
                d2 = np.sum((pts[i] - q) ** 2, axis=1)
                if d2.min() < best_d2[i]:
                    best[i], best_d2[i] = near[np.argmin(d2)], d2.min()
    return best


def face_loads(points, cells, contact_points, normals, forces) -> dict:
    """Per-face loads of contacts (arrays (M, D)) on the surface points (P, D) / cells (F, 2|3)."""
    points = np.asarray(points, float)
    cells = np.asarray(cells, np.int64)
    normals = np.asarray(normals, float)
    forces = np.asarray(forces, float)
    dim = points.shape[1]
    n_faces = len(cells)
    force = np.zeros((n_faces, dim))
    normal_push = np.zeros(n_faces)
    count = np.zeros(n_faces, np.int32)
    if cells.shape[1] == 2:
        a, b = points[cells[:, 0]], points[cells[:, 1]]
        area = np.linalg.norm(b - a, axis=1)
    else:
        tri = points[cells]
        area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    if len(contact_points):
        if cells.shape[1] == 2:
            face = _nearest_segment(np.asarray(contact_points, float), a, b)
        else:
            face = _nearest_triangle(np.asarray(contact_points, float), points, cells)
        np.add.at(force, face, forces)
        np.add.at(normal_push, face, -np.sum(forces * normals, axis=1))
        tangential = forces - np.sum(forces * normals, axis=1)[:, None] * normals
        shear = np.zeros((n_faces, dim))
        np.add.at(shear, face, tangential)
        np.add.at(count, face, 1)
    else:
        shear = np.zeros((n_faces, dim))
    safe = np.maximum(area, 1e-300)
    return {"pressure": normal_push / safe, "shear": shear / safe[:, None], "force": force, "contacts": count}
