"""A tank of water settling to rest, probed along vertical lines: the shared measurement of
the hydrostatic tests (tests/test_hydrostatic_3d.py, tests/test_hydrostatic_floors.py)."""

import numpy as np

from taichi_sph import Simulation

RHO, G = 1000.0, 9.81  # kg/m3, m/s2
SAMPLE = 0.01  # s between the samples averaged


def settle(raw: dict, lines: dict, heights: np.ndarray, surface: float, end: float, window: float,
           wall: str = "tank") -> dict:
    """Run `raw` (a case dict) to `end` [s] with pressure probes at `heights` [m] on each of
    `lines` ({name: horizontal position}); average over the last `window` [s].  Returns
    {"error": {name: (p - rho g (surface - z)) / (rho g surface) per height}, "pressure": {name:
    mean p [Pa] per height}, "load": vertical load on `wall` over the fluid weight - 1, "means":
    {probes.csv column: mean over the window} (the case's wall probes too), "sim"}."""
    dim = raw["case"]["dimension"]
    raw = dict(raw)
    raw["probes"] = [{"name": f"{name}_{k}", "position": [float(c) for c in np.atleast_1d(xy)] + [float(z)],
                      "quantity": "pressure"}
                     for name, (xy, zs) in ((n, (xy, heights[n])) for n, xy in lines.items())
                     for k, z in enumerate(zs)]
    sim = Simulation.from_dict(raw, arch="cpu")
    weight = sim.total_mass() * G
    samples, loads = [], []
    t = 0.0
    while t < end - 1e-9:
        t += SAMPLE
        sim.run(until=t)
        if t > end - window - 1e-9:
            samples.append(sim.probe_values())
            loads.append(-sim.wall_forces()[wall][dim - 1])
    error, pressure = {}, {}
    for name in lines:
        zs = heights[name]
        pressure[name] = np.array([np.mean([s[f"{name}_{k}"] for s in samples]) for k in range(len(zs))])
        error[name] = (pressure[name] - RHO * G * (surface - zs)) / (RHO * G * surface)
    means = {c: float(np.mean([s[c] for s in samples])) for c in samples[0]}
    return {"error": error, "pressure": pressure, "load": float(np.mean(loads) / weight - 1.0), "means": means,
            "sim": sim}

