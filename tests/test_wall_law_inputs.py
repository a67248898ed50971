"""Case-file keys of the wall laws and the thermal model: validation, output columns, API.

The physics of these keys is checked elsewhere (test_wall_laws, test_no_slip_contact,
test_thermal, test_startup_flows, test_turbulent_channel); here: bad input names the key,
the files carry the new columns and arrays, and runtime changes take effect.
"""

import copy
import csv
import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from conftest import TINY_CASE, write_case
from taichi_sph import CaseError, Simulation, cli
from taichi_sph.config import validate
from taichi_sph.runner import run_case

THERMAL = {"specific_heat": 4180.0, "thermal_conductivity": 0.6, "initial_temperature": 300.0}


def thermal_case(**wall):
    """The tiny tank case with heat on and the tank held at 350 K (plus `wall` keys)."""
    raw = copy.deepcopy(TINY_CASE)
    raw["thermal"] = {"enabled": True}
    raw["fluid"].update(THERMAL)
    raw["walls"][0].update({"thermal_boundary_type": "fixed_temperature", "temperature": 350.0,
                            "boundary_type": "no_slip_turbulent", **wall})
    raw["probes"].append({"name": "T_low", "position": [0.05, 0.05], "quantity": "temperature"})
    return raw


def _fail(raw):
    with pytest.raises(CaseError) as err:
        validate(raw, "case.toml")
    return str(err.value)


@pytest.mark.parametrize("change,needle", [
    (lambda r: r["fluid"].pop("specific_heat"), "case.toml: [fluid] specific_heat: expected this key to be set"),
    (lambda r: r["fluid"].pop("thermal_conductivity"), "[fluid] thermal_conductivity: expected this key"),
    (lambda r: r["fluid"].pop("initial_temperature"), "[fluid] initial_temperature: expected this key"),
    (lambda r: r["walls"][0].pop("temperature"), "[[walls]] #1 ('tank') temperature: expected this key to be set "
                                                 "with thermal_boundary_type = \"fixed_temperature\""),
    (lambda r: r["walls"][0].update(thermal_boundary_type="adiabatic"),
     "[[walls]] #1 ('tank') thermal_boundary_type: expected \"fixed_temperature\""),
    (lambda r: r["walls"][0].update(thermal_boundary_type="hot"), "thermal_boundary_type: expected one of 'adiabatic'"),
    (lambda r: r["walls"][0].update(boundary_type="no_slip"), "boundary_type: expected one of 'free_slip', "
                                                              "'no_slip_laminar', 'no_slip_turbulent'"),
    (lambda r: r["fluid"].update(viscosity=0.0), "[[walls]] #1 ('tank') boundary_type: expected 'free_slip' with "
                                                 "[fluid] viscosity = 0"),
    (lambda r: r["walls"][0].update(roughness=-1e-3), "[[walls]] #1 ('tank') roughness: expected a number >= 0"),
    (lambda r: r["walls"][0].update(temperature=-5.0), "[[walls]] #1 ('tank') temperature: expected a number > 0 [K]"),
    (lambda r: r["walls"][0].update(distance_floor_factor=2.0), "distance_floor_factor: expected a floor no larger "
                                                                "than tangential_distance_factor"),
    (lambda r: r["fluid"].update(viscosity=1e-3, thermal_conductivity=60.0, specific_heat=100.0),
     "wall_prandtl_number: expected a wall Prandtl number for which the two T+ branches"),  # Pr = 0.0017
    (lambda r: r["thermal"].update(enabled=False), "[[probes]] #3 ('T_low') quantity: expected a quantity other "
                                                   "than 'temperature'"),
    (lambda r: r["thermal"].update(on=True), "[thermal] on: no such key (known keys: enabled)"),
])
def test_bad_thermal_and_wall_law_input_names_the_key(change, needle):
    raw = thermal_case()
    change(raw)
    msg = _fail(raw)
    assert needle in msg and "\n" not in msg


def test_defaults():
    cfg = validate(thermal_case())
    w = cfg.walls[0]
    assert (w.kappa, w.log_law_e, w.viscous_sublayer_y_plus) == (0.4187, 9.793, 11.225)
    assert (w.roughness, w.wall_prandtl_number, w.distance_floor_factor) == (0.0, 0.85, 0.25)
    assert cfg.method.wall_diffusion_correction is True
    plain = validate(copy.deepcopy(TINY_CASE))
    assert plain.thermal.enabled is False and plain.walls[0].boundary_type == "free_slip"
    assert plain.walls[0].thermal_boundary_type == "adiabatic" and plain.walls[0].temperature is None


def test_cli_exits_2_on_a_bad_thermal_key(tmp_path, capsys):
    raw = thermal_case()
    raw["walls"][0].pop("temperature")
    code = cli.main(["run", write_case(tmp_path / "bad.toml", raw), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "[[walls]] #1 ('tank') temperature" in err and "Traceback" not in err


def test_thermal_keys_without_the_thermal_model_warn():
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"][0].update(thermal_boundary_type="fixed_temperature", temperature=350.0)
    raw["fluid_blocks"][0]["temperature"] = 320.0
    sim = Simulation.from_dict(raw, arch="cpu")
    text = " ".join(sim.warnings)
    assert "[[walls]] 'tank' thermal_boundary_type" in text and "[[fluid_blocks]] #1 temperature" in text
    assert "no effect while [thermal] enabled is false" in text
    assert sim.wall_heat() == {"tank": 0.0}
    with pytest.raises(RuntimeError, match="thermal"):
        sim.temperatures()


@pytest.fixture(scope="module")
def thermal_run(tmp_path_factory):
    """The tiny case run to its end with heat and a turbulent tank: (out dir, sim)."""
    out = tmp_path_factory.mktemp("thermal_run")
    sim = Simulation.from_dict(thermal_case(), arch="cpu")
    summary = run_case(sim, out)
    assert summary["stopped"] == "end_time"
    return out, sim


def _rows(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


@pytest.mark.validation  # reads the thermal run: 25 s (baseline)
def test_walls_csv_carries_heat_shear_and_friction_velocity(thermal_run):
    out, sim = thermal_run
    header, rows = _rows(out / "walls.csv")
    assert header[-4:] == ["tank.heat", "tank.shear", "tank.u_tau", "tank.y_plus"]
    last = dict(zip(header, rows[-1]))
    assert float(last["tank.heat"]) == pytest.approx(sim.wall_heat()["tank"], rel=1e-6)
    assert float(last["tank.heat"]) > 0  # a 350 K tank heats 300 K water
    shear = sim.wall_shear()["tank"]
    for key in ("shear", "u_tau", "y_plus"):
        assert float(last[f"tank.{key}"]) == pytest.approx(shear[key], rel=1e-6)
        assert shear[key] > 0
    # the mean shear is rho u_tau^2 averaged over the contacts: at least rho (mean u_tau)^2
    assert shear["shear"] >= 1000.0 * shear["u_tau"] ** 2 * 0.99


@pytest.mark.validation  # reads the thermal run: 25 s (baseline)
def test_frames_carry_temperature_and_y_plus(thermal_run):
    import pyvista as pv

    out, sim = thermal_run
    files = [ds.get("file") for ds in ET.parse(out / "particles.pvd").getroot().iter("DataSet")]
    last = pv.read(out / files[-1])
    assert set(last.point_data.keys()) >= {"temperature", "y_plus"}
    np.testing.assert_allclose(np.sort(last.point_data["temperature"]), np.sort(sim.temperatures()), rtol=1e-6)
    first = pv.read(out / files[0])
    np.testing.assert_array_equal(first.point_data["temperature"], 300.0)
    y = np.asarray(last.point_data["y_plus"])
    x = np.asarray(last.points)[:, :2]
    d = np.min([x[:, 0], 0.4 - x[:, 0], x[:, 1], 0.4 - x[:, 1]], axis=0)  # to the nearest tank face [m]
    np.testing.assert_array_equal(np.isfinite(y), d < TINY_CASE["method"]["element_size"])  # h_t = s0; NaN beyond
    assert np.all(y[np.isfinite(y)] > 0)


@pytest.mark.validation  # reads the thermal run: 25 s (baseline)
def test_temperature_probe(thermal_run):
    out, sim = thermal_run
    header, rows = _rows(out / "probes.csv")
    assert "T_low" in header
    col = header.index("T_low")
    assert float(rows[0][col]) == pytest.approx(300.0, rel=1e-6)
    assert 300.0 < float(rows[-1][col]) < 350.0
    assert sim.probe_values()["T_low"] == pytest.approx(float(rows[-1][col]), rel=1e-5)


@pytest.mark.validation  # a thermal build: 10.5 s (baseline)
def test_block_temperatures_and_runtime_wall_temperature():
    raw = thermal_case()
    raw["fluid_blocks"] = [{"min": [0.0, 0.0], "max": [0.1, 0.1], "temperature": 280.0},
                           {"min": [0.2, 0.0], "max": [0.3, 0.1]}]
    sim = Simulation.from_dict(raw, arch="cpu")
    x, t = sim.positions(), sim.temperatures()
    np.testing.assert_array_equal(t[x[:, 0] < 0.15], 280.0)
    np.testing.assert_array_equal(t[x[:, 0] > 0.15], 300.0)  # the fluid's initial_temperature
    sim.set("walls.tank.temperature", 300.0)
    assert float(sim.params.wall.T[0]) + sim.consts.t_ref == 300.0  # stored relative to T_ref
    assert "thermal" in sim.info()["time_step_limits_s"]
    info = sim.info()
    assert "fixed temperature 300 K" in info["wall_laws"]["tank"] and "y+_T = 5.7" in info["wall_laws"]["tank"]
    assert info["thermal"]["prandtl"] == pytest.approx(1e-3 * 4180.0 / 0.6)
    assert math.isclose(info["thermal"]["diffusivity_m2_s"], 0.6 / (1000.0 * 4180.0))
