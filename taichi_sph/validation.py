"""Comparisons of shipped validation cases with their reference data.

    python -m taichi_sph.validation runs/dam_break_2d
    python -m taichi_sph.validation runs/hydrostatic_tank_2d

reads a finished run directory (frames, probes.csv, walls.csv, summary.json) and prints
how far the run is from the reference.  The same functions serve the tests.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

MAX_SHIFT = 0.3  # largest gate-opening delay absorbed in T (Martin & Moyce comparisons)
FIT_RANGE = (1.0, 3.0)  # T range of the front comparison
SPEED_RANGE = (1.5, 3.0)  # T range of the front-speed comparison
SETTLED_FRACTION = 2.0 / 3.0  # the hydrostatic tank is compared over the last third of its run


def load_martin_moyce(path) -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of both column widths of the n^2 = 2 series."""
    lines = [line for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    rows = list(csv.DictReader(lines))
    return np.array([float(r["T"]) for r in rows]), np.array([float(r["Z"]) for r in rows])


def _slope(t, z):
    return np.polyfit(t, z, 1)[0]


def front_fit(t_sim, z_sim, exp, max_shift: float = MAX_SHIFT) -> dict:
    """Best time shift of the simulated front (T, Z) onto the experiment and the errors.

    Z_sim(T - shift) is compared with Z_exp(T) for 1 < T < 3; the front speed dZ/dT is
    the least-squares slope over 1.5 < T < 3 of each."""
    t_exp, z_exp = exp
    sel = (t_exp > FIT_RANGE[0]) & (t_exp < FIT_RANGE[1])
    best = None
    for shift in np.arange(0.0, max_shift + 1e-9, 0.005):
        rel = np.abs(np.interp(t_exp[sel] - shift, t_sim, z_sim) - z_exp[sel]) / z_exp[sel]
        if best is None or rel.max() < best[1]:
            best = (float(shift), float(rel.max()))
    unshifted = np.abs(np.interp(t_exp[sel], t_sim, z_sim) - z_exp[sel]) / z_exp[sel]
    se = (t_exp > SPEED_RANGE[0]) & (t_exp < SPEED_RANGE[1])
    ss = (t_sim > SPEED_RANGE[0]) & (t_sim < SPEED_RANGE[1])
    speed_exp, speed_sim = _slope(t_exp[se], z_exp[se]), _slope(t_sim[ss], z_sim[ss])
    return {
        "shift": best[0],
        "max_rel_error": best[1],
        "unshifted_max_rel_error": float(unshifted.max()),
        "unshifted_mean_rel_error": float(unshifted.mean()),
        "speed_exp": float(speed_exp),
        "speed_sim": float(speed_sim),
        "speed_rel_error": float(abs(speed_sim - speed_exp) / speed_exp),
    }


def _frames(run_dir: Path):
    """(time, positions) of every frame listed in particles.pvd."""
    import xml.etree.ElementTree as ET

    import pyvista as pv

    root = ET.parse(run_dir / "particles.pvd").getroot()
    for ds in root.iter("DataSet"):
        yield float(ds.get("timestep")), np.asarray(pv.read(run_dir / ds.get("file")).points)


def compare_dam_break(run_dir: Path, width: float, gravity: float, data: Path) -> dict:
    t, z = [], []
    for time, pts in _frames(run_dir):
        if len(pts):
            t.append(time * np.sqrt(2 * gravity / width))
            z.append(pts[:, 0].max() / width)
    if not t or t[-1] < FIT_RANGE[1]:
        raise ValueError(f"{run_dir}: the frames end before T = {FIT_RANGE[1]:g}: run the case to its end time")
    return front_fit(np.array(t), np.array(z), load_martin_moyce(data))


def compare_hydrostatic(run_dir: Path, density: float, gravity: float, depth: float, settle: float) -> dict:
    """Mean probe pressures after `settle` [s] against rho g (H - z) (density [kg/m3],
    gravity [m/s2], depth H [m]), and the vertical load on the first wall (the tank)."""
    from .config import load

    case = load(run_dir / "case.toml")
    with open(run_dir / "probes.csv") as f:
        rows = [r for r in csv.DictReader(f) if float(r["time"]) > settle]
    with open(run_dir / "walls.csv") as f:
        wrows = [r for r in csv.DictReader(f) if float(r["time"]) > settle]
    if not rows or not wrows:
        raise ValueError(f"{run_dir}: no history after the settling time {settle:g} s: run the case to its end time")
    out = {"probes": {}}
    for p in case.probes:
        z = p.position[1]
        mean = float(np.nanmean([float(r[p.name]) for r in rows]))
        out["probes"][p.name] = {"z": z, "p": mean, "exact": density * gravity * (depth - z),
                                 "error_of_rho_g_H": (mean - density * gravity * (depth - z)) / (density * gravity * depth)}
    summary = json.loads((run_dir / "summary.json").read_text())
    s0 = case.method.element_size
    weight = summary["particles_final"] * density * s0 ** case.case.dimension * gravity
    wall = case.walls[0].name
    load_y = -float(np.mean([float(r[f"{wall}.fy"]) for r in wrows]))
    out["floor_load_over_weight"] = load_y / weight
    return out


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__.strip())
        return 2
    run_dir = Path(argv[0])
    summary = json.loads((run_dir / "summary.json").read_text())
    try:
        return _report(run_dir, summary)
    except ValueError as exc:
        print(f"taichi-sph: error: {exc}", file=sys.stderr)
        return 2


def _report(run_dir: Path, summary: dict) -> int:
    from .config import load

    root = Path(__file__).resolve().parents[1]
    case = load(run_dir / "case.toml")
    block = case.fluid_blocks[0]
    gravity = float(np.linalg.norm(case.fluid.gravity))
    if summary["case"].startswith("dam_break_2d"):
        width = block.max[0] - block.min[0]
        r = compare_dam_break(run_dir, width, gravity, root / "cases" / "data" / "martin_moyce_1952_surge_front_n2_2.csv")
        print(f"Martin & Moyce (1952), n^2 = 2, surge front Z(T) for {FIT_RANGE[0]} < T < {FIT_RANGE[1]}:")
        print(f"  unshifted: max {100 * r['unshifted_max_rel_error']:.1f} %, mean {100 * r['unshifted_mean_rel_error']:.1f} %")
        print(f"  best shift dT = {r['shift']:.3f}: max {100 * r['max_rel_error']:.1f} %")
        print(f"  front speed dZ/dT ({SPEED_RANGE[0]} < T < {SPEED_RANGE[1]}): {r['speed_sim']:.3f} vs "
              f"{r['speed_exp']:.3f} ({100 * r['speed_rel_error']:.1f} %)")
    elif summary["case"].startswith("hydrostatic_tank_2d"):
        settle = SETTLED_FRACTION * case.case.end_time
        r = compare_hydrostatic(run_dir, case.fluid.density, gravity, block.max[1] - block.min[1], settle)
        print(f"Hydrostatic tank, means over t > {settle:g} s:")
        for name, p in r["probes"].items():
            print(f"  {name:<16} z = {p['z']:.3f} m  p = {p['p']:9.1f} Pa  exact {p['exact']:9.1f} Pa  "
                  f"({100 * p['error_of_rho_g_H']:+.2f} % of rho g H)")
        print(f"  vertical tank load / fluid weight = {r['floor_load_over_weight']:.4f}")
    else:
        print(f"no reference data for case {summary['case']!r}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
