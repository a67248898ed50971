"""Start-up plane Poiseuille and Couette flow (Morris, Fox & Zhu 1997) between two
``no_slip_laminar`` plates: the shipped cases ``cases/poiseuille_2d.toml`` and
``cases/couette_2d.toml`` against the series solutions in ``cases/data/``.

Resolution and method: the shipped cases as they are, 20 elements across the gap L = 1 mm
(s0 = 50 um, 10 elements along the periodic x axis, 200 elements), Wendland kernel, f32, CPU,
nu = 1e-6 m2/s, so t* = nu t / L^2 = t [s]; each case runs once from rest to t* = 1.

What is compared (errors in units of u_max = F L^2 / (8 nu) = 1.25e-5 m/s, or of the plate
speed v0 = 1.25e-5 m/s for Couette):

- the series formulas written out here reproduce every row of the CSV series and of the
  centreline history to 1e-5 (the CSV values are the reference; the formula only evaluates
  them at the elements' eta = y/L, which lie midway between the CSV rows);
- centreline history: the mean speed of the element row(s) nearest eta = 0.5 (eta = 0.475 and
  0.525 here) against ``startup_centreline_history.csv`` at each of its 14 times t* <= 1:
  within 3 %.  The rows sit s0/2 off the centreline, which alone puts the steady Poiseuille
  value 0.25 % below the centreline one (4 eta (1 - eta) = 0.9975);
- profiles: every element's u against the series at its own eta at t* = 0.02, 0.1, 0.2 and
  1 (steady): max error within 3 %;
- Poiseuille, steady (mean over 0.95 < t* < 1): the two plates together carry the body force,
  sum of the wall forces' x = total mass x F within 1 %; each plate carries half within 3 %;
- Couette, steady: each plate's shear force is mu v0 / L x plate length (0.5 mm), within 3 %,
  dragging the bottom plate along +x and holding the top plate back (-x);
- the plain source model (``method.wall_diffusion_correction = false``), Poiseuille steady
  profile within 3 %.

Measured (this file, f32, CPU, 1900 steps per run): Poiseuille max profile error 0.09 %
(t* = 0.02), 0.72 % (0.1), 1.13 % (0.2), 1.45 % (1); centreline error grows from 0 to -1.67 %
at t* = 0.75..1 (0.9832 vs 0.99995, of which -0.25 % is the rows' offset); sum of the plate
forces / (total mass F) = 0.99996, each plate 0.99996 of half.  Couette: max profile error
1.54 % (0.02), 0.80 % (0.1), 0.57 % (0.2), 0.40 % (1); centreline error at most +0.45 %
(t* = 0.1); plate forces +6.307e-9 / -6.308e-9 N/m vs mu v0 / L x 0.5 mm = 6.25e-9 N/m
(+0.9 %).  Source model: steady profile max error 1.78 %, centre 1.0146 (the corrected model
is low, the source model high); its plates carry 0.99994 of the body force.  The report test
(the shipped Poiseuille case through the runner to t* = 0.2, then ``compare_startup`` and
``python -m taichi_sph.validation``) gives the fixture's numbers.  The file takes 15..27 s on
2 CPU cores, depending on the machine's load (four runs, 3..12 s each with Taichi's
compilation; the moving plate makes Couette the slowest).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation
from taichi_sph import validation
from taichi_sph.runner import run_case

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "cases" / "data"
PROFILE_TIMES = validation.PROFILE_TIMES  # (0.02, 0.1, 0.2, 1): t* of the series file compared element by element
STEADY = validation.STEADY_T_STAR  # 1: t* of the steady profile
FORCE_WINDOW = validation.FORCE_WINDOW  # (0.95, 1): t* over which the steady wall forces are averaged
TOL = validation.STARTUP_TOL  # 3 % of u_max / v0
FORCE_TOL = validation.STARTUP_FORCE_TOL  # 1 %: Poiseuille, plates together against the body force
SERIES_TOL = validation.SERIES_TOL  # 1e-5: the formula against the CSV values


# --- the reference series ------------------------------------------------------------


def read_csv(path: Path) -> list[dict]:
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(lines)]


def poiseuille_series(t_star, eta, terms: int = 200):
    """u / u_max of the file's header formula (200 terms, as the file)."""
    eta = np.asarray(eta, float)
    n = 2 * np.arange(terms)[:, None] + 1
    modes = 32.0 / (np.pi ** 3 * n ** 3) * np.sin(n * np.pi * eta[None]) * np.exp(-(n ** 2) * np.pi ** 2 * t_star)
    return 4.0 * eta * (1.0 - eta) - modes.sum(axis=0)


def couette_series(t_star, eta, terms: int = 2000):
    """u / v0 of the file's header formula (2000 terms, as the file)."""
    eta = np.asarray(eta, float)
    n = np.arange(1, terms + 1)[:, None]
    modes = 2.0 / (n * np.pi) * (-1.0) ** n * np.sin(n * np.pi * eta[None]) * np.exp(-(n ** 2) * np.pi ** 2 * t_star)
    return eta + modes.sum(axis=0)


KINDS = {
    "poiseuille": {"case": "poiseuille_2d.toml", "series_file": "poiseuille_startup_series.csv",
                   "column": "u_over_umax", "history_column": "poiseuille_u_over_umax", "series": poiseuille_series},
    "couette": {"case": "couette_2d.toml", "series_file": "couette_startup_series.csv",
                "column": "u_over_v0", "history_column": "couette_u_over_v0", "series": couette_series},
}


def history(kind: str) -> tuple[np.ndarray, np.ndarray]:
    rows = read_csv(DATA / "startup_centreline_history.csv")
    t = np.array([r["t_star"] for r in rows])
    u = np.array([r[KINDS[kind]["history_column"]] for r in rows])
    keep = t <= STEADY * (1 + 1e-9)
    return t[keep], u[keep]


# --- the runs --------------------------------------------------------------------------


def run_startup(kind: str, overrides=()) -> dict:
    """Run the shipped case once from rest to t* = 1; record the centreline speed at the
    history times, the element profiles at PROFILE_TIMES and the wall forces of the last
    steps (all speeds over the scale u_max / v0)."""
    sim = Simulation.from_file(ROOT / "cases" / KINDS[kind]["case"], overrides=list(overrides), arch="cpu")
    cfg = sim.config
    walls = {w.name: w for w in cfg.walls}
    y0, y1 = walls["bottom"].point[1], walls["top"].point[1]
    gap = y1 - y0
    nu = cfg.fluid.viscosity / cfg.fluid.density
    t_scale = gap ** 2 / nu  # [s] per unit t*
    if kind == "poiseuille":
        scale = cfg.fluid.gravity[0] * gap ** 2 / (8.0 * nu)  # u_max
    else:
        scale = walls["top"].motion.velocity[0]  # v0
    t_hist, _ = history(kind)
    times = sorted(set(np.round(np.concatenate([t_hist, PROFILE_TIMES]), 12)))
    out = {"centre": {}, "profiles": {}, "scale": scale, "gap": gap, "length": cfg.domain.max[0] - cfg.domain.min[0],
           "mu": cfg.fluid.viscosity, "gravity": cfg.fluid.gravity[0], "total_mass": sim.total_mass()}
    forces = []

    def record(s):
        if s.time >= FORCE_WINDOW[0] * t_scale * (1 - 1e-9):
            forces.append([s.wall_forces()[w][0] for w in ("bottom", "top")])

    for ts in times:
        sim.run(until=ts * t_scale, callback=record)
        x, v = sim.positions(), sim.velocities()
        eta = (x[:, 1] - y0) / gap
        u = v[:, 0] / scale
        off = np.abs(eta - 0.5)
        centre = off <= off.min() + 0.25 * sim.element_size / gap
        out["centre"][ts] = float(u[centre].mean())
        out["profiles"][ts] = (eta.astype(float), u.astype(float))
    out["forces"] = np.mean(forces, axis=0)  # [bottom fx, top fx] on the walls [N/m]
    out["steps"] = sim.steps
    return out


@pytest.fixture(scope="module")
def poiseuille():
    return run_startup("poiseuille")


@pytest.fixture(scope="module")
def couette():
    return run_startup("couette")


@pytest.fixture(scope="module")
def poiseuille_source_model():
    return run_startup("poiseuille", ["method.wall_diffusion_correction=false"])


def profile_error(run: dict, kind: str, t_star: float) -> float:
    eta, u = run["profiles"][t_star]
    return float(np.max(np.abs(u - KINDS[kind]["series"](t_star, eta))))


def centreline_errors(run: dict, kind: str) -> np.ndarray:
    t, ref = history(kind)
    return np.array([run["centre"][ts] for ts in np.round(t, 12)]) - ref


# --- the series --------------------------------------------------------------------------


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_series_formula_reproduces_the_csv(kind):
    k = KINDS[kind]
    rows = read_csv(DATA / k["series_file"])
    t = np.array([r["t_star"] for r in rows])
    eta = np.array([r["eta"] for r in rows])
    ref = np.array([r[k["column"]] for r in rows])
    calc = np.concatenate([k["series"](ts, eta[t == ts]) for ts in np.unique(t)])
    order = np.concatenate([np.flatnonzero(t == ts) for ts in np.unique(t)])
    assert np.unique(t).size >= 10 and np.isinf(t).any()
    assert np.max(np.abs(calc - ref[order])) < SERIES_TOL
    assert {0.02, 0.1, 0.2, 1.0} <= set(np.unique(t))  # the profile times are rows of the file


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_series_formula_reproduces_the_centreline_history(kind):
    t, ref = history(kind)
    calc = np.array([KINDS[kind]["series"](ts, [0.5])[0] for ts in t])
    assert len(t) == 14
    assert np.max(np.abs(calc - ref)) < SERIES_TOL


# --- Poiseuille ------------------------------------------------------------------------


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
def test_poiseuille_centreline_history(poiseuille):
    err = centreline_errors(poiseuille, "poiseuille")
    assert np.max(np.abs(err)) < TOL, err


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
@pytest.mark.parametrize("t_star", PROFILE_TIMES)
def test_poiseuille_profile(poiseuille, t_star):
    assert profile_error(poiseuille, "poiseuille", t_star) < TOL


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
def test_poiseuille_plates_carry_the_body_force(poiseuille):
    bottom, top = poiseuille["forces"]
    body = poiseuille["total_mass"] * poiseuille["gravity"]  # [N/m] along +x
    assert abs((bottom + top) / body - 1.0) < FORCE_TOL
    # symmetric: each plate half of it, dragged along the flow
    for f in (bottom, top):
        assert abs(f / (0.5 * body) - 1.0) < TOL


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
def test_poiseuille_source_model_steady_profile(poiseuille_source_model):
    assert profile_error(poiseuille_source_model, "poiseuille", STEADY) < TOL


# --- Couette ---------------------------------------------------------------------------


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
def test_couette_centreline_history(couette):
    err = centreline_errors(couette, "couette")
    assert np.max(np.abs(err)) < TOL, err


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
@pytest.mark.parametrize("t_star", PROFILE_TIMES)
def test_couette_profile(couette, t_star):
    assert profile_error(couette, "couette", t_star) < TOL


@pytest.mark.validation  # the start-up run it reads: 22-33 s (baseline)
def test_couette_plate_shear_force(couette):
    bottom, top = couette["forces"]
    exact = couette["mu"] * couette["scale"] / couette["gap"] * couette["length"]  # [N/m]
    assert abs(bottom / exact - 1.0) < TOL  # the fluid drags the resting plate along +x
    assert abs(-top / exact - 1.0) < TOL  # and holds the sliding one back


# --- the validation report ----------------------------------------------------------------


@pytest.mark.validation  # a run to t* = 0.2 and the fixture's run to t* = 1: 23 + 25 s (baseline)
def test_validation_report_of_a_short_run(tmp_path, poiseuille, capsys):
    """compare_startup / ``python -m taichi_sph.validation`` on the shipped case run to t* = 0.2
    through the runner (frames every 0.05): the numbers of the fixture's run."""
    sim = Simulation.from_file(ROOT / "cases" / "poiseuille_2d.toml", overrides=["case.end_time=0.2"], arch="cpu")
    run_case(sim, tmp_path)
    r = validation.compare_startup(tmp_path, "poiseuille")
    assert r["series_check"] < SERIES_TOL
    assert [p["t_star"] for p in r["times"]] == [0.05, 0.1, 0.15, 0.2]
    assert r["steady_t_star"] == pytest.approx(0.2)
    for p in r["times"]:
        ts = p["t_star"]
        assert abs(p["centre"] - poiseuille["centre"][ts]) < 1e-3  # other step lengths at the stops
        if ts in PROFILE_TIMES:
            assert abs(p["profile_error"] - profile_error(poiseuille, "poiseuille", ts)) < 1e-3
    assert r["steady"] == pytest.approx(r["times"][-1]["profile_error"])
    capsys.readouterr()
    assert validation.main([str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "Poiseuille" in text and text.count("centreline u/u_max") == 4 and "steady profile" in text
    with pytest.raises(ValueError, match="kind"):
        validation.compare_startup(tmp_path, "channel")


if __name__ == "__main__":  # the measured numbers of the docstring
    for kind, ov in (("poiseuille", []), ("couette", []), ("poiseuille", ["method.wall_diffusion_correction=false"])):
        r = run_startup(kind, ov)
        print(kind, ov, "steps", r["steps"])
        print("  profile max error:", {t: round(100 * profile_error(r, kind, t), 3) for t in PROFILE_TIMES}, "%")
        e = centreline_errors(r, kind)
        print(f"  centreline max |error| {100 * np.abs(e).max():.3f} %, at t* = 1: {r['centre'][1.0]:.5f}")
        b, t = r["forces"]
        if kind == "poiseuille":
            body = r["total_mass"] * r["gravity"]
            print(f"  forces bottom {b:.4e} top {t:.4e} N/m; sum / body {(b + t) / body:.5f}, "
                  f"each / half {b / (0.5 * body):.5f} {t / (0.5 * body):.5f}")
        else:
            exact = r["mu"] * r["scale"] / r["gap"] * r["length"]
            print(f"  forces bottom {b:.4e} top {t:.4e} N/m; exact {exact:.4e}; "
                  f"ratios {b / exact:.5f} {-t / exact:.5f}")
