"""Wall loads: the per-face map of contact loads (taichi_sph.walls.loads.face_loads), the
``walls/<wall>_NNNNNN.vtp`` files of ``[output] wall_loads = true`` and the torque columns of
``walls.csv``.

The closed-form tests of face_loads are pure numpy.  Two tiny simulations (2D: the 50 elements
of TINY_CASE; 3D: 313 elements in a box tank around a small sphere) are built once per module
and run through run_case; the tests read their files back.  Precision is f32 on the CPU: the
solver sums wall forces with f32 atomics, the load maps sum the same f32 contact forces in
float64, so the two agree to ~1e-7 relative; the tolerances below (1e-4, 1e-5) leave room for
that rounding only.
"""

import copy
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import pyvista as pv

from conftest import TINY_CASE
from taichi_sph.runner import run_case
from taichi_sph.simulation import Simulation
from taichi_sph.walls.build import outline
from taichi_sph.walls.loads import face_loads


# --- face_loads in closed form ---------------------------------------------------------------------
# the unit square z = 0 as two triangles: #0 below the diagonal (x > y), #1 above it (y > x)
SQUARE_POINTS = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
SQUARE_CELLS = np.array([[0, 1, 2], [0, 2, 3]])
UP = [0.0, 0.0, 1.0]  # the normal towards the fluid


def test_square_of_two_triangles():
    points = np.array([[0.7, 0.2, 0.0],     # inside #0
                       [0.2, 0.6, 0.0],     # inside #1
                       [0.5, 0.49, 0.0],    # 0.007 m from the shared edge, on #0
                       [0.49, 0.5, 1e-3]])  # just above #1, 0.007 m from the shared edge
    normals = np.array([UP, UP, UP, UP])
    forces = np.array([[0.0, 0.0, -2.0],    # pure push 2 N
                       [0.5, 0.0, -3.0],    # push 3 N, tangential 0.5 N along x
                       [0.0, 0.25, -1.0],   # push 1 N, tangential 0.25 N along y
                       [0.0, 0.0, -1.0]])
    out = face_loads(SQUARE_POINTS, SQUARE_CELLS, points, normals, forces)
    assert out["contacts"].tolist() == [2, 2]  # the contacts near the edge go to the face they lie on
    # area 0.5 m2 each: pressure = push / area, shear = tangential force / area
    np.testing.assert_allclose(out["pressure"], [(2.0 + 1.0) / 0.5, (3.0 + 1.0) / 0.5], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["shear"], [[0.0, 0.5, 0.0], [1.0, 0.0, 0.0]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["force"], [[0.0, 0.25, -3.0], [0.5, 0.0, -4.0]], rtol=0, atol=1e-12)
    np.testing.assert_allclose(out["force"].sum(axis=0), forces.sum(axis=0), rtol=0, atol=1e-12)


def test_square_pull_is_negative_pressure_and_tilted_normal():
    """The sign convention: a force away from the fluid side is a push (> 0), towards it a pull (< 0);
    only the normal part counts, whatever the normal's direction."""
    n = np.array([[0.0, 0.6, 0.8]])
    out = face_loads(SQUARE_POINTS, SQUARE_CELLS, np.array([[0.8, 0.1, 0.0]]), n, np.array([[0.0, 0.0, 2.0]]))
    # f . n = 1.6 (a pull of 1.6 N), tangential part f - 1.6 n = (0, -0.96, 0.72)
    np.testing.assert_allclose(out["pressure"], [-1.6 / 0.5, 0.0], atol=1e-12)
    np.testing.assert_allclose(out["shear"][0], np.array([0.0, -0.96, 0.72]) / 0.5, atol=1e-12)
    np.testing.assert_allclose(out["shear"][1], 0.0, atol=0)


def test_segment_outline_2d():
    """The unit square's outline (per metre of depth): bottom, right, top, left."""
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cells = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    cp = np.array([[0.5, 0.0], [0.999, 0.0],   # bottom; the second 1 mm from the corner, on the bottom
                   [1.0, 0.001],              # 1 mm above the same corner: on the right side
                   [0.0, 0.3], [0.0, 0.6]])   # left side
    normals = np.array([[0.0, 1.0], [0.0, 1.0], [-1.0, 0.0], [1.0, 0.0], [1.0, 0.0]])
    forces = np.array([[0.3, -2.0], [0.0, -1.0], [4.0, 0.0], [-1.5, 0.2], [-0.5, 0.0]])
    out = face_loads(pts, cells, cp, normals, forces)
    assert out["contacts"].tolist() == [2, 1, 0, 2]
    np.testing.assert_allclose(out["pressure"], [3.0, 4.0, 0.0, 2.0], atol=1e-12)  # length 1 m each
    np.testing.assert_allclose(out["shear"], [[0.3, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.2]], atol=1e-12)
    np.testing.assert_allclose(out["force"], [[0.3, -3.0], [4.0, 0.0], [0.0, 0.0], [-2.0, 0.2]], atol=1e-12)
    np.testing.assert_allclose(out["force"].sum(axis=0), forces.sum(axis=0), rtol=0, atol=1e-12)


def test_segment_lengths_divide_2d():
    """Segments of unequal length: pressure is the push over the segment's length [Pa]."""
    pts = np.array([[0.0, 0.0], [0.25, 0.0], [2.25, 0.0]])
    cells = np.array([[0, 1], [1, 2]])
    out = face_loads(pts, cells, np.array([[0.1, 0.0], [1.0, 0.0]]), np.array([[0.0, 1.0], [0.0, 1.0]]),
                     np.array([[0.0, -1.0], [0.0, -1.0]]))
    np.testing.assert_allclose(out["pressure"], [1.0 / 0.25, 1.0 / 2.0], atol=1e-12)


def test_no_contacts_gives_zero_loads():
    out = face_loads(SQUARE_POINTS, SQUARE_CELLS, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)))
    assert out["contacts"].tolist() == [0, 0]
    assert not out["pressure"].any() and not out["shear"].any() and not out["force"].any()
    assert out["force"].shape == (2, 3) and out["shear"].shape == (2, 3)


def test_many_random_contacts_on_a_sphere_conserve_force_exactly():
    """500 contacts on an icosphere: every contact counted once, the face forces add up to the
    input sum (1e-12 abs, float64 summation of O(1) numbers), each contact on its nearest face."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.5)
    rng = np.random.default_rng(7)
    cp, fid = trimesh.sample.sample_surface(sphere, 500, seed=3)
    normals = -sphere.face_normals[fid]  # fluid inside the ball
    forces = rng.normal(size=(500, 3))
    out = face_loads(sphere.vertices, sphere.faces, cp, normals, forces)
    assert out["contacts"].sum() == 500
    np.testing.assert_allclose(out["force"].sum(axis=0), forces.sum(axis=0), rtol=0, atol=1e-12)
    # a sampled point lies on face fid; the assigned face is at distance ~0 (ties on edges allowed)
    expected = np.bincount(fid, minlength=len(sphere.faces))
    assert np.abs(out["contacts"] - expected).sum() <= 4  # measured: 0
    area = sphere.area_faces
    push = -np.sum(forces * normals, axis=1)
    np.testing.assert_allclose((out["pressure"] * area).sum(), push.sum(), rtol=1e-12)


def test_contact_on_a_large_triangle_beside_many_small_ones():
    # one big floor triangle holding the contact point (distance 0), and 20 small vertical
    # triangles 0.5 m above it whose centroids are nearer to the contact than the big one's
    pts = [[-10.0, -10.0, 0.0], [10.0, -10.0, 0.0], [0.0, 10.0, 0.0]]
    cells = [[0, 1, 2]]
    for k in range(20):
        x, b = 2.0 + 0.01 * k, len(pts)
        pts += [[x, 0.0, 0.5], [x + 0.01, 0.0, 0.5], [x, 0.0, 0.6]]
        cells.append([b, b + 1, b + 2])
    out = face_loads(np.array(pts), np.array(cells), np.array([[2.05, 0.0, 0.0]]), np.array([UP]),
                     np.array([[0.0, 0.0, -1.0]]))
    assert np.nonzero(out["contacts"])[0].tolist() == [0]  # got [6] (a small face 0.5 m away)


# --- a tiny 2D run with wall loads -------------------------------------------------------------------
def _snapshot(sim):
    """The element-wall contacts behind the last load maps (internal fields): wall index,
    contact point, normal, force on the wall, all float64."""
    snap = sim.walls.snapshot
    return snap.arrays(int(snap.count[None]))


def _run(raw, out):
    sim = Simulation.from_dict(raw, arch="cpu")
    summary = run_case(sim, out)
    maps = sim.wall_load_maps()  # the state of the last frame; fills the contact snapshot
    return {"sim": sim, "out": out, "summary": summary, "forces": sim.wall_forces(),
            "torques": sim.wall_torques(), "contacts": sim.wall_contacts(), "maps": maps,
            "snapshot": _snapshot(sim), "warnings": list(sim.warnings)}


@pytest.fixture(scope="module")
def run2d(tmp_path_factory):
    """TINY_CASE (50 elements, box tank 0.4 x 0.4 m, column 0.1 x 0.2 m in its left corner) with
    wall loads, run to 0.02 s: frames at 0, 0.01, 0.02 s (~13 s on 2 cores, mostly compilation)."""
    raw = copy.deepcopy(TINY_CASE)
    raw["output"] = {"wall_loads": True}
    return _run(raw, tmp_path_factory.mktemp("loads2d"))


def _csv(path):
    lines = path.read_text().splitlines()
    head = lines[0].split(",")
    rows = np.array([[float(x) for x in line.split(",")] for line in lines[1:]])
    return head, rows


def _frames(out, wall):
    return sorted((out / "walls").glob(f"{wall}_*.vtp"))


def _segment_kind(mesh):
    """Per line cell of a 2D tank outline: 'floor', 'right', 'top' or 'left'."""
    seg = mesh.lines.reshape(-1, 3)
    assert (seg[:, 0] == 2).all()
    a, b = mesh.points[seg[:, 1], :2], mesh.points[seg[:, 2], :2]
    kinds = []
    for p, q in zip(a, b):
        if p[1] == q[1]:
            kinds.append("floor" if p[1] == 0.0 else "top")
        else:
            kinds.append("left" if p[0] == 0.0 else "right")
    return kinds, np.linalg.norm(b - a, axis=1)


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_a_load_file_per_frame_and_pvd(run2d):
    out = run2d["out"]
    assert run2d["summary"]["stopped"] == "end_time" and run2d["summary"]["frames"] == 3
    assert [f.name for f in _frames(out, "tank")] == ["tank_000000.vtp", "tank_000001.vtp", "tank_000002.vtp"]
    root = ET.parse(out / "walls.pvd").getroot()
    sets = root.findall("./Collection/DataSet")
    assert [d.get("file") for d in sets] == [f"walls/tank_{k:06d}.vtp" for k in range(3)]
    np.testing.assert_allclose([float(d.get("timestep")) for d in sets], [0.0, 0.01, 0.02], rtol=0, atol=1e-12)
    # the same times as the particle frames; pyvista reads the collection
    particle_times = [float(d.get("timestep")) for d in ET.parse(out / "particles.pvd").getroot().iter("DataSet")]
    assert [float(d.get("timestep")) for d in sets] == particle_times
    assert pv.get_reader(out / "walls.pvd").time_values == pytest.approx([0.0, 0.01, 0.02], abs=1e-12)
    assert not list((out / "walls").glob("*.tmp"))


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_load_files_hold_the_outline_segments(run2d):
    for f in _frames(run2d["out"], "tank"):
        mesh = pv.read(f)
        assert mesh.n_cells == 4 and mesh.n_lines == 4 and mesh.n_points == 4  # the box's 4 sides
        kinds, length = _segment_kind(mesh)
        assert sorted(kinds) == ["floor", "left", "right", "top"]
        np.testing.assert_allclose(length, 0.4, rtol=1e-12)
        assert not mesh.points[:, 2].any()
        for name, comps in (("pressure", 1), ("shear", 3), ("force", 3), ("contacts", 1)):
            a = mesh.cell_data[name]
            assert (a.ndim == 1) if comps == 1 else (a.shape == (4, 3)), name
            assert np.isfinite(a).all(), name
        assert not mesh.cell_data["force"][:, 2].any() and not mesh.cell_data["shear"][:, 2].any()


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_face_forces_add_up_to_the_wall_force_of_each_frame(run2d):
    """Frame k's face forces sum to walls.csv's force at the frame's time (both are written from
    the same state), and for the last frame to sim.wall_forces() directly.
    Measured last frame: F = (-24.3791, -43.2176) N/m, face sum equal to 2.4e-8 relative."""
    out = run2d["out"]
    head, rows = _csv(out / "walls.csv")
    fx, fy, nc = head.index("tank.fx"), head.index("tank.fy"), head.index("tank.contacts")
    for f, t in zip(_frames(out, "tank"), (0.0, 0.01, 0.02)):
        mesh = pv.read(f)
        row = rows[np.argmin(np.abs(rows[:, 0] - t))]
        assert row[0] == pytest.approx(t, abs=1e-9)
        total = mesh.cell_data["force"][:, :2].sum(axis=0)
        ref = row[[fx, fy]]
        # rel 1e-4 of |F| (f32 sums; the csv keeps 9 digits); at t = 0 |F| ~ 3e-3 N/m
        np.testing.assert_allclose(total, ref, rtol=0, atol=1e-4 * np.linalg.norm(ref) + 1e-9)
        assert mesh.cell_data["contacts"].sum() == row[nc]
    last = pv.read(_frames(out, "tank")[-1])
    f = run2d["forces"]["tank"]
    assert np.linalg.norm(f) > 1.0  # the column pushes on the floor and the left side
    np.testing.assert_allclose(last.cell_data["force"][:, :2].sum(axis=0), f, rtol=1e-4, atol=0)
    assert last.cell_data["contacts"].sum() == run2d["contacts"]["tank"] > 0


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_floor_pressure(run2d):
    """Pressure >= 0 everywhere (the spring never pulls), > 0 on the floor under the column at the
    last frame, and pressure * length = the normal push of the face's force.
    Measured last frame: floor 108.04 Pa (43.22 N/m over 0.4 m), left side 60.95 Pa, 0 elsewhere.
    (Not hydrostatic yet: the springs start unloaded, the column weighs 196 N/m.)"""
    for k, f in enumerate(_frames(run2d["out"], "tank")):
        mesh = pv.read(f)
        kinds, length = _segment_kind(mesh)
        p, force, contacts = (mesh.cell_data[n] for n in ("pressure", "force", "contacts"))
        assert (p >= 0.0).all(), p
        floor, left = kinds.index("floor"), kinds.index("left")
        # the push uses the f32 contact normals (|n_y| = 1 - 6e-8): rel 1e-6 (measured 1e-8)
        np.testing.assert_allclose(p[floor] * length[floor], -force[floor, 1], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(p[left] * length[left], -force[left, 0], rtol=1e-6, atol=1e-9)
        for side in ("right", "top"):  # no fluid there
            i = kinds.index(side)
            assert p[i] == 0.0 and contacts[i] == 0 and not force[i].any()
    assert p[floor] > 10.0 and contacts[floor] >= 4  # measured 108 Pa, 5 contacts
    # free slip: shear only from f32 rounding of the normals (measured 3.7e-6 Pa)
    assert np.abs(mesh.cell_data["shear"]).max() < 1e-3 * p.max()


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_maps_are_face_loads_of_the_contacts(run2d):
    """wall_load_maps() = face_loads of the snapshot contacts on the outline (the map is built
    from the contacts the solver applied, nothing else)."""
    sim = run2d["sim"]
    wall, point, normal, force = run2d["snapshot"]
    pts, cells = outline(sim.wall_geometry[0], 2, sim.config.domain.min, sim.config.domain.max)
    sel = wall == 0
    ref = face_loads(pts, cells, point[sel], normal[sel], force[sel])
    got = run2d["maps"]["tank"]
    for name in ("pressure", "shear", "force", "contacts"):
        np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=1e-12, err_msg=name)
    # every contact point is on the wall: x = 0 (left side) or y = 0 (floor), to f32 rounding
    assert np.all(np.min(np.abs(point), axis=1) < 1e-6)


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_walls_csv_has_torque_columns(run2d):
    head, rows = _csv(run2d["out"] / "walls.csv")
    assert head[:7] == ["time", "tank.fx", "tank.fy", "tank.tx", "tank.ty", "tank.tz", "tank.contacts"]
    assert len(rows) == 5 and np.isfinite(rows[:, :7]).all()  # t = 0, 0.005, ..., 0.02 (u_tau, y+: nan, free slip)
    np.testing.assert_allclose(rows[:, 0], [0.0, 0.005, 0.01, 0.015, 0.02], atol=1e-12)
    tx, ty, tz = (head.index(f"tank.t{a}") for a in "xyz")
    assert not rows[:, tx].any() and not rows[:, ty].any()  # 2D: only the z torque
    assert np.abs(rows[1:, tz]).max() > 0.1  # measured |tz| 1.05 .. 4.07 N m/m after t = 0
    last = rows[-1]
    np.testing.assert_allclose(last[tz], run2d["torques"]["tank"][2], rtol=1e-7)


@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_torque_is_r_cross_f_of_the_contacts(run2d):
    """The torque about the origin (a static wall's reference point) is exactly sum r x F over
    the contacts the solver applied, r the contact point x_i - d n: compared with the snapshot
    the load map is built from (rel 1e-5, f32 atomics vs float64; measured 1.4e-7).

    The face-centroid estimate sum c_face x F_face is not used: the floor's centroid is at
    x = 0.2 m but the column stands on x = 0 .. 0.1 m, so it is off by ~0.15 m x 43 N/m, more than
    the torque itself (-1.05 N m/m)."""
    wall, point, normal, force = run2d["snapshot"]
    sel = wall == 0
    r, f = point[sel], force[sel]
    tz = float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))
    head, rows = _csv(run2d["out"] / "walls.csv")
    assert abs(tz) > 0.1  # measured -1.0526 N m/m
    np.testing.assert_allclose(rows[-1, head.index("tank.tz")], tz, rtol=1e-5)
    np.testing.assert_allclose(run2d["torques"]["tank"], [0.0, 0.0, tz], rtol=1e-5, atol=0)
    # and the snapshot's forces are the wall force
    np.testing.assert_allclose(f.sum(axis=0), run2d["forces"]["tank"], rtol=1e-4)
    # closed form per face: floor contacts (y = 0) contribute x F_y, left-side ones (x = 0) -y F_x
    on_floor = np.abs(r[:, 1]) < 1e-6
    tz_faces = np.sum(r[on_floor, 0] * f[on_floor, 1]) - np.sum(r[~on_floor, 1] * f[~on_floor, 0])
    np.testing.assert_allclose(tz_faces, tz, rtol=1e-6)


# --- a tiny 3D run: box tank and a sphere ----------------------------------------------------------
RAW_3D = {
    "case": {"name": "loads3d", "dimension": 3, "end_time": 0.02, "output_interval": 0.01},
    "domain": {"min": [-0.03, -0.03, -0.03], "max": [0.19, 0.19, 0.19]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, 0.0, -9.81]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.16, 0.16, 0.1]}],  # 8 x 8 x 5 lattice
    "walls": [
        {"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.16, 0.16, 0.16]},
        # centred on a lattice point: the 12 diagonal neighbours at 0.0283 m stay, 0.0101 m from the
        # surface, just beyond the spring range 0.01 m; they touch it as the fluid settles
        {"name": "ball", "shape": "sphere", "center": [0.07, 0.07, 0.05], "radius": 0.0182},
    ],
    "output": {"wall_loads": True},
}


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    """313 elements, 0.02 s, frames at 0, 0.01, 0.02 s (~15 s on 2 cores, mostly compilation)."""
    return _run(copy.deepcopy(RAW_3D), tmp_path_factory.mktemp("loads3d"))


def _areas(mesh):
    tri = mesh.points[mesh.faces.reshape(-1, 4)[:, 1:]]
    return tri, 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)


@pytest.mark.validation  # reads the 3D run: 28 s (baseline)
def test_3d_load_files_are_triangle_surfaces(run3d):
    out = run3d["out"]
    assert run3d["summary"]["stopped"] == "end_time" and run3d["summary"]["particles"] == 313
    for wall, n_faces, area in (("tank", 12, 6 * 0.16 ** 2), ("ball", None, 4 * math.pi * 0.0182 ** 2)):
        files = _frames(out, wall)
        assert [f.name for f in files] == [f"{wall}_{k:06d}.vtp" for k in range(3)]
        for f in files:
            mesh = pv.read(f)
            faces = mesh.faces.reshape(-1, 4)
            assert (faces[:, 0] == 3).all() and mesh.n_lines == 0
            if n_faces is not None:
                assert mesh.n_cells == n_faces
            _, a = _areas(mesh)
            # tessellated sphere: inscribed polyhedron, area within 2 % (measured 0.5 % low)
            assert a.sum() == pytest.approx(area, rel=0.02 if wall == "ball" else 1e-12)
            assert mesh.cell_data["force"].shape == (mesh.n_cells, 3)
            assert (mesh.cell_data["pressure"] >= 0.0).all()
    sets = ET.parse(out / "walls.pvd").getroot().findall("./Collection/DataSet")
    assert [(d.get("file"), d.get("part")) for d in sets] == [
        (f"walls/{w}_{k:06d}.vtp", str(p)) for k in range(3) for p, w in enumerate(("tank", "ball"))]


@pytest.mark.validation  # reads the 3D run: 28 s (baseline)
@pytest.mark.parametrize("wall", ["tank", "ball"])
def test_3d_face_forces_add_up_to_the_wall_force(run3d, wall):
    """Last frame: sum of face forces = sim.wall_forces() (rel 1e-4; measured tank 5e-8, ball 1.8e-7).
    Measured: tank (-0.233, -0.233, -38.77) N, 224 contacts; ball (0.192, 0.193, 0.344) N, 12 contacts."""
    mesh = pv.read(_frames(run3d["out"], wall)[-1])
    f = run3d["forces"][wall]
    assert np.linalg.norm(f) > 0.01
    np.testing.assert_allclose(mesh.cell_data["force"].sum(axis=0), f, rtol=0, atol=1e-4 * np.linalg.norm(f))
    assert mesh.cell_data["contacts"].sum() == run3d["contacts"][wall] > 0


@pytest.mark.validation  # reads the 3D run: 28 s (baseline)
def test_3d_floor_pressure_carries_the_vertical_force(run3d):
    """sum over the floor's faces of pressure * area = -F_z of the tank.

    Exact but for f32 rounding: the side faces' contact normals are horizontal and free slip adds
    no shear, so they carry no vertical force, and the floor normal is +z to ~1e-7; the tolerance
    rel 1e-4 covers the f32 sum of wall_forces().  Measured: 38.765245 N vs 38.765247 N.
    The weight of the fluid (24.56 N) is only a sanity bound: 0.02 s after an unloaded start the
    floor force still oscillates (measured 1.58 x the weight)."""
    mesh = pv.read(_frames(run3d["out"], "tank")[-1])
    tri, area = _areas(mesh)
    floor = np.all(tri[:, :, 2] == 0.0, axis=1)
    assert floor.sum() == 2
    p, force = mesh.cell_data["pressure"], mesh.cell_data["force"]
    lifted = float(np.sum(p[floor] * area[floor]))
    fz = run3d["forces"]["tank"][2]
    assert lifted == pytest.approx(-fz, rel=1e-4)
    assert lifted == pytest.approx(-force[floor, 2].sum(), rel=1e-6)  # f32 normals; measured 8e-9
    assert not force[~floor, 2].any() or np.abs(force[~floor, 2]).max() < 1e-4 * abs(fz)
    weight = run3d["sim"].mass * run3d["sim"].n_particles * 9.81
    assert 0.5 * weight < lifted < 2.5 * weight


@pytest.mark.validation  # reads the 3D run: 28 s (baseline)
def test_3d_torque_is_r_cross_f_of_the_contacts(run3d):
    """Per wall, sim.wall_torques() (about the origin) = sum (x_i - d n) x F over the contacts
    (rel 1e-4 of |T|; measured tank 1.9e-7, ball 3.5e-7)."""
    wall, point, normal, force = run3d["snapshot"]
    for k, name in enumerate(("tank", "ball")):
        sel = wall == k
        t = np.cross(point[sel], force[sel]).sum(axis=0)
        ref = run3d["torques"][name]
        assert np.linalg.norm(ref) > 1e-3
        np.testing.assert_allclose(t, ref, rtol=0, atol=1e-4 * np.linalg.norm(ref))
        np.testing.assert_allclose(force[sel].sum(axis=0), run3d["forces"][name], rtol=0,
                                   atol=1e-4 * np.linalg.norm(run3d["forces"][name]))
    assert not run3d["warnings"]


@pytest.mark.validation  # reads the 3D run: 28 s (baseline)
def test_3d_ball_contacts_are_on_the_sphere(run3d):
    wall, point, normal, _ = run3d["snapshot"]
    sel = wall == 1
    r = point[sel] - np.array([0.07, 0.07, 0.05])
    # contact point x_i - d n: on the sphere to the voxel field's accuracy (voxel s0/2 = 0.01 m)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 0.0182, atol=5e-4)  # measured within 1e-4
    # the normal points outwards (fluid outside)
    assert np.all(np.sum(r * normal[sel], axis=1) > 0)


# --- the loads of a damped wall ------------------------------------------------------------------------
@pytest.mark.validation  # reads the 2D run: 22 s (baseline)
def test_2d_damped_wall_maps_add_up_to_the_wall_force(run2d):
    sim = run2d["sim"]  # the run's results were captured by the fixture; this test steps on
    sim.set("walls.tank.damping_factor", 0.5)
    try:
        sim.run(until=sim.time + 0.003)
        f = sim.wall_forces()["tank"]
        total = sim.wall_load_maps()["tank"]["force"].sum(axis=0)
    finally:
        sim.set("walls.tank.damping_factor", 0.0)
    np.testing.assert_allclose(total, f, rtol=0, atol=1e-4 * np.linalg.norm(f))
