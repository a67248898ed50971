"""Wall probes ([[wall_probes]], taichi_sph/walls/wall_probes.py): the gauge patch's area
against closed forms, the reading against the wall's own load, and the input checks.  The
hydrostatic readings are in tests/test_hydrostatic_3d.py."""

import math

import numpy as np
import pytest

from taichi_sph import CaseError, Simulation
from taichi_sph.walls.mesh import primitive_mesh
from taichi_sph.walls.wall_probes import patch

R = 0.1  # m, gauge radius of the geometry checks


def _box():
    tm = primitive_mesh("box", min=[0.0, 0.0, 0.0], max=[1.0, 1.0, 1.0])  # 12 triangles
    return np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64)


def test_patch_on_a_face_is_the_disc():
    area, normal, distance, _ = patch(*_box(), [0.5, 0.5, 0.0], R)
    assert area == pytest.approx(math.pi * R * R, rel=2e-3)  # the two triangles' diagonal crosses the disc
    assert abs(normal[2]) == pytest.approx(1.0) and distance == pytest.approx(0.0, abs=1e-12)


def test_patch_by_an_edge_leaves_out_the_face_round_the_corner():
    h = 0.05  # m, the centre's height above the floor edge on the side face x = 0
    area, normal, _, _ = patch(*_box(), [0.0, 0.5, h], R)
    segment = R * R * math.acos(h / R) - h * math.sqrt(R * R - h * h)  # the disc below the edge
    assert area == pytest.approx(math.pi * R * R - segment, rel=2e-3)
    assert abs(normal[0]) == pytest.approx(1.0)


def _box_sdf(lo, hi):
    """Signed distance of points to the box lo..hi, > 0 outside (where the fluid is)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)

    def phi(p):
        q = np.abs(p - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
        return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)
    return phi


def test_patch_on_a_thin_plate_leaves_out_its_back():
    lo, hi = [0.0, 0.0, 0.0], [1.0, 1.0, 0.02]  # a plate 2 cm thick, wetted above
    tm = primitive_mesh("box", min=lo, max=hi)
    v, f = np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64)
    both, _, _, signed = patch(v, f, [0.5, 0.5, 0.02], R)
    assert not signed and both == pytest.approx(math.pi * R * R + math.pi * (R * R - 0.02 ** 2), rel=5e-3)
    top, normal, _, signed = patch(v, f, [0.5, 0.5, 0.02], R, _box_sdf(lo, hi))
    assert signed and normal[2] == pytest.approx(1.0)  # towards the fluid
    assert top == pytest.approx(math.pi * R * R, rel=2e-3)


def test_patch_in_2d_is_exact():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    cells = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
    assert patch(pts, cells, [0.5, 0.0], R)[0] == pytest.approx(2 * R, rel=1e-12)
    assert patch(pts, cells, [0.04, 0.0], R)[0] == pytest.approx(R + 0.04, rel=1e-12)  # not up the side wall


def _tank(**gauge):
    """A 2D tank 0.2 m wide with 0.1 m of water and one floor gauge."""
    return {
        "case": {"name": "gauge", "dimension": 2, "end_time": 0.1, "output_interval": 0.1},
        "domain": {"min": [-0.05, -0.05], "max": [0.25, 0.3]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, -9.81]},
        "method": {"element_size": 0.01, "artificial_viscosity": 0.05, "wall_pressure_correction": True},
        "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.2, 0.1]}],
        "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.2, 0.25],
                   "damping_factor": 1.0}],
        "probes": [{"name": "p_floor", "position": [0.1, 0.005], "quantity": "pressure"}],
        "wall_probes": [{"name": "g", "wall": "tank", "position": [0.1, 0.0], **gauge}],
    }


def test_a_gauge_over_the_whole_floor_reads_the_floor_load():
    # radius 0.2 m from the floor's middle: the whole floor, and (facing) none of the sides;
    # the free-slip sides take no vertical load, so the floor's is the tank's
    sim = Simulation.from_dict(_tank(radius=0.2), arch="cpu")
    sim.run(until=0.1)
    reading = sim.probe_values()["g"]
    floor_load = -sim.wall_forces()["tank"][1] / 0.2  # N/m over the floor's 0.2 m [Pa]
    assert reading == pytest.approx(floor_load, rel=1e-3)  # the gauge sees the state after the step
    assert 0.7 * 1000 * 9.81 * 0.1 < reading < 1.3 * 1000 * 9.81 * 0.1  # and the water is there
    assert sim.probe_columns() == ["p_floor", "g"]


def test_a_gauge_off_its_wall_is_refused():
    with pytest.raises(CaseError, match=r"\[\[wall_probes\]\] #1 \('g'\) position: expected a point on the "
                                        r"surface of wall 'tank'"):
        Simulation.from_dict(_tank(position=[0.1, 0.02]), arch="cpu")


def test_gauge_inputs_are_checked():
    raw = _tank()
    raw["wall_probes"][0]["wall"] = "tnak"
    with pytest.raises(CaseError, match=r"#1 \('g'\) wall: expected the name of a wall of the case \(tank\); "
                                        r"did you mean 'tank'\?"):
        Simulation.from_dict(raw, arch="cpu")
    raw = _tank()
    raw["wall_probes"][0]["name"] = "p_floor"
    with pytest.raises(CaseError, match=r"name: expected a name not used by another probe"):
        Simulation.from_dict(raw, arch="cpu")


def test_spheric2_comparison_on_a_synthetic_signal(tmp_path):
    """compare_spheric2 on a made-up P1 record: a step to 5 rho g H at t* = 1.70, then a
    plateau of 0.62 rho g H with a 10 % ripple from t* = 2.5 on."""
    from taichi_sph import validation as V

    depth, g, rho = 0.55, 9.81, 1000.0
    scale = rho * g * depth
    t = np.arange(0.0, 1.1, 0.001)
    ts = t * np.sqrt(g / depth)
    p = np.where(ts >= 1.70, 5.0, 0.0)
    p = np.where(ts >= 2.5, 0.62 * (1.0 + 0.1 * np.sin(2 * np.pi * t / 0.004)), p)
    with open(tmp_path / "probes.csv", "w") as fh:
        fh.write("time,p1,wall_p1\n")
        for a, b in zip(t, p * scale):
            fh.write(f"{a:.6f},{0.5 * b:.6f},{b:.6f}\n")
    ref = V.load_spheric2(V.Path(V.__file__).resolve().parents[1] / "cases" / "data" / "spheric2_kleefsman_2005.csv")
    r = V.compare_spheric2(tmp_path, depth, g, rho, ref)
    dt_star = 0.001 * np.sqrt(g / depth)
    assert abs(r["wall_p1"]["impact"] - 1.70) <= dt_star  # the first sample at or after the step
    assert r["wall_p1"]["plateau"] == pytest.approx(0.62, abs=2e-3)  # the ripple averages out
    assert r["wall_p1"]["peak"] == pytest.approx(5.0)
    assert r["p1"]["plateau"] == pytest.approx(0.31, abs=1e-3)
    (tmp_path / "probes.csv").write_text("time,p1\n0.0,0.0\n")
    with pytest.raises(ValueError, match="wall_p1"):
        V.compare_spheric2(tmp_path, depth, g, rho, ref)
