"""The element file at the left (free-slip) wall of the 2D dam break (docs/wall_layer.md).

    python benchmarks/wall_layer.py run --out /tmp/layer                 # the shipped case and the correction
    python benchmarks/wall_layer.py run --out /tmp/layer --variants plain --end-time 0.6
    python benchmarks/wall_layer.py run --out /tmp/layer --variant damp1 walls.tank.damping_factor=1
    python benchmarks/wall_layer.py analyse /tmp/layer/plain /tmp/layer/corrected [-v]   # any run directories
    python benchmarks/wall_layer.py well /tmp/layer/plain --time 0.3 --height 0.4
    python benchmarks/wall_layer.py pictures /tmp/layer/plain /tmp/layer/corrected \
           --labels "shipped case,wall_pressure_correction = true"   # docs/images/wall_layer_t*.png
    python benchmarks/wall_layer.py moire /tmp/layer/plain --images docs/images

`run` runs `cases/dam_break_2d.toml` through the Python API (taichi_sph.Simulation and
runner.run_case: the files the CLI writes) into OUT/NAME, one variant after the other, on
the CPU, then analyses the frames.  Variants: ``plain`` (the case as shipped) and
``corrected`` (``method.wall_pressure_correction = true``), or ``--variant NAME KEY=VALUE...``
(repeatable; ``section.key=value`` as for ``--set``).  Keep OUT outside the repository.

`analyse` reads the frames of run directories of this case.  The left wall is x = 0: the dam
stands against it at t = 0 and the front runs right, towards x = 6 m.  Per frame, with d = x
the distance from the left wall, s0 the element size and y from 3 s0 (above the floor's own
file) to the top of the lower of the two strips:

- layer: elements with d < h_n + s0/2 (= s0 with the default f_n = 0.5); bulk: the next 2 s0
  (s0 <= d < 3 s0), the same heights; mean speed |v|, mean v_y and mean pressure of each;
- gap: per height band of 2 s0 the smallest d beyond the layer (the first bulk element),
  median over the bands [s0]; 1.5 on the initial lattice (files at 0.5 and 1.5 s0);
- file spacing: the layer's height span over its element count [s0] (1 on the lattice);
- climb: the highest element within 2 s0 of the left wall, against the free surface next to
  it (the highest element 0.2..0.4 m from the wall, beyond the climbing elements).

It prints the means over 0.3 < t < 0.6 s, and the climb for the second half of the run (t >
end/2): the highest, how far above that surface at most, and at the last frame.  It also
writes RUN_DIR/wall_layer.json with every frame's measures.  `well` computes the wall-normal
force on a layer element moved away from the wall (see :func:`lateral_profile`).  `pictures`
renders the frames nearest 0.44 s and the last with the project's renderer
(taichi_sph.render.render_run, the same as ``taichi-sph render RUN --frame N --size 1920x1080
--clim 0,6.5``), keeps the left 2 m of the tank, and puts the runs side by side.  `moire`
measures the t = 0 picture's holes at several sizes.  Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "dam_break_2d.toml"
VARIANTS = {
    "plain": [],
    "corrected": ["method.wall_pressure_correction=true"],
}
WINDOW = (0.3, 0.6)  # [s] the layer / bulk speeds
FLOOR_SKIP = 3.0  # [s0] heights below this are the floor's layer and the corner
SURFACE_STRIP = (0.2, 0.4)  # [m] from the left wall: the free surface next to the wall (beyond the climbers)
PICTURE_TIMES = (0.44, None)  # [s] the frame nearest; None: the last frame
PICTURE_SIZE = "1920x1080"  # 5 px per element at s0 = 0.02 m (no moire, see docs/wall_layer.md)
PICTURE_CLIM = (0.0, 6.5)  # [m/s] one speed range for all pictures
PICTURE_KEEP = ((-0.06, -0.06), (2.0, 1.6))  # [m] the part of the tank shown (its left end)


# ------------------------------------------------------------------------------------------
# reading frames


def frames_of(run_dir: Path):
    """[(time [s], path)] of a run directory's particles.pvd."""
    import xml.etree.ElementTree as ET

    root = ET.parse(run_dir / "particles.pvd").getroot()
    return [(float(ds.get("timestep")), run_dir / ds.get("file")) for ds in root.iter("DataSet")]


def read_frame(path: Path):
    import pyvista as pv

    m = pv.read(path)
    return (np.asarray(m.points, float), np.asarray(m.point_data["velocity"], float),
            np.asarray(m.point_data["pressure"], float))


def case_of(run_dir: Path) -> dict:
    import tomllib

    with open(run_dir / "case.toml", "rb") as f:
        return tomllib.load(f)


def layer_width(case: dict) -> float:
    """The layer's width [s0]: h_n + s0/2 of the tank wall (1 with the default f_n = 0.5)."""
    f_n = next((w.get("normal_distance_factor", 0.5) for w in case.get("walls", []) if w.get("name") == "tank"), 0.5)
    return f_n + 0.5


# ------------------------------------------------------------------------------------------
# the measures of one frame


def frame_measures(x, v, p, s0: float, width: float = 1.0) -> dict:
    """width: the layer's width [s0] (the bulk strip is the next 2 s0)."""
    d, y = x[:, 0], x[:, 1]  # the left wall is x = 0
    speed = np.linalg.norm(v, axis=1)
    w = width * s0
    in_layer = d < w
    in_bulk = (d >= w) & (d < w + 2 * s0)
    out = {"layer_n": int(in_layer.sum())}
    near = d < 2 * s0
    out["climb"] = float(y[near].max()) if near.any() else float("nan")
    beside = (d >= SURFACE_STRIP[0]) & (d < SURFACE_STRIP[1])
    out["surface"] = float(y[beside].max()) if beside.any() else float("nan")
    if not in_layer.any() or not in_bulk.any():
        return out
    top = min(y[in_layer].max(), y[in_bulk].max())
    band = (y >= FLOOR_SKIP * s0) & (y <= top)
    lay, blk = in_layer & band, in_bulk & band
    if lay.sum() < 3 or blk.sum() < 3:
        return out
    out.update(layer_speed=float(speed[lay].mean()), bulk_speed=float(speed[blk].mean()),
               layer_vy=float(v[lay, 1].mean()), bulk_vy=float(v[blk, 1].mean()),
               layer_p=float(p[lay].mean()), bulk_p=float(p[blk].mean()),
               layer_d=float(d[lay].mean() / s0))
    ys = y[in_layer]
    out["file_spacing"] = float((ys.max() - ys.min()) / max(1, in_layer.sum() - 1) / s0)
    gaps = []
    for lo in np.arange(FLOOR_SKIP * s0, top - 2 * s0, 2 * s0):
        sel = (y >= lo) & (y < lo + 2 * s0) & (d >= w) & (d < w + 5 * s0)
        if sel.any():
            gaps.append(d[sel].min() / s0)
    if gaps:
        out["gap"] = float(np.median(gaps))
    return out


def analyse(run_dir: Path) -> dict:
    run_dir = Path(run_dir)
    case = case_of(run_dir)
    s0, width = float(case["method"]["element_size"]), layer_width(case)
    rows = []
    for t, path in frames_of(run_dir):
        rows.append({"t": t, **frame_measures(*read_frame(path), s0, width)})
    end = rows[-1]["t"]

    def mean(key, lo, hi):
        vals = [r[key] for r in rows if lo < r["t"] < hi and key in r]
        return float(np.mean(vals)) if vals else float("nan")

    window = {k: mean(k, *WINDOW) for k in ("layer_speed", "bulk_speed", "layer_vy", "bulk_vy", "layer_p",
                                            "bulk_p", "gap", "file_spacing", "layer_d")}
    window["frames"] = sum(1 for r in rows if WINDOW[0] < r["t"] < WINDOW[1])
    window["layer_n"] = [r["layer_n"] for r in rows if WINDOW[0] < r["t"] < WINDOW[1]]
    window["layer_n0"] = rows[0]["layer_n"]
    late = [r for r in rows if r["t"] > 0.5 * end]
    top = max(late, key=lambda r: r["climb"])
    above = max(late, key=lambda r: r["climb"] - r["surface"])
    result = {"run": str(run_dir), "s0": s0, "layer_width_s0": width, "window_s": WINDOW, "window": window,
              "climb": {"from_s": 0.5 * end, "max": top["climb"], "at": top["t"], "surface_then": top["surface"],
                        "max_above_surface": above["climb"] - above["surface"], "above_at": above["t"],
                        "end_t": rows[-1]["t"], "end": rows[-1]["climb"], "end_surface": rows[-1]["surface"]},
              "frames": rows}
    (run_dir / "wall_layer.json").write_text(json.dumps(result, indent=1))
    return result


def report(res: dict, verbose: bool) -> None:
    w, c, s0 = res["window"], res["climb"], res["s0"]
    print(f"{res['run']}  (s0 = {s0:g} m)")
    if verbose:
        print("   t      layer|v|  bulk|v|  layer vy  bulk vy  layer p  bulk p   gap  spacing  climb surface")
        for r in res["frames"]:
            print(f"  {r['t']:5.2f}  " + "  ".join(
                f"{r.get(k, float('nan')):{f}}" for k, f in
                (("layer_speed", "7.3f"), ("bulk_speed", "7.3f"), ("layer_vy", "8.3f"), ("bulk_vy", "7.3f"),
                 ("layer_p", "7.0f"), ("bulk_p", "7.0f"), ("gap", "4.2f"), ("file_spacing", "6.2f"),
                 ("climb", "6.3f"), ("surface", "6.3f"))))
    lw = res["layer_width_s0"]
    if not w["frames"]:
        print(f"  no frames in {WINDOW[0]} < t < {WINDOW[1]} s (the run ends at {c['end_t']:.2f} s)")
        return
    print(f"  {WINDOW[0]} < t < {WINDOW[1]} s ({w['frames']} frames): mean speed layer (d < {lw:g} s0) "
          f"{w['layer_speed']:.3f} m/s, bulk ({lw:g}..{lw + 2:g} s0) {w['bulk_speed']:.3f} m/s, ratio "
          f"{w['layer_speed'] / w['bulk_speed']:.2f}; v_y layer {w['layer_vy']:+.3f}, bulk {w['bulk_vy']:+.3f} m/s")
    print(f"    pressure layer {w['layer_p']:.0f} Pa, bulk {w['bulk_p']:.0f} Pa ({w['layer_p'] / w['bulk_p']:.2f}x); "
          f"first bulk element at {w['gap']:.2f} s0 (lattice: 1.50), layer at {w['layer_d']:.2f} s0, "
          f"spacing along the wall {w['file_spacing']:.2f} s0; elements in the layer {w['layer_n0']} at t = 0, "
          f"{w['layer_n'][0]}..{w['layer_n'][-1]} in the window")
    print(f"  climb, t > {c['from_s']:.2f} s: highest element within 2 s0 of the left wall {c['max']:.3f} m "
          f"(t = {c['at']:.2f} s; free surface {SURFACE_STRIP[0]:g}..{SURFACE_STRIP[1]:g} m from the wall "
          f"{c['surface_then']:.3f} m); most above that surface "
          f"{c['max_above_surface']:.3f} m = {c['max_above_surface'] / s0:.1f} s0 (t = {c['above_at']:.2f} s); "
          f"at t = {c['end_t']:.2f} s {c['end']:.3f} m, surface {c['end_surface']:.3f} m")


# ------------------------------------------------------------------------------------------
# the lateral force on an element moved out of the layer (the "well")


def lateral_profile(run_dir: Path, t: float, height: float, distances) -> tuple[float, dict, list]:
    """The wall-normal acceleration [m/s^2] (+: away from the left wall) on a layer element of the
    frame nearest t, at the height nearest `height` [m], moved to each distance d [m] with its
    own p and rho: the pressure force of its neighbours in the frame (docs/fluid.md, Wendland C2 as in
    the case), the spring (2-49, at rest: no dashpot) and the wall pressure correction
    (walls/corrections.py, as if it were on).  Viscous terms are left out (the element is
    placed, not moving).  Returns (frame time, the element's p/rho/d, rows (d, a_p, a_spring,
    a_corr))."""
    case = case_of(run_dir)
    met, fl = case["method"], case["fluid"]
    if met.get("kernel", "wendland") != "wendland":
        raise SystemExit("well: only the Wendland kernel is coded here")
    s0 = float(met["element_size"])
    radius = float(met.get("kernel_distance_factor", 2.6)) * s0
    h = radius / 2
    sigma = 7.0 / (4.0 * np.pi * h * h)
    rho0, c = float(fl["density"]), float(fl["sound_speed"])
    mass = rho0 * s0 * s0
    wall = next(w for w in case["walls"] if w["name"] == "tank")
    h_n = float(wall.get("normal_distance_factor", 0.5)) * s0
    f_k = float(wall.get("stiffness_factor", 0.5))
    frames = frames_of(run_dir)
    t_frame, path = min(frames, key=lambda f: abs(f[0] - t))
    import pyvista as pv

    m = pv.read(path)
    x = np.asarray(m.points, float)[:, :2]
    p = np.asarray(m.point_data["pressure"], float)
    rho = np.asarray(m.point_data["density"], float)
    layer = np.nonzero(x[:, 0] < h_n + 0.5 * s0)[0]
    i = layer[np.argmin(np.abs(x[layer, 1] - height))]

    def grad_factor(r):  # (dW/dr) / r
        q = np.clip(1.0 - 0.5 * r / h, 0.0, None)
        return -5.0 * sigma / (h * h) * q ** 3

    def w_plane(d):
        s = np.linspace(0.0, np.sqrt(max(radius ** 2 - d * d, 0.0)), 2001)
        q = np.sqrt(d * d + s * s) / h
        t_ = np.clip(1.0 - 0.5 * q, 0.0, None)
        return 2.0 * np.trapezoid(sigma * t_ ** 4 * (2.0 * q + 1.0), s) if d < radius else 0.0

    from taichi_sph.walls.corrections import CORRECTION_RAMP

    rows = []
    k_spring = f_k * rho[i] * c * c  # (2-50) in 2D
    for d in distances:
        pos = np.array([d, x[i, 1]])
        dx = pos - x
        r = np.linalg.norm(dx, axis=1)
        sel = (r < radius) & (r > 0)
        sel[i] = False
        g = grad_factor(r[sel])[:, None] * dx[sel]
        a_p = float((-(mass * (p[i] / rho[i] ** 2 + p[sel] / rho[sel] ** 2))[:, None] * g).sum(0)[0])
        a_s = k_spring * (h_n - d) / mass if d < h_n else 0.0
        a_c = 0.0
        if h_n < d < radius:
            a_c = min((d - h_n) / (CORRECTION_RAMP * s0), 1.0) * 2.0 * max(p[i], 0.0) / rho[i] * w_plane(d)
        rows.append((d, a_p, a_s, a_c))
    info = {"p": float(p[i]), "rho": float(rho[i]), "d": float(x[i, 0]), "y": float(x[i, 1]), "s0": s0, "h_n": h_n}
    return t_frame, info, rows


def report_well(run_dir: Path, t: float, height: float) -> None:
    s0 = float(case_of(run_dir)["method"]["element_size"])
    t_frame, info, rows = lateral_profile(run_dir, t, height, np.arange(0.3, 2.61, 0.1) * s0)
    print(f"{run_dir}, t = {t_frame:.2f} s: layer element at d = {info['d'] / s0:.2f} s0, y = {info['y']:.3f} m, "
          f"p = {info['p']:.0f} Pa, moved to d (its neighbours as in the frame); a_x [m/s^2], + away from the wall")
    print("   d/s0  pressure   spring  correction   net (plain)  net (with the correction)")
    for d, a_p, a_s, a_c in rows:
        print(f"   {d / s0:4.1f} {a_p:9.0f} {a_s:8.0f} {a_c:11.0f} {a_p + a_s:13.0f} {a_p + a_s + a_c:13.0f}")


# ------------------------------------------------------------------------------------------
# running and pictures


def run_variant(out_dir: Path, overrides: list[str], arch: str, end_time: float | None = None) -> None:
    from taichi_sph import Simulation
    from taichi_sph.runner import run_case

    sim = Simulation.from_file(CASE, overrides=overrides, arch=arch)
    summary = run_case(sim, out_dir, end_time=end_time)
    print(f"{out_dir}: {summary['stopped']}, {summary.get('steps')} steps, "
          f"{summary.get('wall_clock_s', float('nan')):.0f} s", file=sys.stderr)


def _pixels_per_metre(size, domain) -> float:
    """Scale of render.py's 2D camera: the domain box fitted, with a 4 % margin, into the
    scene region (the left SCENE_REGION[0] x lower SCENE_REGION[1] of the picture)."""
    from taichi_sph.render import SCENE_REGION

    W, H = size
    ex, ey = 0.5 * (np.asarray(domain[1], float) - np.asarray(domain[0], float))
    scale = max(ey * 1.04 / SCENE_REGION[1], ex * 1.04 / (W / H * SCENE_REGION[0]))  # parallel scale [m]
    return H / (2 * scale)


def _crop_box(size, domain, keep):
    """Pixel box (left, top, right, bottom) of the world box keep = ((x0, y0), (x1, y1)) [m] in a
    2D picture of render.py (orthographic; the domain's centre in the middle of the scene region)."""
    from taichi_sph.render import SCENE_REGION

    W, H = size
    ppm = _pixels_per_metre(size, domain)
    cx, cy = 0.5 * SCENE_REGION[0] * W, H - 0.5 * SCENE_REGION[1] * H  # pixel of the domain centre
    centre = 0.5 * (np.asarray(domain[0], float) + np.asarray(domain[1], float))
    (x0, y0), (x1, y1) = keep
    return (round(cx + (x0 - centre[0]) * ppm), round(cy - (y1 - centre[1]) * ppm),
            round(cx + (x1 - centre[0]) * ppm), round(cy - (y0 - centre[1]) * ppm))


def pictures(run_dirs, images: Path, labels=None) -> list[Path]:
    """Per time of PICTURE_TIMES one PNG: the runs' frames side by side (left 2 m of the tank)."""
    from PIL import Image, ImageDraw

    from taichi_sph.render import _font_file, render_run

    images.mkdir(parents=True, exist_ok=True)
    runs = [Path(r) for r in run_dirs]
    labels = labels or [r.name for r in runs]
    size = tuple(int(v) for v in PICTURE_SIZE.split("x"))
    case = case_of(runs[0])
    box = _crop_box(size, (case["domain"]["min"], case["domain"]["max"]), PICTURE_KEEP)
    caption_h = 40
    written = []
    for want in PICTURE_TIMES:
        panels = []
        for run_dir, label in zip(runs, labels):
            frames = frames_of(run_dir)
            times = np.array([t for t, _ in frames])
            i = len(frames) - 1 if want is None else int(np.argmin(np.abs(times - want)))
            tmp = images / f".{run_dir.name}.png"
            render_run(run_dir, field="speed", out=tmp, frame=i, size=PICTURE_SIZE, clim=PICTURE_CLIM)
            img = Image.open(tmp).convert("RGB")
            tmp.unlink()
            body = img.crop(box)
            panel = Image.new("RGB", (body.width, body.height + caption_h), "white")
            panel.paste(body, (0, caption_h))
            draw = ImageDraw.Draw(panel)
            font = _pil_font(_font_file(), 22)
            draw.text((8, 8), f"{label}    t = {times[i]:.2f} s", fill="black", font=font)
            panels.append((panel, times[i]))
        gap = 12
        out = Image.new("RGB", (sum(p.width for p, _ in panels) + gap * (len(panels) - 1),
                                max(p.height for p, _ in panels)), "white")
        x = 0
        for p, _ in panels:
            out.paste(p, (x, 0))
            x += p.width + gap
        name = images / f"wall_layer_t{panels[0][1]:.2f}.png"
        out.quantize(colors=128, method=Image.Quantize.MEDIANCUT).save(name, optimize=True)
        written.append(name)
    return written


def moire(run_dir: Path, images: Path | None = None) -> list[tuple]:
    """The t = 0 frame (a square lattice of spacing s0, speed 0) at several picture sizes: the
    share of the column's pixels where the background shows through the elements, with
    render.py as it is (sprites sqrt(2) s0 + 1 px), without that pixel of overlap (as it was
    when the moire was reported) and with ceil(diameter) + 1 (the point size patched in this
    process only).  With images, also writes the 800x450 frame's column without the overlap,
    enlarged 3x, as images/wall_layer_moire_t0.png (the defect as reported)."""
    from PIL import Image

    import taichi_sph.render as R

    base_set_camera = R._Scene._set_camera

    def with_point_size(rule):
        def set_camera(self, camera, gravity):
            base_set_camera(self, camera, gravity)
            if rule is not None:
                self.cloud_actor.prop.point_size = rule(R.SPHERE_SCALE * self.px_per_m * self.s0)
        return set_camera

    rules = {"no overlap (before)": lambda px: px, "render.py (+1 px)": None,
             "ceil(diameter) + 1": lambda px: math.ceil(px) + 1.0}
    case = case_of(run_dir)
    s0 = float(case["method"]["element_size"])
    block = case["fluid_blocks"][0]
    keep = (tuple(block["min"]), tuple(block["max"]))
    out = []
    tmp = Path(run_dir) / ".moire.png"
    try:
        for size in ("800x450", "1280x720", "1600x900", "1920x1080"):
            for name, rule in rules.items():
                R._Scene._set_camera = with_point_size(rule)
                R.render_run(run_dir, field="speed", out=tmp, frame=0, size=size, clim=PICTURE_CLIM)
                img = Image.open(tmp).convert("RGB")
                wh = tuple(int(v) for v in size.split("x"))
                domain = (case["domain"]["min"], case["domain"]["max"])
                l, t, r, b = _crop_box(wh, domain, keep)
                px = _pixels_per_metre(wh, domain) * s0
                inner = np.asarray(img.crop((l + 3, t + 3, r - 3, b - 3)), int)  # off the edges and the wall line
                light = float((inner.sum(axis=2) > 300).mean())
                out.append((size, name, px, light))
                if images is not None and size == "800x450" and name == "no overlap (before)":
                    images.mkdir(parents=True, exist_ok=True)
                    col = img.crop((l - 6, t - 6, r + 6, b + 6))
                    col = col.resize((3 * col.width, 3 * col.height), Image.NEAREST)
                    col.save(images / "wall_layer_moire_t0.png", optimize=True)
    finally:
        R._Scene._set_camera = base_set_camera
        tmp.unlink(missing_ok=True)
    return out


def _pil_font(path, size):
    from PIL import ImageFont

    try:
        return ImageFont.truetype(path, size) if path else ImageFont.load_default()
    except OSError:
        return ImageFont.load_default()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run variants of cases/dam_break_2d.toml, then analyse them")
    r.add_argument("--out", required=True, type=Path, help="parent folder of the run directories (not the repo)")
    r.add_argument("--variants", default="plain,corrected", help="comma-separated: " + ", ".join(VARIANTS))
    r.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"),
                   help="a variant of your own: its name and case overrides (repeatable; replaces --variants)")
    r.add_argument("--end-time", type=float, default=None, help="[s] instead of the case's 0.9 s")
    r.add_argument("--arch", default="cpu")
    r.add_argument("-v", "--verbose", action="store_true", help="the measures of every frame")
    a = sub.add_parser("analyse", help="analyse run directories of the 2D dam break")
    a.add_argument("runs", nargs="+", type=Path)
    a.add_argument("-v", "--verbose", action="store_true")
    wl = sub.add_parser("well", help="the lateral force on a layer element moved away from the wall")
    wl.add_argument("run", type=Path)
    wl.add_argument("--time", type=float, default=0.3, help="[s] the frame nearest")
    wl.add_argument("--height", type=float, default=0.4, help="[m] the layer element nearest this height")
    mo = sub.add_parser("moire", help="background pixels in the t = 0 column at several picture sizes")
    mo.add_argument("run", type=Path)
    mo.add_argument("--images", type=Path, default=None, help="also write wall_layer_moire_t0.png there")
    p = sub.add_parser("pictures", help="the pictures of docs/wall_layer.md")
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--images", type=Path, default=ROOT / "docs" / "images")
    p.add_argument("--labels", help="comma-separated panel titles (default: the run folders' names)")
    args = ap.parse_args(argv)

    if args.cmd == "well":
        report_well(args.run, args.time, args.height)
        return 0
    if args.cmd == "moire":
        print("size        point size         px per s0   background pixels in the t = 0 column")
        for size, name, px, light in moire(args.run, args.images):
            print(f"{size:10s}  {name:18s} {px:6.2f}      {100 * light:5.1f} %")
        return 0
    if args.cmd == "pictures":
        for f in pictures(args.runs, args.images, args.labels.split(",") if args.labels else None):
            print(f"{f} ({f.stat().st_size // 1024} kB)")
        return 0
    if args.cmd == "run":
        todo = [(n, VARIANTS[n]) for n in args.variants.split(",") if n] if args.variant is None else []
        todo += [(v[0], v[1:]) for v in args.variant or []]
        runs = []
        for name, overrides in todo:
            run_variant(args.out / name, overrides, args.arch, args.end_time)
            runs.append(args.out / name)
    else:
        runs = args.runs
    for run_dir in runs:
        report(analyse(run_dir), args.verbose)
    return 0


if __name__ == "__main__":
    sys.exit(main())
