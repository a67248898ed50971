"""Free bodies in water, 2D, against Archimedes and the metacentric criterion (docs/bodies.md):

- a box of relative density s = 0.7 (locked upright: x and rz, since s (1 - s) > 1/6 would roll
  it) floats with a draft within 2 % of 0.7 a (the issue's acceptance criterion);
- a square of s = 0.85 started 10 degrees off upright comes back to within 3 degrees of it
  (GM = a / (12 s) - a (1 - s) / 2 = 0.023 a > 0: stable);
- a square of s = 0.5 started 2 degrees off upright rolls past 30 degrees (GM < 0).

The draft is the far-field free surface less the bottom of the box: the surface is the top
element of each s0 column near the tank walls plus s0/2 (an element stands for the s0 x s0
cell around it), averaged over the columns and the samples.  Measured here (a = 20 s0,
method.wall_pressure_correction on): draft -1.06 %, the s = 0.85 square within 3 degrees from
2.0 s and at most 0.56 degrees over 2.5..3 s.  In a 0.6 x 0.25 m tank: draft -0.9 % (without
the correction +2.9 %; a = 10 s0: -3.9 % / +5.9 %); a = 10 s0 left the s = 0.85 square near 5.5
degrees, not resolving GM = 0.023 a = 0.23 s0.
"""

import math

import numpy as np
import pytest

from taichi_sph.simulation import Simulation

pytestmark = pytest.mark.validation  # three runs: ~25 s + ~60 s + ~10 s on this project's 2-core machine


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    """One CPU thread: the body's load is an atomic sum over the elements, whose order varies
    between runs on two threads, and the marginally stable square (GM = 0.23 s0) amplifies the
    last bits: on two threads the code of this change and of the two before it left it 3.2-3.8
    degrees off upright in three runs and under 3 in three others; on one thread (about as fast
    here) the run repeats."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TAICHI_SPH_CPU_THREADS", "1")
        yield

A = 0.1  # [m] side of the box
DEPTH = 0.15  # [m] water
WIDTH = 0.5  # [m] tank
G = 9.81
DRAFT_TOL = 0.02  # relative, the criterion
UPRIGHT_TOL = 3.0  # [deg]
LIFT = 0.001  # [m] the Archimedes box starts this much above its expected floating height
SETTLED = 0.01  # std of the draft over the window, relative to a
ROLLED = 30.0  # [deg]
# [m/s] ~7 sqrt(g H) for the roll-over run (a qualitative criterion, passed by 20 degrees); the
# others keep 10 sqrt(g H) = 12 m/s: at 9 m/s the s = 0.85 square still rocked to 3.02 degrees
# in the last 0.5 s of 3 s
STABILITY_SOUND_SPEED = 9.0


def _case(s0, rel, tilt_deg, end_time, locked=(), sound_speed=12.0, lift=0.0):
    """Tank of water DEPTH deep, a square of side A and relative density `rel` centred at its
    upright equilibrium, turned by `tilt_deg` (a polygon: the seeding leaves its inside dry)."""
    yc = DEPTH - rel * A + 0.5 * A + lift
    th = math.radians(tilt_deg)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    square = 0.5 * A * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    points = (square @ rot.T + [0.5 * WIDTH, yc]).tolist()
    return {
        "case": {"name": "floating", "dimension": 2, "end_time": end_time, "output_interval": 0.1,
                 "history_interval": 0.01},
        "domain": {"min": [-0.05, -0.05], "max": [WIDTH + 0.05, 0.45]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": sound_speed, "gravity": [0.0, -G]},
        "method": {"element_size": s0, "artificial_viscosity": 0.05, "wall_pressure_correction": True},
        "fluid_blocks": [{"min": [0.0, 0.0], "max": [WIDTH, DEPTH], "hydrostatic": True}],
        "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [WIDTH, 0.4], "damping_factor": 1.0},
                  {"name": "box", "shape": "polygon", "points": points, "fluid_side": "outside",
                   "damping_factor": 1.0,
                   "motion": {"type": "free", "density": 1000.0 * rel, "locked": list(locked)}}],
    }


def _surface(sim, s0):
    """Far-field free surface [m]: the top element of each s0 column within 0.1 m of the
    tank's side walls, plus s0/2, averaged."""
    x = sim.positions().astype(float)
    far = (x[:, 0] < 0.1) | (x[:, 0] > WIDTH - 0.1)
    cols = np.floor(x[far, 0] / s0).astype(int)
    top = np.full(cols.max() + 1, -np.inf)
    np.maximum.at(top, cols, x[far, 1])
    return float(top[np.isfinite(top)].mean()) + 0.5 * s0


def _run(raw, sample_from, every=0.02):
    """Run to the end time; samples (t, angle [deg], c, far-field surface) from `sample_from` [s]."""
    sim = Simulation.from_dict(raw, arch="cpu")
    body = sim.bodies.bodies[0]
    s0 = raw["method"]["element_size"]
    tilt = math.degrees(math.atan2(raw["walls"][1]["points"][1][1] - raw["walls"][1]["points"][0][1],
                                   raw["walls"][1]["points"][1][0] - raw["walls"][1]["points"][0][0]))
    out = []
    nxt = sample_from
    while sim.time < raw["case"]["end_time"]:
        sim.step()
        if sim.time >= nxt:
            out.append((sim.time, tilt + math.degrees(body.angle), body.c.copy(), _surface(sim, s0)))
            nxt += every
    x = sim.positions().astype(float)
    inside = sim.wall_geometry[1].own_frame_distance((x - body.c) @ body.rotation + body.c0)
    return out, body, inside


def test_archimedes_draft_of_a_locked_box():
    """s = 0.7, a = 20 s0, 1 s from rest 0.001 m (1.4 % of the draft) above the expected draft,
    so that it has to find its level: the mean draft over 0.3..1 s within 2 % of 0.7 a, its
    spread there below 1 % of a (at rest); no element inside the box at the end."""
    s0 = 0.005
    samples, body, inside = _run(_case(s0, 0.7, 0.0, 1.0, locked=("x", "rz"), lift=LIFT), sample_from=0.3)
    drafts = np.array([surf - (c[1] - 0.5 * A) for _, _, c, surf in samples])
    assert abs(drafts.mean() / (0.7 * A) - 1.0) < DRAFT_TOL, (drafts.mean(), 0.7 * A)
    assert drafts.std() < SETTLED * A, drafts.std()  # it came to rest (bobbing less than 1 % of a)
    assert inside.min() > 0.0


def test_stable_square_comes_back_upright():
    """s = 0.85 started 10 degrees off upright, a = 20 s0: every sample of the last 0.5 s
    of 3 s within 3 degrees of upright (measured: at most 0.56 degrees; within 3 from 2.0 s on)."""
    samples, _, inside = _run(_case(0.005, 0.85, 10.0, 3.0), sample_from=2.5)
    angles = np.array([a for _, a, _, _ in samples])
    assert np.abs(angles).max() < UPRIGHT_TOL, f"largest {np.abs(angles).max():.3f} deg in 2.5..3 s"
    assert inside.min() > 0.0


def test_unstable_square_rolls_over():
    """s = 0.5 started 2 degrees off upright (a = 10 s0 suffices): past 30 degrees within 1 s."""
    samples, _, _ = _run(_case(0.01, 0.5, 2.0, 1.0, sound_speed=STABILITY_SOUND_SPEED), sample_from=0.0)
    assert max(abs(a) for _, a, _, _ in samples) > ROLLED
