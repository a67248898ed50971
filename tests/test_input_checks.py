"""Cases that validate key by key but cannot run: errors name the key, warnings say why."""

import copy

import pytest

from conftest import TINY_CASE
from taichi_sph import CaseError, Simulation, backend, cli


def build(change):
    raw = copy.deepcopy(TINY_CASE)
    change(raw)
    return Simulation.from_dict(raw, arch="cpu")


@pytest.mark.parametrize("change,needle", [
    (lambda r: r["method"].update(element_size=1e-5), "[method] element_size"),
    (lambda r: r["walls"][0].update(voxel_size=1e-6), "[[walls]] #1 ('tank') voxel_size"),
    (lambda r: r["walls"].append({"name": "far", "shape": "plane", "point": [0.0, -50.0], "normal": [0.0, 1.0]}),
     "[[walls]] #2 ('far')"),
    (lambda r: r["walls"].append({"name": "away", "shape": "box", "min": [5.0, 5.0], "max": [6.0, 6.0],
                                  "fluid_side": "outside"}), "[[walls]] #2 ('away')"),
    (lambda r: r["walls"].append({"name": "block", "shape": "box", "min": [-0.01, -0.01], "max": [0.2, 0.3],
                                  "fluid_side": "outside"}), "[[fluid_blocks]] #1"),
])
def test_unrunnable_case_names_the_key(change, needle):
    with pytest.raises(CaseError) as err:
        build(change)
    assert needle in str(err.value) and "\n" not in str(err.value)


@pytest.mark.validation  # builds: 13.7 s (baseline)
def test_warnings():
    sim = build(lambda r: (r["method"].update(fixed_time_step=0.01, element_size=0.03)))
    text = " ".join(sim.warnings)
    assert "fixed_time_step" in text and "acoustic limit" in text
    assert "[[fluid_blocks]] #1" in text and "whole number" in text


@pytest.mark.validation  # a build and a step: 13.2 s (baseline)
def test_set_changes_runtime_parameters_only():
    sim = build(lambda r: None)
    sim.set("fluid.viscosity", 2e-3)
    sim.set("walls.tank.damping_factor", 0.4)
    assert sim.params.value("mu") == pytest.approx(2e-3)
    assert float(sim.params.wall.fd[0]) == pytest.approx(0.4)
    assert sim.config.fluid.viscosity == 2e-3
    sim.step()
    with pytest.raises(CaseError, match="element_size"):
        sim.set("method.element_size", 0.01)
    with pytest.raises(CaseError, match="viscosity"):
        sim.set("fluid.viscosity", -1.0)
    with pytest.raises(CaseError, match="wall grids were built for"):
        sim.set("walls.tank.normal_distance_factor", 10.0)


@pytest.mark.skipif(backend._resolve_gpu() is not None, reason="this machine has a GPU")
def test_gpu_asked_for_without_one_is_bad_input(tmp_path, capsys):
    from conftest import write_case

    case = write_case(tmp_path / "tiny.toml", TINY_CASE)
    assert cli.main(["info", str(case), "--arch", "gpu"]) == 2
    assert "--arch gpu" in capsys.readouterr().err
