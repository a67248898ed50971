"""Fingerprints of short runs with the near-wall pressure correction off: a SHA-256 of the
state's bytes after a fixed number of steps, for the test that the switch off reproduces the
source model bit for bit (tests/test_pressure_correction.py).

    python tests/model_fingerprint.py

regenerates the reference (only when the source model itself is meant to change)."""

import hashlib
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STEPS = 40
REFERENCE = ROOT / "tests" / "data" / "correction_off_fingerprints.json"
# (case, overrides): walls of every kind the correction touches (box faces, a mesh, a moving
# wall, a free body, a no-slip turbulent wall, heated walls)
CASES = {
    "dam_break_2d": ("cases/dam_break_2d.toml", ["method.element_size=0.02"]),
    "funnel_3d": ("cases/funnel_3d.toml", []),
    "rotating_paddle_2d": ("cases/rotating_paddle_2d.toml", []),
    "floating_box_2d": ("cases/floating_box_2d.toml", ["method.element_size=0.02"]),
    "turbulent_channel_2d": ("cases/turbulent_channel_2d.toml", []),
    "heated_channel_2d": ("cases/heated_channel_2d.toml", []),
}


def statistics(arr) -> list[float]:
    """Per component the mean and the root mean square over the elements (float64)."""
    a = np.asarray(arr, np.float64).reshape(len(arr), -1)
    return np.concatenate([a.mean(axis=0), np.sqrt((a ** 2).mean(axis=0))]).tolist()


def fingerprint(case: str, overrides: list[str]) -> dict:
    from taichi_sph.simulation import Simulation

    sim = Simulation.from_file(ROOT / case, overrides + ["method.wall_pressure_correction=false"], arch="cpu")
    for _ in range(STEPS):
        sim.step()
    order = np.argsort(sim.ids())
    out = {"stats": {}}
    for key, arr in (("x", sim.positions()), ("v", sim.velocities()), ("rho", sim.densities())):
        out[key] = hashlib.sha256(np.ascontiguousarray(arr[order]).tobytes()).hexdigest()
        out["stats"][key] = statistics(arr)
    out["time"] = float(sim.time)
    out["wall_forces"] = {k: np.asarray(f, np.float64).tolist() for k, f in sorted(sim.wall_forces().items())}
    return out


if __name__ == "__main__":
    names = sys.argv[1:] or list(CASES)
    ref = json.loads(REFERENCE.read_text()) if REFERENCE.exists() else {}
    ref.update({n: fingerprint(*CASES[n]) for n in names})
    REFERENCE.write_text(json.dumps(ref, indent=1) + "\n")
