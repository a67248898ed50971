"""Body-force-driven channel between two smooth ``no_slip_turbulent`` walls: the shipped case
``cases/turbulent_channel_2d.toml`` (half height delta = 10 mm, g = 0.09 m/s2 along x, water,
s0 = 2 mm: 10 elements across, 10 along the periodic x axis, 100 elements; f32, CPU).

At steady state the wall shear carries the body force, 2 tau_w L = rho g (2 delta) L, so
u_tau = sqrt(g delta) = 0.03 m/s, Re_tau = u_tau delta / nu = 300, and the first element layer
(d = s0/2) sits at y+ = 30, in the log layer.

Start: from rest the bulk needs ~20 s to settle (the case's header; ~170k steps, ~150 s of wall
time here), too slow for the suite.  The test starts the case near its steady state instead,
with the override ``fluid_blocks.0.initial_velocity = [0.435, 0.0]`` (a uniform plug at the
measured settled bulk speed; the settled profile runs from 0.41 m/s in the first layer to
0.455 m/s at the centre), runs T_END = 3 s and averages over the last third, 2 s < t < 3 s,
every step.  Measured from this start, 0.1 s means of the wall force over the body force: 1.07
in the first 0.1 s (the plug's steep wall layer), 0.987..0.993 from 0.3 s to 1.7 s while the
profile forms, then 0.997..1.002 from 2.2 s on, as the lattice next to the walls disorders
(the largest |v_y| grows from 1e-4 to 3e-3 m/s by ~2 s) and the bulk speed stops changing.
A plug at 0.4324 m/s behaves alike (0.980 at 1 s, 0.996 at 2.5 s, 1.000 at 4 s); runs of 6 s
from 0.42 m/s end at 0.997..1.006.  So 3 s is the shortest run whose last third is settled.

Tests (averages over the window):
- settled: the bulk speed changes by < 0.5 % over the window;
- momentum balance: the two walls' x forces together equal total mass x g within 3 %;
- the mean u_tau that ``sim.wall_shear()`` reports (both walls) equals sqrt(F / (rho L)) of
  the walls' force (L the wall length, 20 mm) within 3 %, and sqrt(g delta) within 3 %;
- the first layer's mean y+ is in the log layer (> y+_v = 11.225); Re_tau = u_tau delta / nu
  is 200..500;
- the law of the wall, element by element at the end of the run: each first-layer element's
  speed U and distance d give, through ``wall_laws.u_tau``, a u_tau that satisfies
  U / u_tau = ln(E y+) / kappa to 1e-4, and the mean of those u_tau (and of y+) per wall is
  what ``sim.wall_shear()`` reports, within 1e-3 relative (the kernel solves the same law in
  f32 with the half-step velocity; the element count must match too);
- the validation report: ``validation.compare_channel`` on the runner's files of the window
  (11 history rows, instantaneous) agrees with the per-step means within 1 %, and
  ``python -m taichi_sph.validation`` prints its lines.

Measured (window 2..3 s, 8400 steps averaged, 25.2k steps in all): sum of wall fx / (total
mass g) = 0.998 (bottom 1.0004, top 0.9956 of half); mean u_tau 0.02999 / 0.02993 m/s, each
0.9998 of sqrt(F_wall / (rho L)), 0.9999 / 0.9976 of sqrt(g delta); mean y+ 29.96 / 29.89;
Re_tau 299.6; bulk speed 0.43578 -> 0.43596 m/s over the window; log-law residual 3e-16
(Python f64 Newton); wall_shear's u_tau, y+, tau against the Python law on the same 10
elements per wall: <= 1.4e-6 relative.  compare_channel on the history rows: 0.9985, u_tau
-0.02 % of sqrt(F/(2 rho L)), -0.10 % of sqrt(g delta), y+ 29.94.  The file takes 16..21 s on
2 CPU cores (25k steps at ~0.7 ms).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from taichi_sph import Simulation, validation
from taichi_sph.runner import run_case
from taichi_sph.walls import wall_laws as wl

pytestmark = pytest.mark.validation  # 3 s of the turbulent channel: 59 s (baseline)

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "turbulent_channel_2d.toml"
START_SPEED = 0.435  # m/s: the settled bulk mean (measured), a uniform plug
T_END = 3.0  # s
WINDOW = (2.0, T_END)  # s: the settled part, averaged over every step
TOL = validation.CHANNEL_TOL  # 3 %
LAW_TOL = 1e-4  # the log law on each element (Python, f64)
REPORT_TOL = 1e-3  # wall_shear's means against the Python law on the same elements
WALLS = ("bottom", "top")


def run_channel(out_dir) -> dict:
    """Run the shipped case from the plug start to WINDOW[0], then through the runner (files in
    out_dir) to T_END; the window's per-step means and the last step."""
    sim = Simulation.from_file(CASE, overrides=[f"fluid_blocks.0.initial_velocity=[{START_SPEED},0.0]"], arch="cpu")
    cfg = sim.config
    sums = {"fx": np.zeros(2), "u_tau": np.zeros(2), "y_plus": np.zeros(2), "n": 0}

    def record(progress):  # after every step of the window
        f, sh = sim.wall_forces(), sim.wall_shear()
        sums["fx"] += [f[w][0] for w in WALLS]
        sums["u_tau"] += [sh[w]["u_tau"] for w in WALLS]
        sums["y_plus"] += [sh[w]["y_plus"] for w in WALLS]
        sums["n"] += 1

    sim.run(until=WINDOW[0])
    u_start = float(sim.velocities()[:, 0].mean())
    run_case(sim, out_dir, end_time=T_END, progress=record)
    n = sums["n"]
    walls = {w.name: w for w in cfg.walls}
    y_bottom, y_top = walls["bottom"].point[1], walls["top"].point[1]
    out = {
        "fx": sums["fx"] / n, "u_tau": sums["u_tau"] / n, "y_plus": sums["y_plus"] / n, "samples": n,
        "total_mass": sim.total_mass(), "g": float(np.linalg.norm(cfg.fluid.gravity)),
        "delta": 0.5 * (y_top - y_bottom), "rho": cfg.fluid.density, "mu": cfg.fluid.viscosity,
        "length": cfg.domain.max[0] - cfg.domain.min[0], "steps": sim.steps, "run_dir": Path(out_dir),
        "u_bulk": (u_start, float(sim.velocities()[:, 0].mean())),
        # the last step, element by element
        "x": sim.positions().astype(float), "v": sim.velocities().astype(float), "rho_i": sim.densities().astype(float),
        "shear": sim.wall_shear(), "s0": sim.element_size,
        "h_t": {w: walls[w].tangential_distance_factor * sim.element_size for w in WALLS},
        "d_min": {w: walls[w].distance_floor_factor * sim.element_size for w in WALLS},
        "distance": {"bottom": lambda x: x[:, 1] - y_bottom, "top": lambda x: y_top - x[:, 1]},
    }
    return out


@pytest.fixture(scope="module")
def channel(tmp_path_factory):
    return run_channel(tmp_path_factory.mktemp("turbulent_channel_2d"))


def first_layer(ch, wall):
    """(U, d_eff, rho) of the elements within h_t of the wall (the walls rest, their normal is y)."""
    d = ch["distance"][wall](ch["x"])
    sel = (d > 0) & (d < ch["h_t"][wall])
    return np.abs(ch["v"][sel, 0]), np.maximum(d[sel], ch["d_min"][wall]), ch["rho_i"][sel]


def test_the_window_is_settled(channel):
    """The bulk speed changes by < 0.5 % over the window (g alone would add 0.09 m/s per s)."""
    u0, u1 = channel["u_bulk"]
    assert abs(u1 / u0 - 1.0) < 0.005
    assert channel["samples"] > 5000


def test_momentum_balance(channel):
    body = channel["total_mass"] * channel["g"]  # [N/m] along +x
    assert abs(channel["fx"].sum() / body - 1.0) < TOL
    for f in channel["fx"]:  # symmetric: each wall half of it, dragged along the flow
        assert abs(f / (0.5 * body) - 1.0) < TOL


def test_u_tau_from_the_wall_force(channel):
    for k, w in enumerate(WALLS):
        from_force = math.sqrt(channel["fx"][k] / (channel["rho"] * channel["length"]))
        assert abs(channel["u_tau"][k] / from_force - 1.0) < TOL, w
    total = math.sqrt(channel["fx"].sum() / (2 * channel["rho"] * channel["length"]))
    assert abs(channel["u_tau"].mean() / total - 1.0) < TOL


def test_u_tau_is_sqrt_g_delta(channel):
    exact = math.sqrt(channel["g"] * channel["delta"])  # 0.03 m/s
    for k in range(2):
        assert abs(channel["u_tau"][k] / exact - 1.0) < TOL


def test_first_layer_in_the_log_layer(channel):
    assert np.all(channel["y_plus"] > wl.Y_PLUS_VISCOUS)
    nu = channel["mu"] / channel["rho"]
    re_tau = channel["u_tau"].mean() * channel["delta"] / nu
    assert validation.RE_TAU_RANGE[0] < re_tau < validation.RE_TAU_RANGE[1]  # 200 .. 500


@pytest.mark.parametrize("wall", WALLS)
def test_first_layer_satisfies_the_log_law(channel, wall):
    U, d, rho = first_layer(channel, wall)
    mu = channel["mu"]
    shear = channel["shear"][wall]
    assert len(U) == shear["contacts"] > 0
    u_tau = np.array([wl.u_tau(u, di, r, mu) for u, di, r in zip(U, d, rho)])
    y_plus = rho * u_tau * d / mu
    assert np.all(y_plus > wl.Y_PLUS_VISCOUS)
    residual = np.abs(U / u_tau - np.log(wl.LOG_LAW_E * y_plus) / wl.KAPPA) / (U / u_tau)
    assert residual.max() < LAW_TOL
    # the same through wall_shear_stress, and what the run reports
    tau = np.array([wl.wall_shear_stress(u, di, r, mu, law="no_slip_turbulent")[0] for u, di, r in zip(U, d, rho)])
    assert np.allclose(tau, rho * u_tau ** 2, rtol=1e-12)
    assert abs(shear["u_tau"] / u_tau.mean() - 1.0) < REPORT_TOL
    assert abs(shear["y_plus"] / y_plus.mean() - 1.0) < REPORT_TOL
    assert abs(shear["shear"] / tau.mean() - 1.0) < 2 * REPORT_TOL  # tau ~ u_tau^2


def test_validation_report(channel, capsys):
    """compare_channel / ``python -m taichi_sph.validation`` on the window's run directory (the
    history rows of 2..3 s are the last third of the run's walls.csv): the per-step means."""
    r = validation.compare_channel(channel["run_dir"])
    assert r["window"] == (WINDOW[0], T_END) and r["samples"] == 11
    assert r["g"] == pytest.approx(channel["g"]) and r["delta"] == pytest.approx(channel["delta"])
    body = channel["total_mass"] * channel["g"]
    assert r["body"] == pytest.approx(body)
    # instantaneous rows every 0.1 s against means over every step: a smooth history
    assert abs(r["force_over_body"] - channel["fx"].sum() / body) < 0.01
    assert abs(r["u_tau"] / channel["u_tau"].mean() - 1.0) < 0.01
    assert abs(r["y_plus"] / channel["y_plus"].mean() - 1.0) < 0.01
    assert abs(r["u_tau_over_force"] - 1.0) < TOL and abs(r["u_tau_over_exact"] - 1.0) < TOL
    assert validation.RE_TAU_RANGE[0] < r["re_tau"] < validation.RE_TAU_RANGE[1]
    capsys.readouterr()
    assert validation.main([str(channel["run_dir"])]) == 0
    text = capsys.readouterr().out
    assert "Turbulent channel" in text and "body force" in text and "sqrt(g delta)" in text and "Re_tau" in text


if __name__ == "__main__":  # the measured numbers of the docstring
    import tempfile

    ch = run_channel(tempfile.mkdtemp())
    body = ch["total_mass"] * ch["g"]
    print("steps", ch["steps"], "samples", ch["samples"], "bulk speed", ch["u_bulk"])
    print("fx / (M g):", ch["fx"].sum() / body, "each / half:", ch["fx"] / (0.5 * body))
    print("u_tau", ch["u_tau"], "vs sqrt(F/(rho L))", np.sqrt(ch["fx"] / (ch["rho"] * ch["length"])),
          "vs sqrt(g delta)", math.sqrt(ch["g"] * ch["delta"]))
    print("y+", ch["y_plus"], "Re_tau", ch["u_tau"].mean() * ch["delta"] * ch["rho"] / ch["mu"])
    for w in WALLS:
        U, d, rho = first_layer(ch, w)
        ut = np.array([wl.u_tau(u, di, r, ch["mu"]) for u, di, r in zip(U, d, rho)])
        yp = rho * ut * d / ch["mu"]
        res = np.abs(U / ut - np.log(wl.LOG_LAW_E * yp) / wl.KAPPA) / (U / ut)
        sh = ch["shear"][w]
        print(w, "n", len(U), sh["contacts"], "log-law residual", res.max(), "U", U.min(), U.max(),
              "u_tau report/python", sh["u_tau"] / ut.mean() - 1, "y+", sh["y_plus"] / yp.mean() - 1,
              "tau", sh["shear"] / (rho * ut ** 2).mean() - 1)
    validation.main([str(ch["run_dir"])])
