"""The shipped free-body cases, coarsened and shortened, keep the fluid out of their bodies
and the bodies out of the tank; a body that leaves the domain stops the run with its files.

- cases/floating_box_2d.toml, flap_2d.toml (s0 = 0.01 m) and box_drop_3d.toml (s0 =
  0.025 m), each run for a few tenths of a second (the impact, the swing): every 20 steps no
  element is inside a free body (its fluid-side distance > 0) and no surface point of a body
  is deeper in the tank wall than the contact reach h_n (the issue's criterion);
- a body thrown out of the domain: `taichi-sph run` exits 1 naming the body, summary.json says
  stopped = "body_left_domain" with the reason, and the files written so far stay.
"""

import contextlib
import copy
import io
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import TINY_CASE, write_case
from taichi_sph import Simulation
from taichi_sph.cli import main

pytestmark = pytest.mark.validation  # three short runs of the shipped cases: ~50 s in all

ROOT = Path(__file__).resolve().parents[1]
CASES = {  # case: (overrides, simulated time [s])
    "floating_box_2d": (["method.element_size=0.01"], 0.25),  # falls in at ~0.1 s
    "flap_2d": (["method.element_size=0.01"], 0.25),  # the surge reaches the flap at ~0.2 s
    "box_drop_3d": (["method.element_size=0.025"], 0.2),  # hits the water at ~0.16 s
}
CHECK_EVERY = 20  # steps


@pytest.mark.parametrize("name", sorted(CASES))
def test_no_element_inside_a_body_and_no_body_in_the_tank(name):
    overrides, until = CASES[name]
    sim = Simulation.from_file(ROOT / "cases" / f"{name}.toml", overrides=overrides + ["output.frames=false"],
                               arch="cpu")
    bodies = sim.bodies.bodies
    geometry = sim.wall_geometry
    tank = next(k for k, w in enumerate(geometry) if w.side == "inside")
    reach = geometry[tank].config.normal_distance_factor * sim.element_size
    closest, deepest = np.inf, np.inf
    start = [b.c.copy() for b in bodies]
    while sim.time < until:
        sim.step()
        if sim.steps % CHECK_EVERY:
            continue
        x = sim.positions().astype(float)
        for b in bodies:
            own = (x - b.c) @ b.rotation + b.c0  # the elements in the body's frame
            closest = min(closest, float(geometry[b.index].own_frame_distance(own).min()))
            deepest = min(deepest, float(geometry[tank].own_frame_distance(b.world_points()).min()))
    assert any(np.linalg.norm(b.c - c) > 0.01 for b, c in zip(bodies, start))  # something moved
    assert closest > 0.0, (name, closest)
    assert deepest > -reach, (name, deepest)


def test_a_body_that_leaves_the_domain_stops_the_run(tmp_path):
    raw = copy.deepcopy(TINY_CASE)
    raw["domain"]["max"] = [0.45, 0.6]
    raw["walls"][0]["max"] = [0.4, 0.3]  # an open-topped tank lower than the domain
    raw["walls"].append({"name": "ball", "shape": "sphere", "center": [0.3, 0.45], "radius": 0.02,
                         "fluid_side": "outside", "motion": {"type": "free", "density": 500.0,
                                                              "velocity": [0.0, 6.0]}})
    raw["case"]["end_time"] = 0.2
    out_dir = tmp_path / "run"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = main(["run", write_case(tmp_path / "thrown.toml", raw), "--arch", "cpu", "--out", str(out_dir),
                     "--quiet"])
    assert code == 1
    assert "free body 'ball' left the domain" in err.getvalue() and "Traceback" not in err.getvalue()
    summary = json.loads((out_dir / "summary.json").read_text())
    assert summary["stopped"] == "body_left_domain" and "'ball'" in summary["message"]
    assert 0.0 < summary["simulated_time_s"] < 0.2
    rows = (out_dir / "walls.csv").read_text().splitlines()
    assert len(rows) > 2 and "ball.cy" in rows[0]


MESH_LANDING_3D = {
    "case": {"name": "landing", "dimension": 3, "end_time": 0.12, "output_interval": 0.1, "history_interval": 0.01},
    "domain": {"min": [-0.05, -0.05, -0.05], "max": [0.65, 0.65, 0.65]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0, -9.81]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [0.5, 0.5, 0.0], "max": [0.6, 0.6, 0.04]}],  # far away
    "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.6, 0.6, 0.6]},
              {"name": "block", "shape": "mesh", "file": str(ROOT / "boundaries" / "obstacle.stl"),
               "scale": 2.0, "translate": [0.3, 0.3, 0.1]},  # a 0.2 m cube, top at z = 0.2 m
              {"name": "ball", "shape": "sphere", "center": [0.3, 0.3, 0.33], "radius": 0.12,
               "fluid_side": "outside", "motion": {"type": "free", "density": 500.0, "locked": ["x", "y"]}}],
}


def test_a_large_body_lands_on_a_mesh_wall():
    """A ball of radius 0.12 m (6 s0, its centre beyond the mesh field's stored band) falls
    0.01 m onto a mesh cube: its contact points see the mesh (the broad phase does not skip a
    wall whose field has no value at the centre) and it stays on top, no deeper than h_n."""
    sim = Simulation.from_dict(copy.deepcopy(MESH_LANDING_3D), arch="cpu")
    ball = sim.bodies.bodies[0]
    block = sim.wall_geometry[1]
    reach = block.config.normal_distance_factor * sim.element_size
    deepest = np.inf
    while sim.time < MESH_LANDING_3D["case"]["end_time"]:
        sim.step()
        deepest = min(deepest, float(block.own_frame_distance(ball.world_points()).min()))
    assert sim.wall_contacts()["block"] > 0
    assert deepest > -reach, deepest
    assert ball.c[2] > 0.2 + 0.12 - reach
