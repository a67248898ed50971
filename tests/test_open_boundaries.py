"""Open boundaries (taichi_sph.openings, docs/open_boundaries.md): the buffer lattices, the
case checks, the inflow against rho U A in 2D and 3D for both profiles, switching on and
off, the mass balance, element ids, capacity, restart, and the open Poiseuille flow against
its closed form."""

import copy
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import write_case
from taichi_sph import Simulation
from taichi_sph.config import validate
from taichi_sph.errors import CaseError
from taichi_sph.openings.patches import inflow_volume, patches_of, speed

ROOT = Path(__file__).resolve().parents[1]
from taichi_sph.validation import OPEN_BALANCE_TOL as BALANCE_TOL
from taichi_sph.validation import OPEN_CENTRELINE_TOL as CENTRELINE_TOL
from taichi_sph.validation import OPEN_GRADIENT_TOL as GRADIENT_TOL
from taichi_sph.validation import OPEN_INFLOW_TOL as INFLOW_TOL
from taichi_sph.validation import evaluate

U_JET = 0.5  # m/s
JET_2D = {  # two 2D inlets side by side into an empty box, without gravity or walls
    "case": {"name": "jet2", "dimension": 2, "end_time": 0.16, "output_interval": 0.04, "history_interval": 0.01},
    "domain": {"min": [-0.03, -0.05], "max": [0.4, 0.35]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": 0.005},
    "fluid_blocks": [{"min": [0.3, 0.3], "max": [0.31, 0.31]}],  # a drop far from the jets
    "inlets": [
        {"name": "flat", "shape": "segment", "points": [[0.0, 0.0], [0.0, 0.1]], "normal": [1.0, 0.0],
         "velocity": U_JET, "start_time": 0.02, "end_time": 0.12},
        {"name": "curved", "shape": "segment", "points": [[0.0, 0.15], [0.0, 0.25]], "normal": [1.0, 0.0],
         "flow_rate": U_JET * 0.1, "profile": "parabolic"},
    ],
    "outlets": [  # nothing reaches it in the tests' time: it makes the capacity a runtime limit
        {"name": "far", "shape": "segment", "points": [[0.38, 0.1], [0.38, 0.2]], "normal": [-1.0, 0.0]},
    ],
}
JET_3D = {
    "case": {"name": "jet3", "dimension": 3, "end_time": 0.1, "output_interval": 0.05, "history_interval": 0.01},
    "domain": {"min": [-0.04, -0.1, -0.1], "max": [0.2, 0.3, 0.1]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0, 0.0]},
    "method": {"element_size": 0.01},
    "fluid_blocks": [{"min": [0.15, 0.25, 0.05], "max": [0.17, 0.27, 0.07]}],
    "inlets": [
        {"name": "round", "shape": "disc", "center": [0.0, 0.0, 0.0], "radius": 0.05, "normal": [1.0, 0.0, 0.0],
         "velocity": U_JET},
        {"name": "pipe", "shape": "disc", "center": [0.0, 0.18, 0.0], "radius": 0.05, "normal": [1.0, 0.0, 0.0],
         "velocity": U_JET, "profile": "parabolic"},
    ],
}


def _jet_2d(**method):
    raw = copy.deepcopy(JET_2D)
    raw["method"].update(method)
    return Simulation.from_dict(raw, arch="cpu")


@pytest.fixture(scope="module")
def jet_2d():
    sim = _jet_2d()
    series = []  # (t, totals) every 0.01 s
    series.append((sim.time, sim.boundary_totals()))
    while sim.time < 0.16 - 1e-9:
        sim.run(until=sim.time + 0.01)
        series.append((sim.time, sim.boundary_totals()))
    return sim, series


def _rate(series, name, t0, t1) -> float:
    """Mass flow [kg/s] of boundary `name` over [t0, t1], from the cumulative masses."""
    at = {round(t, 9): tot for t, tot in series}
    return (at[round(t1, 9)][name]["mass"] - at[round(t0, 9)][name]["mass"]) / (t1 - t0)


# --- host side ----------------------------------------------------------------------------
def test_buffer_lattices_hold_the_patch_area():
    cfg = validate(copy.deepcopy(JET_3D))
    rnd, pipe = patches_of(cfg)
    s0 = 0.01
    assert rnd.area == pytest.approx(np.pi * 0.05 ** 2)
    # every buffer element stands for s0^3: the layers' spacing makes up for the lattice's area
    assert len(rnd.lattice) * rnd.spacing * (rnd.area / len(rnd.lattice)) == pytest.approx(len(rnd.lattice) * s0 ** 3)
    assert rnd.layers == 3 and rnd.buffer_length == pytest.approx(3 * rnd.spacing)
    assert np.all(np.linalg.norm(rnd.lattice - rnd.center, axis=1) < 0.05)
    assert np.allclose((rnd.lattice - rnd.center) @ rnd.normal, 0.0)
    assert pipe.profile.mean() == pytest.approx(1.0) and pipe.profile.max() > 1.8  # 2 (1 - (r/a)^2) sampled
    flat, curved, far = patches_of(validate(copy.deepcopy(JET_2D)))
    assert len(flat.lattice) == 20 and flat.spacing == pytest.approx(0.005)
    assert curved.profile.mean() == pytest.approx(1.0) and curved.profile.max() == pytest.approx(1.5, abs=0.01)
    pts, f = curved.buffer_points()
    assert len(pts) == 20 * curved.layers and np.all(pts[:, 0] < 0) and np.all(pts[:, 0] > -curved.buffer_length)


def test_inlet_speed_schedules():
    cfg = validate(copy.deepcopy(JET_2D))
    flat, curved = cfg.inlets
    assert speed(flat, 0.1, 0.0) == 0.0 and speed(flat, 0.1, 0.05) == U_JET and speed(flat, 0.1, 0.12) == 0.0
    assert speed(curved, 0.1, 0.0) == pytest.approx(U_JET)  # flow_rate / area
    raw = copy.deepcopy(JET_2D)
    raw["inlets"][0].pop("velocity")
    raw["inlets"][0]["velocity_table"] = [[0.0, 0.0], [0.1, 1.0]]
    table = validate(raw).inlets[0]
    assert speed(table, 0.1, 0.05) == pytest.approx(0.5) and speed(table, 0.1, 0.13) == 0.0  # after end_time
    # the volume: the ramp's integral between start and end (0.02 .. 0.1 up, 0.1 .. 0.12 held at 1)
    assert inflow_volume(table, 0.1, 1.0) == pytest.approx(0.1 * (0.5 * (0.2 + 1.0) * 0.08 + 0.02))


@pytest.mark.parametrize("change, message", [
    (lambda r: r["inlets"][0].pop("velocity"), r"\[\[inlets\]\] #1 \('flat'\) velocity: expected exactly one of"),
    (lambda r: r["inlets"][0].update(flow_rate=0.1), r"expected exactly one of velocity, flow_rate"),
    (lambda r: r["inlets"][0].update(shape="disc"), r"#1 \('flat'\) shape: expected 'segment' in 2D"),
    (lambda r: r["inlets"][0].update(normal=[1.0, 0.2]), r"normal: expected a normal perpendicular to the segment"),
    (lambda r: r["inlets"][0].update(layers=10), r"#1 \('flat'\) layers: expected the patch and its buffer "
                                                  r"\(10 layers, 0.05 m deep behind it\) inside the domain"),
    (lambda r: r["inlets"][0].update(points=[[-0.02, 0.0], [-0.02, 0.1]]), r"#1 \('flat'\) points: expected the "
                                                                          r"patch and its buffer"),
    (lambda r: r["inlets"][0].update(velocity=-0.5), r"velocity: expected a number >= 0"),
    (lambda r: (r["inlets"][1].pop("flow_rate"), r["inlets"][1].update(velocity_table=[[0.0, 0.1], [1.0, -0.1]])),
     r"#2 \('curved'\) velocity_table: expected speeds U >= 0"),
    (lambda r: r["inlets"][0].update(temperature=300.0), r"temperature: expected no temperature while"),
    (lambda r: r["inlets"][0].update(density="hydrostatic"), r"free_surface: expected this key to be set"),
    (lambda r: r["outlets"][0].update(name="flat"), r"\[\[outlets\]\] #1 \('flat'\) name: expected a name not used"),
    (lambda r: r["outlets"][0].update(velocity="zero"), r"velocity: expected one of 'frozen', 'extrapolated'"),
    (lambda r: r["outlets"][0].update(points=[[-0.01, 0.0], [-0.01, 0.1]]),
     r"\[\[outlets\]\] #1 \('far'\) points: expected a buffer clear of the buffer of \[\[inlets\]\] #1 \('flat'\)"),
    (lambda r: r["inlets"][1].update(points=[[0.0, 0.05], [0.0, 0.15]]),
     r"#2 \('curved'\) points: expected a buffer clear of the buffer of \[\[inlets\]\] #1 \('flat'\)"),
])
def test_open_boundary_case_errors(change, message):
    raw = copy.deepcopy(JET_2D)
    change(raw)
    with pytest.raises(CaseError, match=message):
        validate(raw, "jet.toml")


def test_a_patch_inside_a_wall_is_refused_before_the_run(tmp_path):
    raw = copy.deepcopy(JET_2D)
    raw["walls"] = [{"name": "block", "shape": "box", "min": [-0.02, -0.04], "max": [0.01, 0.05],
                     "fluid_side": "outside"}]
    message = r"\[\[inlets\]\] #1 \('flat'\) points: expected a patch on the fluid side of the walls; 10 of its 20"
    with pytest.raises(CaseError, match=message):
        Simulation.from_dict(copy.deepcopy(raw), arch="cpu")
    case = write_case(tmp_path / "jet.toml", raw)
    done = subprocess.run([sys.executable, "-m", "taichi_sph", "info", case], capture_output=True, text=True,
                          timeout=300, cwd=ROOT)
    assert done.returncode == 2 and "jet.toml: [[inlets]] #1 ('flat') points: expected a patch" in done.stderr
    assert "Traceback" not in done.stderr


def test_parabolic_needs_a_segment_or_disc():
    raw = copy.deepcopy(JET_3D)
    raw["inlets"][1].update(shape="rectangle", size=[0.1, 0.05], up=[0.0, 1.0, 0.0])
    raw["inlets"][1].pop("radius")
    with pytest.raises(CaseError, match=r"profile: expected 'uniform' for a rectangle or polygon"):
        validate(raw, "jet.toml")


def test_capacity_that_cannot_hold_the_inflow_is_refused_before_the_run():
    raw = copy.deepcopy(JET_2D)
    raw.pop("outlets")
    raw["domain"]["capacity"] = 500
    with pytest.raises(CaseError, match=r"<dict>: \[domain\] capacity: expected at least \d+ elements: the inlets "
                                        r"bring about \d+ by the end time 0.16 s and nothing leaves"):
        Simulation.from_dict(raw, arch="cpu")


# --- inflow -------------------------------------------------------------------------------
def test_inflow_is_rho_u_a_for_both_profiles_2d(jet_2d):
    sim, series = jet_2d
    expected = 1000.0 * U_JET * 0.1  # kg/s per m depth
    for name, (t0, t1) in (("flat", (0.04, 0.12)), ("curved", (0.03, 0.16))):
        rate = _rate(series, name, t0, t1)
        assert abs(rate / expected - 1) < INFLOW_TOL, (name, rate, expected)


def test_inlet_switches_on_and_off_at_its_times(jet_2d):
    sim, series = jet_2d
    before = [tot["flat"]["elements"] for t, tot in series if t <= 0.02 + 1e-9]
    after = [tot["flat"]["elements"] for t, tot in series if t >= 0.125]
    assert before == [0] * len(before)
    assert len(set(after)) == 1 and after[0] > 0  # nothing more after end_time
    assert _rate(series, "flat", 0.13, 0.16) == pytest.approx(0.0, abs=1e-9)


def test_elements_balance_and_keep_unique_ids(jet_2d, tmp_path):
    sim, _ = jet_2d
    ids, zones = sim.ids(), sim.zones()
    assert len(np.unique(ids)) == len(ids)
    assert ids.max() == int(sim.openings.next_id[None]) - 1 > sim.n_initial  # numbered on, never reused
    tot = sim.boundary_totals()
    fluid0 = int(np.sum(sim._initial.zone < 0))
    assert sim.n_lost == 0 and tot["far"]["elements"] == 0
    assert int(np.sum(sim._initial.zone == 2 + 3)) == 0  # no fluid in front of the outlet at t = 0: its buffer empty
    assert int(np.sum(zones < 0)) == fluid0 + tot["flat"]["elements"] + tot["curved"]["elements"]


def test_inflow_3d_disc_both_profiles():
    sim = Simulation.from_dict(copy.deepcopy(JET_3D), arch="cpu")
    sim.run(until=0.02)
    start = sim.boundary_totals()
    sim.run(until=0.1)
    end = sim.boundary_totals()
    expected = 1000.0 * U_JET * np.pi * 0.05 ** 2  # kg/s
    for name in ("round", "pipe"):
        rate = (end[name]["mass"] - start[name]["mass"]) / 0.08
        assert abs(rate / expected - 1) < INFLOW_TOL, (name, rate, expected)
    vel = sim.velocities()[sim.zones() == 1]  # the pipe's buffer: 2 U (1 - (r/a)^2) along x
    r = np.hypot(*(sim.positions()[sim.zones() == 1][:, 1:] - [0.18, 0.0]).T)
    scale = sim.patches[1].profile_scale
    assert np.allclose(vel[:, 0], U_JET * scale * (1 - (r / 0.05) ** 2), rtol=1e-4, atol=1e-6)


def test_verlet_inflow_and_restart_bit_for_bit(tmp_path):
    sim = _jet_2d(time_integrator="verlet")
    sim.run(until=0.05)
    path = sim.save_checkpoint(tmp_path / "ck.npz")
    sim.run(until=0.08)
    x_a, ids_a, tot_a = sim.positions().copy(), sim.ids().copy(), sim.boundary_totals()
    again = Simulation.from_checkpoint(path, arch="cpu")
    again.run(until=0.08)
    assert np.array_equal(again.positions(), x_a) and np.array_equal(again.ids(), ids_a)
    assert again.boundary_totals()["flat"]["elements"] == tot_a["flat"]["elements"]
    rate = tot_a["flat"]["mass"] / (0.08 - 0.02)  # from its start time, counting the buffer's progress
    assert abs(rate / (1000.0 * U_JET * 0.1) - 1) < INFLOW_TOL


def test_resume_with_a_later_end_time_keeps_the_capacity(tmp_path):
    sim = _jet_2d()
    sim.run(until=0.03)
    path = sim.save_checkpoint(tmp_path / "ck.npz")
    later = Simulation.from_checkpoint(path, overrides=["case.end_time=0.3"], arch="cpu")
    assert later.state.capacity == sim.state.capacity  # the default estimate would follow the end time
    later.run(until=0.04)
    assert later.boundary_totals()["curved"]["elements"] > 0


def test_full_capacity_stops_the_run_with_files_kept(tmp_path):
    raw = copy.deepcopy(JET_2D)
    raw["domain"]["capacity"] = 260  # the start holds 4 + 2 x 60 buffer elements (the outlet's is empty)
    case = write_case(tmp_path / "jet.toml", raw)
    out = tmp_path / "run"
    done = subprocess.run([sys.executable, "-m", "taichi_sph", "run", case, "--out", str(out), "--arch", "cpu",
                           "--quiet"], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 1, done.stderr
    assert "capacity_full" in done.stderr and "[domain] capacity" in done.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stopped"] == "capacity_full" and summary["particles_final"] == 260
    rows = list(csv.DictReader((out / "boundaries.csv").open()))
    assert rows and int(rows[-1]["curved.elements"]) > 0
    assert (out / "frames" / "frame_000000.vtp").is_file()


# --- open Poiseuille (the shipped case) ------------------------------------------------------
@pytest.fixture(scope="module")
def open_poiseuille(tmp_path_factory):
    out = tmp_path_factory.mktemp("open_poiseuille")
    from taichi_sph.runner import run_case

    sim = Simulation.from_file(ROOT / "cases" / "poiseuille_open_2d.toml", arch="cpu",
                               overrides=["output.frames=false"])
    summary = run_case(sim, out, end_time=6.0)
    return sim, summary, out


@pytest.mark.validation
def test_open_poiseuille_profile_and_pressure_gradient(open_poiseuille):
    sim, summary, out = open_poiseuille
    assert summary["stopped"] == "end_time"
    U, H, mu = 0.01, 0.05, sim.config.fluid.viscosity
    rows = list(csv.DictReader((out / "probes.csv").open()))
    late = [r for r in rows if float(r["time"]) > 3.0]  # after the ramp (1.5 s) and 2.4 decay times
    u_c = np.mean([float(r["u_centre.x"]) for r in late])
    assert abs(u_c / (1.5 * U) - 1) < CENTRELINE_TOL, u_c
    xs = [p.position[0] for p in sim.config.probes if p.quantity == "pressure"]
    ps = [np.mean([float(r[p.name]) for r in late]) for p in sim.config.probes if p.quantity == "pressure"]
    slope = np.polyfit(xs, ps, 1)[0]
    assert abs(slope / (-12 * mu * U / H ** 2) - 1) < GRADIENT_TOL, slope


@pytest.mark.validation
def test_open_poiseuille_mass_balance(open_poiseuille):
    sim, summary, out = open_poiseuille
    assert summary["particles_lost"] == 0 and summary["mass_out_kg"] > 0.5 * summary["mass_in_kg"] > 0
    assert np.isfinite(sim.positions()).all() and len(sim.positions()) == summary["particles_final"]
    assert np.isnan(sim.y_plus()[sim.zones() >= 0]).all()  # the walls leave the buffers alone
    assert abs(summary["mass_balance_error"]) < BALANCE_TOL
    change = summary["fluid_mass_change_kg"]
    assert abs(change - (summary["mass_in_kg"] - summary["mass_out_kg"])) <= BALANCE_TOL * (
        summary["mass_in_kg"] + summary["mass_out_kg"])
    rows = list(csv.DictReader((out / "boundaries.csv").open()))
    late = [r for r in rows if float(r["time"]) > 3.0]
    inflow = np.mean([float(r["inflow.mass_flow"]) for r in late])
    assert abs(inflow / (1000.0 * 0.01 * 0.05) - 1) < INFLOW_TOL, inflow


@pytest.mark.validation
def test_validate_compares_the_open_poiseuille_run(open_poiseuille):
    sim, summary, out = open_poiseuille
    rep = evaluate(out)
    assert [c.passed for c in rep.checks] == [True] * 4
    r = rep.result
    assert r["window"][0] == pytest.approx(3.0) and r["window"][1] == pytest.approx(6.0)
    rows = [row for row in csv.DictReader((out / "probes.csv").open()) if float(row["time"]) > 3.0]
    assert r["centre"] == pytest.approx(np.mean([float(row["u_centre.x"]) for row in rows]))


# --- heat ------------------------------------------------------------------------------------
HOT_JET_2D = {  # a 2D water jet onto a hot plate, draining through an outlet under it
    "case": {"name": "hotjet", "dimension": 2, "end_time": 0.25, "output_interval": 0.05},
    "domain": {"min": [-0.4, -0.03], "max": [0.4, 0.25]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 30.0, "gravity": [0.0, -9.81],
              "specific_heat": 4180.0, "thermal_conductivity": 60.0, "initial_temperature": 300.0},
    "thermal": {"enabled": True},
    "method": {"element_size": 0.0025},
    "fluid_blocks": [{"min": [-0.02, 0.02], "max": [0.02, 0.025], "temperature": 330.0}],
    "walls": [{"name": "plate", "shape": "box", "min": [-0.05, 0.0], "max": [0.05, 0.02], "fluid_side": "outside",
               "boundary_type": "no_slip_laminar", "thermal_boundary_type": "fixed_temperature",
               "temperature": 360.0}],
    "inlets": [{"name": "nozzle", "shape": "segment", "points": [[-0.01, 0.2], [0.01, 0.2]], "normal": [0.0, -1.0],
                "velocity": 1.0, "temperature": 290.0}],
    "outlets": [{"name": "drain", "shape": "segment", "points": [[-0.4, -0.01], [0.4, -0.01]],
                 "normal": [0.0, 1.0]}],
}
ENERGY_TOL = 0.02  # the fluid's energy change against enthalpy in - out + wall heat + patch conduction, of the wall heat


def test_energy_balance_of_a_jet_on_a_hot_plate():
    sim = Simulation.from_dict(copy.deepcopy(HOT_JET_2D), arch="cpu")
    m_cp = sim.mass * 4180.0

    def energy():  # sum m c_p (T - T_ref) over the fluid [J/m]
        return m_cp * float(np.sum(sim.temperatures()[sim.zones() < 0] - 300.0))

    sim.run(until=0.05)
    e0, h0 = energy(), {k: v["enthalpy"] for k, v in sim.boundary_totals().items()}
    heat = conduction = 0.0  # [J/m] as each step's temperature update used them
    while sim.time < 0.25 - 1e-12:
        dt = sim.step(max_dt=0.25 - sim.time)
        heat += sim.wall_heat()["plate"] * dt
        conduction += sum(sim.boundary_conduction().values()) * dt
    e1, h1 = energy(), {k: v["enthalpy"] for k, v in sim.boundary_totals().items()}
    flows = (h1["nozzle"] - h0["nozzle"]) - (h1["drain"] - h0["drain"])
    assert heat > 0 and sim.boundary_totals()["drain"]["elements"] > 0 and sim.n_lost == 0
    assert set(sim.boundary_conduction()) == {"nozzle", "drain"}
    residual = (e1 - e0) - (flows + heat + conduction)
    # The inlet's smooth count runs ahead of or behind its whole elements by up to a layer
    # (8 m c_p |T_in - T_ref|); 0.2 s is 80 of its periods d_n / U = 2.5 ms, so that cancels.
    # Measured: the residual 1.8e-6 of the wall heat, the conduction 5.6e-4 of it (26 J/m).
    assert abs(residual) < 0.1 * abs(conduction) and abs(residual) < ENERGY_TOL * heat, (residual, heat, conduction)
