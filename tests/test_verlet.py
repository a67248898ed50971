"""The one-loop Verlet integrator (``method.time_integrator = "verlet"``, docs/fluid.md
(F-22b), (F-22c)): one step equals its equations, filter included, the Euler steps come
where they should, the viscous terms see the state one step back, and a restart is bit for
bit."""

import copy

import numpy as np
import pytest

from conftest import TINY_CASE
from taichi_sph import Simulation
from taichi_sph.integrator import NO_HISTORY, ROBERT_ASSELIN

DT = 2e-4  # s, fixed
INTERVAL = 4  # verlet_euler_interval of the tests
STEPS_TAKEN = [DT, 0.5 * DT, DT, 0.8 * DT, DT, DT, 0.6 * DT, DT]  # s: unequal, so that dt(n-1) + dt != 2 dt


def verlet_case(**method) -> dict:
    raw = copy.deepcopy(TINY_CASE)
    raw["method"].update(time_integrator="verlet", verlet_euler_interval=INTERVAL, fixed_time_step=DT, **method)
    raw["fluid_blocks"][0]["initial_velocity"] = [0.3, -0.1]  # moving, so that v(n-1) != v(n)
    return raw


@pytest.fixture(scope="module")
def sim():
    return Simulation.from_dict(verlet_case(), arch="cpu")


def by_id(sim) -> dict:
    """The state in id order (the step re-sorts the elements)."""
    order = np.argsort(sim.ids())
    st = sim.state
    return {k: st.to_numpy(k)[order] for k in ("x", "v", "a", "rho", "drho", "v_prev", "rho_prev")}


def test_the_steps_follow_their_equations(sim):
    """After a reset the first step is an Euler step, the next INTERVAL - 1 are centred
    (F-22b) and filtered (F-22c), then an Euler step again; each equals its formula to f32
    round-off."""
    sim.reset()
    assert sim.stepper.verlet_steps[None] == NO_HISTORY
    kinds = []
    dt_prev = 0.0
    for n, dt in enumerate(STEPS_TAKEN):
        before = by_id(sim)
        assert sim.step(max_dt=dt) == dt
        after = by_id(sim)
        euler = sim.stepper.verlet_steps[None] == 0
        kinds.append("E" if euler else "V")
        b = before
        np.testing.assert_allclose(after["x"], b["x"] + dt * b["v"] + 0.5 * dt * dt * b["a"], rtol=0, atol=2e-7)
        if euler:
            v, rho = b["v"] + dt * b["a"], b["rho"] + dt * b["drho"]
        else:  # t(n+1) - t(n-1) = dt(n-1) + dt
            v, rho = b["v_prev"] + (dt_prev + dt) * b["a"], b["rho_prev"] + (dt_prev + dt) * b["drho"]
        dt_prev = dt
        np.testing.assert_allclose(after["v"], v, rtol=0, atol=2e-6)
        np.testing.assert_allclose(after["rho"], rho, rtol=1e-6, atol=0)
        if euler:
            np.testing.assert_array_equal(after["v_prev"], b["v"])
            np.testing.assert_array_equal(after["rho_prev"], b["rho"])
        else:  # the Robert-Asselin filter (F-22c)
            nu = ROBERT_ASSELIN
            np.testing.assert_allclose(after["v_prev"], b["v"] + nu * (after["v"] - 2 * b["v"] + b["v_prev"]),
                                       rtol=0, atol=2e-7)
            np.testing.assert_allclose(after["rho_prev"], b["rho"] + nu * (after["rho"] - 2 * b["rho"] + b["rho_prev"]),
                                       rtol=2e-7, atol=0)
    assert "".join(kinds) == "EVVVEVVV"
    assert np.abs(by_id(sim)["v"] - by_id(sim)["v_prev"]).max() > 1e-4  # the history is not trivial


def test_an_evaluation_forgets_the_history(sim):
    sim.reset()
    for _ in range(2):
        sim.step()
    assert sim.stepper.verlet_steps[None] == 1
    sim.evaluate()
    assert sim.stepper.verlet_steps[None] == NO_HISTORY
    s = by_id(sim)
    np.testing.assert_array_equal(s["v_prev"], s["v"])
    sim.step()
    assert sim.stepper.verlet_steps[None] == 0  # an Euler step


SHEAR = {  # a periodic shear flow v_x = U sin(k y): the viscous force is all the acceleration
    "case": {"name": "shear", "dimension": 2, "end_time": 0.01, "output_interval": 0.01},
    "domain": {"min": [0.0, 0.0], "max": [0.2, 0.2], "periodic": [True, True]},
    "fluid": {"density": 1000.0, "viscosity": 1.0, "sound_speed": 20.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": 0.02, "fixed_time_step": DT},
    "fluid_blocks": [{"min": [0.0, 0.0], "max": [0.2, 0.2], "hydrostatic": False}],
}


def _shear(integrator: str) -> Simulation:
    raw = copy.deepcopy(SHEAR)
    raw["method"]["time_integrator"] = integrator
    sim = Simulation.from_dict(raw, arch="cpu")
    y = sim.positions()[:, 1]
    sim.state.v.from_numpy(np.stack([0.5 * np.sin(2 * np.pi * y / 0.2), 0 * y], axis=1).astype(np.float32))
    sim.evaluate()
    return sim


def _acceleration_at(sim, x, v, rho, ids) -> np.ndarray:
    """The midpoint integrator's rates at a given state, in id order."""
    st = sim.state
    n = len(x)
    for f, a in ((st.x, x), (st.v, v), (st.rho, rho)):
        full = f.to_numpy()
        full[:n] = a
        f.from_numpy(full)
    full = st.id.to_numpy()
    full[:n] = ids
    st.id.from_numpy(full)
    sim.evaluate()
    return st.to_numpy("a")[np.argsort(sim.ids())]


def test_the_viscous_terms_see_the_velocity_one_step_back():
    """After a centred step the acceleration is the viscous force of v(n), the velocity
    before the step, not of v(n+1): the midpoint integrator's force loop at (x(n+1), v(n))
    gives it to round-off, at (x(n+1), v(n+1)) it differs (a made-up history makes the
    step change v by half)."""
    sim = _shear("verlet")
    sim.step()
    sim.state.v_prev.from_numpy(0.5 * sim.state.v.to_numpy())  # a made-up history: v(n+1) ~ v(n) / 2
    sim.step()  # centred
    assert sim.stepper.verlet_steps[None] == 1
    st = sim.state
    x, v, v_prev, rho, rho_prev, ids = (st.to_numpy(k) for k in ("x", "v", "v_prev", "rho", "rho_prev", "id"))
    a = st.to_numpy("a")[np.argsort(ids)]
    assert np.abs(rho - rho_prev).max() < 1e-3  # no compression: the pressure plays no part
    ref = _shear("midpoint")
    lagged = _acceleration_at(ref, x, v_prev, rho, ids)
    present = _acceleration_at(ref, x, v, rho, ids)
    scale = np.abs(a).max()
    assert scale > 0.5 * 1e-3 * (2 * np.pi / 0.2) ** 2 * 0.5  # m/s2: half of nu k^2 U, the shear flow's
    change = np.abs(present - lagged).max()
    assert change > 0.3 * scale  # the check below can fail
    np.testing.assert_allclose(a, lagged, rtol=0, atol=0.02 * change)


def test_a_restart_is_bit_identical(tmp_path):
    raw = verlet_case()
    raw["thermal"] = {"enabled": True}
    raw["fluid"].update(specific_heat=4000.0, thermal_conductivity=0.6, initial_temperature=300.0)
    raw["walls"][0].update(boundary_type="no_slip_laminar", thermal_boundary_type="fixed_temperature",
                           temperature=320.0)
    sim = Simulation.from_dict(raw, arch="cpu")
    for _ in range(6):  # the checkpoint lands inside a run of centred steps
        sim.step()
    sim.save_checkpoint(tmp_path / "half.npz")
    for _ in range(6):
        sim.step()
    straight = sim.checkpoint_arrays()
    resumed = Simulation.from_checkpoint(tmp_path / "half.npz", arch="cpu")
    for _ in range(6):
        resumed.step()
    again = resumed.checkpoint_arrays()
    assert straight.keys() == again.keys()
    for k in straight:
        assert np.array_equal(straight[k], again[k], equal_nan=True), k
    assert "particles/v_prev" in straight and "particles/dTdt" in straight


def test_verify_takes_the_settings_to_compare(tmp_path):
    """`taichi-sph verify --set method.time_integrator=verlet` runs every validation case with
    the key after the quick settings, as another run than without it (not reused)."""
    from taichi_sph.study.verify import QUICK, verify_tasks

    plain = verify_tasks(tmp_path, quick=True)
    other = verify_tasks(tmp_path, quick=True, overrides=["method.time_integrator=verlet"])
    for a, b in zip(plain, other):
        assert b.overrides == QUICK[a.name] + ["method.time_integrator=verlet"]
        assert a.identity() != b.identity()


def test_info_counts_the_history(tmp_path):
    """`taichi-sph info`'s bytes per element and checkpoint size count v(n-1), rho(n-1) (and
    dT/dt) in place of the midpoint density; a written checkpoint holds that much per element."""
    from taichi_sph import checkpoint, state

    assert state.particle_bytes(2, False, 4, history=True) - state.particle_bytes(2, False, 4) == 4 * 2
    sim = Simulation.from_dict(verlet_case(), arch="cpu")
    assert sim.info()["memory_bytes"]["per_particle"] == state.particle_bytes(2, False, 4, history=True) + 12
    sim.save_checkpoint(tmp_path / "c.npz")
    arrays, _ = checkpoint.read(tmp_path / "c.npz")
    n = sim.n_particles
    per_element = sum(a.nbytes for k, a in arrays.items() if k.startswith("particles/") and a.ndim >= 1 and len(a) == n)
    assert per_element == checkpoint.bytes_per_element(2, False, False, 4, history=True) * n


def test_the_wall_outputs_see_the_forces_velocity():
    """The load maps and wall probes re-evaluate the contacts after a step with the velocity
    the step's wall forces saw (v one step back): the maps sum to the wall's load."""
    raw = verlet_case()
    raw["walls"][0].update(boundary_type="no_slip_laminar", damping_factor=0.5)  # the dashpot: v matters
    raw["output"] = {"wall_loads": True}
    raw["wall_probes"] = [{"name": "floor", "wall": "tank", "position": [0.05, 0.0]}]
    sim = Simulation.from_dict(raw, arch="cpu")
    for _ in range(12):
        sim.step()
    load = np.asarray(sim.wall_forces()["tank"], float)
    maps = sim.wall_load_maps()["tank"]
    np.testing.assert_allclose(maps["force"].sum(axis=0), load, rtol=1e-5, atol=1e-6 * np.abs(load).max())
    assert np.isfinite(sim.probe_values()["floor"]) and sim.probe_values()["floor"] > 0.0
