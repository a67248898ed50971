"""Moving walls (walls/motion.py, walls/field.py poses): the field stays in the wall's frame.

- sampling a posed wall equals sampling the fixed wall at the back-transformed point, with
  the normal turned by the pose (exact up to float32: 1e-5 m, 1e-4);
- the wall velocity lin + spin x of a rotation is omega x (x - c) (1e-5 m/s);
- an element resting on a plate that moves up at 0.1 m/s is carried with it: after 0.4 s it
  has risen with the plate within 2 % of the plate's travel, at the plate's speed within 5 %,
  and the plate carries its weight within 1 %
  (free slip: only the normal motion carries; the tangential laws are issue 4's);
- a rotating paddle in still water (cases/rotating_paddle_2d.toml at s0 = 0.02 m) feels a
  torque opposing its rotation: mean over 0.35-0.7 s < 0 for omega = +2 rad/s and > 0 for
  omega = -2 rad/s, each by more than 5 standard errors of the mean (measured: -4.50 +- 0.07
  and +4.54 +- 0.07 N m/m).
"""

import copy

import numpy as np
import pytest
import taichi as ti

from conftest import TINY_CASE, paddle_2d
from taichi_sph import Simulation, backend
from taichi_sph.walls.field import WallSet
from taichi_sph.walls.geometry import Box
from taichi_sph.walls.motion import Motion
from taichi_sph.walls.sdf import voxelise

V = 0.01


@pytest.fixture(scope="module")
def posed_box():
    backend.init("cpu")
    shape = Box([0.3, 0.35], [0.6, 0.55])
    grid = voxelise(shape, [0.2, 0.2], [0.7, 0.7], V)
    walls = WallSet(2, [grid], ["outside"], [0], 1, backend.real_dtype(), moving=True)
    n_max = 4000
    x = ti.Vector.field(2, ti.f32, n_max)
    d = ti.field(ti.f32, n_max)
    n = ti.Vector.field(2, ti.f32, n_max)
    hit = ti.field(ti.i32, n_max)
    v = ti.Vector.field(2, ti.f32, n_max)

    @ti.kernel
    def run(count: ti.i32):
        for k in range(count):
            dk, nk, hk = walls.sample(0, x[k])
            d[k] = dk
            n[k] = nk
            hit[k] = hk
            v[k] = walls.velocity_at(0, x[k])

    def sample(pts):
        buf = np.zeros((n_max, 2), np.float32)
        buf[: len(pts)] = pts
        x.from_numpy(buf)
        run(len(pts))
        m = len(pts)
        return d.to_numpy()[:m], n.to_numpy()[:m], hit.to_numpy()[:m], v.to_numpy()[:m]

    return shape, walls, sample


def test_posed_sampling_matches_the_wall_frame(posed_box):
    shape, walls, sample = posed_box
    motion = Motion.from_config({"type": "rotation", "center": [0.45, 0.45], "angular_velocity": 1.3}, 2, None,
                                "<test>", "box")
    rot, trans = motion.pose(0.7)
    lin, spin = motion.velocity_field(0.7)
    walls.set_poses(rot[None], trans[None], lin[None], spin[None])
    rng = np.random.default_rng(7)
    x0 = rng.uniform([0.25, 0.27], [0.65, 0.63], size=(3000, 2))  # wall frame
    q, phi = shape.closest(x0)
    keep = (np.abs(phi) < 0.04) & (np.abs(phi) > 1e-3)
    # well inside the flat faces' range: the distance is exact there
    inner = np.all((q > shape.lo + 0.02) & (q < shape.hi - 0.02) | (np.abs(q - shape.lo) < 1e-12)
                   | (np.abs(q - shape.hi) < 1e-12), axis=1) & keep
    xw = x0 @ rot.T + trans
    d, n, hit, v = sample(xw)
    assert np.all(hit[keep] == 1)
    n_exact0 = (x0 - q) / np.abs(phi)[:, None] * np.sign(phi)[:, None]
    # outside, nearest point on a face and not a corner: the field is linear in those cells
    face = inner & (phi > 0) & (np.sum(np.abs(x0 - q) > 1e-12, axis=1) == 1)
    assert face.sum() > 500
    assert np.max(np.abs(d[face] - phi[face])) < 1e-5
    assert np.max(np.abs(n[face] - n_exact0[face] @ rot.T)) < 1e-4
    omega = 1.3
    r = xw - np.array([0.45, 0.45])
    assert np.max(np.abs(v - omega * np.stack([-r[:, 1], r[:, 0]], axis=1))) < 1e-5


def _plate_case():
    raw = copy.deepcopy(TINY_CASE)
    raw["case"].update(end_time=0.4, output_interval=0.1)
    raw["probes"] = []
    raw["fluid_blocks"] = [{"min": [0.1, 0.1], "max": [0.12, 0.12]}]  # one element, s0 = 0.02 m
    raw["walls"] = [{"name": "plate", "shape": "box", "min": [0.0, 0.05], "max": [0.4, 0.1],
                     "fluid_side": "outside", "damping_factor": 1.0,
                     "motion": {"type": "translation", "velocity": [0.0, 0.1]}}]
    return raw


@pytest.mark.validation  # 41 s (baseline)
def test_element_resting_on_a_rising_plate_is_carried():
    sim = Simulation.from_dict(_plate_case(), arch="cpu")
    assert sim.n_particles == 1
    y0 = float(sim.positions()[0, 1])
    sim.run(0.4)
    rise = float(sim.positions()[0, 1]) - y0
    assert abs(rise - 0.04) < 0.02 * 0.04, rise
    assert abs(float(sim.velocities()[0, 1]) - 0.1) < 0.05 * 0.1
    # at constant speed the plate carries the element's weight (measured 3.920 N/m, m g = 3.924)
    assert sim.wall_contacts()["plate"] == 1
    assert abs(-sim.wall_forces()["plate"][1] - sim.mass * 9.81) < 0.01 * sim.mass * 9.81


@pytest.fixture(scope="module")
def paddle_torques(shared_simulation):
    out = {}
    for omega in (2.0, -2.0):
        # +2 (the shipped speed): the build test_mesh_walls checks the seeding of, unstepped
        sim = shared_simulation("paddle_2d_coarse", paddle_2d)["sim"] if omega == 2.0 else paddle_2d(omega)
        assert sim.time == 0.0
        tz = []
        while sim.time < 0.7:
            sim.step()
            if sim.time > 0.35:
                tz.append(sim.wall_torques()["paddle"][2])
        out[omega] = np.array(tz)
    return out


@pytest.mark.validation  # 98 s (baseline, the fixture)
@pytest.mark.parametrize("omega", [2.0, -2.0])
def test_rotating_paddle_torque_opposes_rotation(paddle_torques, omega):
    tz = paddle_torques[omega]
    mean, se = tz.mean(), tz.std() / np.sqrt(len(tz))
    assert np.sign(mean) == -np.sign(omega)
    assert abs(mean) > 5 * se, (mean, se)


@pytest.mark.validation  # 12.5 s (baseline: a build)
def test_seeding_uses_the_pose_at_t0():
    """An oscillation with phase 90 deg starts displaced by its amplitude: the fluid is seeded
    around the wall where it is at t = 0, not where the geometry is written."""
    raw = copy.deepcopy(TINY_CASE)
    raw["probes"] = []
    raw["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.4, 0.2]}]
    raw["walls"] = [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4]},
                    {"name": "block", "shape": "box", "min": [0.1, 0.0], "max": [0.2, 0.1], "fluid_side": "outside",
                     "motion": {"type": "oscillation", "amplitude": 0.1, "frequency": 1.0, "direction": [1.0, 0.0],
                                "phase": 90.0}}]
    sim = Simulation.from_dict(raw, arch="cpu")
    x = sim.positions()
    s0 = sim.element_size
    eps = 1e-6  # a lattice point exactly s0/2 from the block is kept
    inside_posed = np.all((x > [0.2 - 0.5 * s0 + eps, -1.0]) & (x < [0.3 + 0.5 * s0 - eps, 0.1 + 0.5 * s0 - eps]),
                          axis=1)
    assert int(inside_posed.sum()) == 0  # nothing within s0/2 of the block where it is at t = 0
    in_written_place = np.all((x > [0.1, 0.0]) & (x < [0.2, 0.1]), axis=1)
    assert int(in_written_place.sum()) > 0  # where the geometry is written there is fluid
