"""Particle shifting (`method.particle_shifting`, taichi_sph/equations/shifting.py): the
step moves each element by -A h |v| dt grad C (faded at the free surface, capped), grad C is
the pair sum completed at a wall by the cut-off kernel field, and the key needs the wall
pressure correction.  Switched off (the default) the model is unchanged bit for bit: the
fingerprints of tests/test_pressure_correction.py run with it off."""

import numpy as np
import pytest

from taichi_sph import CaseError, Simulation
from taichi_sph.equations import shifting as S

A = 2.0
S0 = 0.01  # m


def _column(**method):
    """A 2D column 0.2 x 0.2 m (400 elements) in a 0.6 m wide tank: a small dam break."""
    return {
        "case": {"name": "shift", "dimension": 2, "end_time": 0.1, "output_interval": 0.1},
        "domain": {"min": [-0.05, -0.05], "max": [0.65, 0.35]},
        "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 15.0, "gravity": [0.0, -9.81]},
        "method": {"element_size": S0, "wall_pressure_correction": True, "particle_shifting": A, **method},
        "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.2, 0.2]}],
        "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0], "max": [0.6, 0.3]}],
    }


@pytest.fixture(scope="module")
def collapsing():
    sim = Simulation.from_dict(_column(), arch="cpu")
    sim.run(until=0.05)  # the column is moving
    return sim


@pytest.fixture(scope="module")
def capped():
    """The same with A = 2000: most shifts hit the cap of MAX_SHIFT s0."""
    raw = _column()
    raw["method"]["particle_shifting"] = 2000.0
    sim = Simulation.from_dict(raw, arch="cpu")
    sim.run(until=0.02)
    return sim, 2000.0


def _by_id(sim, arr):
    out = np.empty_like(arr)
    out[sim.ids()] = arr
    return out


@pytest.mark.parametrize("which", ["collapsing", "capped"])
def test_the_step_moves_each_element_by_the_shift(which, request):
    sim, a_coef = (request.getfixturevalue(which), A) if which == "collapsing" else request.getfixturevalue(which)
    x0, v0, a0 = (_by_id(sim, f()) for f in (sim.positions, sim.velocities, sim.accelerations))
    dt = sim.step()
    sh = sim.stepper.scheme.shifting
    n = sim.n_particles
    x1, v1 = _by_id(sim, sim.positions()), _by_id(sim, sim.velocities())
    conc = _by_id(sim, sh.conc.to_numpy()[:n].astype(float))
    grad = _by_id(sim, sh.grad.to_numpy()[:n].astype(float))
    drift = x0 + dt * (v0 + 0.5 * dt * a0)  # x(n+1) before the shift
    fade = np.clip((conc - S.C_NONE) / (S.C_FULL - S.C_NONE), 0.0, 1.0)
    expected = -(a_coef * sim.consts.h * np.linalg.norm(v1, axis=1) * dt * fade)[:, None] * grad
    size = np.linalg.norm(expected, axis=1)
    cap = S.MAX_SHIFT * S0
    expected *= np.minimum(1.0, cap / np.maximum(size, 1e-300))[:, None]
    moved = x1 - drift
    assert np.count_nonzero(size > 5e-7) > 100  # shifts ten times the tolerance below
    assert np.abs(moved - expected).max() < 5e-8  # m; f32 positions ~0.1 m
    if which == "capped":
        assert np.count_nonzero(size > cap) > 100  # the cap acts
        assert np.linalg.norm(moved, axis=1).max() < cap * (1 + 1e-4) + 5e-8


def test_wall_completes_the_concentration_gradient(collapsing):
    """On the floor, away from the column's sides: the pair sum alone points away from the
    wall (the missing support); the wall's -P cancels most of it."""
    sim = collapsing
    sim.evaluate()  # the rates (and C, grad C) of the current state
    sh = sim.stepper.scheme.shifting
    n = sim.n_particles
    x = sim.positions()
    grad = sh.grad.to_numpy()[:n].astype(float)
    rho = sim.densities()
    pick = np.nonzero((x[:, 1] < 2.5 * S0) & (x[:, 0] > 0.06) & (x[:, 0] < 0.14))[0]
    assert len(pick) >= 10
    radius = sim.kernel.radius
    pair = np.zeros((len(pick), 2))
    for k, i in enumerate(pick):
        xij = x[i] - x
        r = np.linalg.norm(xij, axis=1)
        near = (r > 0) & (r < radius)
        f = sim.kernel.grad_factor_host(r[near])
        pair[k] = np.sum((sim.consts.mass / rho[near] * f)[:, None] * xij[near], axis=0)
    wall = grad[pick] - pair  # the wall's part: -W_plane(d) n on a flat floor
    expected = -sim.kernel.plane_integral(x[pick, 1])
    free = x[pick, 1] >= S.WALLWARD_FREE * S0  # the first file's wallward part is taken out (below)
    assert np.count_nonzero(free) >= 5 and np.count_nonzero(~free) >= 5
    assert np.allclose(wall[free, 1], expected[free], rtol=2e-3, atol=1e-3)
    assert np.abs(wall[:, 0]).max() < 1e-3
    # the completed gradient across the wall is a fraction of the pair sum's
    assert np.abs(grad[pick, 1]).mean() < 0.2 * np.abs(pair[:, 1]).mean()
    # and the first file is never shifted into the floor: grad C . n <= 0 there
    assert grad[pick[~free], 1].max() <= 1e-4  # 1/m; the pair sum here is ~40 1/m


def test_shift_fades_out_at_the_free_surface(collapsing):
    sim = collapsing
    sh = sim.stepper.scheme.shifting
    n = sim.n_particles
    x = sim.positions()
    conc = sh.conc.to_numpy()[:n].astype(float)
    strip = np.nonzero((x[:, 0] > 0.03) & (x[:, 0] < 0.08))[0]  # the column's top, away from the wall
    top = strip[x[strip, 1] > x[strip, 1].max() - 0.5 * S0]
    rows = (x[:, 1] > 3 * S0) & (x[:, 1] < 0.1)
    bulk = rows & (x[:, 0] > 0.04) & (x[:, 0] < 0.1)
    wall = rows & (x[:, 0] < 2 * S0)  # the two files at the left wall, C completed by the wall
    assert conc[top].max() < S.C_NONE  # no shift in the top file
    assert np.abs(conc[bulk] - 1.0).max() < 0.015  # full shift inside (measured 1.005..1.007)
    assert conc[wall].min() > S.C_FULL and conc[wall].max() < 1.06  # and at the wall (1.003..1.039)


def test_needs_the_pressure_correction():
    with pytest.raises(CaseError, match=r"\[method\] particle_shifting: expected 0 unless "
                                        r"wall_pressure_correction = true"):
        Simulation.from_dict(_column(wall_pressure_correction=False), arch="cpu")
