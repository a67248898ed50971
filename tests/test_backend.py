"""Backend: no ti.init at import, several simulations per process, re-init detected."""

import subprocess
import sys

import pytest

from conftest import TINY_CASE
from taichi_sph import Simulation, backend


def test_import_does_not_initialise_taichi():
    code = ("import taichi_sph, taichi_sph.simulation, taichi_sph.cli\n"
            "from taichi.lang import impl\n"
            "assert impl.get_runtime().prog is None, 'ti.init was called at import'\n")
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.validation  # three builds and a re-initialisation: 40 s (baseline)
def test_simulations_one_after_another_and_reinit():
    a = Simulation.from_dict(TINY_CASE, arch="cpu")
    b = Simulation.from_dict(TINY_CASE, arch="cpu")
    a.step()
    b.step()
    assert a.time == pytest.approx(b.time)
    backend.init("cpu", "f64")  # another precision resets Taichi: `a` is gone
    try:
        with pytest.raises(RuntimeError, match="re-initialised"):
            a.step()
        c = Simulation.from_dict(TINY_CASE, arch="cpu", precision="f64")
        c.step()
        assert c.positions().dtype.name == "float64"
    finally:
        backend.init("cpu", "f32")


def test_unknown_arch_is_rejected():
    with pytest.raises(ValueError, match="arch"):
        backend.init("tpu")


def test_auto_never_picks_a_software_vulkan():
    """Mesa's lavapipe is a Vulkan device of type CPU: slower than the CPU backend (measured
    here: 55 ms per step of a 100-element case against 1 ms), so `auto` and `gpu` skip it."""
    import taichi as ti

    types = backend.vulkan_device_types()
    if not types or any(t != backend.VK_CPU_DEVICE for t in types):
        pytest.skip(f"needs a machine whose only Vulkan devices are software ones (device types: {types})")
    assert backend._resolve_gpu() != ti.vulkan
