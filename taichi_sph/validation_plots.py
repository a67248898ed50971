"""The plot of each validation comparison: a shipped validation case's run against its
reference data (one PNG of 640 x 420 px per run).

    from taichi_sph.validation_plots import plot_run
    plot_run("runs/dam_break_2d", "dam_break.png")

:func:`plot_run` picks the plot by the case name in the run's summary.json, as
:func:`taichi_sph.validation.evaluate` picks the comparison; ``taichi-sph validate RUN_DIR
--plot``, ``taichi-sph verify`` and ``docs/make_validation_plots.py`` draw with it.
Needs matplotlib (drawn off-screen, Agg).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from . import validation as V
from .config import load

DATA = Path(__file__).resolve().parents[1] / "cases" / "data"
SIZE, DPI = (6.4, 4.2), 100  # inches, dots per inch: 640 x 420 px


def _plt():
    import matplotlib

    matplotlib.use("Agg")  # files only, no display
    import matplotlib.pyplot as plt

    return plt


def figure():
    fig, ax = _plt().subplots(figsize=SIZE, dpi=DPI)
    return fig, ax


def finish(fig, ax, out: Path, name: str, xlabel: str, ylabel: str, title: str, legend_loc: str | None = None,
           title_size: int = 9) -> None:
    """Axis labels, title, legend, grid, then save to `out` (one-axis plots)."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=title_size)
    ax.legend(fontsize=8, **({"loc": legend_loc} if legend_loc else {}))
    ax.grid(alpha=0.3)
    save(fig, out, name)


def save(fig, out: Path, name: str, tight: bool = True) -> None:
    """Write the figure to the PNG file `out` (`name`: the comparison, kept for the callers)."""
    if tight:
        fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    _plt().close(fig)


# --- one plot per case --------------------------------------------------------------------


def plot_dam_break(run_dir: Path, report, out: Path) -> None:
    case = load(run_dir / "case.toml")
    block = case.fluid_blocks[0]
    width, g = block.max[0] - block.min[0], float(np.linalg.norm(case.fluid.gravity))
    t, z = V.dam_break_front(run_dir, width, g)
    r = report.result
    fig, ax = figure()
    lines = (DATA / "martin_moyce_1952_surge_front_n2_2.csv").read_text().splitlines()
    exp = list(csv.DictReader(ln for ln in lines if ln and not ln.startswith("#")))
    for a_in, marker in (("1.125", "o"), ("2.25", "s")):
        sel = [r for r in exp if r["a_in"] == a_in]
        ax.plot([float(r["T"]) for r in sel], [float(r["Z"]) for r in sel], marker, color="k", mfc="none",
                label=f"Martin & Moyce (1952), a = {a_in} in")
    ax.plot(t, z, "--", color="tab:grey",
            label=f"SPH, unshifted (max {100 * r['unshifted_max_rel_error']:.1f} %; the gate opens in 0 s)")
    ax.plot(t + r["shift"], z, "-", color="tab:blue",
            label=f"SPH, shifted by dT = {r['shift']:.2f} (max {100 * r['max_rel_error']:.1f} %)")
    ax.axvspan(*V.FIT_RANGE, color="tab:blue", alpha=0.07, lw=0, label=f"compared: {V.FIT_RANGE[0]:g} < T < "
                                                                         f"{V.FIT_RANGE[1]:g}")
    ax.set_xlim(0, 4.2)
    ax.set_ylim(0.8, 6)
    finish(fig, ax, out, "dam_break", "T = t sqrt(2 g / a)", "Z = x_front / a",
           f"2D dam break, s0 = a/{width / case.method.element_size:.0f}: surge front; speed dZ/dT "
           f"{r['speed_sim']:.3f} vs {r['speed_exp']:.3f} ({100 * r['speed_rel_error']:.1f} %)",
           legend_loc="upper left")


def plot_hydrostatic(run_dir: Path, report, out: Path) -> None:
    """p(z) and its deviation from rho g (H - z): the probes' means (the validated numbers), and
    the elements of the central column |x - 0.5 m| < 0.1 m binned by z (bins of s0): the mean
    over the settled frames and the range over those frames (the column still rings)."""
    case = load(run_dir / "case.toml")
    block = case.fluid_blocks[0]
    rho, g, s0 = case.fluid.density, float(np.linalg.norm(case.fluid.gravity)), case.method.element_size
    depth = block.max[1] - block.min[1]
    scale = rho * g * depth
    settle = V.SETTLED_FRACTION * case.case.end_time
    centre = 0.5 * (block.min[0] + block.max[0])
    edges = np.arange(0.0, depth + s0, s0)
    per_frame = []  # deviation from rho g (H - z) of each element, binned, per frame [of rho g H]
    frame_times = []
    for t, x, data in V._frame_data(run_dir, "pressure"):
        if t > settle:
            frame_times.append(t)
            sel = np.abs(x[:, 0] - centre) < 0.1
            dev = (data["pressure"][sel] - rho * g * (depth - x[sel, 1])) / scale
            k = np.digitize(x[sel, 1], edges) - 1
            per_frame.append([dev[k == b].mean() if np.any(k == b) else np.nan for b in range(len(edges) - 1)])
    per_frame = 100 * np.array(per_frame)
    zc = 0.5 * (edges[1:] + edges[:-1])
    exact = rho * g * (depth - zc)
    probes = report.result["probes"]
    pz = np.array([p["z"] for p in probes.values()])
    pp = np.array([p["p"] for p in probes.values()])
    pe = 100 * np.array([p["error_of_rho_g_H"] for p in probes.values()])
    fig, (a1, a2) = _plt().subplots(1, 2, figsize=SIZE, dpi=DPI, sharey=True, gridspec_kw={"width_ratios": [1, 1.3]})
    zz = np.linspace(0, depth, 50)
    a1.plot(rho * g * (depth - zz) / 1e3, zz, "--", color="k", lw=1, label="rho g (H - z)")
    a1.plot((exact + scale * np.nanmean(per_frame, axis=0) / 100) / 1e3, zc, "-", color="tab:blue", lw=1.5,
            label="elements (frames)")
    a1.plot(pp / 1e3, pz, "o", color="tab:red", ms=7, mfc="none", mew=1.5, label="probes")
    a1.set_xlabel("p [kPa]")
    a1.set_ylabel("z [m]")
    a1.legend(fontsize=8, loc="upper right")
    a1.grid(alpha=0.3)
    a2.axvspan(-100 * V.PRESSURE_TOL, 100 * V.PRESSURE_TOL, color="k", alpha=0.07, lw=0,
               label=f"criterion +-{100 * V.PRESSURE_TOL:g} %")
    a2.axvline(0.0, color="k", lw=1, ls="--")
    a2.fill_betweenx(zc, np.nanmin(per_frame, axis=0), np.nanmax(per_frame, axis=0), color="tab:blue", alpha=0.2,
                     lw=0, label=f"elements: range over {len(per_frame)} frames")
    a2.plot(np.nanmean(per_frame, axis=0), zc, "-", color="tab:blue", lw=1.5,
            label=f"|x - {centre:g}| < 0.1 m: mean of the frames")
    a2.plot(pe, pz, "o", color="tab:red", ms=7, mfc="none", mew=1.5, label="probes: mean every 0.01 s")
    # the probes at the frames' times only: the frames sample the ringing unevenly
    hist = [h for h in V.read_rows(run_dir / "probes.csv") if h["time"] > settle]
    at_frames = [h for h in hist if any(abs(h["time"] - t) < 1e-9 for t in frame_times)]
    pf = [100 * (np.mean([h[name] for h in at_frames]) - rho * g * (depth - p["z"])) / scale
          for name, p in probes.items()]
    a2.plot(pf, pz, "x", color="tab:red", ms=7, mew=1.5, label="probes: mean at the frames' times")
    a2.set_xlim(-3, 7)
    a2.set_xlabel("(p - rho g (H - z)) / (rho g H) [%]")
    fig.legend(*a2.get_legend_handles_labels(), fontsize=7, loc="lower center", ncol=3)
    a2.grid(alpha=0.3)
    fig.suptitle(f"Hydrostatic tank, H = {depth:g} m, s0 = {s0:g} m, t > {settle:g} s: probes within "
                 f"{np.abs(pe).max():.2f} % of rho g H", fontsize=9)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    save(fig, out, "hydrostatic_tank", tight=False)


def plot_startup(run_dir: Path, report, out: Path, kind: str) -> None:
    """Left: the element profiles at the series' times against the series; right: the
    centreline history (the compared times) against startup_centreline_history.csv."""
    case = load(run_dir / "case.toml")
    r = report.result
    series, series_file = V.STARTUP[kind][0], V.STARTUP[kind][1]
    ref_times = sorted({row["t_star"] for row in V.read_rows(DATA / series_file)} - {float("inf")})
    walls = {w.name: w for w in case.walls}
    rest = next(w for w in case.walls if w.motion is None)
    n = np.asarray(rest.normal, float) / np.linalg.norm(rest.normal)
    nu = case.fluid.viscosity / case.fluid.density
    gap, scale = r["gap"], r["scale"]
    along = (np.asarray(case.fluid.gravity, float) if kind == "poiseuille"
             else np.asarray(next(w for w in walls.values() if w.motion is not None).motion.velocity, float))
    along = along / np.linalg.norm(along)
    fig, (ax, ah) = _plt().subplots(1, 2, figsize=SIZE, dpi=DPI, gridspec_kw={"width_ratios": [1.6, 1]})
    eta_fine = np.linspace(0, 1, 201)
    colours = iter(["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"])
    drawn = []
    for t, x, data in V._frame_data(run_dir, "velocity"):
        ts = nu * t / gap ** 2
        match = [rt for rt in ref_times if abs(rt - ts) <= V.FRAME_TIME_TOL * rt]
        if not match or match[0] in drawn:
            continue
        drawn.append(match[0])
        c = next(colours)
        eta = (x[:, : len(n)] - np.asarray(rest.point, float)) @ n / gap
        u = data["velocity"][:, : len(n)] @ along / scale
        err = float(np.max(np.abs(u - series(ts, eta))))
        ax.plot(eta_fine, series(ts, eta_fine), "-", color=c, lw=1)
        ax.plot(eta, u, "o", ms=3, color=c, mfc="none", label=f"t* = {ts:g}: max {100 * err:.2f} %")
    unit = "u_max" if kind == "poiseuille" else "v0"
    ax.plot([], [], "-", color="k", lw=1, label="series (Morris et al. 1997)")
    ax.set_xlabel("eta = y / L")
    ax.set_ylabel(f"u / {unit}")
    ax.legend(fontsize=7, loc="upper left" if kind == "couette" else "lower center")
    ax.grid(alpha=0.3)
    hist = V.read_rows(DATA / "startup_centreline_history.csv")
    column = V.STARTUP[kind][3]
    ah.plot([h["t_star"] for h in hist], [h[column] for h in hist], "-", color="k", lw=1, label="reference")
    tt = [p["t_star"] for p in r["times"]]
    worst = max(abs(p["centre_error"]) for p in r["times"])
    ah.plot(tt, [p["centre"] for p in r["times"]], "o", color="tab:blue", mfc="none", ms=5,
            label=f"SPH centreline (worst {100 * worst:.2f} %)")
    ah.set_xlabel("t* = nu t / L^2")
    ah.set_ylabel(f"centreline u / {unit}")
    ah.legend(fontsize=7, loc="lower right")
    ah.grid(alpha=0.3)
    title = "Poiseuille" if kind == "poiseuille" else "Couette"
    fig.suptitle(f"Start-up {title} flow, {gap / case.method.element_size:.0f} elements across: profiles and "
                 f"centreline history (errors of {unit})", fontsize=9)
    save(fig, out, kind)


def plot_channel(run_dir: Path, report, out: Path) -> None:
    """Left: each wall's u_tau history against sqrt(g delta); right: the law of the wall, u+
    against y+ of every element of the last frame (the first layer, within h_t of a wall,
    marked), with u_tau the window's mean, against u+ = y+ and u+ = ln(E y+) / kappa."""
    r = report.result
    case = load(run_dir / "case.toml")
    hist = V.read_rows(run_dir / "walls.csv")
    t = np.array([h["time"] for h in hist])
    exact = r["u_tau_exact"]
    fig, (ax, al) = _plt().subplots(1, 2, figsize=SIZE, dpi=DPI, gridspec_kw={"width_ratios": [1.2, 1]})
    ax.axhspan(exact * (1 - V.CHANNEL_TOL), exact * (1 + V.CHANNEL_TOL), color="k", alpha=0.08, lw=0,
               label=f"+-{100 * V.CHANNEL_TOL:g} %")
    ax.axhline(exact, color="k", lw=1, label=f"sqrt(g delta) = {exact:.4f} m/s")
    for w, c in zip((w.name for w in case.walls), ("tab:blue", "tab:orange")):
        ax.plot(t, [h[f"{w}.u_tau"] for h in hist], "-", color=c, lw=1, label=f"u_tau, wall '{w}'")
    ax.axvspan(*r["window"], color="tab:green", alpha=0.08, lw=0,
               label=f"averaged: {100 * (r['u_tau_over_exact'] - 1):+.2f} %")
    ax.set_ylim(0.0, 1.25 * exact)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("u_tau [m/s]")
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(alpha=0.3)
    nu = case.fluid.viscosity / case.fluid.density
    u_tau = r["u_tau"]
    _, x, data = list(V._frame_data(run_dir, "velocity"))[-1]
    dims = case.case.dimension
    dist = np.min([(x[:, :dims] - np.asarray(w.point, float)) @ (np.asarray(w.normal, float)
                                                                  / np.linalg.norm(w.normal)) for w in case.walls],
                  axis=0)
    flow = np.abs(data["velocity"][:, 0])
    h_t = min(w.tangential_distance_factor for w in case.walls) * case.method.element_size
    y_plus, u_plus = dist * u_tau / nu, flow / u_tau
    first = dist < h_t
    wall = case.walls[0]
    kappa, e = wall.kappa, wall.log_law_e
    yy = np.logspace(0, np.log10(max(2.0, 1.5 * y_plus.max())), 100)
    y_v = min(w.viscous_sublayer_y_plus for w in case.walls)
    al.plot(yy[yy < 1.2 * y_v], yy[yy < 1.2 * y_v], "--", color="k", lw=1, label="u+ = y+")
    al.plot(yy[yy > 0.7 * y_v], np.log(e * yy[yy > 0.7 * y_v]) / kappa, "-", color="k", lw=1,
            label=f"ln(E y+)/kappa (kappa = {kappa:g})")
    al.plot(y_plus[~first], u_plus[~first], ".", color="tab:grey", ms=3, label="elements")
    al.plot(y_plus[first], u_plus[first], "o", color="tab:red", mfc="none", ms=4, label="first layer (< h_t)")
    al.set_xscale("log")
    al.set_xlabel("y+ = d u_tau / nu")
    al.set_ylabel("u+ = U / u_tau")
    al.legend(fontsize=7, loc="upper left")
    al.grid(alpha=0.3, which="both")
    fig.suptitle(f"Turbulent channel: Re_tau = {r['re_tau']:.0f}, first-layer y+ = {r['y_plus']:.1f}, "
                 f"wall force / body force = {r['force_over_body']:.4f}", fontsize=9)
    save(fig, out, "turbulent_channel")


def plot_heated_plate(run_dir: Path, report, out: Path) -> None:
    r = report.result
    case = load(run_dir / "case.toml")
    hot, cold = sorted((w for w in case.walls if w.temperature is not None), key=lambda w: -w.temperature)
    n = np.asarray(hot.normal, float) / np.linalg.norm(hot.normal)
    gap = abs(float(np.dot(np.asarray(cold.point, float) - np.asarray(hot.point, float), n)))
    frames = list(V._frame_data(run_dir, "temperature"))
    fig, ax = figure()
    pick = [f for f in frames if f[0] in (20.0, 60.0, 140.0)] + [frames[-1]]
    greys = ["0.75", "0.6", "0.45"]
    for k, (t, x, data) in enumerate(pick):
        y = (x[:, :2] - np.asarray(hot.point, float)) @ n
        last = k == len(pick) - 1
        ax.plot(y * 1e3, data["temperature"], "o", ms=3 if last else 2, mfc="none" if last else None,
                color="tab:red" if last else greys[k % 3], label=f"SPH elements, t = {t:g} s")
    ax.plot([0, gap * 1e3], [hot.temperature, cold.temperature], "-", color="k", lw=1,
            label="linear profile (steady conduction)")
    finish(fig, ax, out, "heated_plate", "distance from the hot plate [mm]", "T [K]",
           f"Heated plate, {gap / case.method.element_size:.0f} elements across: "
           f"{100 * r['profile_error']:.2f} % of dT from linear, heat {100 * (r['in_over_fourier'] - 1):+.2f} %"
           f" of Fourier")


def plot_heated_channel(run_dir: Path, report, out: Path) -> None:
    case = load(run_dir / "case.toml")
    frames = list(V._frame_data(run_dir, "temperature"))
    mass = case.fluid.density * case.method.element_size ** case.case.dimension
    t_f = np.array([f[0] for f in frames])
    e = np.array([mass * case.fluid.specific_heat * float(np.sum(f[2]["temperature"].astype(float)))
                  for f in frames])
    hist = V.read_rows(run_dir / "walls.csv")
    t = np.array([h["time"] for h in hist])
    q = sum(np.array([h[f"{w.name}.heat"] for h in hist]) for w in case.walls)
    heat = np.concatenate([[0.0], np.cumsum(0.5 * (q[1:] + q[:-1]) * np.diff(t))])
    fig, ax = figure()
    ax.plot(t, heat / 1e3, "-", color="k", lw=1, label="heat through the walls (walls.csv, trapezoid)")
    ax.plot(t_f, (e - e[0]) / 1e3, "o", color="tab:red", mfc="none",
            label=f"rise of sum m c_p T (frames): {100 * (report.result['rise_over_heat'] - 1):+.4f} %")
    finish(fig, ax, out, "heated_channel", "t [s]", "energy [kJ per m depth]",
           "Heated channel: energy balance of the turbulent thermal wall function", title_size=10)


def plot_thermal_entry(run_dir: Path, report, out: Path) -> None:
    r = report.result
    last = r["last_frame"]
    gap = r["gap"]
    x = np.linspace(float(last["x"][0]), float(last["x"][-1]), 50)
    fig, ax = figure()
    ax.semilogy(last["x"] / gap, last["theta"], "o", color="tab:red", mfc="none",
                label=f"T_w - T_b, mixing cup of slabs (frame at t = {r['window'][1]:g} s)")
    ax.semilogy(x / gap, np.exp(last["fit_offset"] - r["lambda_h"] * x / gap), "-", color="tab:red", lw=1,
                label=f"fit, mean of {r['frames']} frames: Nu = {r['nusselt']:.4g} ({100 * (r['nusselt_ratio'] - 1):+.2f} %)")
    ax.semilogy(x / gap, np.exp(last["fit_offset"] - r["lambda_h_exact"] * x / gap), "--", color="k", lw=1,
                label=f"developed mode at Pe_H = {r['pe_h']:.3g}: Nu = {r['nusselt_exact']:.4g}")
    finish(fig, ax, out, "thermal_entry", "x / H", "T_w - T_b [K]",
           f"Thermal entry: Nu against {V.NUSSELT_T}; energy balance {100 * r['energy_error']:+.2f} % of the wall heat")


def plot_spheric2(run_dir: Path, report, out: Path) -> None:
    """P1's signals (wall probe raw and through the running mean, element probe through the
    mean) against t*, with the experiment's impact time and plateau."""
    case = load(run_dir / "case.toml")
    g = float(np.linalg.norm(case.fluid.gravity))
    depth = case.fluid_blocks[0].max[2] - case.fluid_blocks[0].min[2]
    ref = V.load_spheric2(DATA / "spheric2_kleefsman_2005.csv")
    rows = V.read_rows(run_dir / "probes.csv")
    t = np.array([float(r["time"]) for r in rows])
    ts, scale = t * np.sqrt(g / depth), case.fluid.density * g * depth
    fig, ax = figure()
    wall = np.nan_to_num(np.array([float(r["wall_p1"]) for r in rows])) / scale
    ax.plot(ts, wall, "-", color="tab:blue", lw=0.5, alpha=0.35, label="wall probe, raw (1 ms samples)")
    ax.plot(ts, V.running_mean(t, wall, V.GAUGE_WINDOW), "-", color="tab:blue",
            label=f"wall probe, {1e3 * V.GAUGE_WINDOW:g} ms mean")
    if "p1" in rows[0]:
        elem = np.array([float(r["p1"]) for r in rows]) / scale
        ax.plot(ts, V.running_mean(t, elem, V.GAUGE_WINDOW), "-", color="tab:orange",
                label=f"element probe s0/2 off the face, {1e3 * V.GAUGE_WINDOW:g} ms mean")
    ax.axvline(ref["impact_time"], color="k", ls="--", lw=1, label=f"experiment: impact t* = {ref['impact_time']:g}")
    ax.plot([ref["plateau_start"], ref["plateau_end"]], [ref["plateau_pressure"]] * 2, "k-", lw=2.5,
            label=f"experiment: plateau {ref['plateau_pressure']:g} rho g H")
    ax.set_xlim(1.0, ts[-1])
    ax.set_ylim(-0.5, 4.0)
    r = report.result["wall_p1"]
    finish(fig, ax, out, "spheric2", "t* = t sqrt(g / H)", "p / (rho g H) at P1",
           f"SPHERIC Test 2, s0 = {case.method.element_size:g} m: impact t* {r['impact']:.2f}, plateau "
           f"{r['plateau']:.2f} rho g H (wall probe)", legend_loc="upper right")


PLOTS = {
    "dam_break_2d": plot_dam_break,
    "hydrostatic_tank_2d": plot_hydrostatic,
    "poiseuille_2d": lambda d, r, o: plot_startup(d, r, o, "poiseuille"),
    "couette_2d": lambda d, r, o: plot_startup(d, r, o, "couette"),
    "turbulent_channel_2d": plot_channel,
    "heated_plate_2d": plot_heated_plate,
    "heated_channel_2d": plot_heated_channel,
    "spheric2_3d": plot_spheric2,
    "thermal_entry_2d": plot_thermal_entry,
}


def plot_run(run_dir, out=None, report=None) -> Path:
    """Draw the comparison of a finished validation run into the PNG file `out` (default
    ``RUN_DIR/validation.png``); `report`: its :func:`taichi_sph.validation.evaluate` (computed
    when not given).  Returns the path.  Raises ValueError as ``evaluate`` does."""
    run_dir = Path(run_dir)
    report = V.evaluate(run_dir) if report is None else report
    matches = [c for c in PLOTS if report.case.startswith(c)]
    if not matches:
        raise ValueError(f"{run_dir}: case {report.case!r} has no validation plot")
    out = Path(out) if out is not None else run_dir / "validation.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    PLOTS[max(matches, key=len)](run_dir, report, out)
    return out
