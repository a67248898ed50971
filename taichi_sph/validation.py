"""Comparisons of shipped validation cases with their reference data.

    python -m taichi_sph.validation runs/dam_break_2d
    python -m taichi_sph.validation runs/hydrostatic_tank_2d
    python -m taichi_sph.validation runs/poiseuille_2d          (also couette_2d)
    python -m taichi_sph.validation runs/turbulent_channel_2d
    python -m taichi_sph.validation runs/heated_plate_2d       (also heated_channel_2d)
    python -m taichi_sph.validation runs/spheric2_3d

reads a finished run directory (frames, probes.csv, walls.csv, summary.json), prints how
far the run is from the reference and, per check, its criterion and PASS or FAIL (or "info"
for a number that is no criterion), then "N of M checks passed".  Exit status 0 when every
check passed, 1 when one failed, 2 for input that cannot be compared (not a run directory,
a run that stopped before its end time, a case without reference data, missing files).
The criteria are the constants below, the tolerances of the tests of the same comparison
(which import them); the same functions serve the tests.
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .walls.law_registry import THERMAL_WALLS

MAX_SHIFT = 0.3  # largest gate-opening delay absorbed in T (Martin & Moyce comparisons)
FIT_RANGE = (1.0, 3.0)  # T range of the front comparison
SPEED_RANGE = (1.5, 3.0)  # T range of the front-speed comparison
SETTLED_FRACTION = 2.0 / 3.0  # the hydrostatic tank and the channel: compared over the last third of the run
SERIES_TOL = 1e-5  # the start-up series formulas against the values of their CSV files
FRAME_TIME_TOL = 1e-6  # relative: a frame at a reference time t* (frames land on their times)

# --- the criteria of `taichi-sph validate` ---------------------------------------------------
# Each is the tolerance of the test that makes the same comparison, defined here once; those
# tests import it.  A check passes when the measured value is within its criterion (<=).
FRONT_TOL = 0.05  # tests/test_dam_break.py (also test_dam_break_3d.py): Z(T) after the best shift, max rel. error
FRONT_SPEED_TOL = 0.10  # same tests: front speed dZ/dT against the experiment's, relative
LOAD_TOL = 0.02  # tests/test_hydrostatic.py test_floor_carries_the_weight: vertical tank load / fluid weight
PRESSURE_TOL = 0.02  # tests/test_hydrostatic.py test_pressure_profile: p - rho g (H - z), in units of rho g H,
PRESSURE_TOP_S0 = 3.0  # ... from the floor up to this many element sizes s0 below the surface H,
PLAIN_MODEL_FROM = 0.2  # ... and with wall_pressure_correction off only from z = 0.2 H up (the known excess below)
REST_SPEED_TOL = 0.03  # tests/test_hydrostatic.py test_column_has_settled: fastest element / sqrt(g H), averaged
REST_FROM_FRACTION = 2.5 / 3.0  # ... over t > 2.5 s of the 3 s run
STARTUP_TOL = 0.03  # tests/test_startup_flows.py: centreline, profiles and each plate's force, of u_max or v0
STARTUP_FORCE_TOL = 0.01  # tests/test_startup_flows.py: Poiseuille, both plates together against the body force
PROFILE_TIMES = (0.02, 0.1, 0.2, 1.0)  # tests/test_startup_flows.py: t* of the profiles compared element by element
STEADY_T_STAR = 1.0  # tests/test_startup_flows.py: t* of the steady state (the shipped cases' end)
FORCE_WINDOW = (0.95, 1.0)  # tests/test_startup_flows.py: t* over which the steady plate forces are averaged
CHANNEL_TOL = 0.03  # tests/test_turbulent_channel.py: momentum balance, u_tau against the force and sqrt(g delta)
RE_TAU_RANGE = (200.0, 500.0)  # tests/test_turbulent_channel.py test_first_layer_in_the_log_layer
HEAT_IN_OUT_TOL = 0.02  # tests/test_thermal.py, heated plate: heat in = heat out
FOURIER_TOL = 0.03  # tests/test_thermal.py, heated plate: heat rates against Fourier's k dT / L
LINEAR_PROFILE_TOL = 0.02  # tests/test_thermal.py, heated plate: temperatures against the linear profile, of dT
ENERGY_BALANCE_TOL = 1e-3  # tests/test_thermal.py, heated channel: rise of sum m c_p T against the heat in
IMPACT_TOL = 0.15  # tests/test_spheric2.py: SPHERIC Test 2, impact time at P1 in t* = t sqrt(g/H)
PLATEAU_TOL = 0.20  # tests/test_spheric2.py: P1's mean pressure over the plateau, relative to the experiment's
GAUGE_WINDOW = 0.010  # s: the running mean a gauge signal is read through (the impact's spikes are ~1 ms)
IMPACT_LEVEL = 0.25  # of rho g H: the impact is the first sample above this
OPEN_INFLOW_TOL = 0.01  # tests/test_open_boundaries.py: an inlet's mass flow against rho0 U A
OPEN_BALANCE_TOL = 0.005  # same: fluid mass change against in - out, of the mass that passed
OPEN_CENTRELINE_TOL = 0.02  # same, open Poiseuille: centreline speed against 1.5 U
OPEN_GRADIENT_TOL = 0.05  # same, open Poiseuille: dp/dx against -12 mu U / H^2
OPEN_SETTLE_S = 1.5  # s after the inflow's ramp (2.4 viscous decay times of the shipped case) before the mean
NUSSELT_TOL = 0.05  # tests/test_thermal_entry.py: developed Nu against 7.541 (Shah & London, parallel plates)
ENTRY_ENERGY_TOL = 0.02  # same: fluid energy change against enthalpy in - out + wall heat + patch conduction,
# of the wall heat
NUSSELT_T = 7.541  # developed Nu = h 2H / k between plates at one temperature, Pe -> infinity
ENTRY_FROM_H = 1.5  # the thermal entry: Nu fitted from 1.5 H past the inlet (developed: ~1 H at Pe_H = 30) ...
ENTRY_TO_H = 2.0  # ... to 2 H before the outlet
ENTRY_SLAB_S0 = 5  # slabs 5 element sizes wide, across the channel, for the mixing-cup temperature
CYLINDER_CD_TOL = 0.03  # tests/test_channel_cylinder.py: Schafer-Turek 2D-1, c_D against 5.5795
CYLINDER_DP_TOL = 0.05  # same: p(0.15, 0.2) - p(0.25, 0.2) against 0.11752 Pa
CYLINDER_SETTLE_S = 2.0  # s after the inflow's ramp before the means (the drag is steady 0.5-1 s after it)
SCHAFER_TUREK = {"c_D": 5.5795, "c_L": 0.010619, "delta_p": 0.11752}  # 2D-1, Re = 20 (John 2004)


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


def dam_break_front(run_dir, width: float, gravity: float) -> tuple[np.ndarray, np.ndarray]:
    """(T, Z) of every frame: T = t sqrt(2 g / a), Z = largest x / a (a = width [m], the
    column starts at x = 0, gravity [m/s2])."""
    t, z = [], []
    for time, pts, _ in _frame_data(Path(run_dir)):
        if len(pts):
            t.append(time * np.sqrt(2 * gravity / width))
            z.append(pts[:, 0].max() / width)
    return np.array(t), np.array(z)


def compare_dam_break(run_dir: Path, width: float, gravity: float, data: Path) -> dict:
    t, z = dam_break_front(run_dir, width, gravity)
    if not len(t) or t[-1] < FIT_RANGE[1]:
        raise ValueError(f"{run_dir}: the frames end before T = {FIT_RANGE[1]:g}: run the case to its end time")
    return front_fit(t, z, load_martin_moyce(data))


def compare_hydrostatic(run_dir: Path, density: float, gravity: float, depth: float, settle: float,
                        rest_from: float | None = None) -> dict:
    """Mean probe pressures after `settle` [s] against rho g (H - z) (density [kg/m3],
    gravity [m/s2], depth H [m]), and the vertical load on the first wall (the tank).  With
    `rest_from` [s]: also the fastest element's speed of each frame after it, averaged, over
    sqrt(g H) (``rest_speed``)."""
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
    if rest_from is not None:
        speeds = [float(np.linalg.norm(f["velocity"], axis=1).max())
                  for t, pts, f in _frame_data(Path(run_dir), "velocity") if t > rest_from and len(pts)]
        if not speeds:
            raise ValueError(f"{run_dir}: no frame after t = {rest_from:g} s: run the case to its end time")
        out["rest_speed"] = float(np.mean(speeds)) / np.sqrt(gravity * depth)
        out["rest_frames"] = len(speeds)
    return out


# --- start-up Poiseuille and Couette flow (Morris, Fox & Zhu 1997) ------------------------


def running_mean(t, signal, window: float) -> np.ndarray:
    """Centred running mean of `signal` (NaN read as 0: a dry gauge) over `window` [s] of its
    evenly spaced times `t` [s]."""
    values = np.nan_to_num(np.asarray(signal, float))
    k = min(len(values), max(1, int(round(window / (t[1] - t[0])))))
    return np.convolve(values, np.ones(k) / k, mode="same")


def load_spheric2(path) -> dict:
    """{quantity: value} of the SPHERIC Test 2 reference file (cases/data/spheric2_kleefsman_2005.csv)."""
    with open(path, newline="") as fh:
        rows = [r for r in csv.DictReader(line for line in fh if not line.startswith("#"))]
    return {r["quantity"]: float(r["value"]) for r in rows}


def compare_spheric2(run_dir, depth: float, gravity: float, density: float, reference: dict) -> dict:
    """Impact time and plateau of the gauge P1 of a SPHERIC Test 2 run: per probes.csv column
    of P1 (`wall_p1`: the wall probe; `p1`: the element probe), the first time [t*] a sample
    exceeds IMPACT_LEVEL rho g H (the raw signal: a centred mean would see the impact up to
    half its width early), the mean over the plateau window [rho g H], the highest raw
    sample and the highest GAUGE_WINDOW running mean [rho g H]."""
    path = Path(run_dir) / "probes.csv"
    rows = read_rows(path)
    if len(rows) < 2 or "wall_p1" not in rows[0]:
        raise ValueError(f"{path}: expected a history with a column wall_p1 (the case's wall probe at P1) and at "
                         f"least two rows")
    t = np.array([float(r["time"]) for r in rows])
    t_star = t * np.sqrt(gravity / depth)
    scale = density * gravity * depth
    plateau = (t_star >= reference["plateau_start"]) & (t_star <= reference["plateau_end"])
    out = {}
    for col in ("wall_p1", "p1"):
        if col not in rows[0]:
            continue
        raw = np.array([float(r[col]) for r in rows]) / scale
        mean = running_mean(t, raw, GAUGE_WINDOW)
        above = np.nonzero(np.nan_to_num(raw) > IMPACT_LEVEL)[0]
        impact = float(t_star[above[0]]) if len(above) else float("nan")
        level = float(np.mean(np.nan_to_num(raw[plateau])))
        out[col] = {"impact": impact, "impact_error": impact - reference["impact_time"],
                    "plateau": level, "plateau_error": level / reference["plateau_pressure"] - 1.0,
                    "peak": float(np.nanmax(raw)), "peak_mean": float(mean.max())}
    return out


def read_rows(path) -> list[dict]:
    """The rows of a CSV history (`#` comments and blank lines skipped) as {column: float}."""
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
    ``forces``: when walls.csv reaches t* = STEADY_T_STAR, each wall's force along the flow
    [N/m] averaged over the rows in FORCE_WINDOW, with the body force (the fluid mass times
    |gravity|) and mu v0 / L x the plate length (Couette's shear force); else None.
    The series formulas are first checked against the CSV values (to SERIES_TOL)."""
    from .config import load

    if kind not in STARTUP:
        raise ValueError(f"kind: expected one of {sorted(STARTUP)}, got {kind!r}")
    run_dir = Path(run_dir)
    data = Path(data) if data is not None else Path(__file__).resolve().parents[1] / "cases" / "data"
    series, series_file, column, history_column = STARTUP[kind]
    rows = read_rows(data / series_file)
    check = max(abs(float(series(r["t_star"], [r["eta"]])[0]) - r[column]) for r in rows)
    if check > SERIES_TOL:
        raise ValueError(f"{data / series_file}: the series formula is {check:.2g} off the file's values")
    hist = read_rows(data / "startup_centreline_history.csv")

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
    out = {"kind": kind, "scale": scale, "gap": gap, "series_check": check, "times": times,
           "steady_t_star": t_last, "steady": profile_error(t_last, eta, u), "forces": None}
    # the steady plate forces along the flow: the mean of the walls.csv rows in FORCE_WINDOW,
    # when the run got there
    rows = read_rows(run_dir / "walls.csv")
    if rows and nu * rows[-1]["time"] / gap ** 2 >= STEADY_T_STAR * (1 - FRAME_TIME_TOL):
        lo, hi = FORCE_WINDOW[0] * (1 - FRAME_TIME_TOL), FORCE_WINDOW[1] * (1 + FRAME_TIME_TOL)
        window = [r for r in rows if lo <= nu * r["time"] / gap ** 2 <= hi]
        axes = "xyz"[: len(n)]
        along_wall = {w.name: float(np.mean([np.dot([r[f"{w.name}.f{a}"] for a in axes], along) for r in window]))
                      for w in case.walls}
        summary = json.loads((run_dir / "summary.json").read_text())
        mass = summary["particles_final"] * case.fluid.density * s0 ** case.case.dimension
        length = float(np.dot(np.abs(along), np.subtract(case.domain.max, case.domain.min)))
        out["forces"] = {"window": FORCE_WINDOW, "rows": len(window), "along": along_wall,
                         "resting": next(w.name for w in case.walls if w.motion is None),
                         "sliding": sliding.name if sliding is not None else None,
                         "body": mass * float(np.linalg.norm(case.fluid.gravity)),
                         "shear_exact": case.fluid.viscosity * scale / gap * length}
    return out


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
    rows = read_rows(run_dir / "walls.csv")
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
    rows = [r for r in read_rows(run_dir / "walls.csv") if t0 - 1e-12 <= r["time"] <= t1 + 1e-12]
    t = np.array([r["time"] for r in rows])
    heat = {w.name: float(np.trapezoid([r[f"{w.name}.heat"] for r in rows], t)) for w in case.walls}
    total = sum(heat.values())
    rise = energy[-1] - energy[0]
    return {"window": (t0, t1), "rise": rise, "heat": heat, "heat_total": total,
            "rise_over_heat": rise / total if total else float("nan")}


def compare_open_poiseuille(run_dir) -> dict:
    """Open plane Poiseuille flow (cases/poiseuille_open_2d.toml): the means after the inflow has
    settled (OPEN_SETTLE_S after the last row of its velocity table, or after its start) of the
    centreline probe's speed, the pressure gradient fitted through the pressure probes (by x),
    and the inlet's mass flow; and the summary's mass balance."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    inlet, = _segments(case, need_outlet=False)
    (x0, y0), (x1, y1) = inlet.points
    gap = float(np.hypot(x1 - x0, y1 - y0))
    u_mean, ramp = _inflow(case, inlet)
    start = ramp + OPEN_SETTLE_S
    probes = [r for r in read_rows(run_dir / "probes.csv") if r["time"] > start]
    if not probes:
        raise ValueError(f"{run_dir / 'probes.csv'}: no rows after t = {start:g} s (the inflow settles by then)")
    centre = next(p for p in case.probes if p.quantity == "velocity")
    gauges = sorted((p for p in case.probes if p.quantity == "pressure"), key=lambda p: p.position[0])
    u_c = float(np.mean([r[f"{centre.name}.x"] for r in probes]))
    xs = [g.position[0] for g in gauges]
    ps = [float(np.mean([r[g.name] for r in probes])) for g in gauges]
    slope = float(np.polyfit(xs, ps, 1)[0])
    mu = case.fluid.viscosity
    flows = [r for r in read_rows(run_dir / "boundaries.csv") if r["time"] > start]
    inflow = float(np.mean([r[f"{inlet.name}.mass_flow"] for r in flows]))
    summary = json.loads((run_dir / "summary.json").read_text())
    return {"window": (start, probes[-1]["time"]), "u_mean": u_mean, "gap": gap,
            "centre": u_c, "centre_ratio": u_c / (1.5 * u_mean),
            "gradient": slope, "gradient_exact": -12 * mu * u_mean / gap ** 2,
            "gradient_ratio": slope / (-12 * mu * u_mean / gap ** 2),
            "inflow": inflow, "inflow_ratio": inflow / (case.fluid.density * u_mean * gap),
            "balance_error": float(summary.get("mass_balance_error", float("nan"))),
            "lost": int(summary.get("particles_lost", 0))}


def graetz_mode(pe_h: float, n: int = 400) -> dict:
    """The developed temperature between two plates at one temperature, with axial
    conduction: T_w - T = f(y) exp(-lambda x) in u(y) dT/dx = alpha (T_xx + T_yy) with the
    parabolic u of mean U, Pe_H = U H / alpha; f'' + (lambda Pe_H u/U + lambda^2) f = 0 (y, x
    in units of H), f = 0 on both plates.  Bisection on the smallest eigenvalue of the
    finite-difference operator (second order, n points across).  Returns {"lambda_h",
    "mean_over_bulk": the area mean of f over its mixing-cup mean sum u f / sum u,
    "nusselt": the flux Nu = 2H f'(0) / f_b (second-order one-sided f'(0))}."""
    h = 1.0 / (n + 1)
    y = h * np.arange(1, n + 1)
    u = 6.0 * y * (1.0 - y)
    lap = (np.diag(np.full(n, 2.0)) - np.diag(np.ones(n - 1), 1) - np.diag(np.ones(n - 1), -1)) / h ** 2

    def lowest(lam):
        return np.linalg.eigvalsh(lap - np.diag(lam * pe_h * u + lam ** 2))[0]

    lo, hi = 0.0, 1.0
    while lowest(hi) > 0.0:
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lowest(mid) > 0.0 else (lo, mid)
    lam = 0.5 * (lo + hi)
    f = np.abs(np.linalg.eigh(lap - np.diag(lam * pe_h * u + lam ** 2))[1][:, 0])
    bulk = float(np.sum(u * f) / np.sum(u))
    slope = (4.0 * f[0] - f[1]) / (2.0 * h)  # f(0) = 0
    mean = float(np.sum(f)) * h  # the integral over the gap (f = 0 on the plates)
    return {"lambda_h": lam, "mean_over_bulk": mean / bulk, "nusselt": float(2.0 * slope / bulk)}


def nusselt_of_decay(lam_h: float, pe_h: float, mean_over_bulk: float) -> float:
    """Nu = h 2H / k of a developed decay theta ~ exp(-lambda x) between two heated plates:
    a slice's heat balance 2 q = rho c_p U H lambda theta_b + k H lambda^2 theta_m (advection
    of the mixing-cup theta_b, axial conduction of the area mean theta_m) with q = h theta_b
    gives Nu = Pe_H (lambda H) + (lambda H)^2 theta_m / theta_b (docs/open_boundaries.md (O-5))."""
    return pe_h * lam_h + lam_h ** 2 * mean_over_bulk


def _inflow(case, inlet) -> tuple[float, float]:
    """(mean speed U [m/s] after the inlet's ramp, the time [s] the ramp ends) of an inlet."""
    if inlet.velocity_table is not None:
        return float(inlet.velocity_table[-1][1]), float(inlet.velocity_table[-1][0])
    if inlet.velocity is not None:
        return float(inlet.velocity), float(inlet.start_time)
    from .openings.patches import patches_of

    area = next(p.area for p in patches_of(case) if p.name == inlet.name)
    return float(inlet.flow_rate) / area, float(inlet.start_time)


def _segments(case, need_outlet: bool = True):
    """The first inlet (and outlet) of a 2D channel case; ValueError unless they are segments."""
    if not case.inlets or (need_outlet and not case.outlets):
        raise ValueError(f"{case.source}: expected an inlet" + (" and an outlet" if need_outlet else ""))
    entries = [case.inlets[0]] + ([case.outlets[0]] if need_outlet else [])
    if any(e.shape != "segment" for e in entries):
        raise ValueError(f"{case.source}: expected a 2D channel: a segment inlet" + (" and outlet" if need_outlet else ""))
    return entries


def compare_thermal_entry(run_dir) -> dict:
    """The thermal entry (cases/thermal_entry_2d.toml): a developed flow of mean speed U
    between plates H apart at T_w, entering at T_in.  Per frame after the start-up, the
    mixing-cup temperature T_b = sum u T / sum u of the fluid in slabs ENTRY_SLAB_S0 s0 wide,
    ln(T_w - T_b) fitted linearly from ENTRY_FROM_H H past the inlet to ENTRY_TO_H H before
    the outlet gives the decay lambda and Nu (:func:`nusselt_of_decay`, with the frame's
    theta_m / theta_b of the same slabs); the frames' mean against NUSSELT_T, and lambda H
    against :func:`graetz_mode` (exact at this Pe_H).  The energy balance over the same
    time: the fluid's sum m c_p (T - T_ref) from the first to the last frame against the
    enthalpy flows (means between rows, times their intervals) and the integrals (trapezoid
    over the rows) of the walls' heat and the conduction across the patches.  The start-up ends when
    the fluid that entered after the inflow's ramp has passed the fitted range's end."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    if not case.thermal.enabled:
        raise ValueError(f"{case.source}: expected a run with [thermal] enabled = true")
    inlet, outlet = _segments(case)
    hot = [w for w in case.walls if w.temperature is not None]
    if not hot or len({w.temperature for w in hot}) != 1:
        raise ValueError(f"{case.source}: expected walls at one fixed temperature")
    t_wall = float(hot[0].temperature)
    p0, p1 = (np.asarray(p, float) for p in inlet.points)
    gap = float(np.linalg.norm(p1 - p0))
    normal = np.asarray(inlet.normal, float) / np.linalg.norm(inlet.normal)
    length = float(np.dot(np.asarray(outlet.points[0], float) - p0, normal))
    u_mean, ramp = _inflow(case, inlet)
    fl = case.fluid
    alpha = fl.thermal_conductivity / (fl.density * fl.specific_heat)
    pe_h = u_mean * gap / alpha
    s0 = case.method.element_size
    lo, hi = ENTRY_FROM_H * gap, length - ENTRY_TO_H * gap
    edges = np.arange(lo, hi + 1e-9 * gap, ENTRY_SLAB_S0 * s0)
    if len(edges) < 4:
        raise ValueError(f"{case.source}: the channel is too short for the fit (from {ENTRY_FROM_H:g} H past the "
                         f"inlet to {ENTRY_TO_H:g} H before the outlet)")
    settled = ramp + hi / u_mean
    mass = fl.density * s0 ** case.case.dimension
    t_ref = fl.initial_temperature
    frames, energy = [], []
    dim = len(normal)  # the frames' points are 3D
    for t, x, d in _frame_data(run_dir, "temperature", "velocity", "zone"):
        fluid = d["zone"] < 0
        temp = d["temperature"][fluid].astype(float)
        energy.append((t, mass * fl.specific_heat * float(np.sum(temp - t_ref))))
        if t < settled - 1e-9:
            continue
        along = (x[fluid, :dim] - p0) @ normal
        u = d["velocity"][fluid, :dim] @ normal
        slab = np.digitize(along, edges) - 1
        centres, theta, area_mean = [], [], []
        for k in range(len(edges) - 1):
            mine = slab == k
            flux = float(np.sum(u[mine]))
            if flux > 0.0:
                centres.append(0.5 * (edges[k] + edges[k + 1]))
                theta.append(t_wall - float(np.sum(u[mine] * temp[mine])) / flux)
                area_mean.append(t_wall - float(np.mean(temp[mine])))
        theta = np.asarray(theta)
        if len(theta) < 3:
            raise ValueError(f"{run_dir}: frame at t = {t:g} s: fewer than 3 slabs of the fitted range hold fluid "
                             f"moving downstream")
        if np.any(theta <= 0.0):
            raise ValueError(f"{run_dir}: frame at t = {t:g} s: the fluid is not below the wall temperature "
                             f"over the fitted range")
        slope, offset = np.polyfit(centres, np.log(theta), 1)
        frames.append((t, -float(slope) * gap, float(np.mean(np.asarray(area_mean) / theta))))
        last = (np.asarray(centres), theta, float(offset))
    if not frames:
        raise ValueError(f"{run_dir}: no frame after t = {settled:g} s (the start-up): run the case to its end time")
    lam_h = float(np.mean([f[1] for f in frames]))
    nusselt = float(np.mean([nusselt_of_decay(f[1], pe_h, f[2]) for f in frames]))
    mode = graetz_mode(pe_h)
    exact = mode["lambda_h"]
    t0 = frames[0][0]
    t1 = energy[-1][0]
    e0 = next(e for t, e in energy if abs(t - t0) < 1e-9)

    def rows_of(path):
        return [r for r in read_rows(path) if t0 - 1e-9 <= r["time"] <= t1 + 1e-9]

    def trapezoid(rows, columns):  # of rates at the rows' times
        t = np.array([r["time"] for r in rows])
        return {c: float(np.trapezoid([r[c] for r in rows], t)) for c in columns}

    names = [p.name for p in (*case.inlets, *case.outlets)]
    rows = rows_of(run_dir / "boundaries.csv")
    # an enthalpy flow is the mean since the row before: exact as rate x interval
    carried = {n: float(sum(b[f"{n}.enthalpy_flow"] * (b["time"] - a["time"]) for a, b in zip(rows, rows[1:])))
               for n in names}
    enthalpy = sum(carried[p.name] for p in case.inlets) - sum(carried[p.name] for p in case.outlets)
    conduction = sum(trapezoid(rows, [f"{n}.conduction" for n in names]).values())
    heat = sum(trapezoid(rows_of(run_dir / "walls.csv"), [f"{w.name}.heat" for w in case.walls]).values())
    change = energy[-1][1] - e0
    residual = change - (enthalpy + heat + conduction)
    return {"window": (t0, t1), "frames": len(frames), "gap": gap, "u_mean": u_mean, "pe_h": pe_h,
            "fit_range": (lo, hi), "lambda_h": lam_h, "lambda_h_exact": exact,
            "lambda_ratio": lam_h / exact, "nusselt": nusselt, "nusselt_ratio": nusselt / NUSSELT_T,
            "nusselt_exact": mode["nusselt"],
            "energy_change": change, "enthalpy_net": enthalpy, "wall_heat": heat, "patch_conduction": conduction,
            "energy_error": residual / heat if heat else float("nan"),
            "last_frame": {"x": last[0], "theta": last[1], "fit_offset": last[2], "t_wall": t_wall}}


def compare_cylinder(run_dir) -> dict:
    """Schafer-Turek 2D-1 (cases/channel_cylinder_2d.toml): the means, from CYLINDER_SETTLE_S
    after the inflow's ramp to the end, of the drag and lift coefficients of the wall named
    `cylinder` (walls.csv: the fluid's force on it per m depth), c = 2 F / (rho U^2 D), and of
    the pressure difference between the element probes `pf_0` and `pb_0` (the benchmark's
    points in front of and behind it; `wf`, `wb`: the wall probes there, for comparison);
    the first and second half of the window's drag, and the summary's mass balance."""
    from .config import load

    run_dir = Path(run_dir)
    case = load(run_dir / "case.toml")
    cylinder = next((w for w in case.walls if w.name == "cylinder"), None)
    if cylinder is None or cylinder.radius is None:
        raise ValueError(f"{case.source}: expected a round wall named 'cylinder'")
    inlet, = _segments(case, need_outlet=False)
    u_mean, ramp = _inflow(case, inlet)
    start = ramp + CYLINDER_SETTLE_S
    rows = [r for r in read_rows(run_dir / "walls.csv") if r["time"] > start]
    probes = [r for r in read_rows(run_dir / "probes.csv") if r["time"] > start]
    if len(rows) < 2 or not probes:
        raise ValueError(f"{run_dir / 'walls.csv'}: no rows after t = {start:g} s (the drag settles by then)")
    diameter = 2.0 * cylinder.radius
    q = 0.5 * case.fluid.density * u_mean ** 2 * diameter  # [N/m]: c = F / q
    t = np.array([r["time"] for r in rows])
    fx = np.array([r["cylinder.fx"] for r in rows])
    fy = np.array([r["cylinder.fy"] for r in rows])
    middle = 0.5 * (t[0] + t[-1])
    dp = float(np.mean([r["pf_0"] - r["pb_0"] for r in probes]))
    dp_wall = float(np.mean([r["wf"] - r["wb"] for r in probes])) if "wf" in probes[0] else float("nan")
    summary = json.loads((run_dir / "summary.json").read_text())
    c_d, c_l = float(fx.mean() / q), float(fy.mean() / q)
    return {"window": (start, float(t[-1])), "u_mean": u_mean, "diameter": diameter,
            "s0": case.method.element_size, "c_D": c_d, "c_L": c_l, "delta_p": dp, "delta_p_wall": dp_wall,
            "c_D_halves": (float(fx[t <= middle].mean() / q), float(fx[t > middle].mean() / q)),
            "c_D_ratio": c_d / SCHAFER_TUREK["c_D"], "delta_p_ratio": dp / SCHAFER_TUREK["delta_p"],
            "delta_p_wall_ratio": dp_wall / SCHAFER_TUREK["delta_p"],
            "balance_error": float(summary.get("mass_balance_error", float("nan"))),
            "lost": int(summary.get("particles_lost", 0))}


# --- the verdicts of `taichi-sph validate` ----------------------------------------------------


@dataclass(frozen=True)
class Check:
    """One comparison: what is compared, the measured value (``value``, and as printed),
    the criterion as printed and the verdict: ``passed`` True or False, or None for a number
    that is informative only (``note`` says why it is no criterion)."""

    name: str
    value: float
    measured: str
    criterion: str
    passed: bool | None
    note: str = ""

    @property
    def verdict(self) -> str:
        return "info" if self.passed is None else ("PASS" if self.passed else "FAIL")


def _pct(x: float, signed: bool = False) -> str:
    return f"{100 * x:+.3g} %" if signed else f"{100 * x:.3g} %"


def max_error(name: str, error: float, tol: float) -> Check:
    """A largest error (>= 0, relative or in units of a scale): passes when <= tol."""
    return Check(name, float(error), _pct(error), f"<= {100 * tol:g} %", bool(error <= tol))


def ratio(name: str, value: float, tol: float) -> Check:
    """A ratio that should be 1: passes when |value - 1| <= tol; printed as value - 1."""
    dev = float(value) - 1.0
    return Check(name, dev, _pct(dev, signed=True), f"within +-{100 * tol:g} %", bool(abs(dev) <= tol))


def info(name: str, value: float, measured: str, note: str) -> Check:
    return Check(name, float(value), measured, "-", None, note)


@dataclass
class Report:
    """What `taichi-sph validate` prints about one run: a title, lines of numbers and the checks."""

    case: str
    title: str
    lines: list = field(default_factory=list)
    checks: list = field(default_factory=list)
    result: dict = field(default_factory=dict)  # the compare_* function's numbers

    @property
    def graded(self) -> list:
        return [c for c in self.checks if c.passed is not None]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.graded)

    def text(self) -> str:
        out = [self.title, *self.lines]
        if self.checks:
            w = max(len(c.name) for c in self.checks)
            m = max(len(c.measured) for c in self.checks)
            k = max(len(c.criterion) for c in self.checks)
            out.append("checks:")
            for c in self.checks:
                verdict = f"info: {c.note}" if c.passed is None else c.verdict
                out.append(f"  {c.name:<{w}}  {c.measured:>{m}}   {c.criterion:<{k}}   {verdict}")
        n_pass = sum(bool(c.passed) for c in self.graded)
        out.append(f"{n_pass} of {len(self.graded)} checks passed")
        return "\n".join(out)


def _dam_break(run_dir: Path, case, data: Path) -> Report:
    block = case.fluid_blocks[0]
    width, gravity = block.max[0] - block.min[0], float(np.linalg.norm(case.fluid.gravity))
    r = compare_dam_break(run_dir, width, gravity, data / "martin_moyce_1952_surge_front_n2_2.csv")
    rep = Report(case.case.name, f"Martin & Moyce (1952), n^2 = 2: surge front Z = x/a against T = t sqrt(2 g/a), "
                                 f"a = {width:g} m, {FIT_RANGE[0]:g} < T < {FIT_RANGE[1]:g}:", result=r)
    rep.lines = [f"  unshifted: max {_pct(r['unshifted_max_rel_error'])}, mean {_pct(r['unshifted_mean_rel_error'])}",
                 f"  best shift dT = {r['shift']:.3f} (searched 0 .. {MAX_SHIFT:g}): max {_pct(r['max_rel_error'])}",
                 f"  front speed dZ/dT ({SPEED_RANGE[0]:g} < T < {SPEED_RANGE[1]:g}): {r['speed_sim']:.3f} vs "
                 f"{r['speed_exp']:.3f} ({_pct(r['speed_rel_error'])})"]
    rep.checks = [
        info("front Z(T) unshifted, max error", r["unshifted_max_rel_error"], _pct(r["unshifted_max_rel_error"]),
             "the experiment's gate took time to open; compared after the shift"),
        info("time shift dT (gate-opening delay)", r["shift"], f"{r['shift']:.3f}",
             f"the best fit in 0 .. {MAX_SHIFT:g}"),
        max_error("front Z(T) shifted by dT, max error", r["max_rel_error"], FRONT_TOL),
        max_error("front speed dZ/dT vs experiment", r["speed_rel_error"], FRONT_SPEED_TOL),
    ]
    return rep


def _hydrostatic(run_dir: Path, case, data: Path) -> Report:
    block = case.fluid_blocks[0]
    gravity = float(np.linalg.norm(case.fluid.gravity))
    depth = block.max[1] - block.min[1]
    end = case.case.end_time
    settle, rest_from = SETTLED_FRACTION * end, REST_FROM_FRACTION * end
    r = compare_hydrostatic(run_dir, case.fluid.density, gravity, depth, settle, rest_from)
    corrected = case.method.wall_pressure_correction
    rep = Report(case.case.name, f"Hydrostatic tank, H = {depth:g} m, wall pressure correction "
                                 f"{'on' if corrected else 'off'}, means over t > {settle:g} s:", result=r)
    top = depth - PRESSURE_TOP_S0 * case.method.element_size
    for name, p in r["probes"].items():
        rep.lines.append(f"  {name:<16} z = {p['z']:.3f} m  p = {p['p']:9.1f} Pa  exact {p['exact']:9.1f} Pa  "
                         f"({_pct(p['error_of_rho_g_H'], True)} of rho g H)")
        label = f"p - rho g (H - z) at z = {p['z']:.3f} m, of rho g H"
        err = p["error_of_rho_g_H"]
        if p["z"] > top:
            rep.checks.append(info(label, err, _pct(err, True), f"within {PRESSURE_TOP_S0:g} s0 of the surface"))
        elif not corrected and p["z"] < PLAIN_MODEL_FROM * depth:
            rep.checks.append(info(label, err, _pct(err, True), "plain wall model: the known near-wall excess"))
        else:
            dev = float(err)
            rep.checks.append(Check(label, dev, _pct(dev, True), f"within +-{100 * PRESSURE_TOL:g} %",
                                    bool(abs(dev) <= PRESSURE_TOL)))
    rep.checks.append(ratio("vertical tank load vs fluid weight", r["floor_load_over_weight"], LOAD_TOL))
    rep.checks.append(max_error(f"fastest element at rest (t > {rest_from:g} s), of sqrt(g H)", r["rest_speed"],
                                REST_SPEED_TOL))
    return rep


def _startup(run_dir: Path, case, data: Path) -> Report:
    kind = "poiseuille" if case.case.name.startswith("poiseuille") else "couette"
    r = compare_startup(run_dir, kind, data)
    unit = "u_max" if kind == "poiseuille" else "v0"
    title = "Poiseuille" if kind == "poiseuille" else "Couette"
    rep = Report(case.case.name, f"Start-up {title} flow (Morris et al. 1997), {unit} = {r['scale']:.4g} m/s, "
                                 f"L = {r['gap']:.4g} m, t* = nu t / L^2 (series formula vs CSV: "
                                 f"{r['series_check']:.1g}):", result=r)
    for p in r["times"]:
        rep.lines.append(f"  t* = {p['t_star']:<6g} centreline u/{unit} = {p['centre']:.4f} vs {p['centre_exact']:.4f} "
                         f"({_pct(p['centre_error'], True)} of {unit}), profile max error "
                         f"{_pct(p['profile_error'])} of {unit}")
    rep.lines.append(f"  steady profile (t* = {r['steady_t_star']:.4g}): max error {_pct(r['steady'])} of {unit}")
    worst = max(abs(p["centre_error"]) for p in r["times"])
    rep.checks.append(max_error(f"centreline vs series, worst of {len(r['times'])} times, of {unit}", worst,
                                STARTUP_TOL))
    for p in r["times"]:
        if any(abs(p["t_star"] - ts) <= FRAME_TIME_TOL * ts for ts in PROFILE_TIMES):
            rep.checks.append(max_error(f"profile at t* = {p['t_star']:g}, max error of {unit}", p["profile_error"],
                                        STARTUP_TOL))
    f = r["forces"]
    if f is None:
        rep.checks.append(info("steady plate forces", float("nan"), "-",
                               f"the run ends at t* = {r['steady_t_star']:.3g}, before the steady state "
                               f"t* = {STEADY_T_STAR:g}"))
    elif kind == "poiseuille":
        body = f["body"]
        rep.lines.append(f"  plate forces along the flow, mean over {f['window'][0]:g} <= t* <= {f['window'][1]:g} "
                         f"({f['rows']} rows): " + ", ".join(f"{w} {v:.4g} N/m" for w, v in f["along"].items())
                         + f"; body force {body:.4g} N/m")
        rep.checks.append(ratio("both plates' force vs body force", sum(f["along"].values()) / body,
                                STARTUP_FORCE_TOL))
        for w, v in f["along"].items():
            rep.checks.append(ratio(f"plate '{w}' force vs half the body force", v / (0.5 * body), STARTUP_TOL))
    else:
        exact = f["shear_exact"]
        rep.lines.append(f"  plate forces along v0, mean over {f['window'][0]:g} <= t* <= {f['window'][1]:g} "
                         f"({f['rows']} rows): " + ", ".join(f"{w} {v:.4g} N/m" for w, v in f["along"].items())
                         + f"; mu v0 / L x length = {exact:.4g} N/m")
        rest = f["resting"]
        rep.checks.append(ratio(f"resting plate '{rest}' shear force vs mu v0/L", f["along"][rest] / exact, STARTUP_TOL))
        rep.checks.append(ratio(f"sliding plate '{f['sliding']}' shear force vs -mu v0/L",
                                -f["along"][f["sliding"]] / exact, STARTUP_TOL))
    return rep


def _channel(run_dir: Path, case, data: Path) -> Report:
    r = compare_channel(run_dir)
    rep = Report(case.case.name, f"Turbulent channel, means over {r['window'][0]:g} s <= t <= {r['window'][1]:g} s "
                                 f"({r['samples']} history rows), g = {r['g']:g} m/s2, delta = {r['delta']:g} m:",
                 result=r)
    y_plus_v = min(w.viscous_sublayer_y_plus for w in case.walls)
    rep.lines = [
        f"  wall force (x, both walls) / body force = {r['force_over_body']:.4f} "
        f"({_pct(r['force_over_body'] - 1, True)})",
        f"  mean u_tau = {r['u_tau']:.5f} m/s vs sqrt(F/(2 rho L)) = {r['u_tau_from_force']:.5f} m/s "
        f"({_pct(r['u_tau_over_force'] - 1, True)})",
        f"  mean u_tau vs sqrt(g delta) = {r['u_tau_exact']:.5f} m/s ({_pct(r['u_tau_over_exact'] - 1, True)})",
        f"  first-layer mean y+ = {r['y_plus']:.2f} (log layer above {y_plus_v:g})",
        f"  Re_tau = u_tau delta / nu = {r['re_tau']:.1f}",
    ]
    rep.checks.append(ratio("walls' force along x vs body force", r["force_over_body"], CHANNEL_TOL))
    for w, fx in r["wall_fx"].items():
        rep.checks.append(ratio(f"wall '{w}' force vs half the body force", fx / (0.5 * r["body"]), CHANNEL_TOL))
    rep.checks.append(ratio("mean u_tau vs sqrt(F / (2 rho L)) of the force", r["u_tau_over_force"], CHANNEL_TOL))
    rep.checks.append(ratio("mean u_tau vs sqrt(g delta)", r["u_tau_over_exact"], CHANNEL_TOL))
    rep.checks.append(Check("first-layer mean y+ (log layer)", r["y_plus"], f"{r['y_plus']:.2f}",
                            f"> {y_plus_v:g}", bool(r["y_plus"] > y_plus_v)))
    lo, hi = RE_TAU_RANGE
    rep.checks.append(Check("Re_tau = u_tau delta / nu", r["re_tau"], f"{r['re_tau']:.1f}", f"{lo:g} .. {hi:g}",
                            bool(lo <= r["re_tau"] <= hi)))
    return rep


def _heated_plate(run_dir: Path, case, data: Path) -> Report:
    r = compare_heated_plate(run_dir)
    rep = Report(case.case.name, f"Conduction between two plates at t = {r['time']:g} s:", result=r)
    rep.lines = [f"  heat in {r['heat_in']:.5g} W/m, out {r['heat_out']:.5g} W/m (in/out {r['in_over_out']:.5f}); "
                 f"Fourier k dT/L x length = {r['fourier']:.5g} W/m ({_pct(r['in_over_fourier'] - 1, True)})",
                 f"  temperatures vs the linear profile: max deviation {_pct(r['profile_error'])} of dT"]
    rep.checks = [ratio("heat in vs heat out", r["in_over_out"], HEAT_IN_OUT_TOL),
                  ratio("heat in vs Fourier k dT / L", r["in_over_fourier"], FOURIER_TOL),
                  ratio("heat out vs Fourier k dT / L", r["heat_out"] / r["fourier"], FOURIER_TOL),
                  max_error("temperatures vs linear profile, of dT", r["profile_error"], LINEAR_PROFILE_TOL)]
    return rep


def _heat_balance(run_dir: Path, case, data: Path) -> Report:
    r = compare_heat_balance(run_dir)
    rep = Report(case.case.name, f"Energy balance over {r['window'][0]:g} s <= t <= {r['window'][1]:g} s:", result=r)
    rep.lines = [f"  heat through {name}: {q:.6g} J/m" for name, q in r["heat"].items()]
    rep.lines.append(f"  rise of sum m c_p T: {r['rise']:.6g} J/m = {r['rise_over_heat']:.5f} of the heat in "
                     f"({_pct(r['rise_over_heat'] - 1, True)})")
    rep.checks.append(ratio("rise of sum m c_p T vs heat in", r["rise_over_heat"], ENERGY_BALANCE_TOL))
    for w in case.walls:
        if not THERMAL_WALLS[w.thermal_boundary_type].heats:
            q = r["heat"][w.name]
            rep.checks.append(Check(f"heat through adiabatic wall '{w.name}'", q, f"{q:.3g} J/m", "= 0", q == 0.0))
    return rep


def _spheric2(run_dir: Path, case, data: Path) -> Report:
    block = case.fluid_blocks[0]
    gravity = float(np.linalg.norm(case.fluid.gravity))
    depth = block.max[2] - block.min[2]
    ref = load_spheric2(data / "spheric2_kleefsman_2005.csv")
    r = compare_spheric2(run_dir, depth, gravity, case.fluid.density, ref)
    corrected = case.method.wall_pressure_correction
    shift = case.method.particle_shifting
    rep = Report(case.case.name, f"SPHERIC Test 2 (Kleefsman et al. 2005), gauge P1 on the box's front face, "
                                 f"H = {depth:g} m, t* = t sqrt(g/H), s0 = {case.method.element_size:g} m, wall "
                                 f"pressure correction {'on' if corrected else 'off'}, particle shifting "
                                 f"{f'A = {shift:g}' if shift > 0 else 'off'}; impact: the first sample "
                                 f"above {IMPACT_LEVEL:g} rho g H; plateau: the mean of the samples:", result=r)
    for col, label in (("wall_p1", "wall probe"), ("p1", "element probe")):
        if col in r:
            g = r[col]
            rep.lines.append(f"  {label:<13} impact t* = {g['impact']:.3f} (experiment {ref['impact_time']:g}), "
                             f"plateau {g['plateau']:.3f} rho g H (experiment {ref['plateau_pressure']:g}), peak "
                             f"{g['peak']:.2f} raw, {g['peak_mean']:.2f} through the mean")
    g = r["wall_p1"]
    rep.checks = [
        Check("impact time at P1 (wall probe), t* - experiment", g["impact_error"], f"{g['impact_error']:+.3f}",
              f"within +-{IMPACT_TOL:g}", bool(abs(g["impact_error"]) <= IMPACT_TOL)),
        ratio(f"P1 plateau {ref['plateau_start']:g} < t* < {ref['plateau_end']:g} (wall probe) vs experiment",
              g["plateau"] / ref["plateau_pressure"], PLATEAU_TOL),
    ]
    if "p1" in r:
        p = r["p1"]
        rep.checks.append(info("P1 plateau (element probe, s0/2 off the face) vs experiment", p["plateau_error"],
                               _pct(p["plateau_error"], True), "the wall probe is the gauge"))
    return rep


def mass_balance_check(error: float) -> Check:
    """The open boundaries' mass balance error (summary.json, of the mass that passed) within OPEN_BALANCE_TOL."""
    return Check("mass balance error (of the mass that passed)", error, f"{error:.2g}",
                 f"within +-{OPEN_BALANCE_TOL:g}", bool(abs(error) <= OPEN_BALANCE_TOL))


def _open_poiseuille(run_dir: Path, case, data: Path) -> Report:
    r = compare_open_poiseuille(run_dir)
    rep = Report(case.case.name, f"Open plane Poiseuille flow, gap H = {r['gap']:g} m, mean inflow U = "
                                 f"{r['u_mean']:g} m/s, means over {r['window'][0]:g} s < t <= "
                                 f"{r['window'][1]:g} s:", result=r)
    rep.lines.append(f"  centreline {r['centre']:.5g} m/s vs 1.5 U = {1.5 * r['u_mean']:.5g}; dp/dx "
                     f"{r['gradient']:.5g} Pa/m vs -12 mu U / H^2 = {r['gradient_exact']:.5g}; inflow "
                     f"{r['inflow']:.5g} kg/s per m; mass balance error {r['balance_error']:.2g}, {r['lost']} lost")
    rep.checks = [
        ratio("centreline speed vs 1.5 U", r["centre_ratio"], OPEN_CENTRELINE_TOL),
        ratio("pressure gradient vs -12 mu U / H^2", r["gradient_ratio"], OPEN_GRADIENT_TOL),
        ratio("inflow vs rho0 U H", r["inflow_ratio"], OPEN_INFLOW_TOL),
        mass_balance_check(r["balance_error"]),
    ]
    return rep


def _thermal_entry(run_dir: Path, case, data: Path) -> Report:
    r = compare_thermal_entry(run_dir)
    rep = Report(case.case.name, f"Thermal entry between plates H = {r['gap']:g} m apart, U = {r['u_mean']:g} m/s, "
                                 f"Pe_H = {r['pe_h']:.3g}; Nu from the decay of T_w - T_b over "
                                 f"{r['fit_range'][0]:g} m < x < {r['fit_range'][1]:g} m, {r['frames']} frames of "
                                 f"{r['window'][0]:g} s <= t <= {r['window'][1]:g} s:", result=r)
    rep.lines.append(f"  Nu {r['nusselt']:.4g} vs {NUSSELT_T} (Pe -> infinity; {r['nusselt_exact']:.4g} at this Pe_H); "
                     f"lambda H {r['lambda_h']:.4g} vs {r['lambda_h_exact']:.4g}; energy change "
                     f"{r['energy_change']:.4g} J/m vs enthalpy in - out {r['enthalpy_net']:.4g} + wall heat "
                     f"{r['wall_heat']:.4g} + patch conduction {r['patch_conduction']:.4g}")
    rep.checks = [
        ratio(f"developed Nu vs {NUSSELT_T}", r["nusselt_ratio"], NUSSELT_TOL),
        info("decay lambda H vs the developed mode at this Pe_H", r["lambda_ratio"] - 1.0,
             _pct(r["lambda_ratio"] - 1.0, True), "graetz_mode: the same flow with axial conduction"),
        Check("energy balance error (of the wall heat)", r["energy_error"], _pct(r["energy_error"], True),
              f"within +-{_pct(ENTRY_ENERGY_TOL)}", bool(abs(r["energy_error"]) <= ENTRY_ENERGY_TOL)),
    ]
    return rep


def _cylinder(run_dir: Path, case, data: Path) -> Report:
    r = compare_cylinder(run_dir)
    ref = SCHAFER_TUREK
    rep = Report(case.case.name, f"Schafer-Turek 2D-1 (Re = 20), D = {r['diameter']:g} m = {r['diameter'] / r['s0']:.3g} "
                                 f"s0, U = {r['u_mean']:g} m/s, means over {r['window'][0]:g} s < t <= "
                                 f"{r['window'][1]:g} s:", result=r)
    rep.lines.append(f"  c_D {r['c_D']:.4g} vs {ref['c_D']} (halves {r['c_D_halves'][0]:.4g}, {r['c_D_halves'][1]:.4g}); "
                     f"c_L {r['c_L']:.3g} vs {ref['c_L']}; delta_p {r['delta_p']:.4g} Pa vs {ref['delta_p']} "
                     f"(wall probes {r['delta_p_wall']:.4g}); mass balance error {r['balance_error']:.2g}, "
                     f"{r['lost']} lost")
    rep.checks = [
        ratio(f"drag coefficient c_D vs {ref['c_D']}", r["c_D_ratio"], CYLINDER_CD_TOL),
        ratio(f"delta_p (element probes) vs {ref['delta_p']} Pa", r["delta_p_ratio"], CYLINDER_DP_TOL),
        info(f"lift coefficient c_L vs {ref['c_L']}", r["c_L"], f"{r['c_L']:.3g}",
             "not resolved: the window's mean scatters by more than the value"),
        info("delta_p (wall probes) vs the reference", r["delta_p_wall_ratio"] - 1.0,
             _pct(r["delta_p_wall_ratio"] - 1.0, True), "the wall load over an arc of a kernel radius"),
        mass_balance_check(r["balance_error"]),
    ]
    return rep


VALIDATION_CASES = {  # case name: its comparison (the shipped cases/NAME.toml)
    "dam_break_2d": _dam_break,
    "hydrostatic_tank_2d": _hydrostatic,
    "poiseuille_2d": _startup,
    "couette_2d": _startup,
    "turbulent_channel_2d": _channel,
    "heated_plate_2d": _heated_plate,
    "heated_channel_2d": _heat_balance,
}
# validation cases that `taichi-sph verify` leaves out: no coarse version meets their criteria
# in the minutes its quick mode has (`taichi-sph validate` compares them as the others)
LONG_CASES = {
    "spheric2_3d": _spheric2,
    "poiseuille_open_2d": _open_poiseuille,  # 5 s of flow; verify's quick mode has no coarse version yet
    "thermal_entry_2d": _thermal_entry,  # 20 s of flow
    "channel_cylinder_2d": _cylinder,  # 14 s of flow, 3 min
}
COMPARISONS = {**VALIDATION_CASES, **LONG_CASES}


def evaluate(run_dir, data=None) -> Report:
    """The checks of a finished run of a validation case (COMPARISONS), chosen by the case
    name in summary.json (a name that starts with one of them counts as that case).

    Raises ValueError (or OSError for a missing or unreadable file) for input that cannot be
    compared: no summary.json, a run that did not reach its end time, a case that is not a
    validation case, or files missing from the run."""
    from .config import load

    run_dir = Path(run_dir)
    data = Path(data) if data is not None else Path(__file__).resolve().parents[1] / "cases" / "data"
    try:
        summary = json.loads((run_dir / "summary.json").read_text())
    except FileNotFoundError:
        raise ValueError(f"{run_dir}: not a run directory (no summary.json)") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{run_dir / 'summary.json'}: not valid JSON ({exc})") from None
    name = str(summary.get("case", ""))
    matches = [c for c in COMPARISONS if name.startswith(c)]
    if not matches:
        raise ValueError(f"{run_dir}: case {name!r} is not a validation case (no reference data); validation cases: "
                         + ", ".join(COMPARISONS))
    stopped = summary.get("stopped")
    if stopped != "end_time":
        raise ValueError(f"{run_dir}: the run stopped early (stopped = {stopped!r}: {summary.get('message', '')}); "
                         f"only a run that reached its end time can be validated")
    case = load(run_dir / "case.toml")
    return COMPARISONS[max(matches, key=len)](run_dir, case, data)


def main(argv=None) -> int:
    """Print the checks of a run directory; 0 when all passed, 1 when any failed, 2 for input
    that cannot be compared (one line on stderr)."""
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print(__doc__.strip())
        return 2
    report = report_or_error(argv[0])
    if report is None:
        return 2
    print(report.text())
    return 0 if report.passed else 1


def report_or_error(run_dir) -> Report | None:
    """:func:`evaluate`, or None after one line ``taichi-sph: error: ...`` on stderr for a run
    that cannot be compared."""
    try:
        return evaluate(run_dir)
    except (ValueError, OSError, KeyError) as exc:
        text = f"{exc.filename}: {exc.strerror}" if isinstance(exc, OSError) and exc.filename else str(exc)
        if isinstance(exc, KeyError):
            text = f"{run_dir}: a file of the run lacks the column or key {exc}"
        print(f"taichi-sph: error: {text}", file=sys.stderr)
        return None


if __name__ == "__main__":
    raise SystemExit(main())
