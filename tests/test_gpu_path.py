"""The GPU code path where no GPU is: Taichi's Vulkan backend over Mesa's software driver
(lavapipe) runs the same kernels and the same parallel binning, scan and reordering that a
GPU would, so a short dam break there must agree with the CPU backend to round-off.

Found by this test (Taichi 1.7.4, lavapipe): an atomic add into the i32 contact counts of the
wall-load struct, taken by the touching elements only, made the last, partly filled
workgroup of the force loop drop its writes: 32 of 800 elements had no acceleration at all, not even gravity.  The
counts are reals since.  Skipped where no Vulkan device works (package mesa-vulkan-drivers).
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from taichi_sph import backend

pytestmark = pytest.mark.validation  # per integrator two builds and 60 steps on a software GPU: ~30 s

ROOT = Path(__file__).resolve().parents[1]
STEPS = 60
# 800 elements: not a multiple of the 128-wide workgroups, so the last one is partly filled
OVERRIDES = ["method.element_size=0.05", "output.wall_loads=true"]

RUN = textwrap.dedent("""\
    import sys, numpy as np
    from taichi_sph import Simulation
    sim = Simulation.from_file({case!r}, overrides={overrides!r}, arch=sys.argv[1])
    out = {{"backend": np.array(sim.backend)}}
    order = np.argsort(sim.ids())
    out["a0"] = sim.accelerations()[order]
    while sim.steps < {steps}:
        sim.step()
    order = np.argsort(sim.ids())
    out["x"], out["v"], out["rho"] = sim.positions()[order], sim.velocities()[order], sim.densities()[order]
    out["fy"] = np.array(sim.wall_forces()["tank"][1])
    out["contacts"] = np.array(sim.wall_contacts()["tank"])
    maps = sim.wall_load_maps()["tank"]  # the contact list: an index from an integer atomic
    out["map_force"], out["map_contacts"] = maps["force"].sum(axis=0), np.array(maps["contacts"].sum())
    np.savez(sys.argv[2], **out)
    """)


def _run(arch: str, path: Path, env: dict, integrator: str) -> dict:
    code = RUN.format(case=str(ROOT / "cases" / "dam_break_2d.toml"),
                      overrides=OVERRIDES + [f"method.time_integrator={integrator}"], steps=STEPS)
    subprocess.run([sys.executable, "-c", code, arch, str(path)], check=True, env=env, cwd=ROOT, timeout=600,
                   stdout=subprocess.DEVNULL)
    return dict(np.load(path))


def _vulkan_works() -> bool:
    types = backend.vulkan_device_types()
    return bool(types)


@pytest.fixture(scope="module", params=["midpoint", "verlet"])
def runs(request, tmp_path_factory):
    """Both integrators (the Verlet one measured: positions within 2.4e-7 m, velocities 4.1e-5
    m/s of 0.29, densities 3.1e-4 kg/m3)."""
    if not _vulkan_works():
        pytest.skip("no Vulkan device here (install mesa-vulkan-drivers for lavapipe)")
    d = tmp_path_factory.mktemp("gpu_path")
    env = {**os.environ, "TAICHI_SPH_CPU_THREADS": "1"}
    cpu = _run("cpu", d / "cpu.npz", env, request.param)
    vk = _run("gpu", d / "vulkan.npz", {**env, backend.SOFTWARE_VULKAN_ENV: "1"}, request.param)
    return cpu, vk


def test_the_gpu_run_is_on_vulkan(runs):
    cpu, vk = runs
    assert str(cpu["backend"]) == "x64" and str(vk["backend"]) == "vulkan"


def test_every_element_has_its_rates(runs):
    """The regression: no element without an acceleration at t = 0 (the column's top rows
    were left at exactly 0, gravity included)."""
    cpu, vk = runs
    assert np.all(np.linalg.norm(vk["a0"], axis=1) > 0)
    scale = np.abs(cpu["a0"]).max()  # ~350 m/s2: the wall springs of the first layer
    assert np.abs(vk["a0"] - cpu["a0"]).max() < 1e-5 * scale  # measured 1.7e-7 of it


def test_vulkan_agrees_with_the_cpu(runs):
    """After 60 steps (measured: positions within 1.2e-7 m, velocities 1.3e-5 m/s of 0.35,
    densities 1.2e-4 kg/m3): f32 round-off of sums in another order, nothing more."""
    cpu, vk = runs
    assert np.abs(vk["x"] - cpu["x"]).max() < 1e-5  # m (s0 = 0.05 m)
    assert np.abs(vk["v"] - cpu["v"]).max() < 1e-3 * np.abs(cpu["v"]).max()
    assert np.abs(vk["rho"] - cpu["rho"]).max() < 1e-2  # kg/m3 of 1000
    assert float(vk["contacts"]) == float(cpu["contacts"])


def test_the_wall_load_maps_agree(runs):
    """The per-face loads come from a list of contacts filled through an integer atomic taken
    by the touching elements only: every contact is in it on Vulkan too."""
    cpu, vk = runs
    assert float(vk["map_contacts"]) == float(cpu["map_contacts"]) == float(cpu["contacts"])
    scale = np.abs(cpu["map_force"]).max()
    assert np.abs(vk["map_force"] - cpu["map_force"]).max() < 1e-4 * scale
    assert abs(float(vk["fy"]) - float(cpu["fy"])) < 1e-4 * abs(float(cpu["fy"]))
