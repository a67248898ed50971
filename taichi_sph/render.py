"""Pictures and animations of a finished run, read from its output directory only.

    from taichi_sph.render import render_run
    render_run("runs/dam_break_2d")                                   # runs/dam_break_2d/animation.mp4
    render_run("runs/dam_break_2d", field="pressure", out="p.gif")    # an animated GIF
    render_run("runs/dam_break_2d", out="still.png", frame=-1)        # the last frame as a PNG
    render_run("runs/dam_break_2d", out="pngs/")                      # pngs/frame_000000.png, ...
    render_run("runs/tank", walls_field="pressure")                   # walls coloured by their loads

render_run touches no live simulation and no Taichi (only :func:`picture_of` reads a live one,
through its public read-out methods): the frames (``particles.pvd``), the case
(``case.toml``), the walls (``geometry/``, ``wall_poses.csv``) and the wall loads
(``walls.pvd``) are read as :mod:`taichi_sph.output` wrote them.  Rendering is offscreen
(pyvista/VTK, no display needed).  Units: SI; the colour bar titles carry them.

- Fields (``field``): ``speed`` (|velocity| [m/s]), ``pressure`` [Pa], ``density`` [kg/m3],
  ``temperature`` [K], ``y_plus`` [-], or any other point array of the frames (a vector array
  is shown by its magnitude).  NaN values (e.g. y+ away from no-slip walls) are drawn grey.
- Colour range: fixed over the whole animation (a still uses the same one),
  :func:`colour_range`: the 1st to 99th percentile of the finite values of all frames pooled
  (evenly sub-sampled to ~2 million values; percentiles so that a few splashing elements do
  not wash the colours out), unless ``clim=(lo, hi)`` is given; one value everywhere gives
  (0, 1) or +-1 % around it.  The wall-load bar likewise (:func:`walls_colour_range`).
- Elements are drawn as spheres (point sprites) about s0 (``method.element_size``) wide:
  diameter in pixels = sqrt(2) x s0 x (pixels per metre at the focal plane) + 1, the circle
  around an element's s0 x s0 square with a pixel of overlap, so that a fluid at rest shows
  no gaps at any picture size; flat discs in 2D, lit spheres in 3D.
- Walls are drawn at their pose of each frame (``wall_poses.csv``): closed containers
  (``closed_container``) semi-transparent (opacity 0.25) in 3D, other walls opaque grey; in
  2D walls are lines (3 px wide), all opaque (a line hides no fluid), containers darker.
  With ``walls_field="pressure"`` or ``"shear"`` (|shear|) [Pa] (or another cell array) the
  surfaces of ``walls.pvd`` (``[output] wall_loads = true``; already posed) are drawn instead,
  coloured by that cell array, with their own colour bar (containers at opacity 0.45 in 3D).
- Camera: 2D: orthographic, looking down -z onto the domain box (only ``"xy"``).  3D:
  ``"iso"`` (default, perspective, from above one corner with the axis against gravity up),
  ``"xy"`` (orthographic from +z), ``"xz"`` (orthographic from -y, z up), ``"yz"``
  (orthographic from +x, z up), all fitted to the domain box; or an explicit
  ``"px,py,pz;fx,fy,fz;ux,uy,uz"`` (position; focal point; view up [m], perspective, 30 deg).
  The left 84 % x lower 92 % of the picture hold the scene; the colour bars sit at the right,
  the case name and the simulated time ("t = 0.250 s") at the top left.
- Output (``out``): ``.mp4`` (H.264 via imageio-ffmpeg; width and height are rounded up to
  even numbers, with a :class:`RenderWarning`), ``.gif`` (Pillow, a palette per frame; the
  frames are kept in memory until written, ~1 byte per pixel per frame; delays in 1/100 s;
  identical consecutive frames would be merged, but the caption's time differs), a
  directory (``DIR/``, an existing directory, or a name without suffix):
  ``frame_NNNNNN.png`` (NNNNNN = the frame's index in particles.pvd), ``.png``: one still,
  frame ``frame`` (default -1, the last; negative counts from the end).  ``frame`` with a directory writes that one PNG there.
  Default: ``<run_dir>/animation.mp4``.  Videos are written to ``NAME.part.EXT`` and renamed
  at the end, so an interrupted render leaves no truncated file under the requested name.
- Frame rate (``fps``): by default the rate that plays in real time, 1 / (median interval
  between frame times), clamped to 5..30 fps (a run written every 0.01 s plays at 30 fps,
  i.e. 0.3x real time).
- Speed: one Plotter for all frames; each frame's point cloud is swapped into the mapper
  (0.06 s a frame against 0.16 s for removing and re-adding the actor, 5000 elements at
  1280x720 on Mesa's CPU renderer), and memory stays flat.
- Errors: :class:`RenderError` (a ValueError), one line naming the argument, e.g.
  ``--field temperature: the frames of runs/x have no 'temperature' (they have: velocity,
  pressure, density)``.

:func:`picture` is the one drawing routine (numpy arrays in, an (H, W, 3) uint8 image out),
used by :func:`render_run` for every frame and by :func:`picture_of`, the picture of a live
Simulation's current state (``picture_of(sim, "pressure")``).  Field names and units come from
:mod:`taichi_sph.fields`.
"""

from __future__ import annotations

import csv
import json
import math
import os
import re
import sys
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from . import fields
from .colours import OPENING_COLORS, PERCENTILES, nice_ticks, pad3, percentile_range
from .errors import RenderError, RenderWarning
from .fields import UNITS, WALL_UNITS, field_label  # noqa: F401  (UNITS, WALL_UNITS: names kept for callers)

CAMERAS = ("xy", "xz", "yz", "iso")
FPS_RANGE = (5.0, 30.0)
SCENE_REGION = (0.84, 0.92)  # fractions of the width and height (from the lower left) the scene fits into
BACKGROUND = (255, 255, 255)
NAN_COLOR = (0.62, 0.62, 0.62)
WALL_COLOR_2D = {True: (0.25, 0.25, 0.25), False: (0.45, 0.45, 0.45)}  # closed container or not
WALL_COLOR_3D = {True: (0.55, 0.60, 0.66), False: (0.50, 0.50, 0.50)}
WALL_OPACITY_3D = {True: 0.25, False: 1.0}
SPHERE_SCALE = math.sqrt(2.0)  # drawn diameter / s0: the circle around an element's s0 x s0 square
SPRITE_OVERLAP_PX = 1.0  # [px] added to every sprite's diameter
VIEW_ANGLE = 30.0  # deg, vertical, of the perspective cameras
_SAMPLE_CAP = 2_000_000  # values pooled over all frames for the percentiles


# --------------------------------------------------------------------------------------------
# reading a run directory


def _read_pvd(path: Path) -> list[tuple[float, str, int]]:
    """[(time [s], file relative to the pvd, part)] of a VTK collection."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise RenderError(f"{path}: not a readable VTK collection ({exc})") from None
    out = []
    for ds in root.iter("DataSet"):
        out.append((float(ds.get("timestep", "0")), ds.get("file"), int(ds.get("part", "0") or 0)))
    return out


def _read_mesh(path: Path):
    import pyvista as pv

    if not path.is_file():
        raise RenderError(f"{path}: missing (listed in the run's .pvd)")
    return pv.read(path)


def _field_values(mesh, field: str) -> np.ndarray:
    """The scalar of `field` per point: speed = |velocity|, a vector array by its magnitude."""
    a = np.asarray(mesh.point_data[fields.array_name(field)], dtype=float)
    return np.linalg.norm(a, axis=1) if a.ndim == 2 else a


def _wall_values(mesh, field: str) -> np.ndarray:
    a = np.asarray(mesh.cell_data[field], dtype=float)
    return np.linalg.norm(a, axis=1) if a.ndim == 2 else a


def _has_field(mesh, field: str) -> bool:
    return fields.array_name(field) in mesh.point_data.keys()


class _Run:
    """What a run directory holds, read lazily: the case, the frames, the walls and their poses."""

    def __init__(self, run_dir):
        self.dir = Path(run_dir)
        pvd = self.dir / "particles.pvd"
        if not self.dir.is_dir() or not pvd.is_file():
            raise RenderError(f"{self.dir}: no frames (particles.pvd) here: run a case first")
        self.frames = [(t, f) for t, f, _ in _read_pvd(pvd)]
        if not self.frames:
            raise RenderError(f"{self.dir}: no frames (particles.pvd is empty): run a case first")
        self._read_case()
        self._walls = None
        self._poses = None

    def _read_case(self) -> None:
        path = self.dir / "case.toml"
        if not path.is_file():
            raise RenderError(f"{self.dir}: no case.toml here: not a run directory")
        from .config import load

        try:
            cfg = load(path)
            self.name = cfg.case.name
            self.dim = int(cfg.case.dimension)
            self.s0 = float(cfg.method.element_size)
            self.domain = (np.asarray(cfg.domain.min, float), np.asarray(cfg.domain.max, float))
            self.gravity = np.asarray(cfg.fluid.gravity, float)
        except Exception:  # e.g. a mesh file moved away: the few numbers needed, straight from the TOML
            try:
                import tomllib
            except ImportError:  # Python 3.10
                import tomli as tomllib
            try:
                raw = tomllib.loads(path.read_text())
                self.name = str(raw.get("case", {}).get("name", self.dir.name))
                self.dim = int(raw["case"]["dimension"])
                self.s0 = float(raw["method"]["element_size"])
                self.domain = (np.asarray(raw["domain"]["min"], float), np.asarray(raw["domain"]["max"], float))
                self.gravity = np.asarray(raw.get("fluid", {}).get("gravity", [0.0] * self.dim), float)
            except Exception as exc:
                raise RenderError(f"{path}: unreadable case ({type(exc).__name__}: {exc})") from None

    def frame(self, i: int):
        return _read_mesh(self.dir / self.frames[i][1])

    def walls(self) -> list[dict]:
        """[{"name", "closed", "mesh" (in the wall's own frame)}] from geometry/ ([] without)."""
        if self._walls is None:
            self._walls = []
            meta = self.dir / "geometry" / "walls.json"
            if meta.is_file():
                for w in json.loads(meta.read_text()).get("walls", []):
                    self._walls.append({"name": w["name"], "closed": bool(w.get("closed_container")),
                                        "mesh": _read_mesh(self.dir / w["file"])})
        return self._walls

    def openings(self) -> list[dict]:
        """[{"name", "kind" (inlet | outlet), "mesh"}] of geometry/open_boundaries.json ([] without)."""
        meta = self.dir / "geometry" / "open_boundaries.json"
        if not meta.is_file():
            return []
        return [{"name": b["name"], "kind": b["kind"], "mesh": _read_mesh(self.dir / b["file"])}
                for b in json.loads(meta.read_text()).get("boundaries", [])]

    def poses(self) -> dict:
        """{frame index: {wall name: 4x4 matrix}} from wall_poses.csv ({} without)."""
        if self._poses is None:
            self._poses = {}
            path = self.dir / "wall_poses.csv"
            if path.is_file():
                with open(path, newline="") as f:
                    for row in csv.DictReader(f):
                        mats = {}
                        for w in self.walls():
                            n = w["name"]
                            try:
                                m = np.eye(4)
                                m[:3, :3] = [[float(row[f"{n}.r{i}{j}"]) for j in range(3)] for i in range(3)]
                                m[:3, 3] = [float(row[f"{n}.{a}"]) for a in "xyz"]
                            except (KeyError, TypeError, ValueError):
                                continue
                            mats[n] = m
                        self._poses[int(row["frame"])] = mats
        return self._poses

    def load_frames(self) -> list[dict]:
        """Per frame {part: file} of walls.pvd (RenderError without)."""
        entries = _read_pvd(self.dir / "walls.pvd")
        per_part: dict[int, list[str]] = {}
        for _, f, part in entries:
            per_part.setdefault(part, []).append(f)
        n = max((len(v) for v in per_part.values()), default=0)
        return [{p: files[i] for p, files in per_part.items() if i < len(files)} for i in range(n)]


def _check_field(run: _Run, field) -> str:
    if not isinstance(field, str) or not field:
        raise RenderError(f"--field {field!r}: expected a field name, e.g. speed, pressure, density")
    mesh = run.frame(0)
    if not _has_field(mesh, field):
        arrays = list(mesh.point_data.keys())
        names = [n for n in fields.FIELD_ORDER if _has_field(mesh, n)]
        names += [a for a in arrays if a not in names and fields.array_name(a) == a]
        raise RenderError(f"--field {field}: no such field in the frames of {run.dir}"
                          f"{fields.suggestion(field, names + arrays)} (fields: {', '.join(names)})")
    return field


def _robust_range(samples: list[np.ndarray]) -> tuple[float, float]:
    rng = percentile_range(np.concatenate(samples) if samples else np.zeros(0), PERCENTILES)
    if rng is None:
        return 0.0, 1.0
    lo, hi = rng
    if not hi > lo:  # one value everywhere (e.g. a fluid at rest): a range around it
        lo, hi = (0.0, 1.0) if lo == 0.0 else (lo - 0.01 * abs(lo), hi + 0.01 * abs(hi))
    return lo, hi


def _subsample(v: np.ndarray, cap: int) -> np.ndarray:
    v = v[np.isfinite(v)]
    return v[:: max(1, math.ceil(v.size / cap))]


def _parse_clim(clim) -> tuple[float, float]:
    text = clim
    if isinstance(clim, str):
        text = clim.replace(":", ",").split(",")
    try:
        lo, hi = (float(x) for x in text)
    except (TypeError, ValueError):
        raise RenderError(f"--clim {clim!r}: expected LO,HI, two numbers with LO < HI") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise RenderError(f"--clim {clim!r}: expected LO,HI, two finite numbers with LO < HI")
    return lo, hi


def colour_range(run_dir, field: str = "speed", clim=None, frames=None) -> tuple[float, float]:
    """The colour range (lo, hi) that :func:`render_run` uses for every frame: `clim` when given,
    else the 1st-99th percentile of the finite values of `field` over all frames (or those of
    `frames`, indices), pooled (at most ~2 million values, evenly sub-sampled per frame)."""
    if clim is not None:
        return _parse_clim(clim)
    run = run_dir if isinstance(run_dir, _Run) else _Run(run_dir)
    _check_field(run, field)
    idx = range(len(run.frames)) if frames is None else frames
    cap = max(1000, _SAMPLE_CAP // max(1, len(idx)))
    samples = []
    for i in idx:
        mesh = run.frame(i)
        if not _has_field(mesh, field):
            raise RenderError(f"--field {field}: frame {i} of {run.dir} ({run.frames[i][1]}) has no '{field}'")
        samples.append(_subsample(_field_values(mesh, field), cap))
    return _robust_range(samples)


def walls_colour_range(run_dir, walls_field: str = "pressure", clim=None) -> tuple[float, float]:
    """The fixed colour range of the wall loads (walls.pvd, cell array `walls_field`, |vector|):
    `clim` when given, else the 1st-99th percentile over all faces of all frames."""
    if clim is not None:
        return _parse_clim(clim)
    run = run_dir if isinstance(run_dir, _Run) else _Run(run_dir)
    loads = _check_walls_field(run, walls_field)
    samples = []
    for entry in loads:
        for f in entry.values():
            samples.append(_subsample(_wall_values(_read_mesh(run.dir / f), walls_field), _SAMPLE_CAP))
    return _robust_range(samples)


def _check_walls_field(run: _Run, walls_field) -> list[dict]:
    if not (run.dir / "walls.pvd").is_file():
        raise RenderError(f"--walls-field {walls_field}: {run.dir} has no wall loads (walls.pvd): run the case "
                          f"with [output] wall_loads = true")
    loads = run.load_frames()
    if not loads:
        raise RenderError(f"--walls-field {walls_field}: walls.pvd of {run.dir} lists no surfaces")
    first = _read_mesh(run.dir / next(iter(loads[0].values())))
    if not isinstance(walls_field, str) or walls_field not in first.cell_data.keys():
        have = ", ".join(first.cell_data.keys())
        raise RenderError(f"--walls-field {walls_field}: the wall loads of {run.dir} have no '{walls_field}' "
                          f"(they have: {have})")
    return loads


# --------------------------------------------------------------------------------------------
# arguments


def _parse_size(size, even: bool) -> tuple[int, int]:
    text = size
    if isinstance(size, str):
        text = re.split(r"[x,X* ]+", size.strip())
    try:
        w, h = (int(x) for x in text)
        if isinstance(size, (tuple, list)) and any(float(x) != int(x) for x in size):
            raise ValueError
    except (TypeError, ValueError):
        raise RenderError(f"--size {size!r}: expected WIDTHxHEIGHT, two whole numbers of pixels, "
                          f"e.g. 1280x720") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise RenderError(f"--size {size!r}: expected WIDTHxHEIGHT with both between 16 and 8192 pixels")
    if even and (w % 2 or h % 2):
        w2, h2 = w + w % 2, h + h % 2
        warnings.warn(f"--size {w}x{h}: rounded up to {w2}x{h2} (the mp4 codec needs even sizes)",
                      RenderWarning, stacklevel=3)
        w, h = w2, h2
    return w, h


def _parse_camera(camera, dimension: int):
    """None | one of CAMERAS | (position, focal point, view up) as three 3-vectors."""
    if camera is None:
        return None
    if isinstance(camera, str) and camera.strip().lower() in CAMERAS:
        name = camera.strip().lower()
        if dimension == 2 and name != "xy":
            raise RenderError(f"--camera {camera}: a 2D run is seen from +z only ('xy')")
        return name
    try:
        parts = camera.split(";") if isinstance(camera, str) else list(camera)
        vecs = [np.asarray([float(x) for x in (p.split(",") if isinstance(p, str) else p)]) for p in parts]
        if len(vecs) != 3 or any(v.shape != (3,) or not np.all(np.isfinite(v)) for v in vecs):
            raise ValueError
    except (TypeError, ValueError, AttributeError):
        raise RenderError(f"--camera {camera!r}: expected one of {', '.join(CAMERAS)} or "
                          f"'px,py,pz;fx,fy,fz;ux,uy,uz' (position; focal point; view up)") from None
    if np.linalg.norm(vecs[0] - vecs[1]) == 0 or np.linalg.norm(np.cross(vecs[1] - vecs[0], vecs[2])) == 0:
        raise RenderError(f"--camera {camera!r}: the position equals the focal point, or the view up is "
                          f"along the view direction")
    return tuple(vecs)


def _output(out, run_dir: Path, frame) -> tuple[str, Path]:
    """(kind, path): kind "mp4" | "gif" | "png" | "dir"."""
    if out is None:
        return "mp4", run_dir / "animation.mp4"
    text = os.fspath(out)
    path = Path(text)
    if text.endswith(("/", os.sep)) or path.is_dir() or path.suffix == "":
        return "dir", path
    kind = path.suffix.lower().lstrip(".")
    if kind not in ("mp4", "gif", "png"):
        raise RenderError(f"--out {text}: expected a .mp4, .gif or .png file or a directory, not '{path.suffix}'")
    if frame is not None and kind in ("mp4", "gif"):
        raise RenderError(f"--frame {frame}: a single frame goes to a .png file or a directory, not {text}")
    return kind, path


def _frame_index(frame, n: int, run_dir: Path) -> int:
    try:
        i = int(frame)
        if float(frame) != i:
            raise ValueError
    except (TypeError, ValueError):
        raise RenderError(f"--frame {frame!r}: expected a whole number (negative counts from the end)") from None
    if not -n <= i < n:
        raise RenderError(f"--frame {frame}: {run_dir} has {n} frames (0..{n - 1}, or -{n}..-1 from the end)")
    return i % n


def _frame_at(time, run) -> int:
    """The index of the frame nearest the simulated time `time` [s]; RenderError outside
    the run's frames (by more than half their spacing)."""
    try:
        t = float(time)
    except (TypeError, ValueError):
        t = float("nan")
    times = np.array([ft for ft, _ in run.frames], float)
    if not np.isfinite(t):
        raise RenderError(f"--time {time!r}: expected a simulated time in seconds")
    spacing = float(np.max(np.diff(times))) if len(times) > 1 else 0.0
    if t < times[0] - 0.5 * spacing or t > times[-1] + 0.5 * spacing:
        raise RenderError(f"--time {time}: {run.dir} has frames from t = {times[0]:g} to {times[-1]:g} s")
    i = int(np.argmin(np.abs(times - t)))
    if abs(times[i] - t) > 1e-6 * max(abs(t), spacing, 1e-30):
        warnings.warn(f"--time {time}: the nearest frame is frame {i} at t = {times[i]:g} s", RenderWarning,
                      stacklevel=3)
    return i


def _default_fps(times: list[float]) -> float:
    if len(times) < 2:
        return FPS_RANGE[0]
    dt = float(np.median(np.diff(times)))
    real = 1.0 / dt if dt > 0 else FPS_RANGE[1]
    return float(min(max(real, FPS_RANGE[0]), FPS_RANGE[1]))


def _time_decimals(times: list[float]) -> int:
    d = np.diff(times)
    d = d[d > 0]
    return 3 if d.size == 0 else int(min(9, max(3, math.ceil(-math.log10(float(d.min())) + 1e-9))))


# --------------------------------------------------------------------------------------------
# the scene: one place that builds the picture


def _surface(points, cells):
    """A pv.PolyData of triangles (cells (F, 3)) or line segments (cells (F, 2))."""
    import pyvista as pv

    cells = np.asarray(cells, dtype=np.int64)
    if cells.size == 0:
        return pv.PolyData(pad3(points, float))
    k = cells.shape[1]
    flat = np.hstack([np.full((len(cells), 1), k, np.int64), cells]).ravel()
    pts = pad3(points, float)
    return pv.PolyData(pts, lines=flat) if k == 2 else pv.PolyData(pts, faces=flat)


def _box_corners(lo, hi) -> np.ndarray:
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])


def _up_axis(gravity) -> np.ndarray:
    g = np.zeros(3)
    if gravity is not None:
        gv = np.asarray(gravity, float).ravel()[:3]
        g[: len(gv)] = gv
    if not np.any(g):
        return np.array([0.0, 0.0, 1.0])
    k = int(np.argmax(np.abs(g)))
    up = np.zeros(3)
    up[k] = -np.sign(g[k])
    return up


def _font_file() -> str | None:
    """DejaVu Sans from matplotlib (a pyvista dependency): VTK's built-in "Arial" of some
    builds draws [ ] like ( )."""
    try:
        import matplotlib

        f = os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf")
        return f if os.path.isfile(f) else None
    except Exception:
        return None


def _offscreen_window() -> None:
    """On Linux without a display, ask VTK for its EGL window straight away (when libEGL is
    there): otherwise it first tries X and logs "bad X server connection" on stderr."""
    if sys.platform.startswith("linux") and not os.environ.get("DISPLAY") \
            and "VTK_DEFAULT_OPENGL_WINDOW" not in os.environ:
        import ctypes.util

        if ctypes.util.find_library("EGL"):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = "vtkEGLRenderWindow"


def _set_font(prop) -> None:
    f = _font_file()
    if f is not None:
        prop.SetFontFamily(4)  # VTK_FONT_FILE
        prop.SetFontFile(f)
    else:
        prop.SetFontFamilyToTimes()


class _Scene:
    """One offscreen Plotter with the elements, the walls, the colour bar(s) and the caption.

    walls: [{"mesh": pv.PolyData, "closed": bool}] (the meshes may be replaced per frame by
    :meth:`draw`), with walls_label/walls_clim the walls are coloured by a cell array.
    """

    def __init__(self, *, dimension, element_size, domain, size=(1280, 720), camera=None, label="",
                 clim=None, cmap="viridis", title="", walls=(), walls_label=None, walls_clim=None,
                 walls_cmap="plasma", gravity=None, time_decimals=3, openings=()):
        import pyvista as pv

        _offscreen_window()
        self.dim = int(dimension)
        self.s0 = float(element_size)
        self.size = (int(size[0]), int(size[1]))
        self.title = title
        self.time_decimals = time_decimals
        lo, hi = pad3(np.atleast_2d(domain[0]), float)[0], pad3(np.atleast_2d(domain[1]), float)[0]
        if self.dim == 2:
            lo[2], hi[2] = -0.5 * self.s0, 0.5 * self.s0
        self.lo, self.hi = lo, hi
        self.clim = None if clim is None else (float(clim[0]), float(clim[1]))
        self.walls_clim = None if walls_clim is None else (float(walls_clim[0]), float(walls_clim[1]))
        self.coloured_walls = walls_label is not None
        self.wall_lift = np.eye(4)
        if self.dim == 2:  # walls just above the elements (the camera looks down -z)
            self.wall_lift[2, 3] = 2.0 * self.s0

        p = pv.Plotter(off_screen=True, window_size=list(self.size))
        self.plotter = p
        p.set_background([c / 255 for c in BACKGROUND])
        W, H = self.size
        font = max(8, round(H / 36))

        self.cloud = pv.PolyData(np.zeros((1, 3)))
        self.cloud.point_data["values"] = np.array([np.nan])
        scalar = self.clim is not None
        self.cloud_actor = p.add_mesh(
            self.cloud, scalars="values" if scalar else None, color=None if scalar else (0.2, 0.45, 0.8),
            clim=self.clim, cmap=cmap, nan_color=NAN_COLOR, render_points_as_spheres=True, point_size=1.0,
            # 2D: flat discs (shaded spheres band along the lattice rows); 3D: lit spheres for depth
            show_scalar_bar=False, lighting=self.dim == 3, ambient=0.4, diffuse=0.7, specular=0.0)
        if not scalar:
            self.cloud_actor.mapper.SetScalarVisibility(False)
        bar = dict(vertical=True, position_x=1.0 - (1.0 - SCENE_REGION[0]) * 0.72, width=0.05, color="black",
                   title_font_size=font, label_font_size=max(7, round(font * 0.85)), fmt="%.3g", n_labels=5)
        if scalar:
            top = 0.52 if self.coloured_walls else 0.08
            p.add_scalar_bar(title=label + "\n", mapper=self.cloud_actor.mapper, position_y=top,
                             height=(0.9 - top) if self.coloured_walls else 0.78, **bar)

        self.wall_actors = []
        for w in walls:
            closed = bool(w.get("closed"))
            mesh = w["mesh"]
            if self.dim == 2:
                style = dict(line_width=3, color=WALL_COLOR_2D[closed], opacity=1.0, lighting=False)
            else:
                style = dict(color=WALL_COLOR_3D[closed], opacity=WALL_OPACITY_3D[closed], smooth_shading=False)
            if self.coloured_walls:
                mesh = mesh.copy()
                if "values" not in mesh.cell_data:
                    mesh.cell_data["values"] = np.full(mesh.n_cells, np.nan)
                style.update(color=None, scalars="values", clim=self.walls_clim, cmap=walls_cmap,
                             nan_color=NAN_COLOR)
                if self.dim == 2:
                    style["line_width"] = 5
                else:
                    style["opacity"] = 0.45 if closed else 1.0
            actor = p.add_mesh(mesh, show_scalar_bar=False, **style)
            actor.user_matrix = self.wall_lift
            self.wall_actors.append(actor)
        for ob in openings:  # inlets and outlets: their edges, drawn over everything
            actor = p.add_mesh(ob["mesh"], color=OPENING_COLORS[ob["kind"]], line_width=4, lighting=False,
                               show_scalar_bar=False)
            actor.user_matrix = self.wall_lift
        if self.coloured_walls and self.wall_actors:
            p.add_scalar_bar(title=walls_label + "\n", mapper=self.wall_actors[0].mapper, position_y=0.08,
                             height=0.36 if scalar else 0.78, **bar)

        self.text = p.add_text(title, position=(round(0.012 * W), round(0.985 * H)),
                               font_size=max(6, round(H / 48)), color="black")
        self.text.prop.SetVerticalJustificationToTop()
        _set_font(self.text.prop)
        ranges = ([self.clim] if scalar else []) + ([self.walls_clim] if self.coloured_walls and self.wall_actors else [])
        for sb, rng in zip(p.scalar_bars.values(), ranges):
            _set_font(sb.GetTitleTextProperty())
            _set_font(sb.GetLabelTextProperty())
            _round_labels(sb, *rng)
        self._set_camera(camera, gravity)

    def _set_camera(self, camera, gravity) -> None:
        cam = self.plotter.camera
        W, H = self.size
        aspect = W / H
        xr, yr = SCENE_REGION
        margin = 1.04
        center = 0.5 * (self.lo + self.hi)
        corners = _box_corners(self.lo, self.hi) - center
        explicit = isinstance(camera, tuple)
        name = None if explicit else (camera or ("xy" if self.dim == 2 else "iso"))
        if explicit:
            position, focal, up = camera
        else:
            up = {"xy": [0, 1, 0], "xz": [0, 0, 1], "yz": [0, 0, 1]}.get(name)
            view = {"xy": [0, 0, 1], "xz": [0, -1, 0], "yz": [1, 0, 0]}.get(name)  # focal -> camera
            if name == "iso":
                up = _up_axis(gravity)
                k = int(np.argmax(np.abs(up)))
                a, b = np.eye(3)[(k + 1) % 3], np.eye(3)[(k + 2) % 3]
                view = 0.6 * a - 1.0 * b + 0.7 * up
            up, view = np.asarray(up, float), np.asarray(view, float)
            focal, position = center, center + view / np.linalg.norm(view)
        forward = np.asarray(focal, float) - np.asarray(position, float)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, up)
        right /= np.linalg.norm(right)
        upv = np.cross(right, forward)
        parallel = self.dim == 2 or name in ("xy", "xz", "yz")
        tan_half = math.tan(math.radians(VIEW_ANGLE) / 2)
        if parallel:
            ex = np.max(np.abs(corners @ right))
            ey = np.max(np.abs(corners @ upv))
            scale = max(ey * margin / yr, ex * margin / (aspect * xr), 1e-9)
            depth = np.max(np.abs(corners @ forward))
            dist = np.linalg.norm(self.hi - self.lo) + 1.0 * self.s0 + 1e-9
            if not explicit or self.dim == 2:
                focal = center if not explicit else np.asarray(focal, float)
                position = focal - forward * max(dist, 2 * depth)
            cam.parallel_projection = True
            cam.parallel_scale = scale
            self.px_per_m = H / (2 * scale)
        else:
            if not explicit:
                tv, th = tan_half * yr, tan_half * aspect * xr
                d = max(max(abs(c @ right) * margin / th, abs(c @ upv) * margin / tv) - c @ forward
                        for c in corners)
                position = center - forward * d
            cam.parallel_projection = False
            cam.view_angle = VIEW_ANGLE
            self.px_per_m = H / (2 * np.linalg.norm(np.asarray(focal) - np.asarray(position)) * tan_half)
        cam.position = tuple(np.asarray(position, float))
        cam.focal_point = tuple(np.asarray(focal, float))
        cam.up = tuple(upv)
        # put the optical centre in the middle of the scene region (left/bottom part of the window)
        cam.SetWindowCenter(1.0 - xr, 1.0 - yr)
        self.plotter.camera_set = True
        # clipping: the domain box with room for splashes (and in 2D the walls drawn above z = 0)
        pad = 0.5 * np.linalg.norm(self.hi - self.lo) + 4 * self.s0
        lo, hi = self.lo - pad, self.hi + pad
        self.plotter.renderer.ResetCameraClippingRange(lo[0], hi[0], lo[1], hi[1], lo[2], hi[2])
        # one pixel of overlap: sprites that only just touch leave pinholes wherever the
        # lattice falls between pixels, a moire at small sizes (docs/wall_layer.md)
        self.cloud_actor.prop.point_size = max(1.0, SPHERE_SCALE * self.px_per_m * self.s0 + SPRITE_OVERLAP_PX)

    def draw(self, cloud, walls=None, time=None) -> np.ndarray:
        """Render one picture and return it as (H, W, 3) uint8.

        cloud: pv.PolyData of the elements (vertex cells) with a point array "values" (ignored
        without a colour range); walls: per wall (in the order given at construction) a 4x4 pose
        (world = pose @ own frame) or a replacement mesh (world coordinates; with coloured walls
        carrying a cell array "values"), or None to leave it; time [s] for the caption.
        """
        if self.clim is not None:
            cloud.set_active_scalars("values")
        self.cloud_actor.mapper.SetInputData(cloud)
        for actor, w in zip(self.wall_actors, walls or ()):
            if w is None:
                continue
            if isinstance(w, np.ndarray) and w.shape == (4, 4):
                actor.user_matrix = self.wall_lift @ w
            else:
                if self.coloured_walls:
                    w.set_active_scalars("values", preference="cell")
                actor.mapper.SetInputData(w)
                actor.user_matrix = self.wall_lift
        caption = self.title
        if time is not None:
            caption = f"{caption}    t = {time:.{self.time_decimals}f} s" if caption else \
                f"t = {time:.{self.time_decimals}f} s"
        self.text.SetInput(caption)
        self.plotter.render()
        img = self.plotter.screenshot(return_img=True)
        return np.ascontiguousarray(img[..., :3], dtype=np.uint8)

    def close(self) -> None:
        self.plotter.close()
        self.plotter.deep_clean()


def _cloud(points, values):
    import pyvista as pv

    pts = pad3(points, float)
    cloud = pv.PolyData(pts)
    if values is not None:
        cloud.point_data["values"] = np.asarray(values, float).ravel()
    else:
        cloud.point_data["values"] = np.zeros(len(pts))
    return cloud


def picture(points, values=None, *, dimension, element_size, domain, walls=(), title="", clim=None,
            size=(1280, 720), label="", time=None, camera=None, cmap="viridis", walls_label=None,
            walls_clim=None, gravity=None) -> np.ndarray:
    """One picture of elements and walls as an (H, W, 3) uint8 array (the renderer of every frame).

    points: (N, D) [m]; values: (N,) colouring them (None: one colour, no bar), NaN grey;
    dimension: 2 or 3; element_size: s0 [m] (the drawn diameter); domain: (lo, hi) [m], the box
    the camera fits; walls: [(points (P, D), cells (F, 2 | 3), closed)] in world coordinates,
    or (points, cells, closed, face values) with walls_label (and walls_clim) to colour them;
    title: the caption (the case name); time [s]: "t = ... s" after it; clim: (lo, hi) (default:
    min/max of the finite values); label: the colour bar title, e.g. "speed [m/s]"; camera: as in
    :func:`render_run`; gravity: picks "up" of the 3D iso camera.
    """
    dim = int(dimension)
    if dim not in (2, 3):
        raise RenderError(f"dimension {dimension!r}: expected 2 or 3")
    w, h = _parse_size(size, even=False)
    if values is not None and clim is None:
        v = np.asarray(values, float)
        v = v[np.isfinite(v)]
        clim = _robust_range([v]) if v.size == 0 else (float(v.min()), float(v.max()))
        if not clim[1] > clim[0]:
            clim = _robust_range([v])
    elif clim is not None:
        clim = _parse_clim(clim)
    specs, meshes = [], []
    for item in walls:
        pts, cells, closed = item[0], item[1], bool(item[2])
        mesh = _surface(pts, cells)
        if walls_label is not None:
            vals = np.asarray(item[3], float).ravel() if len(item) > 3 else np.full(mesh.n_cells, np.nan)
            mesh.cell_data["values"] = vals
        specs.append({"mesh": mesh, "closed": closed})
        meshes.append(mesh)
    if walls_label is not None and walls_clim is None:
        vals = np.concatenate([m.cell_data["values"] for m in meshes]) if meshes else np.zeros(0)
        walls_clim = _robust_range([vals])
    scene = _Scene(dimension=dim, element_size=element_size, domain=domain, size=(w, h),
                   camera=_parse_camera(camera, dim), label=label, clim=clim if values is not None else None,
                   cmap=cmap, title=title, walls=specs, walls_label=walls_label, walls_clim=walls_clim,
                   gravity=gravity)
    try:
        return scene.draw(_cloud(points, values), [None] * len(specs), time)
    finally:
        scene.close()


def picture_of(sim, field: str = "speed", size=(960, 540), clim=None, **kwargs) -> np.ndarray:
    """A picture of a live Simulation's current state, (H, W, 3) uint8 (offscreen, no display
    needed): the elements coloured by `field` (see :func:`taichi_sph.fields.field_values`; a
    field the simulation lacks is a ValueError) and the walls where they are now. Other
    keywords go to :func:`picture` (camera, cmap, ...).
    In a notebook: ``PIL.Image.fromarray(picture_of(sim))``, or matplotlib's ``imshow``."""
    values = fields.field_values(sim, field)
    rot, trans, *_ = sim.wall_poses(sim.time)
    walls = [(pts @ rot[k].T + trans[k], cells, wg.side == "inside")
             for k, (wg, (pts, cells)) in enumerate(zip(sim.wall_geometry, sim.wall_outlines().values()))]
    cfg = sim.config
    return picture(sim.positions(), values, dimension=sim.dim, element_size=cfg.method.element_size,
                   domain=(cfg.domain.min, cfg.domain.max), walls=walls, title=cfg.case.name, time=sim.time,
                   label=field_label(field), size=size, clim=clim, gravity=cfg.fluid.gravity, **kwargs)


# --------------------------------------------------------------------------------------------
# writers


class _Writer:
    def __init__(self, kind: str, path: Path, fps: float):
        self.kind, self.path, self.fps = kind, path, fps
        self.tmp = path.with_name(f"{path.stem}.part{path.suffix}") if kind in ("mp4", "gif") else None
        self.gif_frames = []
        self.written = 0
        if kind == "dir":
            path.mkdir(parents=True, exist_ok=True)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
        if kind == "mp4":
            import imageio.v2 as imageio

            self.video = imageio.get_writer(self.tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
                                            pixelformat="yuv420p", macro_block_size=1,
                                            output_params=["-crf", "20"], ffmpeg_log_level="error")

    def add(self, img: np.ndarray, index: int) -> None:
        import imageio.v3 as iio

        if self.kind == "mp4":
            self.video.append_data(img)
        elif self.kind == "gif":
            from PIL import Image

            self.gif_frames.append(Image.fromarray(img).quantize(colors=256, method=Image.Quantize.MEDIANCUT))
        elif self.kind == "dir":
            iio.imwrite(self.path / f"frame_{index:06d}.png", img)
        else:
            iio.imwrite(self.path, img)
        self.written += 1

    def finish(self) -> None:
        if self.kind == "mp4":
            self.video.close()
            os.replace(self.tmp, self.path)
        elif self.kind == "gif":
            first, rest = self.gif_frames[0], self.gif_frames[1:]
            # GIF delays are in 1/100 s; Pillow merges identical consecutive frames
            first.save(self.tmp, format="GIF", save_all=True, append_images=rest,
                       duration=max(20, round(100 / self.fps) * 10), loop=0, optimize=False, disposal=1)
            self.gif_frames = []
            os.replace(self.tmp, self.path)

    def abort(self) -> None:
        if self.kind == "mp4":
            try:
                self.video.close()
            except Exception:
                pass
        if self.tmp is not None and self.tmp.exists():
            self.tmp.unlink()


# --------------------------------------------------------------------------------------------
# the run


def _round_labels(bar, lo: float, hi: float) -> None:
    """Label a colour bar at round values within (lo, hi) (colours.nice_ticks), not at
    lo + k (hi - lo) / 4."""
    from vtkmodules.vtkCommonCore import vtkDoubleArray

    ticks = nice_ticks(lo, hi)
    if len(ticks) < 2:
        return
    labels = vtkDoubleArray()
    for t in ticks:
        labels.InsertNextValue(float(t))
    bar.SetUseCustomLabels(True)
    bar.SetCustomLabels(labels)


def render_run(run_dir, field: str = "speed", out=None, fps=None, size=(1280, 720), camera=None, clim=None,
               frame=None, walls_field=None, progress=None, cmap: str = "viridis", time=None) -> Path:
    """Render the frames of a run directory to a video, a GIF, PNGs or one still; return the path.

    run_dir: the output directory of a run; field: speed | pressure | density | temperature |
    y_plus | any point array of the frames; out: .mp4 | .gif | .png (with frame) | a directory
    (default run_dir/animation.mp4); fps: frames per second (default: real time, clamped to
    5..30); size: (width, height) [px] or "WxH"; camera: xy | xz | yz | iso |
    "px,py,pz;fx,fy,fz;ux,uy,uz"; clim: (lo, hi) fixed colour range in the field's unit
    (default :func:`colour_range`); frame: the frame of a .png still or of one PNG in a directory
    (negative from the end); time: instead of frame, the frame nearest this simulated time [s]
    (a RenderWarning names the frame's own time when it differs); walls_field: pressure |
    shear: colour the walls by their loads
    (walls.pvd); progress: callback(done, total) after each picture written; cmap: a matplotlib
    colour map name.  Raises RenderError for bad arguments (one line naming the argument).
    """
    run = _Run(run_dir)
    if time is not None:
        if frame is not None:
            raise RenderError(f"--time {time}: give --frame or --time, not both")
        frame = _frame_at(time, run)
    kind, path = _output(out, run.dir, frame)
    w, h = _parse_size(size, even=(kind == "mp4"))
    cam = _parse_camera(camera, run.dim)
    n = len(run.frames)
    if kind == "png" or (kind == "dir" and frame is not None):
        indices = [_frame_index(-1 if frame is None else frame, n, run.dir)]
    else:
        indices = list(range(n))
    if fps is not None:
        try:
            rate = float(fps)
        except (TypeError, ValueError):
            rate = float("nan")
        if not (math.isfinite(rate) and 0 < rate <= 240):
            raise RenderError(f"--fps {fps}: expected a number of frames per second in (0, 240]")
        fps = rate
    times = [run.frames[i][0] for i in range(n)]
    fps = _default_fps(times) if fps is None else fps
    _check_field(run, field)
    lims = colour_range(run, field, clim)

    loads = None
    walls = run.walls()
    if walls_field is not None:
        loads = _check_walls_field(run, walls_field)
        wlims = walls_colour_range(run, walls_field)
        parts = sorted({p for entry in loads for p in entry})  # part = the wall's index in walls.json
        meta = walls + [{"name": f"part {k}", "closed": False} for k in range(len(walls), 1 + parts[-1])]
        first = {p: next(e[p] for e in loads if p in e) for p in parts}
        specs = [{"mesh": _read_mesh(run.dir / first[p]), "closed": meta[p]["closed"]} for p in parts]
        for s in specs:
            s["mesh"].cell_data["values"] = _wall_values(s["mesh"], walls_field)
        wlabel = fields.wall_field_label(walls_field)
    else:
        parts, specs, wlims, wlabel = [], [{"mesh": w_["mesh"], "closed": w_["closed"]} for w_ in walls], None, None
    poses = run.poses() if walls_field is None else {}

    scene = _Scene(dimension=run.dim, element_size=run.s0, domain=run.domain, size=(w, h), camera=cam,
                   label=field_label(field), clim=lims, cmap=cmap, title=run.name, walls=specs,
                   walls_label=wlabel, walls_clim=wlims, gravity=run.gravity, time_decimals=_time_decimals(times),
                   openings=run.openings())
    writer = None
    try:
        writer = _Writer(kind, path, fps)
        for done, i in enumerate(indices, 1):
            mesh = run.frame(i)
            if not _has_field(mesh, field):
                raise RenderError(f"--field {field}: frame {i} of {run.dir} ({run.frames[i][1]}) has no '{field}'")
            cloud = mesh
            cloud.point_data["values"] = _field_values(mesh, field)
            if loads is not None:
                update = []
                for p in parts:
                    f = loads[i].get(p) if i < len(loads) else None
                    if f is None:
                        update.append(None)
                        continue
                    surf = _read_mesh(run.dir / f)
                    surf.cell_data["values"] = _wall_values(surf, walls_field)
                    update.append(surf)
            else:
                pose = poses.get(i, {})
                update = [pose.get(w_["name"], np.eye(4)) for w_ in walls]
            img = scene.draw(cloud, update, run.frames[i][0])
            writer.add(img, i)
            if progress is not None:
                progress(done, len(indices))
        writer.finish()
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        scene.close()
    return path
