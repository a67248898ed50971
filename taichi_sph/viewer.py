"""A live view of a running simulation in a Taichi window (``taichi-sph run CASE --gui``).

    sim = Simulation.from_file("cases/dam_break_2d.toml")
    result = run_viewer(sim, field="speed")

The viewer steps the simulation itself, several steps between two draws, and shows
the elements coloured by one field with the walls at their current pose.  It writes
no frames, history or summary (a plain ``taichi-sph run`` does); screenshots only.

Windows
    2D: ``ti.GUI`` (Taichi's CPU-drawn window, X11 on Linux): one circle per element, radius
    s0/2 in pixels of the view, walls as lines, the edges of inlets green and of outlets red
    (as in the renderings). 3D: GGUI (``ti.ui.Window``, a lit 3D scene, needs Taichi's
    Vulkan backend; on a machine without a GPU Mesa's lavapipe, package
    ``mesa-vulkan-drivers``, serves). Where GGUI cannot start, the 3D view falls back to a
    side projection in ``ti.GUI`` (the horizontal axis against the vertical one, the
    vertical being the axis of gravity) with a one-line note on stderr; ``renderer="ggui"``
    makes that an error instead.

Keys
    space pause / resume; ``s`` or Right: one step while paused (pauses when running);
    ``f``: next field (speed, pressure, density, then temperature with the thermal
    model and y_plus with a no-slip wall); ``r``: reset the colour range; ``p``: save a
    screenshot (PNG ``<case>_step<N>_<field>.png`` in `out_dir`, its path printed);
    Escape, ``q`` or closing the window: stop.  3D (GGUI): drag with the left mouse
    button to orbit, Up / Down zoom in / out.  Each draw takes `steps_per_frame` steps
    (default: adapted to about 1/30 s of stepping per frame); the text line shows the
    simulated time, the step, the element count, the field with its range and state.

Colour range
    Per field, the range starts as the 1st to 99th percentile of the first frame the
    field is shown in (speed from 0) and afterwards only widens, to the union of the
    frames' percentile ranges: a colour keeps its value while the range stays put, a
    single outlier does not squeeze the scale, and values outside clip to the end
    colours.  ``r`` restarts it from the current frame.  The map is viridis (dark purple
    low, yellow high); NaN (y_plus away from no-slip walls) is grey.

End of the run
    At the end time (or when the simulation fails) stepping stops and the window stays
    open, showing the last state and the reason, until it is closed.

Without a display
    With ``show_window=True`` on Linux, DISPLAY must name a reachable X server; this is
    checked before any window is made and otherwise :class:`ViewerUnavailable` is raised
    with a one-line message (the CLI prints it and exits with status 2).  GGUI would
    end the process (``exit(1)`` inside GLFW) rather than raise, hence the check.
    ``show_window=False`` draws off screen and needs no display (both renderers; GGUI
    then renders only the frames it saves).
"""

from __future__ import annotations

import math
import os
import re
import socket
import sys
import time as _time
from dataclasses import dataclass, field as _dc_field
from pathlib import Path

import numpy as np

from . import fields as _fields
from .colours import OPENING_COLORS, PERCENTILES, percentile_range
from .errors import ViewerUnavailable

FIELD_ORDER = _fields.FIELD_ORDER
UNITS = {name: f.unit for name, f in _fields.FIELDS.items()}
HELP = "space pause | s/Right step | f field | r range | p screenshot | Esc quit"
HELP_3D = HELP + " | drag orbit | Up/Down zoom"

NO_DISPLAY = "--gui needs a display (DISPLAY is not set); run without --gui, or under xvfb-run"

BACKGROUND = 0x1E1E1E  # ti.GUI colours (0xRRGGBB)
WALL_COLOUR = 0xC8C8C8
TEXT_COLOUR = 0xFFFFFF
NAN_RGB = (0.55, 0.55, 0.55)
TEXT_BAND_PX = 46  # ti.GUI: band at the top of the window for the two text lines and the colour bar
MAX_SIDE_PX = 800  # default window: the longer side
MIN_SIDE_PX = 320
TARGET_STEP_S = 1.0 / 30.0  # adaptive steps per frame: about this much stepping per frame

# viridis at 0, 1/8, ..., 1 (matplotlib's table); linear in between
_VIRIDIS = np.array([
    (0.267004, 0.004874, 0.329415), (0.282623, 0.140926, 0.457517), (0.229739, 0.322361, 0.545706),
    (0.172719, 0.448791, 0.557885), (0.127568, 0.566949, 0.550556), (0.157851, 0.683765, 0.501686),
    (0.369214, 0.788888, 0.382914), (0.678489, 0.863742, 0.189503), (0.993248, 0.906157, 0.143936),
])


# --- fields and colours ------------------------------------------------------------------

def available_fields(sim) -> list[str]:
    """The fields `f` cycles through for a Simulation (or its validated config), in FIELD_ORDER:
    speed, pressure, density, then temperature with [thermal] and y_plus with a no-slip wall
    (:func:`taichi_sph.fields.field_names`)."""
    return _fields.field_names(sim)


def field_values(sim, name: str) -> np.ndarray:
    """(N,) float values of field `name` for the live elements (:func:`taichi_sph.fields.field_values`)."""
    return _fields.field_values(sim, name)


def next_field(fields, current: str) -> str:
    """The field after `current` in `fields` (cyclic)."""
    fields = list(fields)
    if current not in fields:
        return fields[0]
    return fields[(fields.index(current) + 1) % len(fields)]


def frame_range(name: str, values: np.ndarray, q=PERCENTILES) -> tuple[float, float] | None:
    """The (lo, hi) percentile range of one frame's finite values (speed from 0); None when none is finite."""
    rng = percentile_range(values, q)
    if rng is None:
        return None
    lo, hi = rng
    if name == "speed":
        lo = 0.0
    return lo, hi


class ColourRange:
    """Per field: the union of the frames' percentile ranges since the field was first shown or reset."""

    def __init__(self):
        self.ranges: dict[str, tuple[float, float]] = {}

    def update(self, name: str, values) -> tuple[float, float]:
        new = frame_range(name, values)
        old = self.ranges.get(name)
        if new is None:
            rng = old if old is not None else (0.0, 1.0)
        elif old is None:
            rng = new
        else:
            rng = (min(old[0], new[0]), max(old[1], new[1]))
        self.ranges[name] = rng
        return rng

    def reset(self, name: str | None = None) -> None:
        if name is None:
            self.ranges.clear()
        else:
            self.ranges.pop(name, None)


def normalise(values, lo: float, hi: float) -> np.ndarray:
    """Values mapped to [0, 1] over [lo, hi], clipped; NaN stays NaN; a zero-width range gives 0."""
    v = np.asarray(values, dtype=float)
    width = hi - lo
    if not width > 0:
        t = np.zeros_like(v)
    else:
        with np.errstate(invalid="ignore"):
            t = np.clip((v - lo) / width, 0.0, 1.0)
    t[~np.isfinite(v)] = np.nan
    return t


def colormap(t) -> np.ndarray:
    """(N, 3) RGB in [0, 1] for t in [0, 1] (viridis); NaN -> grey."""
    t = np.asarray(t, dtype=float)
    nan = ~np.isfinite(t)
    x = np.clip(np.where(nan, 0.0, t), 0.0, 1.0) * (len(_VIRIDIS) - 1)
    i = np.minimum(x.astype(int), len(_VIRIDIS) - 2)
    f = (x - i)[:, None]
    rgb = _VIRIDIS[i] * (1 - f) + _VIRIDIS[i + 1] * f
    rgb[nan] = NAN_RGB
    return rgb


def to_hex(rgb) -> np.ndarray:
    """(N, 3) RGB in [0, 1] -> (N,) uint32 0xRRGGBB (ti.GUI colours)."""
    c = np.clip(np.round(np.asarray(rgb, dtype=float) * 255), 0, 255).astype(np.uint32)
    return (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2]


def field_colours(values, lo: float, hi: float) -> np.ndarray:
    """(N, 3) RGB of `values` over the range [lo, hi]."""
    return colormap(normalise(values, lo, hi))


# --- walls -------------------------------------------------------------------------------

def wall_edges(points, cells, max_edges: int = 20000) -> np.ndarray:
    """(E, 2) vertex index pairs to draw of one wall outline.

    2D: the segments themselves.  3D: the triangle edges except those between two
    coplanar faces (a box shows its 12 edges, a plane its border, a sphere its wireframe);
    above `max_edges` only the edges with a kink over 20 degrees and the open borders.
    """
    cells = np.asarray(cells, dtype=np.int64)
    if cells.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if cells.shape[1] == 2:
        return cells
    p = np.asarray(points, dtype=float)
    n = np.cross(p[cells[:, 1]] - p[cells[:, 0]], p[cells[:, 2]] - p[cells[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e = np.sort(cells[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    face = np.repeat(np.arange(len(cells)), 3)
    uniq, inv, count = np.unique(e, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(len(uniq)))
    f0 = face[order[starts]]
    f1 = face[order[np.minimum(starts + 1, len(order) - 1)]]
    cos = np.einsum("ij,ij->i", n[f0], n[f1])
    pair = count == 2
    for limit in (math.cos(math.radians(1.0)), math.cos(math.radians(20.0))):
        keep = ~pair | (pair & (np.abs(cos) < limit))
        if keep.sum() <= max_edges:
            break
    return uniq[keep]


def _posed_wall_segments(sim, t: float, edges: dict) -> np.ndarray:
    """(S, 2, D) world segments of all walls at time t (outline in the wall frame, then its pose)."""
    outlines = sim.wall_outlines()
    if not outlines:
        return np.zeros((0, 2, sim.dim))
    rot, trans, _, _, _ = sim.wall_poses(t)
    segs = []
    for k, (name, (pts, cells)) in enumerate(outlines.items()):
        if name not in edges:
            edges[name] = wall_edges(pts, cells)
        world = np.asarray(pts, dtype=float) @ rot[k].T + trans[k]
        segs.append(world[edges[name]])
    return np.concatenate(segs) if segs else np.zeros((0, 2, sim.dim))


def opening_segments(sim) -> dict:
    """{"inlet" | "outlet": (S, 2, D) world segments [m]} of the open boundaries' edges
    (they do not move); empty without open boundaries."""
    from .openings.patches import INLET, outline

    out: dict = {}
    for p in sim.patches:
        pts, segs = outline(p)
        out.setdefault("inlet" if p.kind == INLET else "outlet", []).append(pts[segs])
    return {kind: np.concatenate(s) for kind, s in out.items()}


# --- display checks ------------------------------------------------------------------------

def _x_server_reachable(display: str) -> bool:
    """Whether a connection to the X server of DISPLAY opens (an unparsable DISPLAY counts as yes)."""
    m = re.fullmatch(r"(?P<host>[^:]*):(?P<num>\d+)(\.\d+)?", display)
    if m is None:
        return True  # e.g. a launchd path: leave it to the window system
    host, num = m.group("host"), int(m.group("num"))
    if host in ("", "unix"):
        path = f"/tmp/.X11-unix/X{num}"
        for addr in ("\0" + path, path):  # the abstract socket (Linux), then the file
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
                s.settimeout(2.0)
                try:
                    s.connect(addr)
                    return True
                except OSError:
                    continue
        if host == "unix":
            return False
        host = "localhost"
    try:
        with socket.create_connection((host, 6000 + num), timeout=2.0):
            return True
    except OSError:
        return False


def check_display(environ=None, platform: str | None = None) -> None:
    """Raise ViewerUnavailable unless a window can be shown (Linux: DISPLAY set and its X server reachable)."""
    env = os.environ if environ is None else environ
    plat = sys.platform if platform is None else platform
    if not plat.startswith("linux"):
        return  # Windows / macOS: a desktop session has a window system
    display = env.get("DISPLAY", "")
    if not display:
        raise ViewerUnavailable(NO_DISPLAY)
    if not _x_server_reachable(display):
        raise ViewerUnavailable(f"--gui needs a display (cannot connect to the X server of DISPLAY={display}); "
                                f"run without --gui, or under xvfb-run")


# --- keys ----------------------------------------------------------------------------------

@dataclass
class ViewerState:
    """What the keys change; :func:`handle_key` updates it."""

    fields: list
    field: str
    paused: bool = False
    single_steps: int = 0  # steps asked for with `s` while paused, not yet taken
    screenshots: int = 0  # screenshots asked for with `p`, not yet saved
    reset_range: bool = False
    stop: bool = False
    zoom: float = 1.0  # 3D camera distance factor
    log: list = _dc_field(default_factory=list)  # every key pressed, bound or not


def handle_key(state: ViewerState, key: str) -> None:
    """Apply one key press (ti.GUI / GGUI key names: ' ', 's', 'Right', 'Escape', 'WMClose', ...)."""
    state.log.append(key)
    k = key.lower() if len(key) == 1 else key
    if k in (" ", "space"):
        state.paused = not state.paused
    elif k in ("s", "Right"):
        if state.paused:
            state.single_steps += 1
        else:
            state.paused = True  # a first `s` while running pauses
    elif k == "f":
        state.field = next_field(state.fields, state.field)
        state.reset_range = False
    elif k == "r":
        state.reset_range = True
    elif k == "p":
        state.screenshots += 1
    elif k == "Up":
        state.zoom = max(0.05, state.zoom / 1.2)
    elif k == "Down":
        state.zoom = min(20.0, state.zoom * 1.2)
    elif k in ("Escape", "WMClose", "q"):
        state.stop = True


# --- renderers -----------------------------------------------------------------------------

def _fmt(x: float) -> str:
    return f"{x:.4g}"


def _vertical_axis(sim) -> int:
    g = np.asarray(sim.config.fluid.gravity, dtype=float)
    return int(np.argmax(np.abs(g))) if np.any(g) else sim.dim - 1


class _GuiRenderer:
    """ti.GUI: 2D, or a 3D case projected onto (horizontal, vertical) axes."""

    kind = "gui"

    def __init__(self, sim, title: str, res, show_window: bool, axes=None):
        import taichi as ti

        self.ti = ti
        self.sim = sim
        self.axes = list(axes) if axes is not None else [0, 1]
        lo = np.asarray(sim.config.domain.min, dtype=float)[self.axes]
        hi = np.asarray(sim.config.domain.max, dtype=float)[self.axes]
        span = hi - lo
        margin = 0.03 * span.max()
        lo, hi = lo - margin, hi + margin
        span = hi - lo
        if res is None:
            aspect = span[0] / span[1]
            w, h = (MAX_SIDE_PX, MAX_SIDE_PX / aspect) if aspect >= 1 else (MAX_SIDE_PX * aspect, MAX_SIDE_PX)
            res = (max(MIN_SIDE_PX, int(round(w))), max(MIN_SIDE_PX, int(round(h))) + TEXT_BAND_PX)
        self.res = (int(res[0]), int(res[1]))
        view_h = self.res[1] - TEXT_BAND_PX
        # one scale for both axes (pixels per metre), the view centred in the area below the band
        scale = min(self.res[0] / span[0], view_h / span[1])
        centre = 0.5 * (lo + hi)
        self.px_per_m = scale
        self._lo = centre - 0.5 * np.array([self.res[0], view_h]) / scale
        self._view_h = view_h
        try:
            self.gui = ti.GUI(title, res=self.res, background_color=BACKGROUND, show_gui=show_window)
        except Exception as exc:  # the window system refused (no X server, ...)
            raise ViewerUnavailable(f"--gui could not open a window ({_first_line(exc)}); run without --gui, "
                                    f"or under xvfb-run") from None
        self.radius_px = max(1.5, 0.5 * sim.config.method.element_size * scale)
        self._edges = {}
        self._openings = opening_segments(sim)

    def to_screen(self, xy) -> np.ndarray:
        """World (N, 2) [m] -> ti.GUI coordinates in [0, 1] (y up)."""
        px = (np.asarray(xy, dtype=float) - self._lo) * self.px_per_m
        return np.stack([px[:, 0] / self.res[0], px[:, 1] / self.res[1]], axis=1)

    @property
    def running(self) -> bool:
        return bool(self.gui.running)

    def events(self) -> list[str]:
        ti = self.ti
        keys = []
        for e in self.gui.get_events(ti.GUI.PRESS):
            keys.append(e.key)
        return keys

    def draw(self, positions, rgb, lo, hi, lines, save=None):
        gui = self.gui
        ax = self.axes
        segs = _posed_wall_segments(self.sim, self.sim.time, self._edges)
        if len(segs):
            gui.lines(self.to_screen(segs[:, 0, ax]), self.to_screen(segs[:, 1, ax]), radius=1.5, color=WALL_COLOUR)
        for kind, segs in self._openings.items():  # inlets green, outlets red, as the renderer draws them
            gui.lines(self.to_screen(segs[:, 0, ax]), self.to_screen(segs[:, 1, ax]), radius=2.5,
                      color=int(to_hex([OPENING_COLORS[kind]])[0]))
        if len(positions):
            pos = positions[:, ax]
            if len(ax) == 2 and self.sim.dim == 3:  # far elements first, near ones on top
                depth_axis = ({0, 1, 2} - set(ax)).pop()
                order = np.argsort(-positions[:, depth_axis])
                pos, rgb = pos[order], rgb[order]
            gui.circles(self.to_screen(pos), radius=self.radius_px, color=to_hex(rgb))
        # the band at the top: text, then a colour bar after the range's numbers
        top = 1.0
        h = self.res[1]
        gui.text(lines[0], (4 / self.res[0], top - 2 / h), font_size=15, color=TEXT_COLOUR)
        gui.text(lines[1], (4 / self.res[0], top - 22 / h), font_size=15, color=TEXT_COLOUR)
        self._colour_bar(0.62, 0.97, 1 - 31 / h)
        gui.show(str(save) if save is not None else None)

    def _colour_bar(self, x0, x1, y, n=48):
        xs = np.linspace(x0, x1, n + 1)
        begin = np.stack([xs[:-1], np.full(n, y)], axis=1)
        end = np.stack([xs[1:], np.full(n, y)], axis=1)
        col = to_hex(colormap((np.arange(n) + 0.5) / n))
        self.gui.lines(begin, end, radius=5, color=col)

    def close(self):
        try:
            self.gui.close()
        except Exception:
            pass


class _GguiRenderer:
    """GGUI (Vulkan): a lit 3D scene; orbit with the left mouse button."""

    kind = "ggui"

    def __init__(self, sim, title: str, res, show_window: bool):
        import taichi as ti

        self.ti = ti
        self.sim = sim
        self.res = tuple(int(r) for r in (res or (1024, 768)))
        self.window = ti.ui.Window(title, self.res, vsync=False, show_window=show_window, fps_limit=60)
        self.shown = show_window
        try:
            self.canvas = self.window.get_canvas()
            self.scene = self.window.get_scene() if hasattr(self.window, "get_scene") else ti.ui.Scene()
            self.camera = ti.ui.Camera()
            self.imgui = self.window.get_gui()
            cap = max(1, sim.state.capacity)  # open boundaries: the elements grow up to it
            self.pos_f = ti.Vector.field(3, ti.f32, cap)
            self.col_f = ti.Vector.field(3, ti.f32, cap)
            self._edges = {}
            segs = _posed_wall_segments(sim, sim.time, self._edges)
            self.n_wall_vertices = 2 * len(segs)
            self.wall_f = ti.Vector.field(3, ti.f32, max(2, self.n_wall_vertices))
            self.opening_f = {}  # kind: vertices of its edges (fixed)
            for kind, segs in opening_segments(sim).items():
                self.opening_f[kind] = ti.Vector.field(3, ti.f32, 2 * len(segs))
                self.opening_f[kind].from_numpy(segs.reshape(-1, 3).astype(np.float32))
            self._panel(("", ""))  # imgui lays a window out on its first frame and draws it from the next
            if show_window:
                self.window.show()
            else:
                import tempfile

                with tempfile.TemporaryDirectory() as tmp:
                    _save_quietly(self.window, os.path.join(tmp, "warm-up.png"))
        except Exception:
            self.close()
            raise
        self.radius = 0.5 * sim.config.method.element_size
        lo = np.asarray(sim.config.domain.min, dtype=float)
        hi = np.asarray(sim.config.domain.max, dtype=float)
        self.centre = 0.5 * (lo + hi)
        self.distance = 1.35 * float(np.linalg.norm(hi - lo))
        up = _vertical_axis(sim)
        others = [a for a in range(3) if a != up]
        self.e_up, self.e_a, self.e_b = (np.eye(3)[i] for i in (up, others[0], others[1]))
        self.yaw, self.pitch = math.radians(-70.0), math.radians(20.0)
        self._cursor = None

    @property
    def running(self) -> bool:
        return bool(self.window.running)

    def events(self) -> list[str]:
        ti = self.ti
        if not self.shown:  # off screen: GGUI has no events
            return []
        keys = [e.key for e in self.window.get_events(ti.ui.PRESS)]
        # orbit: drag with the left mouse button
        if self.window.is_pressed(ti.ui.LMB):
            x, y = self.window.get_cursor_pos()
            if self._cursor is not None:
                dx, dy = x - self._cursor[0], y - self._cursor[1]
                self.yaw -= 2.5 * dx
                self.pitch = min(math.radians(85), max(math.radians(-85), self.pitch - 2.0 * dy))
            self._cursor = (x, y)
        else:
            self._cursor = None
        return keys

    def draw(self, positions, rgb, lo, hi, lines, save=None, zoom=1.0):
        if not self.shown and save is None:
            return  # off screen only saved frames are rendered (and show() would crash GGUI 1.7)
        n = len(positions)
        if n:
            buf = np.zeros((self.pos_f.shape[0], 3), dtype=np.float32)
            buf[:n] = positions
            self.pos_f.from_numpy(buf)
            buf[:n] = rgb
            self.col_f.from_numpy(buf)
        d = self.distance * zoom
        direction = (math.cos(self.pitch) * (math.cos(self.yaw) * self.e_a + math.sin(self.yaw) * self.e_b)
                     + math.sin(self.pitch) * self.e_up)
        eye = self.centre + d * direction
        cam = self.camera
        cam.position(*eye)
        cam.lookat(*self.centre)
        cam.up(*self.e_up)
        cam.z_near(max(1e-4, 0.01 * d))
        cam.z_far(10 * d + 10)
        scene = self.scene
        scene.set_camera(cam)
        scene.ambient_light((0.35, 0.35, 0.35))
        scene.point_light(pos=tuple(eye), color=(0.8, 0.8, 0.8))
        if n:
            scene.particles(self.pos_f, radius=self.radius, per_vertex_color=self.col_f, index_count=n)
        if self.n_wall_vertices:
            segs = _posed_wall_segments(self.sim, self.sim.time, self._edges)
            self.wall_f.from_numpy(segs.reshape(-1, 3).astype(np.float32))
            scene.lines(self.wall_f, width=2, color=(0.8, 0.8, 0.8), vertex_count=self.n_wall_vertices)
        for kind, vertices in self.opening_f.items():
            scene.lines(vertices, width=3, color=OPENING_COLORS[kind])
        self.canvas.set_background_color((0.12, 0.12, 0.12))
        self.canvas.scene(scene)
        self._panel(lines)
        if save is not None:
            _save_quietly(self.window, str(save))
        if self.shown:
            self.window.show()

    def _panel(self, lines):
        """The text panel at the top left (about 560 x 76 px)."""
        g = self.imgui
        w, h = self.res
        with g.sub_window("taichi-sph", 6 / w, 6 / h, min(0.98, 560 / w), min(0.5, 76 / h)):
            for line in lines:
                g.text(line)

    def close(self):
        try:
            self.window.destroy()
        except Exception:
            pass


def _save_quietly(window, path: str) -> None:
    """window.save_image without Taichi's info line about dumping the image buffer."""
    import taichi as ti
    from taichi import _logging

    level = next((lv for lv in ("trace", "debug", "info", "warn", "error", "critical")
                  if _logging.is_logging_effective(lv)), "info")
    ti.set_logging_level(ti.WARN)
    try:
        window.save_image(path)
    finally:
        ti.set_logging_level(level)


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


def _open_renderer(sim, renderer: str, title: str, res, show_window: bool, note):
    if renderer not in ("auto", "gui", "ggui"):
        raise ValueError(f"renderer: expected auto, gui or ggui, got {renderer!r}")
    if sim.dim == 2:
        if renderer == "ggui":
            raise ValueError("renderer 'ggui' is for 3D cases; a 2D case is shown with ti.GUI")
        return _GuiRenderer(sim, title + " | " + HELP, res, show_window)
    up = _vertical_axis(sim)
    axes = [[a for a in range(3) if a != up][0], up]
    if renderer != "gui":
        try:
            return _GguiRenderer(sim, title + " | " + HELP_3D, res, show_window)
        except Exception as exc:
            reason = _first_line(exc)
            if renderer == "ggui":
                raise ViewerUnavailable(f"--gui: the 3D view (Taichi GGUI) cannot start: {reason}") from None
            names = "xyz"
            note(f"the 3D view needs Taichi's GGUI on Vulkan ({reason}); showing a side projection "
                 f"({names[axes[0]]} against {names[axes[1]]}) in ti.GUI instead")
    return _GuiRenderer(sim, title + " | " + HELP, res, show_window, axes=axes)


# --- the loop ------------------------------------------------------------------------------

def _free_name(path: Path) -> Path:
    """`path`, or with -2, -3, ... before the suffix when it exists (several screenshots while paused)."""
    k = 1
    out = path
    while out.exists():
        k += 1
        out = path.with_name(f"{path.stem}-{k}{path.suffix}")
    return out


def _advance(sim, n: int, end: float) -> int:
    """Up to n steps, landing exactly on `end` [s]; returns the steps taken."""
    taken = [0]

    def count(_):
        taken[0] += 1
        return taken[0] >= n

    sim.run(until=end, callback=count)
    return taken[0]


def run_viewer(sim, field: str = "speed", steps_per_frame: int | None = None, max_frames: int | None = None,
               screenshot=None, show_window: bool = True, *, out_dir=None, renderer: str = "auto",
               res=None, keys=None, quiet: bool = False) -> dict:
    """Show `sim` live in a window, stepping it to its end time between draws.

    field: the field shown first (see :func:`available_fields`).
    steps_per_frame: steps between two draws; None adapts it so that stepping takes
        about 1/30 s of wall clock per frame.
    max_frames: close after drawing this many frames (None: when the window is closed).
    screenshot: a PNG path written at the last frame when max_frames is given, else at
        the first frame drawn after the run stopped (end time or failure).
    show_window: False draws off screen (no display needed; screenshots still work).
    out_dir: folder for the `p` screenshots (default: the current directory).
    renderer: "auto" (3D: GGUI, else a projection in ti.GUI), "gui" or "ggui" (3D only).
    res: window size (width, height) in pixels (default: fitted to the domain, 800 px
        on the longer side in 2D; 1024 x 768 in 3D).
    keys: {frame number: [key, ...]} pressed before that frame (0-based) is drawn, for
        scripted runs; applied like the window's own key events.
    quiet: print nothing (the help line at the start and the screenshot paths).

    Returns a dict: renderer ("gui", "gui-projection" or "ggui"), res, frames, steps,
    time, stopped ("end_time", "closed", "max_frames", "interrupted", "nan" or
    "all_particles_lost"), message, field (the last shown), ranges {field: [lo, hi]},
    screenshots (paths saved), wall_clock_s, frames_per_second, steps_per_frame (the last),
    keys (every key pressed, in order).

    Raises ViewerUnavailable (before any window is made) when show_window is set and
    there is no display, ValueError for an unknown field or renderer.
    """
    from .simulation import SimulationError

    fields = available_fields(sim)
    if field not in fields:
        raise ValueError(f"field {field!r}: no such field for this case{_fields.suggestion(field, fields)} "
                         f"(fields: {', '.join(fields)})")
    if steps_per_frame is not None and int(steps_per_frame) < 1:
        raise ValueError(f"steps_per_frame: expected at least 1, got {steps_per_frame}")
    if max_frames is not None and int(max_frames) < 1:
        raise ValueError(f"max_frames: expected at least 1, got {max_frames}")
    if show_window:
        check_display()

    def say(text):
        if not quiet:
            print(text, flush=True)

    def note(text):
        print(f"taichi-sph: note: {text}", file=sys.stderr, flush=True)

    cfg = sim.config
    end = float(cfg.case.end_time)
    title = f"taichi-sph: {cfg.case.name}"
    view = _open_renderer(sim, renderer, title, res, show_window, note)
    kind = view.kind if not (view.kind == "gui" and sim.dim == 3) else "gui-projection"
    say(f"taichi-sph: viewer ({kind}, {view.res[0]} x {view.res[1]} px): {HELP_3D if kind == 'ggui' else HELP}")

    out_dir = Path(out_dir) if out_dir is not None else Path.cwd()
    state = ViewerState(fields=fields, field=field)
    ranges = ColourRange()
    keys = dict(keys or {})
    spf = int(steps_per_frame) if steps_per_frame is not None else 1
    stopped, message = None, ""
    frames, saved = 0, []
    start = _time.perf_counter()
    screenshot_done = False

    def finished() -> bool:
        return stopped is not None

    try:
        while True:
            if show_window and not view.running:
                state.stop = True
            for key in view.events() + list(keys.pop(frames, [])):
                handle_key(state, key)
            if state.stop:
                break
            # advance
            if not finished():
                n = 0
                if not state.paused:
                    n = spf
                elif state.single_steps:
                    n, state.single_steps = 1, state.single_steps - 1
                if n:
                    t0 = _time.perf_counter()
                    try:
                        taken = _advance(sim, n, end)
                    except SimulationError as exc:
                        stopped = getattr(exc, "stopped", None) or ("all_particles_lost" if sim.n_particles == 0
                                                                    else "nan")
                        message = str(exc)
                        taken = 0
                    elapsed = _time.perf_counter() - t0
                    if steps_per_frame is None and taken == n and elapsed > 0:
                        # aim at TARGET_STEP_S of stepping per frame; at most double per frame
                        spf = int(min(2 * spf, max(1, round(spf * TARGET_STEP_S / elapsed)), 10000))
                if stopped is None and sim.time >= end * (1 - 1e-12):
                    stopped, message = "end_time", f"reached the end time {end:g} s"
            # draw
            values = field_values(sim, state.field)
            if state.reset_range:
                ranges.reset(state.field)
                state.reset_range = False
            lo, hi = ranges.update(state.field, values)
            rgb = field_colours(values, lo, hi)
            status = ("finished: " + message if stopped == "end_time" else
                      f"STOPPED ({stopped}): {message}" if stopped else "paused" if state.paused else "running")
            lines = (f"t = {sim.time:.5g} / {end:g} s   step {sim.steps}   {sim.n_particles} elements   {status}",
                     f"{_fields.field_label(state.field)}: {_fmt(lo)} .. {_fmt(hi)}")
            last = max_frames is not None and frames + 1 >= max_frames
            save = None
            if screenshot is not None and not screenshot_done and (last if max_frames is not None else finished()):
                save = Path(screenshot)
                screenshot_done = True
            elif state.screenshots:
                state.screenshots = 0
                save = _free_name(out_dir / f"{cfg.case.name}_step{sim.steps:06d}_{state.field}.png")
            if save is not None:
                save.parent.mkdir(parents=True, exist_ok=True)
            positions = sim.positions().astype(float)
            if view.kind == "ggui":
                view.draw(positions, rgb, lo, hi, lines, save=save, zoom=state.zoom)
            else:
                view.draw(positions, rgb, lo, hi, lines, save=save)
            frames += 1
            if save is not None:
                saved.append(str(save))
                if save != (Path(screenshot) if screenshot is not None else None):
                    say(f"screenshot: {save}")
            if last:
                break
    except KeyboardInterrupt:
        if stopped is None:
            stopped, message = "interrupted", f"interrupted at t = {sim.time:.6g} s (step {sim.steps})"
    finally:
        view.close()

    wall = _time.perf_counter() - start
    if stopped is None:
        if max_frames is not None and frames >= max_frames:
            stopped, message = "max_frames", f"drew {frames} frames, t = {sim.time:.6g} s"
        else:
            stopped, message = "closed", f"window closed at t = {sim.time:.6g} s (step {sim.steps})"
    return {
        "renderer": kind, "res": list(view.res), "frames": frames, "steps": sim.steps, "time": sim.time,
        "stopped": stopped, "message": message, "field": state.field,
        "ranges": {k: [float(a), float(b)] for k, (a, b) in ranges.ranges.items()},
        "screenshots": saved, "wall_clock_s": wall, "frames_per_second": frames / wall if wall > 0 else None,
        "steps_per_frame": spf, "keys": list(state.log),
    }
