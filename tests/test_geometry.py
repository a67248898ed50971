"""Wall geometry on the host: exact primitives (Sphere, Cylinder, TriangleMesh) and the
mesh pipeline of taichi_sph.walls.mesh (load, repair, z = 0 section, primitive meshes).

Pure numpy / scipy / trimesh: no Taichi.  Measured values are noted next to each tolerance.
"""

import subprocess
import sys

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from taichi_sph.walls.geometry import Box, Cylinder, Sphere, TriangleMesh
from taichi_sph.walls.mesh import (MeshError, euler_matrix, is_watertight, load_mesh, prepare,
                                   primitive_mesh, slice_z0)

EXACT = 1e-12  # [m] round-off on O(1) m coordinates


def _check_against_cloud(pts, q, phi, cloud, cover):
    """closest() vs brute force over a dense surface cloud whose covering radius is
    ``cover`` [m]: no cloud point is nearer than |phi| (the answer is the minimum), and
    the nearest cloud point is at most ``cover`` farther; returns the largest gap."""
    assert np.allclose(np.linalg.norm(pts - q, axis=1), np.abs(phi), rtol=0, atol=EXACT)
    d_cloud, _ = cKDTree(cloud).query(pts)
    assert np.all(np.abs(phi) <= d_cloud + EXACT)
    gap = np.max(d_cloud - np.abs(phi))
    assert gap <= cover
    return gap


# ---------------------------------------------------------------- Sphere


def test_sphere_3d_exact_and_brute_force():
    rng = np.random.default_rng(1)
    c, r = np.array([0.1, -0.2, 0.3]), 0.4
    s = Sphere(c, r)
    pts = c + rng.uniform(-1.0, 1.0, (3000, 3))
    pts = np.vstack([pts, c, c + [r, 0, 0], c - [0, 0, r]])  # centre and surface points
    q, phi = s.closest(pts)
    assert np.allclose(np.linalg.norm(q - c, axis=1), r, rtol=0, atol=EXACT)
    dist_c = np.linalg.norm(pts - c, axis=1)
    assert np.allclose(phi, dist_c - r, rtol=0, atol=EXACT)
    off = np.abs(dist_c - r) > EXACT
    assert np.array_equal(phi[off] < 0, dist_c[off] < r)
    assert np.allclose(q[3000], c + [r, 0, 0], atol=EXACT) and phi[3000] == -r  # centre: +x
    # Fibonacci sphere of 200 000 points: spacing sqrt(4 pi r^2 / M) = 3.2e-3 m
    m = 200_000
    k = np.arange(m) + 0.5
    z = 1 - 2 * k / m
    th = np.pi * (1 + 5**0.5) * k
    cloud = c + r * np.c_[np.sqrt(1 - z**2) * np.cos(th), np.sqrt(1 - z**2) * np.sin(th), z]
    gap = _check_against_cloud(pts, q, phi, cloud, cover=np.sqrt(4 * np.pi * r**2 / m))
    assert gap < 1.6e-3  # measured 1.26e-3 m
    assert np.allclose(s.bounds(), [c - r, c + r])


def test_sphere_2d_exact_and_brute_force():
    rng = np.random.default_rng(2)
    c, r = np.array([0.3, 0.2]), 0.25
    s = Sphere(c, r)
    pts = np.vstack([c + rng.uniform(-0.8, 0.8, (3000, 2)), c])
    q, phi = s.closest(pts)
    assert np.allclose(np.linalg.norm(q - c, axis=1), r, rtol=0, atol=EXACT)
    dist_c = np.linalg.norm(pts - c, axis=1)
    assert np.array_equal(phi < 0, dist_c < r)
    assert np.allclose(q[-1], c + [r, 0], atol=EXACT)
    m = 100_000  # chord 1.6e-5 m: covering radius half of it
    t = 2 * np.pi * np.arange(m) / m
    cloud = c + r * np.c_[np.cos(t), np.sin(t)]
    gap = _check_against_cloud(pts, q, phi, cloud, cover=np.pi * r / m)
    # off the surface the gap is second order in the spacing: measured 1.3e-7 m
    assert gap < 5e-7


# ---------------------------------------------------------------- Cylinder

CYL = dict(center=np.array([0.2, -0.1, 0.05]), axis=np.array([1.0, 2.0, 2.0]), radius=0.3, length=0.8)


def _cyl_frame(cyl):
    a = cyl.axis
    u = np.cross(a, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    return a, u, np.cross(a, u)


def _cyl_local(cyl, p):
    """(radial distance, axial coordinate) [m] of points p."""
    d = p - cyl.center
    h = d @ cyl.axis
    return np.linalg.norm(d - h[:, None] * cyl.axis, axis=1), h


def test_cylinder_exact_and_brute_force():
    rng = np.random.default_rng(3)
    cyl = Cylinder(**CYL)
    r, half = cyl.radius, cyl.length / 2
    a, u, v = _cyl_frame(cyl)
    assert np.allclose(cyl.axis, [1 / 3, 2 / 3, 2 / 3], atol=EXACT)

    def at(h, rho, ang):  # points from local cylindrical coordinates
        ang = np.asarray(ang)
        return (cyl.center + np.asarray(h)[..., None] * a
                + np.asarray(rho)[..., None] * (np.cos(ang)[..., None] * u + np.sin(ang)[..., None] * v))

    n = 1000
    ang = rng.uniform(0, 2 * np.pi, n)
    pts = np.vstack([
        cyl.center + rng.uniform(-0.9, 0.9, (3000, 3)),             # everywhere
        at(rng.uniform(-1, 1, n) * half, rng.uniform(0, r, n), ang),  # inside
        at(half + rng.uniform(0, 0.2, n), r + rng.uniform(0, 0.2, n), ang),  # beyond a rim
        at(rng.choice([-half, half], n), rng.uniform(0, r, n), ang),  # on the caps
        at(rng.choice([-half, half], n), np.full(n, r), ang),         # on the rims
        at(rng.uniform(-1.5, 1.5, n) * half, np.zeros(n), ang),       # on the axis
        cyl.center,
    ])
    q, phi = cyl.closest(pts)

    # closest points lie on the side or on a cap
    rho_q, h_q = _cyl_local(cyl, q)
    on_side = (np.abs(rho_q - r) < EXACT) & (np.abs(h_q) <= half + EXACT)
    on_cap = (np.abs(np.abs(h_q) - half) < EXACT) & (rho_q <= r + EXACT)
    assert np.all(on_side | on_cap)
    # sign against the analytic solid
    rho, h = _cyl_local(cyl, pts)
    inside = (rho < r) & (np.abs(h) < half)
    off = np.abs(phi) > EXACT
    assert np.array_equal(phi[off] < 0, inside[off])
    assert np.all(np.abs(phi[3000 + 3 * n: 3000 + 4 * n]) < EXACT)  # surface points: phi = 0
    assert phi[-1] == pytest.approx(-min(r, half), abs=EXACT)
    # a hand case beyond the rim: 0.3 m past the cap, 0.4 m outside the side -> 0.5 m
    p = at(np.array([half + 0.3]), np.array([r + 0.4]), np.array([1.0]))
    qp, phip = cyl.closest(p)
    assert phip[0] == pytest.approx(0.5, abs=EXACT)
    assert np.allclose(qp, at(np.array([half]), np.array([r]), np.array([1.0])), atol=EXACT)

    # dense cloud: side grid and polar cap grids, spacing ~2 mm
    ds = 2e-3
    nt = int(np.ceil(2 * np.pi * r / ds))
    t = 2 * np.pi * np.arange(nt) / nt
    hh = np.linspace(-half, half, int(np.ceil(2 * half / ds)) + 1)
    side = at(*np.meshgrid(hh, r, t, indexing="ij"))
    caps = []
    for rho_j in np.linspace(0, r, int(np.ceil(r / ds)) + 1):
        m = max(1, int(np.ceil(2 * np.pi * rho_j / ds)))
        tj = 2 * np.pi * np.arange(m) / m
        caps += [at(np.full(m, -half), np.full(m, rho_j), tj), at(np.full(m, half), np.full(m, rho_j), tj)]
    cloud = np.vstack([side.reshape(-1, 3)] + caps)  # 5.2e5 points
    gap = _check_against_cloud(pts, q, phi, cloud, cover=ds)
    assert gap < 1.5e-3  # measured 1.35e-3 m (grid covering radius ~ ds / sqrt 2 = 1.4e-3 m)


def test_cylinder_bounds_match_its_mesh():
    cyl = Cylinder(**CYL)
    mesh = primitive_mesh("cylinder", **CYL)
    lo, hi = cyl.bounds()
    # the 64-gon rim is inside the circle: bounds agree to R (1 - cos(pi/64)) = 3.6e-4 m (measured 8.3e-5)
    assert np.allclose(mesh.bounds, [lo, hi], rtol=0, atol=4e-4)
    assert np.all(mesh.vertices >= lo - EXACT) and np.all(mesh.vertices <= hi + EXACT)
    rho, h = _cyl_local(cyl, mesh.vertices)
    assert np.all(rho <= cyl.radius + EXACT) and np.all(np.abs(h) <= cyl.length / 2 + EXACT)


def test_bad_primitive_parameters():
    with pytest.raises(ValueError):
        Sphere([0, 0], 0.0)
    with pytest.raises(ValueError):
        Cylinder([0, 0, 0], [0, 0, 0], 1.0, 1.0)
    with pytest.raises(ValueError):
        Cylinder([0, 0], [0, 1], 1.0, 1.0)


# ---------------------------------------------------------------- TriangleMesh


def test_triangle_mesh_matches_box():
    rng = np.random.default_rng(4)
    lo, hi = np.array([-0.3, -0.2, -0.1]), np.array([0.5, 0.4, 0.7])
    tm = TriangleMesh.from_trimesh(primitive_mesh("box", min=lo, max=hi))
    assert tm.closed and tm.vertices.dtype == np.float64 and tm.faces.dtype == np.int64
    pts = rng.uniform(lo - 0.5, hi + 0.5, (2000, 3))
    q, phi = tm.closest(pts)
    qb, phib = Box(lo, hi).closest(pts)
    assert np.max(np.abs(q - qb)) < 1e-9  # measured 1.7e-16 m
    assert np.max(np.abs(phi - phib)) < 1e-9  # measured 1.1e-16 m
    assert np.allclose(tm.bounds(), [lo, hi], atol=EXACT)
    # an inwards-wound copy has the same sign (|winding number| is used)
    inv = TriangleMesh(tm.vertices, tm.faces[:, ::-1], closed=True)
    assert np.max(np.abs(inv.closest(pts)[1] - phib)) < 1e-9


def test_triangle_mesh_open_and_hash():
    plate = TriangleMesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]], closed=False)
    q, phi = plate.closest(np.array([[0.5, 0.5, 0.2], [0.5, 0.5, -0.3], [2.0, 0.5, 0.0]]))
    assert np.allclose(phi, [0.2, -0.3, 1.0], atol=EXACT)  # signed by the face normal (+z)
    assert np.allclose(q, [[0.5, 0.5, 0], [0.5, 0.5, 0], [1, 0.5, 0]], atol=EXACT)

    h = plate.content_hash()
    assert len(h) == 64 and int(h, 16) >= 0
    assert TriangleMesh(plate.vertices.copy(), plate.faces.copy(), False).content_hash() == h
    assert TriangleMesh(plate.vertices, plate.faces, True).content_hash() != h
    moved = plate.vertices.copy()
    moved[0, 0] += 1e-12
    assert TriangleMesh(moved, plate.faces, False).content_hash() != h


# ---------------------------------------------------------------- euler_matrix


def test_euler_matrix():
    rng = np.random.default_rng(5)
    for ang in rng.uniform(-360, 360, (20, 3)):
        r = euler_matrix(ang)
        assert np.allclose(r.T @ r, np.eye(3), atol=1e-14)
        assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-14)
        # scipy's upper-case sequence is intrinsic
        assert np.allclose(r, Rotation.from_euler("XYZ", ang, degrees=True).as_matrix(), atol=1e-14)
    x, y, z = np.eye(3)
    assert np.allclose(euler_matrix([90, 0, 0]) @ y, z, atol=1e-15)
    assert np.allclose(euler_matrix([0, 90, 0]) @ z, x, atol=1e-15)
    assert np.allclose(euler_matrix([0, 0, 90]) @ x, y, atol=1e-15)
    # composed: intrinsic Rx(90) Ry(90) takes x to y; extrinsic (Ry(90) Rx(90)) would give -z
    assert np.allclose(euler_matrix([90, 90, 0]) @ x, y, atol=1e-15)
    assert np.allclose(Rotation.from_euler("xyz", [90, 90, 0], degrees=True).as_matrix() @ x, -z, atol=1e-15)


# ---------------------------------------------------------------- load_mesh


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply"])
def test_load_mesh_transforms(tmp_path, suffix):
    path = tmp_path / f"box.{suffix}"
    trimesh.creation.box(extents=[1.0, 2.0, 3.0]).export(path)
    m = load_mesh(path, scale=2.0, rotate=[0, 0, 90], translate=[1.0, 2.0, 3.0])
    # scaled to 2 x 4 x 6 about the origin, z-rotated by 90 deg (x -> y), then moved by (1, 2, 3)
    assert np.allclose(m.bounds, [[-1.0, 1.0, 0.0], [3.0, 3.0, 6.0]], rtol=0, atol=1e-9)
    assert m.volume == pytest.approx(48.0, rel=1e-12)
    assert len(m.vertices) == 8  # STL's 36 corners merged
    assert is_watertight(m)


def test_load_mesh_scene_is_concatenated(tmp_path):
    path = tmp_path / "two.obj"
    trimesh.Scene([trimesh.creation.box(), trimesh.creation.box().apply_translation([3, 0, 0])]).export(path)
    m = load_mesh(path, scale=0.5)
    assert len(m.faces) == 24
    assert m.volume == pytest.approx(2 * 0.125, rel=1e-9)
    assert np.allclose(m.bounds, [[-0.25, -0.25, -0.25], [1.75, 0.25, 0.25]], atol=1e-9)


@pytest.mark.parametrize("name, content, what", [
    ("missing.stl", None, "no such file"),
    ("garbage.stl", b"this is not a mesh\x00\x01\x02" * 5, "no triangles"),
    ("empty.stl", b"", "no triangles"),
    ("empty.obj", b"", "no triangles"),
    ("empty.ply", b"", "cannot read"),
    ("points.obj", b"v 0 0 0\nv 1 0 0\n", "no triangles"),
    ("nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "non-finite"),
    ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "zero area"),
    ("mesh.step", b"solid", "unsupported"),
])
def test_load_mesh_errors(tmp_path, name, content, what):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(MeshError, match=what) as err:
        load_mesh(path)
    assert str(path) in str(err.value)


def test_load_mesh_bad_scale(tmp_path):
    path = tmp_path / "b.stl"
    trimesh.creation.box().export(path)
    for bad in (0.0, -1.0, "big"):
        with pytest.raises(MeshError, match="scale"):
            load_mesh(path, scale=bad)


# ---------------------------------------------------------------- prepare


def test_prepare_fills_a_missing_face():
    box = trimesh.creation.box()
    holed = trimesh.Trimesh(box.vertices, box.faces[2:], process=False)  # one side (2 triangles) gone
    assert not is_watertight(holed)
    fixed, msgs = prepare(holed, "holed.stl", want_closed=True)
    assert is_watertight(fixed) and len(fixed.faces) == 12
    assert fixed.volume == pytest.approx(1.0, abs=1e-12)
    assert len(msgs) == 1 and "holed.stl" in msgs[0] and "repaired" in msgs[0]
    assert "4 boundary edges" in msgs[0] and "10 faces before, 12 after" in msgs[0]
    assert len(holed.faces) == 10  # the input is left alone


def test_prepare_open_plate_as_solid_fails():
    plate = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], [[0, 1, 2], [0, 2, 3]])
    with pytest.raises(MeshError, match="not watertight") as err:
        prepare(plate, "plate.stl", want_closed=True)
    assert "plate.stl" in str(err.value) and "(4 boundary edges" in str(err.value)
    assert "fluid_side = 'both'" in str(err.value)
    same, msgs = prepare(plate, "plate.stl", want_closed=False)
    assert same is plate and msgs == []


def test_prepare_flips_inverted_winding():
    box = trimesh.creation.box(extents=[1.0, 2.0, 0.5])
    inv = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    assert inv.volume == pytest.approx(-1.0, rel=1e-12)
    fixed, msgs = prepare(inv, "inv.obj", want_closed=True)
    assert fixed.volume == pytest.approx(1.0, rel=1e-12)
    assert len(msgs) == 1 and "inv.obj" in msgs[0] and "flipped" in msgs[0]
    ok, msgs = prepare(box, "box.obj", want_closed=True)
    assert ok.volume == pytest.approx(1.0, rel=1e-12) and msgs == []


# ---------------------------------------------------------------- slice_z0


def _area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - np.roll(x, -1) @ y)


def _perimeter(p, closed=True):
    q = np.vstack([p, p[:1]]) if closed else p
    return np.sum(np.linalg.norm(np.diff(q, axis=0), axis=1))


def test_slice_box():
    m = primitive_mesh("box", min=[-0.3, -0.2, -0.5], max=[0.5, 0.4, 0.7])
    (loop, closed), = slice_z0(m, "box.stl")
    assert closed and loop.dtype == np.float64 and loop.shape == (4, 2)  # collinear mid-points merged
    assert _area(loop) == pytest.approx(0.8 * 0.6, rel=1e-9)  # counter-clockwise: > 0
    assert _perimeter(loop) == pytest.approx(2 * (0.8 + 0.6), rel=1e-9)
    assert np.min(np.linalg.norm(loop - np.roll(loop, -1, axis=0), axis=1)) > 0.5  # no repeated point


def test_slice_cylinder_and_two_bodies():
    r = 0.3
    m = primitive_mesh("cylinder", center=[0.1, 0.2, 0.1], axis=[0, 0, 1], radius=r, length=1.0)
    (loop, closed), = slice_z0(m, "cyl.stl")
    assert closed and len(loop) == 64
    assert np.allclose(np.linalg.norm(loop - [0.1, 0.2], axis=1), r, atol=EXACT)
    # the inscribed 64-gon: area pi r^2 (1 - 1.6e-3), perimeter 2 pi r (1 - 4.0e-4)
    assert _area(loop) == pytest.approx(32 * r**2 * np.sin(2 * np.pi / 64), rel=1e-9)
    assert _area(loop) == pytest.approx(np.pi * r**2, rel=2e-3)  # measured 1.6e-3
    assert _perimeter(loop) == pytest.approx(2 * np.pi * r, rel=5e-4)  # measured 4.0e-4

    two = trimesh.util.concatenate([m, primitive_mesh("box", min=[1, 1, -1], max=[2, 3, 1])])
    loops = slice_z0(two, "two.stl")
    assert sorted(len(p) for p, c in loops if c) == [4, 64] and len(loops) == 2
    assert sum(_area(p) for p, _ in loops) == pytest.approx(2.0 + _area(loop), rel=1e-9)


def test_slice_open_surfaces():
    # a vertical plate from (0, 0.2) to (1, 0.7), z in [-0.5, 0.5], as a 4 x 4 grid of quads
    s, z = np.meshgrid(np.linspace(0, 1, 5), np.linspace(-0.5, 0.5, 5), indexing="ij")
    verts = np.c_[s.ravel(), 0.2 + 0.5 * s.ravel(), z.ravel()]
    idx = np.arange(25).reshape(5, 5)
    faces = np.vstack([np.c_[idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()],
                       np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]])
    plate = trimesh.Trimesh(verts, faces)
    (chain, closed), = slice_z0(plate, "plate.stl")
    assert not closed and chain.shape == (2, 2)  # its 5 collinear points merged to the ends
    ends = chain[np.argsort(chain[:, 0])]
    assert np.allclose(ends, [[0.0, 0.2], [1.0, 0.7]], rtol=0, atol=EXACT)

    # the side of a half cylinder (open): an arc of 33 points from (0, -r) to (0, r)
    c = trimesh.creation.cylinder(radius=0.3, height=1.0, sections=64)
    keep = (np.abs(c.face_normals[:, 2]) < 0.5) & (c.triangles_center[:, 0] > 0)
    (arc, closed), = slice_z0(trimesh.Trimesh(c.vertices, c.faces[keep]), "arc.stl")
    assert not closed and len(arc) == 33
    assert np.allclose(np.linalg.norm(arc, axis=1), 0.3, atol=EXACT)
    assert np.allclose(sorted(arc[[0, -1], 1]), [-0.3, 0.3], atol=EXACT)
    assert _perimeter(arc, closed=False) == pytest.approx(64 * 0.3 * np.sin(np.pi / 64), rel=1e-9)


def test_slice_misses():
    m = primitive_mesh("box", min=[0, 0, 1], max=[1, 1, 2])
    with pytest.raises(MeshError, match="does not cut") as err:
        slice_z0(m, "high.stl")
    assert "high.stl" in str(err.value)


# ---------------------------------------------------------------- primitive_mesh


def test_primitive_meshes():
    box = primitive_mesh("box", min=[0, 0, 0], max=[1, 2, 3])
    assert is_watertight(box) and box.volume == pytest.approx(6.0, rel=1e-12)

    sph = primitive_mesh("sphere", center=[1, 2, 3], radius=0.5)
    assert is_watertight(sph) and len(sph.faces) == 1280
    exact = 4 / 3 * np.pi * 0.5**3
    assert sph.volume == pytest.approx(exact, rel=1e-2)  # icosphere(3) measured -8.6e-3
    assert np.allclose(sph.center_mass, [1, 2, 3], atol=1e-12)

    cyl = primitive_mesh("cylinder", **CYL)
    assert is_watertight(cyl)
    exact = np.pi * CYL["radius"] ** 2 * CYL["length"]
    assert cyl.volume == pytest.approx(exact, rel=2e-3)  # 64-gon measured -1.6e-3
    assert cyl.volume == pytest.approx(32 * np.sin(2 * np.pi / 64) * CYL["radius"] ** 2 * CYL["length"], rel=1e-9)

    n = np.array([1.0, 1.0, 2.0]) / np.sqrt(6)
    lo, hi = np.array([0.0, 0.0, 0.0]), np.array([1.0, 2.0, 1.0])
    patch = primitive_mesh("plane", point=[0.5, 0.5, 0.5], normal=[1, 1, 2], lo=lo, hi=hi)
    assert len(patch.faces) == 2 and not is_watertight(patch)
    assert np.allclose(patch.face_normals, n, atol=1e-12)
    assert np.allclose((patch.vertices - [0.5, 0.5, 0.5]) @ n, 0.0, atol=1e-12)
    # every box corner projected on the plane lies within the square
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    o = patch.vertices[0]
    eu, ev = patch.vertices[1] - o, patch.vertices[3] - o
    st = np.c_[(corners - o) @ eu / (eu @ eu), (corners - o) @ ev / (ev @ ev)]
    assert np.all((st >= 0) & (st <= 1))

    with pytest.raises(ValueError, match="unknown primitive"):
        primitive_mesh("torus")


def test_no_taichi_import():
    code = ("import sys, taichi_sph.walls.geometry, taichi_sph.walls.mesh; "
            "sys.exit('taichi' in sys.modules)")
    assert subprocess.run([sys.executable, "-c", code], timeout=60).returncode == 0
