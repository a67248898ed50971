"""Wall meshes on the host: loading (STL / OBJ / PLY), repair, z = 0 sections, primitives.

Everything here is numpy + trimesh and runs before Taichi is involved.  Lengths are in
metres, angles in degrees.  Errors about a file are :class:`MeshError`, whose message
names the file, says what is wrong and what is expected.
"""

from __future__ import annotations

import os

import numpy as np
import trimesh

from ..errors import MeshError  # also its old import path

SUFFIXES = (".stl", ".obj", ".ply")


def euler_matrix(rotate_deg) -> np.ndarray:
    """(3, 3) rotation for intrinsic x-y-z Euler angles [deg]: ``R = Rx(a) @ Ry(b) @ Rz(c)``,
    applied to column vectors (``x' = R @ x``): rotate about x, then about the new y,
    then about the newest z."""
    a, b, c = np.radians(np.asarray(rotate_deg, float).reshape(3))
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ca, -sa], [0.0, sa, ca]])
    ry = np.array([[cb, 0.0, sb], [0.0, 1.0, 0.0], [-sb, 0.0, cb]])
    rz = np.array([[cc, -sc, 0.0], [sc, cc, 0.0], [0.0, 0.0, 1.0]])
    return rx @ ry @ rz


def load_mesh(path, scale=1.0, rotate=(0.0, 0.0, 0.0), translate=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Read an STL, OBJ or PLY file as one triangle mesh and place it in the case frame.

    Duplicate vertices are merged (STL stores each triangle's corners separately); the
    geometries of a multi-object file are concatenated.  Transform order: scale about
    the origin (a number > 0), then rotate about the origin (:func:`euler_matrix`,
    degrees), then translate [m]."""
    name = os.fspath(path)
    if not os.path.isfile(name):
        raise MeshError(f"{name}: no such file; expected a wall mesh file (STL, OBJ or PLY)")
    suffix = os.path.splitext(name)[1].lower()
    if suffix not in SUFFIXES:
        raise MeshError(f"{name}: unsupported mesh format {suffix or '(no suffix)'!r}; expected .stl, .obj or .ply")
    try:
        scale = float(scale)
    except (TypeError, ValueError):
        raise MeshError(f"{name}: scale must be a number > 0, got {scale!r}") from None
    if not (np.isfinite(scale) and scale > 0.0):
        raise MeshError(f"{name}: scale must be a number > 0, got {scale}")
    rotate = np.asarray(rotate, float).reshape(-1)
    translate = np.asarray(translate, float).reshape(-1)
    if rotate.shape != (3,) or translate.shape != (3,) or not np.all(np.isfinite(np.r_[rotate, translate])):
        raise MeshError(f"{name}: rotate [deg] and translate [m] must be 3 finite numbers each")

    try:
        # process=False first so non-finite vertices can be reported (processing drops them)
        mesh = trimesh.load(name, file_type=suffix[1:], force="mesh", process=False)
    except Exception as exc:  # trimesh raises a zoo of types for bad files
        raise MeshError(f"{name}: cannot read the file as {suffix[1:].upper()} ({exc}); "
                        "expected a valid triangle mesh") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"{name}: the file holds no triangles; expected a triangle mesh")
    if not np.all(np.isfinite(mesh.vertices)):
        raise MeshError(f"{name}: the mesh has non-finite vertex coordinates (NaN or inf); expected finite coordinates")
    if not mesh.area > 0.0:
        raise MeshError(f"{name}: all {len(mesh.faces)} triangles have zero area; expected a surface")
    mesh.process(validate=False)  # merge duplicate vertices, as process=True would

    transform = np.eye(4)
    transform[:3, :3] = euler_matrix(rotate) * scale
    transform[:3, 3] = translate
    mesh.apply_transform(transform)  # det > 0: the winding is kept
    return mesh


def is_watertight(mesh) -> bool:
    """True when every edge is shared by exactly two faces (a closed surface)."""
    return len(mesh.faces) > 0 and bool(mesh.is_watertight)


def _edge_defects(mesh) -> tuple[int, int]:
    """(boundary edges used by one face, non-manifold edges used by more than two)."""
    _, counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    return int(np.sum(counts == 1)), int(np.sum(counts > 2))


def prepare(mesh, path, want_closed: bool) -> tuple[trimesh.Trimesh, list[str]]:
    """Make a loaded mesh fit for its wall; returns (mesh, messages for the user).

    ``want_closed``: the case declares the wall a solid (fluid inside or outside), which
    needs a watertight mesh.  A mesh that is not is repaired (merge vertices, drop
    degenerate and duplicate faces, fill triangle / quad holes, fix the winding); if it
    then is watertight it is returned with a message, else :class:`MeshError`.  A closed
    mesh is also made consistently wound with outward normals (volume > 0).  For an open
    surface (``want_closed`` False) the mesh is returned as is.  The input is not modified."""
    name = os.fspath(path)
    if not want_closed:
        return mesh, []
    mesh = mesh.copy()
    messages = []
    if not is_watertight(mesh):
        faces_before = len(mesh.faces)
        boundary, nonmanifold = _edge_defects(mesh)
        mesh.merge_vertices()
        mesh.update_faces(mesh.nondegenerate_faces())
        mesh.update_faces(mesh.unique_faces())
        mesh.remove_unreferenced_vertices()
        trimesh.repair.fill_holes(mesh)  # only single-triangle and quad holes
        trimesh.repair.fix_normals(mesh)
        if not is_watertight(mesh):
            boundary, nonmanifold = _edge_defects(mesh)
            extra = f", {nonmanifold} edges shared by more than two faces" if nonmanifold else ""
            raise MeshError(
                f"{name}: the mesh is not watertight ({boundary} boundary edges{extra}) and the automatic "
                "repair (merge vertices, remove degenerate/duplicate faces, fill small holes) did not close it; "
                "a solid wall needs a closed surface: declare fluid_side = 'both' for an open surface or "
                "repair the mesh")
        messages.append(
            f"{name}: the mesh was not watertight ({boundary} boundary edges"
            f"{f', {nonmanifold} non-manifold edges' if nonmanifold else ''}); repaired by merging vertices, "
            f"removing degenerate/duplicate faces, filling holes and fixing the winding: "
            f"{faces_before} faces before, {len(mesh.faces)} after")
    else:
        volume_before = mesh.volume
        trimesh.repair.fix_normals(mesh)  # consistent winding, then outward
        if volume_before < 0.0 < mesh.volume:
            messages.append(f"{name}: the faces were wound inwards (volume {volume_before:.6g} m^3); flipped outwards")
    if not mesh.volume > 0.0:
        raise MeshError(f"{name}: the closed mesh encloses no volume ({mesh.volume:.6g} m^3); expected a solid")
    return mesh, messages


def _clean_chain(pts: np.ndarray, closed: bool, tol: float) -> np.ndarray:
    """Drop consecutive duplicate points and points lying on the segment between their
    neighbours (within ``tol`` [m]); a closed chain has no repeated end point."""
    step = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pts = pts[np.r_[True, step > tol]]
    if closed and len(pts) > 1 and np.linalg.norm(pts[-1] - pts[0]) <= tol:
        pts = pts[:-1]
    if len(pts) < 3:
        return pts

    def on_segment(a, b, c):  # b on the segment a-c, within tol
        ac = c - a
        lac2 = ac @ ac
        cross = abs(ac[0] * (b[1] - a[1]) - ac[1] * (b[0] - a[0]))
        return cross * cross <= tol * tol * lac2 and 0.0 <= (b - a) @ ac <= lac2

    if closed:
        # start at a corner, so the loop can be walked as an open chain back to it
        n = len(pts)
        corners = [i for i in range(n) if not on_segment(pts[i - 1], pts[i], pts[(i + 1) % n])]
        if len(corners) < 3:
            return pts[corners]  # a degenerate (flat) loop, dropped by the caller
        pts = np.vstack([np.roll(pts, -corners[0], axis=0), pts[corners[0]]])
    keep = [pts[0]]
    for i in range(1, len(pts) - 1):  # greedy: test against the last point kept
        if not on_segment(keep[-1], pts[i], pts[i + 1]):
            keep.append(pts[i])
    if not closed:
        keep.append(pts[-1])
    return np.array(keep)


def _join_open(chains: list[np.ndarray], tol: float) -> list[tuple[np.ndarray, bool]]:
    """Join open chains that share end points (a traversal may split one); a chain
    whose two ends meet becomes closed."""
    chains = [c for c in chains]
    out = []
    while chains:
        cur = chains.pop()
        grown = True
        while grown:
            grown = False
            for j, other in enumerate(chains):
                if np.linalg.norm(cur[-1] - other[0]) <= tol:
                    cur = np.vstack([cur, other[1:]])
                elif np.linalg.norm(cur[-1] - other[-1]) <= tol:
                    cur = np.vstack([cur, other[::-1][1:]])
                elif np.linalg.norm(cur[0] - other[-1]) <= tol:
                    cur = np.vstack([other, cur[1:]])
                elif np.linalg.norm(cur[0] - other[0]) <= tol:
                    cur = np.vstack([other[::-1], cur[1:]])
                else:
                    continue
                chains.pop(j)
                grown = True
                break
        out.append((cur, len(cur) > 2 and np.linalg.norm(cur[-1] - cur[0]) <= tol))
    return out


def slice_z0(mesh, path) -> list[tuple[np.ndarray, bool]]:
    """Section of a 3D mesh with the plane z = 0, for 2D cases.

    Returns (points (K, 2) float64 [m], closed) chains: closed loops where a solid is cut
    (counter-clockwise, without repeating the first point), open chains where an open
    surface is.  Duplicate and collinear points are merged.  The plane should not
    contain faces of the mesh (a coplanar face has no well-defined section)."""
    name = os.fspath(path)
    section = mesh.section(plane_origin=[0.0, 0.0, 0.0], plane_normal=[0.0, 0.0, 1.0])
    if section is None or len(section.entities) == 0:
        lo, hi = mesh.bounds
        raise MeshError(f"{name}: the plane z = 0 does not cut the mesh (z from {lo[2]:.6g} to {hi[2]:.6g} m); "
                        "a 2D case needs a mesh crossing z = 0")
    scale = float(np.linalg.norm(mesh.extents)) or 1.0
    tol = 1e-9 * scale  # well below any real feature, above round-off of the section
    closed_loops, open_chains = [], []
    for entity in section.entities:
        # entity.discrete, not section.discrete: the latter lists closed paths only
        pts = np.asarray(entity.discrete(section.vertices), float)[:, :2]
        (closed_loops if entity.closed else open_chains).append(pts)
    chains = [(p, True) for p in closed_loops] + _join_open(open_chains, tol)

    result = []
    for pts, closed in chains:
        pts = _clean_chain(pts, closed, tol)
        if len(pts) < (3 if closed else 2):
            continue  # the plane only touches an edge or a vertex
        if closed:
            x, y = pts[:, 0], pts[:, 1]
            if np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y) < 0.0:
                pts = pts[::-1]  # counter-clockwise
        result.append((np.ascontiguousarray(pts, dtype=np.float64), bool(closed)))
    if not result:
        raise MeshError(f"{name}: the plane z = 0 only touches the mesh at edges or vertices; "
                        "a 2D case needs a mesh crossing z = 0")
    return result


def primitive_mesh(kind: str, **params) -> trimesh.Trimesh:
    """Triangle mesh of a wall primitive, for display and per-face wall loads (3D, [m]).

    - ``"box"``: ``min``, ``max`` corners
    - ``"sphere"``: ``center``, ``radius`` (icosphere, 3 subdivisions: 1280 faces)
    - ``"cylinder"``: ``center`` (axis midpoint), ``axis``, ``radius``, ``length`` (64 sections)
    - ``"plane"``: ``point``, ``normal``, ``lo``, ``hi``: a square patch of the plane,
      normal along ``normal``, covering every point of the box lo..hi projected on it
    """
    if kind == "box":
        lo, hi = np.asarray(params["min"], float), np.asarray(params["max"], float)
        return trimesh.creation.box(bounds=np.array([lo, hi]))
    if kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=3, radius=float(params["radius"]))
        return mesh.apply_translation(np.asarray(params["center"], float))
    if kind == "cylinder":
        axis = np.asarray(params["axis"], float)
        axis = axis / np.linalg.norm(axis)
        transform = trimesh.geometry.align_vectors([0.0, 0.0, 1.0], axis)
        transform[:3, 3] = np.asarray(params["center"], float)
        return trimesh.creation.cylinder(radius=float(params["radius"]), height=float(params["length"]),
                                         sections=64, transform=transform)
    if kind == "plane":
        n = np.asarray(params["normal"], float)
        n = n / np.linalg.norm(n)
        lo, hi = np.asarray(params["lo"], float), np.asarray(params["hi"], float)
        c = 0.5 * (lo + hi)
        c = c - ((c - np.asarray(params["point"], float)) @ n) * n  # box centre projected on the plane
        half = 0.5 * np.linalg.norm(hi - lo)  # a projected box point is within this of c
        e = np.zeros(3)
        e[np.argmin(np.abs(n))] = 1.0
        u = np.cross(n, e)
        u /= np.linalg.norm(u)
        v = np.cross(n, u)  # (u, v, n) right-handed: counter-clockwise faces point along n
        corners = c + half * np.array([-u - v, u - v, u + v, -u + v])
        return trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]], process=False)
    raise ValueError(f"unknown primitive {kind!r}; expected 'box', 'sphere', 'cylinder' or 'plane'")
