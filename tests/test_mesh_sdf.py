"""Narrow-band mesh distance grid (taichi_sph/walls/mesh_sdf.py) against independent references.

References: a brute-force closest point over all triangles in numpy (plane projection
when it falls inside the triangle, else the nearest of the three edges: a different
method from the kernels' Ericson regions), analytic distances of boxes and plates; for
the sign the half-space test of convex meshes, cell occupancy and winding numbers.
Tolerances are in metres; the measured values (Taichi 1.7.4 CPU, numpy 2; printed with
``pytest -s``) are in the docstrings.
"""

import numpy as np
import pytest
import trimesh

from taichi_sph import backend
from taichi_sph.walls.mesh_sdf import mesh_distance_grid

DIST_TOL = 1e-5  # [m] |phi| and closest point vs brute force (voxel 0.01 m: 1e-3 voxel)


@pytest.fixture(scope="module", autouse=True)
def taichi_cpu():
    if not backend.is_initialised():
        backend.init("cpu", "f32")


# ---------------------------------------------------------------------------------------
# references


def _closest_on_segments(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("...i,...i", p - a, ab) / np.maximum(np.einsum("...i,...i", ab, ab), 1e-300), 0, 1)
    return a + t[..., None] * ab


def brute_closest(points, vertices, faces, chunk=500_000):
    """Closest point on the mesh and its distance for every point, over all triangles."""
    tri = vertices[faces]
    a, b, c = (tri[None, :, m] for m in range(3))
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[None]
    nn = np.einsum("...i,...i", n, n)
    q_out = np.empty_like(points)
    d_out = np.empty(len(points))
    step = max(1, chunk // len(faces))
    for s in range(0, len(points), step):
        p = points[s:s + step, None, :]
        q = p - (np.einsum("...i,...i", p - a, n) / nn)[..., None] * n  # foot on the plane
        inside = np.ones(q.shape[:2], bool)
        for u, v in ((a, b), (b, c), (c, a)):
            inside &= np.einsum("...i,...i", np.cross(v - u, q - u), n) >= 0
        best = np.where(inside[..., None], q, np.nan)
        dbest = np.where(inside, np.linalg.norm(q - p, axis=-1), np.inf)
        for u, v in ((a, b), (b, c), (c, a)):
            qe = _closest_on_segments(p, u, v)
            de = np.linalg.norm(qe - p, axis=-1)
            better = de < dbest
            best = np.where(better[..., None], qe, best)
            dbest = np.where(better, de, dbest)
        k = np.argmin(dbest, axis=1)
        rows = np.arange(len(k))
        q_out[s:s + step] = best[rows, k]
        d_out[s:s + step] = dbest[rows, k]
    return q_out, d_out


def convex_signed(points, vertices, faces):
    """Max over the face planes of the signed plane distance: < 0 exactly inside a convex
    mesh (outward normals), and then minus the exact distance to its surface."""
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    off = np.einsum("ij,ij->i", n, tri[:, 0])
    out = np.full(len(points), -np.inf)
    for s in range(0, len(points), 20000):
        out[s:s + 20000] = (points[s:s + 20000] @ n.T - off).max(axis=1)
    return out


def nodes(origin, voxel, shape):
    """Node positions in the output order: i + nx*(j + ny*k)."""
    nx, ny, nz = shape
    idx = np.arange(nx * ny * nz)
    ijk = np.stack([idx % nx, idx // nx % ny, idx // (nx * ny)], axis=1)
    return np.asarray(origin, float) + voxel * ijk


def rotation(ax, ay, az):
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def check_band_against_brute(phi, offset, X, mesh, band, n_sample, seed=0):
    """|phi| on a sample of band nodes and the band edge on a sample of far nodes.  The
    offset must end on the mesh at distance |phi|: a closest point, the true one where it
    is unique (nodes on a medial surface have several).  Returns (max |phi| error, max
    closest-point error) [m]."""
    rng = np.random.default_rng(seed)
    fin = np.flatnonzero(np.isfinite(phi))
    s = rng.choice(fin, min(n_sample, len(fin)), replace=False)
    _, d = brute_closest(X[s], mesh.vertices, mesh.faces)
    assert np.all(d <= band * (1 + 1e-6)), "a node beyond the band has a finite phi"
    err_d = np.abs(np.abs(phi[s]) - d).max()
    _, on_mesh = brute_closest(X[s] + offset[s], mesh.vertices, mesh.faces)
    err_q = max(on_mesh.max(), np.abs(np.linalg.norm(offset[s], axis=1) - d).max())
    far = np.flatnonzero(~np.isfinite(phi))
    s = rng.choice(far, min(n_sample // 4, len(far)), replace=False)
    _, d = brute_closest(X[s], mesh.vertices, mesh.faces)
    assert np.all(d >= band * (1 - 1e-6)), "a node within the band has an infinite phi"
    assert np.all(offset[s] == 0)
    return err_d, err_q


# ---------------------------------------------------------------------------------------


def test_sphere_distance_offset_and_sign_everywhere():
    """Icosphere, 5120 faces, r = 0.3 m, voxel 0.01 m, band 0.06 m, 81^3 nodes.
    Measured: |phi| error 1.9e-9 m (half a float32 ulp of 0.06 m), closest point 4.6e-9 m,
    sign: 0 wrong of 531k nodes, |phi| vs the analytic sphere within the facets' sagitta
    (3.4e-4 m)."""
    r, voxel, band = 0.3, 0.01, 0.06
    c = np.array([0.5, 0.5, 0.5]) + 0.00123  # off the lattice
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=r)
    mesh.vertices += c
    origin, shape = c - 0.4 - 0.00123, (81, 81, 81)
    phi, offset = mesh_distance_grid(mesh.vertices, mesh.faces, origin, voxel, shape, band, True)
    X = nodes(origin, voxel, shape)

    err_d, err_q = check_band_against_brute(phi, offset, X, mesh, band, 1200)
    print(f"sphere: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL, (err_d, err_q)

    # sign of every node where it is unambiguous: outside the circumsphere (vertices lie
    # on it) or inside the insphere of the facets
    rho = np.linalg.norm(X - c, axis=1)
    r_in = -convex_signed(c[None], mesh.vertices, mesh.faces)[0]
    sagitta = r - r_in
    out, inn = rho > r, rho < r_in
    assert out.sum() > 300_000 and inn.sum() > 100_000
    assert np.all(phi[out] > 0) and np.all(phi[inn] < 0)
    assert np.all(np.isinf(phi[rho < r - band - sagitta]))  # deep inside: -inf, by parity

    fin = np.isfinite(phi)
    analytic = rho[fin] - r
    assert np.all(np.abs(phi[fin] - analytic) <= sagitta + 1e-6)
    # every node within band of the sphere minus the faceting is in the band
    assert np.all(fin[np.abs(rho - r) < band - sagitta])


def test_rotated_box_exact_everywhere():
    """Box 0.5 x 0.3 x 0.4 m rotated by non-axis angles (edges off the lattice), voxel
    0.01 m, band 0.05 m: analytic exact distance for every node.  Measured: max |phi|
    error 1.9e-9 m, closest point 2.5e-9 m; sign: 0 wrong."""
    half = np.array([0.25, 0.15, 0.2])
    R = rotation(0.3, 0.5, 0.7)
    c = np.array([0.4, 0.41, 0.39])
    mesh = trimesh.creation.box(2 * half)
    mesh.vertices = mesh.vertices @ R.T + c
    voxel, band, origin, shape = 0.01, 0.05, np.zeros(3), (81, 83, 79)
    phi, offset = mesh_distance_grid(mesh.vertices, mesh.faces, origin, voxel, shape, band, True)
    X = nodes(origin, voxel, shape)

    L = (X - c) @ R  # box frame
    q = np.clip(L, -half, half)
    outside = np.any(L != q, axis=1)
    d_out = np.linalg.norm(L - q, axis=1)
    gap = half - np.abs(L)  # inside: distance to each face pair
    d_in = gap.min(axis=1)
    k = gap.argmin(axis=1)
    q_in = L.copy()
    rows = np.arange(len(L))
    q_in[rows, k] = np.sign(L[rows, k]) * half[k]
    exact = np.where(outside, d_out, -d_in)
    closest = np.where(outside[:, None], q, q_in) @ R.T + c

    within = np.abs(exact) <= band
    edge = np.abs(np.abs(exact) - band) < 1e-9  # on the band's rim: either answer is right
    assert np.array_equal(np.isfinite(phi)[~edge], within[~edge])
    err_d = np.abs(phi[within] - exact[within]).max()
    # closest point: unique except on the medial planes inside (equal face gaps)
    sorted_gap = np.sort(gap, axis=1)
    unique = within & (outside | (sorted_gap[:, 1] - sorted_gap[:, 0] > 1e-6))
    err_q = np.linalg.norm(X[unique] + offset[unique] - closest[unique], axis=1).max()
    print(f"box: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL
    sure = np.abs(exact) > 1e-9
    assert np.all(np.sign(phi[sure]) == np.sign(exact[sure]))


def test_cylinder_sign_and_distance():
    """48-sided cylinder, r = 0.25 m, height 0.6 m, tilted, voxel 0.01 m, band 0.06 m.
    Inside the mesh (convex) the exact distance is the nearest face plane.  Measured:
    |phi| error 1.9e-9 m (brute-force sample, and all 63k band nodes inside), closest
    point 5.3e-9 m, 0 wrong signs."""
    R = rotation(0.2, 0.4, 0.1)
    c = np.array([0.45, 0.45, 0.45])
    mesh = trimesh.creation.cylinder(radius=0.25, height=0.6, sections=48)
    mesh.vertices = mesh.vertices @ R.T + c
    voxel, band, origin, shape = 0.01, 0.06, np.zeros(3), (91, 91, 91)
    phi, offset = mesh_distance_grid(mesh.vertices, mesh.faces, origin, voxel, shape, band, True)
    X = nodes(origin, voxel, shape)

    err_d, err_q = check_band_against_brute(phi, offset, X, mesh, band, 2000)
    print(f"cylinder: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL, (err_d, err_q)
    s = convex_signed(X, mesh.vertices, mesh.faces)
    assert np.all(phi[s > 1e-9] > 0) and np.all(phi[s < -1e-9] < 0)
    inner = (s < 0) & (s > -band * (1 - 1e-9))
    err_in = np.abs(phi[inner] - s[inner]).max()
    print(f"cylinder inside: |phi| error {err_in:.2e} m over {inner.sum()} nodes")
    assert err_in < DIST_TOL


def voxel_surface(occupied, h, corner):
    """Closed, outward-oriented surface of the filled cells of a boolean array (cell size
    h, cell (0,0,0) at `corner`): two triangles per face between a filled and an empty
    cell, a triangle soup with vertices on the cell corners."""
    pad = np.pad(occupied, 1)
    verts, faces = [], []
    for cell in zip(*np.nonzero(occupied)):
        for axis in range(3):
            for side in (0, 1):
                nb = np.array(cell) + 1
                nb[axis] += 2 * side - 1
                if pad[tuple(nb)]:
                    continue
                u, v = (axis + 1) % 3, (axis + 2) % 3
                base = np.array(cell, float)
                base[axis] += side
                quad = [base + du * np.eye(3)[u] + dv * np.eye(3)[v] for du, dv in ((0, 0), (1, 0), (1, 1), (0, 1))]
                if side == 0:  # (u, v, axis) is right-handed: counter-clockwise about +axis
                    quad = quad[::-1]
                s = len(verts)
                verts += [corner + h * q for q in quad]
                faces += [[s, s + 1, s + 2], [s, s + 2, s + 3]]
    return np.array(verts), np.array(faces)


def winding_number(points, vertices, faces):
    """Generalised winding number (Van Oosterom-Strackee solid angles): 1 inside a closed
    outward surface, 0 outside, fractional only on it."""
    tri = vertices[faces]
    w = np.empty(len(points))
    for s in range(0, len(points), 4000):
        a, b, c = (tri[None, :, m] - points[s:s + 4000, None] for m in range(3))
        la, lb, lc = (np.linalg.norm(x, axis=-1) for x in (a, b, c))
        dot = lambda x, y: np.einsum("...i,...i", x, y)  # noqa: E731
        num = dot(a, np.cross(b, c))
        den = la * lb * lc + dot(a, b) * lc + dot(b, c) * la + dot(c, a) * lb
        w[s:s + 4000] = np.arctan2(num, den).sum(axis=1) / (2 * np.pi)
    return w


def test_parity_with_vertices_and_edges_on_grid_columns():
    """Ray-parity tie cases, voxel 2**-6 m so that node coordinates are exact: an
    axis-aligned box with corners on nodes (faces, edges and diagonals on grid columns);
    an icosphere centred on a node (pole vertices and the edges in the planes x = c,
    y = c on columns); the staircase surface of random filled cells 2 and 3 voxels wide
    (every vertex a node, half the triangles vertical, shared edges along columns); an
    icosphere with its vertices snapped to nodes (degenerate and vertical triangles).
    Expect no wrong sign at any node off the surface (|phi| > 1e-12 m); measured: 0."""
    voxel = 2.0**-6
    origin = np.array([-0.25, -0.25, -0.25])
    shape = (41, 40, 42)
    X = nodes(origin, voxel, shape)

    lo, hi = np.array([-0.125, -0.109375, -0.09375]), np.array([0.1875, 0.140625, 0.234375])  # on nodes
    box = trimesh.creation.box(bounds=[lo, hi])
    phi, _ = mesh_distance_grid(box.vertices, box.faces, origin, voxel, shape, 3 * voxel, True)
    inside = np.all((X > lo) & (X < hi), axis=1)
    on = np.all((X >= lo) & (X <= hi), axis=1) & ~inside
    assert inside.sum() > 5000 and on.sum() > 1000
    assert np.all(phi[inside] < 0) and np.all(phi[~inside & ~on] > 0)
    assert np.all(np.abs(phi[on]) < 1e-12)

    c = origin + voxel * np.array([20, 19, 21])
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.2)
    sphere.vertices += c
    assert np.sum(np.all(sphere.vertices[:, :2] == c[:2], axis=1)) == 2  # poles on a column
    phi, _ = mesh_distance_grid(sphere.vertices, sphere.faces, origin, voxel, shape, 3 * voxel, True)
    s = convex_signed(X, sphere.vertices, sphere.faces)
    assert np.all(phi[s > 1e-12] > 0) and np.all(phi[s < -1e-12] < 0)

    rng = np.random.default_rng(7)
    for cells in (2, 3):
        occupied = rng.random((36 // (3 * cells) + 3,) * 3) < 0.45
        corner = origin + voxel * np.array([1, 2, 1])
        verts, faces = voxel_surface(occupied, cells * voxel, corner)
        phi, _ = mesh_distance_grid(verts, faces, origin, voxel, shape, 2 * voxel, True)
        # the cell holding a point nudged off the node in a generic direction: the
        # node's own state whenever it is off the surface
        cell = np.floor((X - corner) / (cells * voxel) + [1.3e-4, 2.1e-4, 3.7e-4]).astype(int)
        valid = np.all((cell >= 0) & (cell < occupied.shape), axis=1)
        filled = np.zeros(len(X), bool)
        filled[valid] = occupied[tuple(cell[valid].T)]
        off = np.abs(phi) > 1e-12
        assert filled.sum() > 2000 and off.sum() > 40000
        assert np.array_equal(phi[off] < 0, filled[off])

    snapped = trimesh.creation.icosphere(subdivisions=1, radius=0.2)
    snapped.vertices = np.round((snapped.vertices @ rotation(0.4, 1.1, 2.3).T + c - origin) / voxel) * voxel + origin
    phi, _ = mesh_distance_grid(snapped.vertices, snapped.faces, origin, voxel, shape, 2 * voxel, True)
    w = winding_number(X, snapped.vertices, snapped.faces)
    off = (np.abs(phi) > 1e-12) & (np.abs(w - np.round(w)) < 1e-6)
    assert (w > 0.5).sum() > 5000 and off.sum() > 60000
    assert np.array_equal(phi[off] < 0, w[off] > 0.5)


def test_open_plate_and_open_tube_unsigned():
    """signed=False.  A square plate of 2 triangles tilted off the axes: exact analytic
    distance for every band node, phi > 0 on the normal's side, < 0 behind (measured:
    |phi| error 1.9e-9 m, closest point 2.5e-9 m, 0 wrong sides).  An open tube (cylinder
    without caps): brute-force |phi| (measured 1.9e-9 m, closest point 4.0e-9 m) and the
    sign by the side of the wall (normals outward)."""
    R = rotation(0.25, -0.35, 0.6)
    u, v, n = R[:, 0], R[:, 1], R[:, 2]
    c = np.array([0.3, 0.31, 0.29])
    a = 0.2
    corners = np.array([c + sx * a * u + sy * a * v for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    faces = np.array([[0, 1, 2], [0, 2, 3]])  # counter-clockwise about n
    voxel, band, origin, shape = 0.01, 0.05, np.zeros(3), (61, 62, 60)
    phi, offset = mesh_distance_grid(corners, faces, origin, voxel, shape, band, False)
    X = nodes(origin, voxel, shape)
    L = (X - c) @ R
    q = np.concatenate([np.clip(L[:, :2], -a, a), np.zeros((len(L), 1))], axis=1)
    exact = np.linalg.norm(L - q, axis=1)
    within = exact <= band
    assert within.sum() > 10000
    assert np.all(np.isinf(phi[exact > band * (1 + 1e-9)]))
    err_d = np.abs(np.abs(phi[within]) - exact[within]).max()
    err_q = np.linalg.norm(X[within] + offset[within] - (q[within] @ R.T + c), axis=1).max()
    print(f"plate: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL
    h = L[:, 2]
    assert np.all(phi[within & (h > 1e-9)] > 0) and np.all(phi[within & (h < -1e-9)] < 0)

    tube = trimesh.creation.cylinder(radius=0.2, height=0.4, sections=40)
    tube.update_faces(np.abs(tube.face_normals[:, 2]) < 0.5)  # drop the caps
    tube.remove_unreferenced_vertices()
    tube.vertices += [0.3, 0.3, 0.3]
    phi, offset = mesh_distance_grid(tube.vertices, tube.faces, origin, voxel, shape, band, False)
    err_d, err_q = check_band_against_brute(phi, offset, X, tube, band, 2000)
    print(f"tube: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL, (err_d, err_q)
    rho = np.linalg.norm(X[:, :2] - 0.3, axis=1)
    mid = np.abs(X[:, 2] - 0.3) < 0.2 - band  # away from the rims
    fin = np.isfinite(phi)
    assert np.all(phi[fin & mid & (rho > 0.2)] > 0)
    assert np.all(phi[fin & mid & (rho < 0.2 * np.cos(np.pi / 40))] < 0)


def test_mesh_outside_or_cut_by_the_grid():
    """The grid need not contain the mesh.  A plate 0.03 m beyond the grid's top face
    (band 0.05 m): the nodes within the band get their exact distance (measured error
    1.9e-9 m), although no triangle touches the grid.  A sphere cut by the grid's bottom
    and side (crossings below the grid count into node 0): sign right at every node off
    the surface (measured: 0 wrong), |phi| vs brute force (measured 1.9e-9 m, closest
    point 4.1e-9 m)."""
    voxel, band, origin, shape = 0.01, 0.05, np.zeros(3), (41, 43, 40)
    X = nodes(origin, voxel, shape)
    top = origin[2] + voxel * (shape[2] - 1)
    corners = np.array([[-0.1, -0.1, top + 0.03], [0.6, -0.1, top + 0.035], [0.6, 0.6, top + 0.04],
                        [-0.1, 0.6, top + 0.035]])
    plate = trimesh.Trimesh(corners, [[0, 1, 2], [0, 2, 3]], process=False)
    phi, offset = mesh_distance_grid(plate.vertices, plate.faces, origin, voxel, shape, band, False)
    q, d = brute_closest(X, plate.vertices, plate.faces)
    within = d <= band
    assert within.sum() > 3000
    assert np.array_equal(np.isfinite(phi), within)
    assert np.abs(phi[within] + d[within]).max() < DIST_TOL  # below the upward normal: phi < 0
    assert np.linalg.norm(X[within] + offset[within] - q[within], axis=1).max() < DIST_TOL

    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.25)
    sphere.vertices += [0.12, 0.3, 0.05]  # through the bottom (z < 0) and the side x < 0
    phi, offset = mesh_distance_grid(sphere.vertices, sphere.faces, origin, voxel, shape, band, True)
    s = convex_signed(X, sphere.vertices, sphere.faces)
    assert (s < 0).sum() > 10000
    assert np.all(phi[s > 1e-12] > 0) and np.all(phi[s < -1e-12] < 0)
    err_d, err_q = check_band_against_brute(phi, offset, X, sphere, band, 1000)
    assert err_d < DIST_TOL and err_q < DIST_TOL, (err_d, err_q)


def test_layout_band_edge_and_dtypes_on_a_tiny_grid():
    """A tetrahedron on a 7 x 5 x 4 grid: every node against brute force in the output
    order i + nx*(j + ny*k), +-inf beyond the band (sign from the convex half-spaces),
    float32 outputs of the documented shapes (measured error 3.7e-9 m)."""
    verts = np.array([[0.11, 0.07, 0.05], [0.52, 0.12, 0.09], [0.2, 0.38, 0.1], [0.25, 0.2, 0.31]])
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])  # outward
    origin, voxel, shape, band = np.array([0.0, 0.02, -0.01]), 0.1, (7, 5, 4), 0.12
    phi, offset = mesh_distance_grid(verts, faces, origin, voxel, shape, band, True)
    assert phi.shape == (140,) and offset.shape == (140, 3)
    assert phi.dtype == np.float32 and offset.dtype == np.float32
    X = nodes(origin, voxel, shape)
    mesh = trimesh.Trimesh(verts, faces, process=False)
    q, d = brute_closest(X, verts, faces)
    s = np.sign(convex_signed(X, verts, faces))
    within = d <= band
    assert 0 < within.sum() < len(X)
    err_d = np.abs(phi[within] - s[within] * d[within]).max()
    err_q = np.linalg.norm(X[within] + offset[within] - q[within], axis=1).max()
    print(f"tetrahedron: |phi| error {err_d:.2e} m, closest point {err_q:.2e} m")
    assert err_d < DIST_TOL and err_q < DIST_TOL
    assert np.array_equal(phi[~within], s[~within] * np.inf) and np.all(offset[~within] == 0)
    assert mesh.is_watertight and mesh.volume > 0


TRIANGLE = dict(vertices=np.eye(3), faces=np.array([[0, 1, 2]]), origin=np.zeros(3), voxel=0.1, shape=(4, 4, 4),
                band=0.2, signed=True)


@pytest.mark.parametrize("change, match", [
    (dict(vertices=np.zeros((0, 3)), faces=np.zeros((0, 3), int)), "vertices must be a non-empty"),
    (dict(faces=np.zeros((0, 3), int)), "faces must be a non-empty"),
    (dict(faces=np.array([[0, 1, 3]])), r"indices must lie in \[0, 2\], got \[0, 3\]"),
    (dict(faces=np.array([[0, -1, 2]])), r"indices must lie in \[0, 2\], got \[-1, 2\]"),
    (dict(faces=np.array([[0.0, 1, 2]])), "integer vertex indices"),
    (dict(vertices=np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]])), "finite"),
    (dict(shape=(2048, 2048, 512)), r"grid of 2147483648 nodes .* at most 2147483647"),
    (dict(shape=(4, 0, 4)), "positive node counts"),
    (dict(voxel=0.0), "voxel must be > 0"),
    (dict(band=-0.1), "band must be"),
])
def test_bad_input_raises(change, match):
    with pytest.raises(ValueError, match=match):
        mesh_distance_grid(**{**TRIANGLE, **change})
