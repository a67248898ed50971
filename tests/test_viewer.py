"""The live viewer (taichi_sph.viewer, `taichi-sph run CASE --gui`).

ti.GUI windows and off-screen GGUI run in this process (they close cleanly and leave
Taichi usable).  A GGUI window runs in a subprocess: when GLFW cannot start, GGUI ends
its process with exit(1) rather than raising, which would take pytest with it.  The
windowed tests need Xvfb (skipped without it, started here on a free display number);
the off-screen ones need no display.  GGUI needs Taichi's Vulkan backend; without a GPU
Mesa's lavapipe serves (package mesa-vulkan-drivers); without Vulkan those tests skip
with the reason.
"""

import copy
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import CASE_3D, TINY_CASE, tiny_2d
from taichi_sph import viewer
from taichi_sph.viewer import (NO_DISPLAY, ColourRange, ViewerState, ViewerUnavailable, available_fields,
                               check_display, colormap, handle_key, next_field, normalise, run_viewer, to_hex,
                               wall_edges)

BACKGROUND_RGB = np.array([(viewer.BACKGROUND >> s) & 0xFF for s in (16, 8, 0)])


@pytest.fixture(scope="module")
def sim2d(shared_simulation):
    """TINY_CASE at t = 0: the build test_render's picture_of() test draws, when it ran first."""
    return shared_simulation("tiny_2d", tiny_2d)["sim"]


@pytest.fixture(scope="module")
def sim3d():
    from taichi_sph import Simulation

    return Simulation.from_dict(box_case_3d(), arch="cpu")


@pytest.fixture(scope="module")
def xvfb():
    """An Xvfb server on a free display number; yields its DISPLAY string.

    -noreset: Xvfb otherwise resets whenever its last client leaves (the viewer's display
    check is such a client), and a GLFW window opened during a reset can fail."""
    exe = shutil.which("Xvfb")
    if exe is None:
        pytest.skip("Xvfb is not installed (apt-get install xvfb): the windowed viewer tests need an X server")
    for num in range(90, 200):
        if os.path.exists(f"/tmp/.X11-unix/X{num}") or os.path.exists(f"/tmp/.X{num}-lock"):
            continue
        proc = subprocess.Popen([exe, f":{num}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp", "-noreset"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and proc.poll() is None and not os.path.exists(f"/tmp/.X11-unix/X{num}"):
            time.sleep(0.05)
        if proc.poll() is None and os.path.exists(f"/tmp/.X11-unix/X{num}"):
            break
        proc.kill()
        proc.wait()
    else:
        pytest.skip("no free X display number in :90..:199 for Xvfb")
    try:
        yield f":{num}"
    finally:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def _image(path) -> np.ndarray:
    """A PNG as (H, W, 3) uint8, row 0 at the top."""
    import taichi as ti

    img = ti.tools.imread(str(path))  # (W, H, C), y up
    return np.ascontiguousarray(np.transpose(img[:, ::-1, :3], (1, 0, 2)))


def _colour_fractions(img) -> tuple[np.ndarray, np.ndarray]:
    """Per pixel: (differs from the background, lies on the viridis map) as boolean (H, W) masks."""
    px = img.reshape(-1, 3).astype(float)
    non_bg = np.abs(px - BACKGROUND_RGB).sum(axis=1) > 30
    ramp = colormap(np.linspace(0, 1, 256)) * 255
    on_map = np.zeros(len(px), dtype=bool)
    sel = np.flatnonzero(non_bg)
    d = np.min(np.linalg.norm(px[sel, None, :] - ramp[None, :, :], axis=2), axis=1)
    on_map[sel] = d < 12
    return non_bg.reshape(img.shape[:2]), on_map.reshape(img.shape[:2])


# --- without a display ----------------------------------------------------------------

def test_no_display_raises_before_any_window(monkeypatch, sim2d):
    monkeypatch.delenv("DISPLAY", raising=False)
    steps = sim2d.steps
    with pytest.raises(ViewerUnavailable) as info:
        run_viewer(sim2d, max_frames=1)
    assert str(info.value) == NO_DISPLAY
    assert str(info.value) == "--gui needs a display (DISPLAY is not set); run without --gui, or under xvfb-run"
    assert isinstance(info.value, RuntimeError)
    assert sim2d.steps == steps  # nothing ran


def test_check_display_cases(tmp_path):
    with pytest.raises(ViewerUnavailable, match="DISPLAY is not set"):
        check_display({}, "linux")
    with pytest.raises(ViewerUnavailable, match=r"cannot connect to the X server of DISPLAY=:4321"):
        check_display({"DISPLAY": ":4321"}, "linux")  # no server there
    check_display({}, "darwin")  # other systems: left to the window system
    check_display({}, "win32")


def test_bad_field_and_options(sim2d):
    with pytest.raises(ValueError, match=r"temperature.*no such field for this case \(fields: speed, pressure, density"):
        run_viewer(sim2d, field="temperature", show_window=False)
    with pytest.raises(ValueError, match="steps_per_frame"):
        run_viewer(sim2d, steps_per_frame=0, show_window=False)


# --- fields, colours, keys --------------------------------------------------------------

def test_field_cycle_and_colour_functions(sim2d):
    fields = available_fields(sim2d)
    assert fields == ["speed", "pressure", "density"]  # no thermal model, free-slip tank
    seen = ["speed"]
    for _ in range(3):
        seen.append(next_field(fields, seen[-1]))
    assert seen == ["speed", "pressure", "density", "speed"]
    assert next_field(fields, "y_plus") == "speed"

    t = normalise([0.0, 5.0, 10.0, 20.0, np.nan], 0.0, 10.0)
    assert t[:4].tolist() == [0.0, 0.5, 1.0, 1.0] and np.isnan(t[4])
    assert normalise([3.0, 3.0], 3.0, 3.0).tolist() == [0.0, 0.0]  # zero-width range
    rgb = colormap(t)
    assert rgb.shape == (5, 3) and np.all((rgb >= 0) & (rgb <= 1))
    assert np.allclose(rgb[0], viewer._VIRIDIS[0]) and np.allclose(rgb[2], viewer._VIRIDIS[-1])
    assert np.allclose(rgb[4], viewer.NAN_RGB)
    assert to_hex(np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 1.0]])).tolist() == [0xFF0000, 0x0080FF]

    rng = ColourRange()  # percentile range of the first frame, then only widening
    lo, hi = rng.update("pressure", np.linspace(0, 100, 101))
    assert (lo, hi) == (1.0, 99.0)
    assert rng.update("pressure", np.linspace(50, 60, 101)) == (1.0, 99.0)
    assert rng.update("pressure", np.linspace(-100, 0, 101))[0] == pytest.approx(-99.0)
    assert rng.update("speed", np.array([2.0, 3.0]))[0] == 0.0  # speed starts at 0
    rng.reset("pressure")
    assert rng.update("pressure", np.array([5.0, 5.0])) == (5.0, 5.0)


def test_field_values_of_a_simulation(sim2d):
    """The viewer reads the registry (taichi_sph.fields), which agrees with the Simulation's read-outs."""
    assert np.array_equal(viewer.field_values(sim2d, "speed"), np.linalg.norm(sim2d.velocities(), axis=1))
    for name in ("speed", "pressure", "density", "y_plus"):
        values = viewer.field_values(sim2d, name)
        assert values.dtype == np.float64 and values.shape == (sim2d.n_particles,)
        np.testing.assert_array_equal(values, sim2d.field_values(name))
    with pytest.raises(ValueError, match=r"field 'temperature': no such field for this case \(fields: speed, pressure, density"):
        viewer.field_values(sim2d, "temperature")


def test_fields_with_thermal_model_and_no_slip_wall():
    from taichi_sph.config import validate

    raw = copy.deepcopy(TINY_CASE)
    raw["thermal"] = {"enabled": True}
    raw["fluid"].update(specific_heat=4180.0, thermal_conductivity=0.6, initial_temperature=300.0)
    raw["walls"][0]["boundary_type"] = "no_slip_laminar"
    fields = available_fields(validate(raw, "<dict>", None))  # a config works as well as a Simulation
    assert fields == ["speed", "pressure", "density", "temperature", "y_plus"]
    assert next_field(fields, "y_plus") == "speed"


def test_keys_change_the_state():
    s = ViewerState(fields=["speed", "pressure", "density"], field="speed")
    handle_key(s, " ")
    assert s.paused
    handle_key(s, "s")
    handle_key(s, "Right")
    assert s.single_steps == 2
    handle_key(s, "f")
    handle_key(s, "F")
    assert s.field == "density"
    handle_key(s, "p")
    assert s.screenshots == 1
    handle_key(s, "x")  # unbound: logged, nothing else
    handle_key(s, "Down")  # 3D: zoom out
    assert s.zoom == pytest.approx(1.2)
    handle_key(s, " ")
    assert not s.paused and not s.stop
    handle_key(s, "s")  # while running: pauses
    assert s.paused and s.single_steps == 2
    handle_key(s, "Escape")
    assert s.stop
    assert s.log == [" ", "s", "Right", "f", "F", "p", "x", "Down", " ", "s", "Escape"]


def test_wall_edges_drop_coplanar_diagonals():
    # the unit square as two triangles: the diagonal goes, the 4 borders stay
    pts = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], dtype=float)
    edges = wall_edges(pts, np.array([[0, 1, 2], [0, 2, 3]]))
    assert sorted(map(tuple, edges)) == [(0, 1), (0, 3), (1, 2), (2, 3)]
    seg = np.array([[0, 1], [1, 2]])
    assert wall_edges(pts[:, :2], seg) is not None and wall_edges(pts[:, :2], seg).tolist() == seg.tolist()


def test_scripted_keys_off_screen(monkeypatch, sim2d, tmp_path):
    """Keys pressed through run_viewer's `keys` hook, drawn off screen (no display needed)."""
    monkeypatch.delenv("DISPLAY", raising=False)
    steps = sim2d.steps
    r = run_viewer(sim2d, steps_per_frame=3, max_frames=5, show_window=False, out_dir=tmp_path, quiet=True,
                   keys={0: [" "], 1: ["s"], 2: ["f"], 3: ["p"], 4: [" "]})
    # frame 0 paused (no step), 1 one step, 2-3 paused, 4 running again (3 steps)
    assert sim2d.steps - steps == 1 + 3
    assert r["field"] == "pressure" and r["stopped"] == "max_frames" and r["frames"] == 5
    assert set(r["ranges"]) == {"speed", "pressure"}
    assert len(r["screenshots"]) == 1 and Path(r["screenshots"][0]).is_file()
    assert Path(r["screenshots"][0]).parent == tmp_path and r["screenshots"][0].endswith("_pressure.png")


# --- windows --------------------------------------------------------------------------------

def test_2d_window_under_xvfb(monkeypatch, sim2d, xvfb, tmp_path):
    monkeypatch.setenv("DISPLAY", xvfb)
    shot = tmp_path / "view.png"
    t0 = sim2d.time
    r = run_viewer(sim2d, steps_per_frame=5, max_frames=4, screenshot=shot, quiet=True)
    assert r["renderer"] == "gui" and r["frames"] == 4 and r["stopped"] in ("max_frames", "end_time")
    assert sim2d.time > t0 and r["screenshots"] == [str(shot)]
    img = _image(shot)
    assert img.shape[:2] == (r["res"][1], r["res"][0])
    non_bg, on_map = _colour_fractions(img)
    h, w = non_bg.shape
    band = viewer.TEXT_BAND_PX
    view = on_map[band:]
    fluid_quarter = on_map[band + (h - band) // 2:, : w // 2]  # the block stands in the tank's lower left
    air_quarter = on_map[band: band + (h - band) // 2, w // 2:]
    frac_fluid, frac_air = fluid_quarter.mean(), air_quarter.mean()
    print(f"2D screenshot {w} x {h}: {non_bg[band:].mean():.1%} of the view differs from the background, "
          f"{view.mean():.1%} in fluid colours; lower-left quarter {frac_fluid:.1%}, upper-right {frac_air:.2%}")
    assert frac_fluid > 0.05
    assert frac_air < 0.001
    assert on_map[:band].any()  # the colour bar


@pytest.mark.validation  # the 3D build and a viewer run: 10 + 3 s (baseline)
def test_3d_projection_in_ti_gui(monkeypatch, sim3d, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    shot = tmp_path / "proj.png"
    r = run_viewer(sim3d, max_frames=2, screenshot=shot, show_window=False, renderer="gui", quiet=True,
                   keys={0: [" "]})  # paused: the 3D tests compile no step kernels (stepping is tested in 2D)
    assert r["renderer"] == "gui-projection"
    img = _image(shot)
    assert img.shape[:2] == (r["res"][1], r["res"][0])
    _, on_map = _colour_fractions(img)
    print(f"3D projection: {on_map.mean():.1%} of the image in fluid colours")
    assert on_map.mean() > 0.02


def _check_ggui_image(shot, what: str) -> None:
    img = _image(shot)
    assert img.shape[:2] == (360, 480)
    scene = img[80:].astype(int)  # below the text panel
    chroma = scene.max(axis=2) - scene.min(axis=2)  # lit spheres are coloured; background and walls grey
    grey = np.abs(scene - BACKGROUND_RGB).sum(axis=2) > 30
    fluid = chroma > 40
    print(f"GGUI ({what}): below the panel {fluid.mean():.1%} of the pixels coloured (the fluid), "
          f"{(grey & ~fluid).mean():.1%} other non-background (walls)")
    assert fluid.mean() > 0.03
    assert (grey & ~fluid).mean() > 0.002  # the box's edges


GGUI_SKIP = "GGUI unavailable here ({}); install a Vulkan driver, e.g. mesa-vulkan-drivers (lavapipe)"


@pytest.mark.validation  # the 3D build and a viewer run: 10 + 3 s (baseline)
def test_3d_ggui_off_screen(monkeypatch, sim3d, tmp_path):
    monkeypatch.delenv("DISPLAY", raising=False)
    shot = tmp_path / "ggui.png"
    try:
        r = run_viewer(sim3d, max_frames=3, screenshot=shot, show_window=False, renderer="ggui", res=(480, 360),
                       quiet=True, keys={0: [" "]})
    except ViewerUnavailable as exc:
        pytest.skip(GGUI_SKIP.format(exc))
    assert r["renderer"] == "ggui" and r["frames"] == 3
    _check_ggui_image(shot, "off screen")


# A fresh process for what GGUI's window may do: when GLFW cannot start it ends the process
# with exit(1) instead of raising, and in a process that already made an off-screen GGUI
# window a reset of the X server (Xvfb resets when its last client leaves) can make it fail.
SCRIPT = """
import copy, json, sys
sys.path.insert(0, {tests!r})
from test_viewer import CASE_3D, box_case_3d
from taichi_sph import Simulation
from taichi_sph.viewer import ViewerUnavailable, run_viewer
sim = Simulation.from_dict(box_case_3d(), arch="cpu")
out = {{}}
if {forced!r}:
    try:
        run_viewer(sim, renderer="ggui", show_window=False, max_frames=1, quiet=True)
        out["forced"] = "opened"
    except ViewerUnavailable as exc:
        out["forced"] = str(exc)
try:
    r = run_viewer(sim, show_window={window!r}, max_frames=3, screenshot={shot!r}, res=(480, 360),
                   renderer={renderer!r}, quiet=True, keys={{0: [" "]}})  # paused: no step kernels to compile
    out.update(renderer=r["renderer"], frames=r["frames"])
except ViewerUnavailable as exc:
    out["unavailable"] = str(exc)
print(json.dumps(out))
"""


def _run_script(tmp_path, env_changes, **kw) -> tuple[dict, str]:
    import json
    import sys

    env = dict(os.environ, ENABLE_TAICHI_HEADER_PRINT="0")
    for k, v in env_changes.items():
        if v is None:
            env.pop(k, None)
        else:
            env[k] = v
    code = SCRIPT.format(tests=str(Path(__file__).parent), **kw)
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1]), proc.stderr


def box_case_3d() -> dict:
    raw = copy.deepcopy(CASE_3D)
    raw["domain"] = {"min": [-0.05, -0.05, -0.05], "max": [0.55, 0.45, 0.45]}
    raw["walls"] = [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.5, 0.4, 0.4]}]
    return raw


@pytest.mark.validation  # a 3D build and viewer run in a subprocess: 18 s (baseline)
def test_3d_ggui_window_under_xvfb(xvfb, tmp_path):
    shot = tmp_path / "ggui_window.png"
    out, _ = _run_script(tmp_path, {"DISPLAY": xvfb}, forced=False, window=True, shot=str(shot), renderer="ggui")
    if "unavailable" in out:
        pytest.skip(GGUI_SKIP.format(out["unavailable"]))
    assert out == {"renderer": "ggui", "frames": 3}
    _check_ggui_image(shot, "window")


def test_3d_without_vulkan_falls_back_to_a_projection(tmp_path):
    """No Vulkan driver (VK_ICD_FILENAMES pointing nowhere, in a fresh process): a note and ti.GUI."""
    shot = tmp_path / "fallback.png"
    out, err = _run_script(tmp_path, {"VK_ICD_FILENAMES": str(tmp_path / "no_driver.json"), "DISPLAY": None},
                           forced=True, window=False, shot=str(shot), renderer="auto")
    assert out["forced"].startswith("--gui: the 3D view (Taichi GGUI) cannot start: ")
    assert out["renderer"] == "gui-projection"
    assert "taichi-sph: note: the 3D view needs Taichi's GGUI on Vulkan" in err
    assert "showing a side projection (x against z) in ti.GUI instead" in err
    assert shot.is_file()


def test_run_to_the_end_then_wait_for_the_window_to_close(monkeypatch, sim2d, tmp_path):
    """(Last in the file: it leaves sim2d at its end time.)  Stepping stops at end_time, the window
    stays until closed (Escape at frame 3 here); `screenshot` without max_frames: the first frame after."""
    monkeypatch.delenv("DISPLAY", raising=False)
    end = sim2d.config.case.end_time
    shot = tmp_path / "end.png"
    r = run_viewer(sim2d, steps_per_frame=10000, screenshot=shot, show_window=False, quiet=True,
                   keys={3: ["Escape"]})
    assert r["stopped"] == "end_time" and r["message"] == f"reached the end time {end:g} s"
    assert sim2d.time == pytest.approx(end, rel=1e-9) and r["frames"] == 3
    assert r["screenshots"] == [str(shot)] and shot.is_file()


# --- open boundaries ----------------------------------------------------------------------

OPEN_2D = {  # a drop in a box with an inlet on the left and an outlet on the right
    "case": {"name": "open_view", "dimension": 2, "end_time": 0.1, "output_interval": 0.05},
    "domain": {"min": [-0.05, -0.05], "max": [0.45, 0.35]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0]},
    "method": {"element_size": 0.01},
    "fluid_blocks": [{"min": [0.15, 0.1], "max": [0.25, 0.2]}],
    "inlets": [{"name": "in", "shape": "segment", "points": [[0.0, 0.0], [0.0, 0.3]], "normal": [1.0, 0.0],
                "velocity": 0.1}],
    "outlets": [{"name": "out", "shape": "segment", "points": [[0.4, 0.0], [0.4, 0.3]], "normal": [-1.0, 0.0]}],
}


def test_opening_segments_drawn_in_the_2d_view(tmp_path):
    from taichi_sph import Simulation

    sim = Simulation.from_dict(copy.deepcopy(OPEN_2D), arch="cpu")
    segs = viewer.opening_segments(sim)
    assert set(segs) == {"inlet", "outlet"}
    assert np.allclose(np.sort(segs["inlet"][0, :, 1]), [0.0, 0.3]) and np.allclose(segs["inlet"][0, :, 0], 0.0)
    assert np.allclose(segs["outlet"][0, :, 0], 0.4)
    assert viewer.opening_segments(type("NoOpenings", (), {"patches": []})()) == {}
    shot = tmp_path / "open.png"
    r = run_viewer(sim, max_frames=1, screenshot=shot, show_window=False, renderer="gui", quiet=True,
                   keys={0: [" "]})  # paused: no step kernel to compile
    img = _image(shot).reshape(-1, 3).astype(float)
    for kind, rgb in viewer.OPENING_COLORS.items():  # each edge: a line of a few pixels wide and ~200 long
        near = np.linalg.norm(img - 255 * np.asarray(rgb), axis=1) < 40
        assert near.sum() > 200, (kind, near.sum(), r["res"])


OPEN_3D = {  # a drop in a box, a disc inlet below it and a square outlet above
    "case": {"name": "open_view3", "dimension": 3, "end_time": 0.1, "output_interval": 0.05},
    "domain": {"min": [-0.2, -0.2, -0.1], "max": [0.2, 0.2, 0.4]},
    "fluid": {"density": 1000.0, "viscosity": 1e-3, "sound_speed": 10.0, "gravity": [0.0, 0.0, 0.0]},
    "method": {"element_size": 0.02},
    "fluid_blocks": [{"min": [-0.04, -0.04, 0.12], "max": [0.04, 0.04, 0.2]}],
    "inlets": [{"name": "in", "shape": "disc", "center": [0.0, 0.0, 0.0], "radius": 0.12,
                "normal": [0.0, 0.0, 1.0], "velocity": 0.1}],
    "outlets": [{"name": "out", "shape": "rectangle", "center": [0.0, 0.0, 0.3], "size": [0.24, 0.24],
                 "up": [1.0, 0.0, 0.0], "normal": [0.0, 0.0, -1.0]}],
}


@pytest.mark.validation  # a 3D build: ~10 s
def test_opening_edges_in_the_3d_ggui_view(monkeypatch, tmp_path):
    from taichi_sph import Simulation

    monkeypatch.delenv("DISPLAY", raising=False)
    sim = Simulation.from_dict(copy.deepcopy(OPEN_3D), arch="cpu")
    shot = tmp_path / "open3.png"
    try:
        run_viewer(sim, max_frames=2, screenshot=shot, show_window=False, renderer="ggui", res=(480, 360),
                   quiet=True, keys={0: [" "]})
    except ViewerUnavailable as exc:
        pytest.skip(GGUI_SKIP.format(exc))
    img = _image(shot).reshape(-1, 3).astype(float)
    for kind, rgb in viewer.OPENING_COLORS.items():  # lit lines: near their colour
        near = np.linalg.norm(img - 255 * np.asarray(rgb), axis=1) < 60
        assert near.sum() > 30, (kind, near.sum())
