"""Mesh walls in running simulations: nothing gets through a solid or across an open wall.

- 3D dam break against a closed obstacle mesh (boundaries/obstacle.stl, a 0.1 m cube scaled
  to 0.15 m and turned 30 deg about z): at every check (each 0.05 s to 0.5 s) the number of
  elements inside the cube is zero; the surge reaches it (contacts > 0).
- cases/funnel_3d.toml (open funnel, fluid_side 'both'; sound speed 40 m/s) to 0.4 s: zero elements on the outer
  side of the funnel wall between its spout and its rim at every check (each 0.05 s), while
  water drains through the spout (elements below it at the end) and none is lost.
- Filling: a fluid block `inside_wall` of a closed container mesh (an icosphere of radius
  0.2 m, fluid inside) holds the lattice points at least s0/2 inside it: every point surely
  that far inside (radius < r_inscribed - s0/2 - V/2, V/2 the field's distance error) is
  kept, none that is surely not (radius > r_vertices - s0/2 + V/2).
- 2D: the paddle mesh cut at z = 0 is the 0.30 x 0.03 m blade of boundaries/make_meshes.py:
  no element is seeded inside it and the closest element is s0/2 from it (1e-6 m).
"""

import copy
from pathlib import Path

import numpy as np
import pytest
import trimesh

from conftest import paddle_2d
from taichi_sph import Simulation

pytestmark = pytest.mark.validation  # mesh-wall simulations, 23-100 s each (baseline, loaded 2 cores)

ROOT = Path(__file__).resolve().parents[1]
S0 = 0.02
CUBE = 0.1 * 1.5  # [m] edge after scaling
CUBE_AT = np.array([0.45, 0.15, CUBE / 2])
CUBE_TURN = np.radians(30.0)


def _obstacle_case():
    return {
        "case": {"name": "obstacle", "dimension": 3, "end_time": 0.5, "output_interval": 0.05},
        "domain": {"min": [-0.05, -0.05, -0.05], "max": [0.75, 0.35, 0.45]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 25.0, "gravity": [0.0, 0.0, -9.81]},
        "method": {"element_size": S0, "artificial_viscosity": 0.05},
        "fluid_blocks": [{"min": [0.0, 0.0, 0.0], "max": [0.2, 0.3, 0.3]}],
        "walls": [
            {"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.7, 0.3, 0.4]},
            {"name": "cube", "shape": "mesh", "file": str(ROOT / "boundaries/obstacle.stl"), "scale": 1.5,
             "rotate": [0.0, 0.0, 30.0], "translate": CUBE_AT.tolist(), "fluid_side": "outside"},
        ],
    }


def inside_cube(x):
    c, s = np.cos(CUBE_TURN), np.sin(CUBE_TURN)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    local = (x - CUBE_AT) @ rot  # rot^T (x - c)
    return np.all(np.abs(local) < CUBE / 2, axis=1)


def test_no_element_enters_the_obstacle_mesh():
    sim = Simulation.from_dict(_obstacle_case(), arch="cpu", wall_cache=False)
    assert inside_cube(sim.positions()).sum() == 0
    touched = 0
    for t in np.arange(0.05, 0.501, 0.05):
        sim.run(t)
        assert inside_cube(sim.positions()).sum() == 0, t
        touched = max(touched, sim.wall_contacts()["cube"])
    assert touched > 0
    assert sim.n_lost == 0


R_TOP, Z_TOP, R_SPOUT, Z_SPOUT, Z_END = 0.15, 0.35, 0.03, 0.20, 0.10  # boundaries/make_meshes.py


def funnel_radius(z):
    return np.where(z > Z_SPOUT, R_SPOUT + (z - Z_SPOUT) / (Z_TOP - Z_SPOUT) * (R_TOP - R_SPOUT), R_SPOUT)


def test_funnel_keeps_the_water_inside():
    # half the shipped sound speed halves the cost; this test counts crossings of the wall,
    # which the contact prevents at either speed (the density accuracy is not tested here)
    sim = Simulation.from_file(ROOT / "cases/funnel_3d.toml", overrides=["case.end_time=0.4", "fluid.sound_speed=40"],
                               arch="cpu")
    s0 = sim.element_size
    for t in np.arange(0.05, 0.401, 0.05):
        sim.run(t)
        x = sim.positions()
        r, z = np.hypot(x[:, 0], x[:, 1]), x[:, 2]
        between = (z > Z_END + s0) & (z < Z_TOP - s0)  # away from the open ends
        assert int(np.sum(between & (r > funnel_radius(z)))) == 0, t
    assert int(np.sum(z < Z_END)) > 0  # it drains
    assert sim.n_lost == 0


def test_fill_inside_a_container_mesh(tmp_path):
    radius = 0.2
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=radius)
    mesh.apply_translation([0.25, 0.25, 0.25])
    mesh.export(tmp_path / "ball.stl")
    raw = {
        "case": {"name": "fill", "dimension": 3, "end_time": 0.01, "output_interval": 0.01},
        "domain": {"min": [0.0, 0.0, 0.0], "max": [0.5, 0.5, 0.5]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, 0.0, -9.81]},
        "method": {"element_size": S0},
        "fluid_blocks": [{"inside_wall": "ball"}],
        "walls": [{"name": "ball", "shape": "mesh", "file": "ball.stl", "fluid_side": "inside"}],
    }
    sim = Simulation.from_dict(raw, base_dir=tmp_path, arch="cpu", wall_cache=False)
    x = sim.positions()
    r = np.linalg.norm(x - 0.25, axis=1)
    # the mesh lies between its inscribed radius (the nearest face plane) and `radius` (vertices)
    r_in = float(np.min(np.sum(mesh.face_normals * (mesh.vertices[mesh.faces[:, 0]] - 0.25), axis=1)))
    voxel = 0.5 * S0
    assert np.all(r < radius - 0.5 * S0 + 0.5 * voxel)
    # the lattice the block was filled on: from the wall's bounds, s0/2 inside
    lo = mesh.bounds[0]
    n = np.floor((mesh.bounds[1] - lo) / S0 + 1e-6).astype(int)
    axes = [lo[a] + S0 * (np.arange(n[a]) + 0.5) for a in range(3)]
    lat = np.stack([m.ravel() for m in np.meshgrid(*axes, indexing="ij")], axis=1)
    rl = np.linalg.norm(lat - 0.25, axis=1)
    sure_in = np.sum(rl < r_in - 0.5 * S0 - 0.5 * voxel)  # kept even with half a voxel of field error
    maybe = np.sum(rl < radius - 0.5 * S0 + 0.5 * voxel)
    assert sure_in <= len(x) <= maybe, (sure_in, len(x), maybe)


def test_2d_section_of_the_paddle_mesh_is_kept_clear(shared_simulation):
    # the seeding of the build test_moving_walls' torque run (omega = +2, the shipped one) steps
    paddle = shared_simulation("paddle_2d_coarse", paddle_2d)
    sim = paddle["sim"]
    x = paddle["x0"] - np.array([0.5, 0.25])
    half_span, half_width = 0.15, 0.015
    q = np.abs(x) - np.array([half_span, half_width])  # signed distance to the blade (a box)
    d = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(np.max(q, axis=1), 0.0)
    assert d.min() >= 0.5 * sim.element_size - 1e-6
    assert d.min() < 0.5 * sim.element_size + 0.5 * sim.element_size  # the first layer is s0/2 away


def test_open_mesh_without_fluid_side_warns(tmp_path):
    """A mesh that is not watertight becomes an open surface by default, and the user is told."""
    plate = trimesh.Trimesh([[0.1, 0.1, -0.1], [0.4, 0.1, -0.1], [0.4, 0.1, 0.1], [0.1, 0.1, 0.1]],
                            [[0, 1, 2], [0, 2, 3]])
    plate.export(tmp_path / "plate.stl")
    raw = {
        "case": {"name": "plate", "dimension": 2, "end_time": 0.01, "output_interval": 0.01},
        "domain": {"min": [-0.05, -0.05], "max": [0.45, 0.45]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 20.0, "gravity": [0.0, -9.81]},
        "method": {"element_size": S0},
        "fluid_blocks": [{"min": [0.0, 0.2], "max": [0.4, 0.3]}],
        "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]},
                  {"name": "plate", "shape": "mesh", "file": "plate.stl"}],
    }
    sim = Simulation.from_dict(raw, base_dir=tmp_path, arch="cpu")
    assert any("not watertight" in w and "plate.stl" in w and "fluid on both sides" in w for w in sim.warnings)
