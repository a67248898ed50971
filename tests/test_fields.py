"""The output-field registry (taichi_sph.fields) and the shared array helpers (taichi_sph.colours).

No Simulation is built here: a stand-in with the Simulation's read-out methods serves, so
the module runs in well under a second (test_viewer compares with a real Simulation)."""

import copy
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import TINY_CASE
from taichi_sph import fields
from taichi_sph.colours import nice_ticks, pad3, percentile_range
from taichi_sph.config import validate


def _config(thermal=False, no_slip=False):
    raw = copy.deepcopy(TINY_CASE)
    if thermal:
        raw["thermal"] = {"enabled": True}
        raw["fluid"].update(specific_heat=4180.0, thermal_conductivity=0.6, initial_temperature=300.0)
    if no_slip:
        raw["walls"][0]["boundary_type"] = "no_slip_laminar"
    return validate(raw, "<dict>", None)


class FakeSim:
    """The read-out methods fields.py may use, on three elements in 2D (float32 like f32 runs)."""

    def __init__(self, config):
        self.config = config
        self.v = np.array([[3.0, 4.0], [0.0, 0.0], [1.0, 0.0]], np.float32)

    def velocities(self):
        return self.v

    def pressures(self):
        return np.array([1.0, 2.0, 3.0], np.float32)

    def densities(self):
        return np.array([1000.0, 1001.0, 999.0], np.float32)

    def temperatures(self):
        if not self.config.thermal.enabled:
            raise RuntimeError("temperatures need [thermal] enabled = true")
        return np.array([300.0, 301.0, 302.0])

    def y_plus(self):
        return np.array([np.nan, 2.5, np.nan])


def test_field_names_follow_the_case():
    assert fields.field_names(_config()) == ["speed", "pressure", "density"]
    assert fields.field_names(_config(thermal=True)) == ["speed", "pressure", "density", "temperature"]
    assert fields.field_names(_config(no_slip=True)) == ["speed", "pressure", "density", "y_plus"]
    assert fields.field_names(_config(True, True)) == list(fields.FIELD_ORDER)
    assert fields.field_names(SimpleNamespace(config=_config(True))) == fields.field_names(_config(True))


def test_labels_units_and_frame_array_names():
    assert fields.field_label("speed") == "speed [m/s]"
    assert fields.field_label("velocity") == "velocity [m/s]"
    assert fields.field_label("density") == "density [kg/m3]"
    assert fields.field_label("y_plus") == "y_plus [-]"
    assert fields.field_label("vorticity") == "vorticity"  # any other point array: no unit
    assert fields.array_name("speed") == "velocity" and fields.array_name("pressure") == "pressure"
    assert fields.array_name("vorticity") == "vorticity"
    assert fields.wall_field_label("pressure") == "wall pressure [Pa]"
    assert fields.wall_field_label("force") == "wall force"
    assert fields.wall_field_names() == ["pressure", "shear"]
    assert fields.WALL_UNITS == {"pressure": "Pa", "shear": "Pa", "contacts": "-"}
    assert all(f.description for f in fields.FIELDS.values())


def test_field_values_from_the_read_out_methods():
    sim = FakeSim(_config())
    speed = fields.field_values(sim, "speed")
    assert speed.dtype == np.float64 and speed.tolist() == [5.0, 0.0, 1.0]
    assert fields.field_values(sim, "pressure").tolist() == [1.0, 2.0, 3.0]
    assert fields.field_values(sim, "density").dtype == np.float64
    y = fields.field_values(sim, "y_plus")  # readable without a no-slip wall (NaN there), as before
    assert np.isnan(y[0]) and y[1] == 2.5
    with pytest.raises(ValueError, match=r"^field 'temperature': no such field for this case \(fields: speed, pressure, density, y_plus\)$"):
        fields.field_values(sim, "temperature")
    with pytest.raises(ValueError, match=r"^field 'vorticity': no such field for this case \(fields: "):
        fields.field_values(sim, "vorticity")
    assert fields.field_values(FakeSim(_config(thermal=True)), "temperature").tolist() == [300.0, 301.0, 302.0]


def test_frame_arrays_keep_precision_and_follow_the_case():
    sim = FakeSim(_config())
    data = fields.frame_arrays(sim)
    assert list(data) == ["velocity", "pressure", "density"]
    assert data["velocity"].shape == (3, 2) and data["velocity"].dtype == np.float32
    full = fields.frame_arrays(FakeSim(_config(True, True)))
    assert list(full) == ["velocity", "pressure", "density", "temperature", "y_plus"]


def test_pad3_and_percentile_range():
    a = np.array([[1.0, 2.0]], np.float32)
    assert pad3(a).tolist() == [[1.0, 2.0, 0.0]] and pad3(a).dtype == np.float32
    assert pad3(a, float).dtype == np.float64
    b = np.zeros((4, 3))
    assert pad3(b) is b
    assert pad3(np.array([1.0, 2.0])).shape == (2,)  # a scalar array stays (N,)
    assert pad3(np.zeros((0, 2))).shape == (0, 3)
    assert percentile_range(np.linspace(0, 100, 101)) == (1.0, 99.0)
    assert percentile_range([np.nan, 4.0, np.inf]) == (4.0, 4.0)
    assert percentile_range([np.nan]) is None and percentile_range([]) is None
    assert percentile_range(np.arange(11.0), q=(10, 90)) == (1.0, 9.0)


def test_fields_imports_neither_taichi_nor_pyvista():
    code = ("import sys, taichi_sph.fields, taichi_sph.colours, taichi_sph.viewer, taichi_sph.output; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('taichi', 'pyvista', 'vtk', 'vtkmodules')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("lo, hi, ticks", [
    (0.0, 6.53, [0, 2, 4, 6]),  # the bar read 6.53, 4.9, 3.27, ...
    (0.1, 3.27, [0.5, 1.0, 1.5, 2.0, 2.5, 3.0]),
    (0.0, 1.0, [0, 0.25, 0.5, 0.75, 1.0]),
    (-3.2, 4.1, [-2, 0, 2, 4]),
    (0.0, 0.4123, [0, 0.1, 0.2, 0.3, 0.4]),
    (1e-5, 3.3e-5, [1e-5, 1.5e-5, 2e-5, 2.5e-5, 3e-5]),
])
def test_colour_bar_ticks_are_round_and_inside_the_range(lo, hi, ticks):
    got = nice_ticks(lo, hi)
    np.testing.assert_allclose(got, ticks, rtol=0, atol=1e-12 * (hi - lo))
    assert got[0] >= lo and got[-1] <= hi
    step = float(np.diff(got).mean())
    assert round(step / 10 ** np.floor(np.log10(step)), 9) in (1.0, 2.0, 2.5, 5.0)


def test_colour_bar_ticks_of_an_empty_range():
    assert nice_ticks(2.0, 2.0).tolist() == [2.0]
    assert nice_ticks(float("nan"), 1.0).size == 0
