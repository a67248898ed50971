"""Comparisons of shipped validation cases with their reference data.

    python -m taichi_sph.validation runs/dam_break_2d
    python -m taichi_sph.validation runs/hydrostatic_tank_2d
    python -m taichi_sph.validation runs/poiseuille_2d          (also couette_2d)
    python -m taichi_sph.validation runs/turbulent_channel_2d
    python -m taichi_sph.validation runs/heated_plate_2d       (also heated_channel_2d)

reads a finished run directory (frames, probes.csv, walls.csv, summary.json) and prints
how far the run is from the reference.  The same functions serve the tests.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

from .walls.law_registry import THERMAL_WALLS

MAX_SHIFT = 0.3  # largest gate-opening delay absorbed in T (Martin & Moyce comparisons)
FIT_RANGE = (1.0, 3.0)  # T range of the front comparison
SPEED_RANGE = (1.5, 3.0)  # T range of the front-speed comparison
SETTLED_FRACTION = 2.0 / 3.0  # the hydrostatic tank and the channel: compared over the last third of the run
SERIES_TOL = 1e-5  # the start-up series formulas against the values of their CSV files
FRAME_TIME_TOL = 1e-6  # relative: a frame at a reference time t* (frames land on their times)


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


def _frame_data(run_dir: Path, *names):
    """(time, positions, {name: point array}) of every frame listed in particles.pvd."""
    import xml.etree.ElementTree as ET

    import pyvista as pv

    root = ET.parse(run_dir / "particles.pvd").getroot()
    for ds in root.iter("DataSet"):
        mesh = pv.read(run_dir / ds.get("file"))
        yield float(ds.get("timestep")), np.asarray(mesh.points), {n: np.asarray(mesh.point_data[n]) for n in names}


def compare_dam_break(run_dir: Path, width: float, gravity: float, data: Path) -> dict:
    t, z = [], []
    for time, pts, _ in _frame_data(run_dir):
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


# --- start-up Poiseuille and Couette flow (Morris, Fox & Zhu 1997) ------------------------


def _read_rows(path) -> list[dict]:
    lines = [line for line in Path(path).read_text().splitlines() if line.strip() and not line.startswith("#")]
    return [{k: float(v) for k, v in r.items()} for r in csv.DictReader(lines)]


def poiseuille_series(t_star: float, eta, terms: int = 200) -> np.ndarray:
    """u / u_max of start-up plane Poiseuille flow, u_max = F L^2 / (8 nu), at t* = nu t / L^2
    and eta = y / L (the formula of cases/data/poiseuille_startup_series.csv, 200 terms)."""
    eta = np.asarray(eta, float)
    n = 2 * np.arange(terms)[:, None] + 1
    modes = 32.0 / (np.pi ** 3 * n ** 3) * np.sin(n * np.pi * eta[None]) * np.exp(-(n ** 2) * np.pi ** 2 * t_star)
    return 4.0 * eta * (1.0 - eta) - modes.sum(axis=0)


def couette_series(t_star: float, eta, terms: int = 2000) -> np.ndarray:
    """u / v0 of start-up plane Couette flow, the plate at eta = 1 sliding at v0 (the formula of
    cases/data/couette_startup_series.csv, 2000 terms)."""
    eta = np.asarray(eta, float)
    n = np.arange(1, terms + 1)[:, None]
    modes = 2.0 / (n * np.pi) * (-1.0) ** n * np.sin(n * np.pi * eta[None]) * np.exp(-(n ** 2) * np.pi ** 2 * t_star)
    return eta + modes.sum(axis=0)


STARTUP = {  # kind: (series formula, series file, its column, column of the centreline history)
    "poiseuille": (poiseuille_series, "poiseuille_startup_series.csv", "u_over_umax", "poiseuille_u_over_umax"),
    "couette": (couette_series, "couette_startup_series.csv", "u_over_v0", "couette_u_over_v0"),
}


def _plates(case):
    """(point of the resting plate, its unit normal into the fluid, gap L [m], sliding plate or None)."""
    if len(case.walls) != 2 or any(w.shape != "plane" for w in case.walls):
        raise ValueError(f"{case.source}: expected two plane walls (the plates)")
    moving = [w for w in case.walls if w.motion is not None]
    rest = next((w for w in case.walls if w.motion is None), None)
    if rest is None:
        raise ValueError(f"{case.source}: expected a resting plate")
    other = next(w for w in case.walls if w is not rest)
    n = np.asarray(rest.normal, float) / np.linalg.norm(rest.normal)
    gap = abs(float(np.dot(np.asarray(other.point, float) - np.asarray(rest.point, float), n)))
    return np.asarray(rest.point, float), n, gap, (moving[0] if moving else None)


def compare_startup(run_dir, kind: str, data=None) -> dict:
    """A finished start-up run ("poiseuille" or "couette") against the series of Morris et al.

    The velocity scale is u_max = |F| L^2 / (8 nu) (Poiseuille) or the sliding plate's speed v0
    (Couette); t* = nu t / L^2, eta = distance from the resting plate / L.  At each time of
    cases/data/startup_centreline_history.csv that has a frame: the centreline speed (mean over
    the element row(s) nearest eta = 0.5) minus the history value, and the largest error of
    any element against the series at its own eta; ``steady`` is that profile error of the
    last frame (the shipped cases end at t* = 1).  All errors are in units of the scale.
    The series formulas are first checked against the CSV values (to SERIES_TOL)."""
    from .config import load

    if kind not in STARTUP:
        raise ValueError(f"kind: expected one of {sorted(STARTUP)}, got {kind!r}")
    run_dir = Path(run_dir)
    data = Path(data) if data is not None else Path(__file__).resolve().parents[1] / "cases" / "data"
    series, series_file, column, history_column = STARTUP[kind]
    rows = _read_rows(data / series_file)
    check = max(abs(float(series(r["t_star"], [r["eta"]])[0]) - r[column]) for r in rows)
    if check > SERIES_TOL:
        raise ValueError(f"{data / series_file}: the series formula is {check:.2g} off the file's values")
    hist = _read_rows(data / "startup_centreline_history.csv")

    case = load(run_dir / "case.toml")
    p0, n, gap, sliding = _plates(case)
    nu = case.fluid.viscosity / case.fluid.density
    if kind == "poiseuille":
        scale = float(np.linalg.norm(case.fluid.gravity)) * gap ** 2 / (8.0 * nu)
        along = np.asarray(case.fluid.gravity, float)
    else:
        if sliding is None:
            raise ValueError(f"{case.source}: expected a sliding plate for a Couette run")
        along = np.asarray(sliding.motion.velocity, float)
        scale = float(np.linalg.norm(along))
    if not scale > 0:
        raise ValueError(f"{case.source}: expected a driving {'body force' if kind == 'poiseuille' else 'plate speed'}")
    along = along / np.linalg.norm(along)
    s0 = case.method.element_size

    frames = []
    for time, pts, fields in _frame_data(run_dir, "velocity"):
        if len(pts):
            d = pts[:, : len(n)]
            frames.append((nu * time / gap ** 2, (d - p0) @ n / gap, fields["velocity"][:, : len(n)] @ along / scale))
    if not frames or frames[-1][0] <= 0:
        raise ValueError(f"{run_dir}: no frames after t = 0: run the case to its end time")

    def profile_error(t_star, eta, u):
        return float(np.max(np.abs(u - series(t_star, eta))))

    times = []
    for r in hist:
        ts = r["t_star"]
        match = [f for f in frames if abs(f[0] - ts) <= FRAME_TIME_TOL * max(ts, 1e-12)]
        if not match:
            continue
        _, eta, u = match[0]
        off = np.abs(eta - 0.5)
        centre = float(u[off <= off.min() + 0.25 * s0 / gap].mean())
        times.append({"t_star": ts, "centre": centre, "centre_exact": r[history_column],
                      "centre_error": centre - r[history_column], "profile_error": profile_error(ts, eta, u)})
    if not times:
        listed = ", ".join(f"{r['t_star']:g}" for r in hist)
        raise ValueError(f"{run_dir}: no frame at a time of startup_centreline_history.csv (t* = {listed})")
    t_last, eta, u = frames[-1]
    return {"kind": kind, "scale": scale, "gap": gap, "series_check": check, "times": times,
            "steady_t_star": t_last, "steady": profile_error(t_last, eta, u)}


# --- turbulent channel -----------------------------------------------------------------------


def compare_channel(run_dir) -> dict:
    """A finished body-force channel run (two plane walls) over the last third of walls.csv.

    g = |gravity|, delta = half the distance between the two walls' points, rho the fluid
    density, L the domain length along x (the walls' length), the fluid mass from the final
    element count of summary.json.  Returns the walls' x force over the body force, the mean
    u_tau (both walls) against sqrt(F / (2 rho L)) of the mean total force F and against
    sqrt(g delta), the mean y+ and Re_tau = u_tau delta / nu."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    if len(case.walls) != 2 or any(w.shape != "plane" for w in case.walls):
        raise ValueError(f"{case.source}: expected two plane walls")
    with open(run_dir / "walls.csv") as f:
        rows = list(csv.DictReader(f))
    if len(rows) < 3:
        raise ValueError(f"{run_dir}: walls.csv has fewer than 3 rows: run the case to its end time")
    t_end = float(rows[-1]["time"])
    rows = [r for r in rows if float(r["time"]) >= SETTLED_FRACTION * t_end]
    names = [w.name for w in case.walls]
    w0, w1 = case.walls
    n = np.asarray(w0.normal, float) / np.linalg.norm(w0.normal)
    delta = 0.5 * abs(float(np.dot(np.asarray(w1.point, float) - np.asarray(w0.point, float), n)))
    g = float(np.linalg.norm(case.fluid.gravity))
    rho, nu = case.fluid.density, case.fluid.viscosity / case.fluid.density
    length = case.domain.max[0] - case.domain.min[0]
    summary = json.loads((run_dir / "summary.json").read_text())
    mass = summary["particles_final"] * rho * case.method.element_size ** case.case.dimension

    def mean(col):
        return float(np.nanmean([float(r[col]) for r in rows]))

    fx = {w: mean(f"{w}.fx") for w in names}
    force = sum(fx.values())
    u_tau = float(np.mean([mean(f"{w}.u_tau") for w in names]))
    from_force = float(np.sqrt(max(force, 0.0) / (2.0 * rho * length)))
    exact = float(np.sqrt(g * delta))
    return {
        "window": (float(rows[0]["time"]), t_end), "samples": len(rows),
        "wall_fx": fx, "force": force, "body": mass * g, "force_over_body": force / (mass * g),
        "u_tau": u_tau, "u_tau_from_force": from_force, "u_tau_exact": exact,
        "u_tau_over_force": u_tau / from_force if from_force > 0 else float("nan"),
        "u_tau_over_exact": u_tau / exact,
        "y_plus": float(np.mean([mean(f"{w}.y_plus") for w in names])),
        "re_tau": u_tau * delta / nu, "delta": delta, "g": g,
    }


# --- conduction between two plates ----------------------------------------------------------


def compare_heated_plate(run_dir) -> dict:
    """A finished run of fluid at rest between two fixed-temperature planes: the heat rates of
    the last history row against each other and against Fourier's k (T_hot - T_cold) / L per
    plate length (the domain's x extent), and the last frame's temperatures against the
    linear profile between the wall temperatures (max deviation over (T_hot - T_cold))."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    walls = [w for w in case.walls if THERMAL_WALLS[w.thermal_boundary_type].heats]
    if len(walls) != 2 or any(w.shape != "plane" for w in walls):
        raise ValueError(f"{case.source}: expected two fixed-temperature plane walls")
    hot, cold = sorted(walls, key=lambda w: -w.temperature)
    n = np.asarray(hot.normal, float) / np.linalg.norm(hot.normal)
    gap = abs(float(np.dot(np.asarray(cold.point, float) - np.asarray(hot.point, float), n)))
    d_t = hot.temperature - cold.temperature
    length = case.domain.max[0] - case.domain.min[0]
    fourier = case.fluid.thermal_conductivity * d_t / gap * length
    rows = _read_rows(run_dir / "walls.csv")
    if not rows:
        raise ValueError(f"{run_dir}: walls.csv has no rows: run the case to its end time")
    q_in, q_out = rows[-1][f"{hot.name}.heat"], -rows[-1][f"{cold.name}.heat"]
    frames = list(_frame_data(run_dir, "temperature"))
    if not frames:
        raise ValueError(f"{run_dir}: no frames: run the case with [output] frames = true")
    t, x, data = frames[-1]
    eta = (x[:, : case.case.dimension] - np.asarray(hot.point, float)) @ n / gap
    linear = hot.temperature - d_t * eta
    return {"time": t, "fourier": fourier, "heat_in": q_in, "heat_out": q_out,
            "in_over_out": q_in / q_out, "in_over_fourier": q_in / fourier,
            "profile_error": float(np.max(np.abs(data["temperature"] - linear)) / d_t)}


def compare_heat_balance(run_dir) -> dict:
    """Energy balance of a finished thermal run: the rise of sum m c_p T between the first and
    the last frame against the walls' heat rates of walls.csv integrated over that time
    (trapezoid over the history rows, so the history interval must resolve the heat rate)."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    if not case.thermal.enabled:
        raise ValueError(f"{case.source}: expected a run with [thermal] enabled = true")
    frames = list(_frame_data(run_dir, "temperature"))
    if len(frames) < 2:
        raise ValueError(f"{run_dir}: fewer than 2 frames: run the case to its end time")
    mass = case.fluid.density * case.method.element_size ** case.case.dimension
    energy = [mass * case.fluid.specific_heat * float(np.sum(d["temperature"].astype(float))) for _, _, d in frames]
    t0, t1 = frames[0][0], frames[-1][0]
    rows = [r for r in _read_rows(run_dir / "walls.csv") if t0 - 1e-12 <= r["time"] <= t1 + 1e-12]
    t = np.array([r["time"] for r in rows])
    heat = {w.name: float(np.trapezoid([r[f"{w.name}.heat"] for r in rows], t)) for w in case.walls}
    total = sum(heat.values())
    rise = energy[-1] - energy[0]
    return {"window": (t0, t1), "rise": rise, "heat": heat, "heat_total": total,
            "rise_over_heat": rise / total if total else float("nan")}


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
    elif summary["case"].startswith(("poiseuille_2d", "couette_2d")):
        kind = "poiseuille" if summary["case"].startswith("poiseuille_2d") else "couette"
        r = compare_startup(run_dir, kind, root / "cases" / "data")
        unit = "u_max" if kind == "poiseuille" else "v0"
        title = "Poiseuille" if kind == "poiseuille" else "Couette"
        print(f"Start-up {title} flow (Morris et al. 1997), {unit} = {r['scale']:.4g} m/s, L = {r['gap']:.4g} m, "
              f"t* = nu t / L^2 (series formula vs CSV: {r['series_check']:.1g}):")
        for p in r["times"]:
            print(f"  t* = {p['t_star']:<6g} centreline u/{unit} = {p['centre']:.4f} vs {p['centre_exact']:.4f} "
                  f"({100 * p['centre_error']:+.2f} % of {unit}), profile max error {100 * p['profile_error']:.2f} % "
                  f"of {unit}")
        print(f"  steady profile (t* = {r['steady_t_star']:.4g}): max error {100 * r['steady']:.2f} % of {unit}")
    elif summary["case"].startswith("turbulent_channel_2d"):
        r = compare_channel(run_dir)
        print(f"Turbulent channel, means over {r['window'][0]:g} s <= t <= {r['window'][1]:g} s "
              f"({r['samples']} history rows), g = {r['g']:g} m/s2, delta = {r['delta']:g} m:")
        print(f"  wall force (x, both walls) / body force = {r['force_over_body']:.4f} "
              f"({100 * (r['force_over_body'] - 1):+.2f} %)")
        print(f"  mean u_tau = {r['u_tau']:.5f} m/s vs sqrt(F/(2 rho L)) = {r['u_tau_from_force']:.5f} m/s "
              f"({100 * (r['u_tau_over_force'] - 1):+.2f} %)")
        print(f"  mean u_tau vs sqrt(g delta) = {r['u_tau_exact']:.5f} m/s "
              f"({100 * (r['u_tau_over_exact'] - 1):+.2f} %)")
        print(f"  first-layer mean y+ = {r['y_plus']:.2f} (log layer above 11.225)")
        print(f"  Re_tau = u_tau delta / nu = {r['re_tau']:.1f}")
    elif summary["case"].startswith("heated_plate_2d"):
        r = compare_heated_plate(run_dir)
        print(f"Conduction between two plates at t = {r['time']:g} s:")
        print(f"  heat in {r['heat_in']:.5g} W/m, out {r['heat_out']:.5g} W/m (in/out {r['in_over_out']:.5f}); "
              f"Fourier k dT/L x length = {r['fourier']:.5g} W/m ({100 * (r['in_over_fourier'] - 1):+.2f} %)")
        print(f"  temperatures vs the linear profile: max deviation {100 * r['profile_error']:.2f} % of dT")
    elif summary["case"].startswith("heated_channel_2d"):
        r = compare_heat_balance(run_dir)
        print(f"Energy balance over {r['window'][0]:g} s <= t <= {r['window'][1]:g} s:")
        for name, q in r["heat"].items():
            print(f"  heat through {name}: {q:.6g} J/m")
        print(f"  rise of sum m c_p T: {r['rise']:.6g} J/m = {r['rise_over_heat']:.5f} of the heat in "
              f"({100 * (r['rise_over_heat'] - 1):+.2f} %)")
    else:
        print(f"no reference data for case {summary['case']!r}")
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
