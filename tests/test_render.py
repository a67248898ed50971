"""Offscreen rendering of finished runs (taichi_sph.render): videos, GIFs, PNGs, stills, walls.

Two tiny runs are shared by the whole module: a 2D dam break (TINY_CASE for 0.1 s, 11
frames, a small box obstacle translating upwards at 1 m/s, wall loads on) and a 3D tank
(CASE_3D in a box wall, 2 frames).  The 3D run is computed in a subprocess while the 2D
one runs here, so the two Taichi compilations overlap.
"""

import copy
import csv
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import imageio.v3 as iio
import numpy as np
import pytest

from conftest import CASE_3D, TINY_CASE, tiny_2d

from taichi_sph import render
from taichi_sph.render import RenderError, RenderWarning, colour_range, picture, render_run

REPO = Path(__file__).resolve().parents[1]
SMALL = (320, 240)
N_FRAMES = 11
OBSTACLE_SPEED = 1.0  # m/s, upwards
BG = np.array(render.BACKGROUND)

DAM = copy.deepcopy(TINY_CASE)
DAM["case"].update(name="tiny_dam", end_time=0.1, output_interval=0.01)
DAM["output"] = {"wall_loads": True}
DAM["walls"].append({"name": "block", "shape": "box", "min": [0.25, 0.1], "max": [0.3, 0.15],
                     "fluid_side": "outside", "motion": {"type": "translation", "velocity": [0.0, OBSTACLE_SPEED]}})

TANK_3D = copy.deepcopy(CASE_3D)
TANK_3D["case"].update(name="tank_3d", end_time=0.05, output_interval=0.05)
TANK_3D["walls"] = [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]}]

RUN_SCRIPT = """
import json, sys
from taichi_sph import Simulation
from taichi_sph.runner import run_case
run_case(Simulation.from_dict(json.loads(sys.argv[1]), arch="cpu"), sys.argv[2])
"""


def _no_display_env() -> dict:
    """This environment without a display, importing taichi_sph from this checkout."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["ENABLE_TAICHI_HEADER_PRINT"] = "0"
    env["PYTHONPATH"] = os.pathsep.join([str(REPO)] + [p for p in [env.get("PYTHONPATH")] if p])
    return env


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """(2D dam break run dir, 3D tank run dir)."""
    from taichi_sph import Simulation
    from taichi_sph.runner import run_case

    root = tmp_path_factory.mktemp("render_runs")
    dir3 = root / "tank_3d"
    proc = subprocess.Popen([sys.executable, "-c", RUN_SCRIPT, json.dumps(TANK_3D), str(dir3)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=_no_display_env(), text=True)
    try:
        dir2 = root / "dam"
        run_case(Simulation.from_dict(DAM, arch="cpu"), dir2)
    finally:
        log, _ = proc.communicate(timeout=300)
    assert proc.returncode == 0, log
    return dir2, dir3


@pytest.fixture(scope="module")
def dam(runs):
    return runs[0]


@pytest.fixture(scope="module")
def tank3d(runs):
    return runs[1]


@pytest.fixture(scope="module")
def pngs(dam, tmp_path_factory):
    """The dam break as a PNG sequence (a directory given without a suffix), SMALL."""
    out = tmp_path_factory.mktemp("pngs") / "seq"
    assert render_run(dam, out=out, size=SMALL) == out
    return out


def _scene_part(img):
    """The part of a picture that holds the scene (left 84 %, below the caption)."""
    h, w = img.shape[:2]
    return img[round(0.08 * h):, : round(0.84 * w)]


def _not_background(img) -> float:
    return float(np.mean(np.any(img.astype(int) != BG, axis=-1)))


def _chromatic(img):
    """Mask of coloured pixels: the elements (viridis) and coloured walls; background, grey
    walls, NaN grey and black text are achromatic."""
    a = img.astype(int)
    return (a.max(axis=-1) - a.min(axis=-1)) > 30


def _grey(img, level, tol=12):
    a = img.astype(int)
    return (np.abs(a - level).max(axis=-1) <= tol)


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_mp4_has_every_frame_at_the_requested_size_without_display(dam, tmp_path, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    calls = []
    out = render_run(dam, out=tmp_path / "dam.mp4", size=SMALL, progress=lambda d, n: calls.append((d, n)))
    assert out == tmp_path / "dam.mp4" and out.is_file()
    assert not (tmp_path / "dam.part.mp4").exists()
    video = iio.imread(out, plugin="FFMPEG", index=None)
    assert video.shape == (N_FRAMES, SMALL[1], SMALL[0], 3)
    assert calls == [(i, N_FRAMES) for i in range(1, N_FRAMES + 1)]
    assert iio.immeta(out, plugin="FFMPEG")["fps"] == pytest.approx(30.0)  # 100 fps real time, clamped
    for img in (video[0], video[-1]):
        assert _not_background(_scene_part(img)) > 0.03  # measured 0.10 in the PNGs


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_gif_has_every_frame(dam, tmp_path):
    out = render_run(dam, out=tmp_path / "dam.gif", size=SMALL, fps=10)
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (N_FRAMES, SMALL[1], SMALL[0])
    assert iio.immeta(out)["duration"] == 100  # ms, 10 fps


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_png_sequence_is_not_blank_and_the_fluid_changes_colour(pngs):
    files = sorted(pngs.glob("frame_*.png"))
    assert [f.name for f in files] == [f"frame_{i:06d}.png" for i in range(N_FRAMES)]
    first, last = (iio.imread(f)[..., :3] for f in (files[0], files[-1]))
    assert first.shape == last.shape == (SMALL[1], SMALL[0], 3)
    for img in (first, last):
        part = _scene_part(img)
        assert _not_background(part) > 0.05  # measured 0.105 (first), 0.103 (last)
        assert _chromatic(part).mean() > 0.02  # elements: measured 0.059, 0.056
    # at rest every element is at the bottom of viridis (dark purple); collapsing they speed up
    c0 = first[_chromatic(first)].mean(axis=0)
    c1 = last[_chromatic(last)].mean(axis=0)
    assert np.linalg.norm(c1 - c0) > 60  # measured 119: mean RGB (64, 27, 79) -> (76, 144, 96)
    assert c1[1] - c0[1] > 50  # greener


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_still_of_the_last_frame(dam, pngs, tmp_path):
    out = render_run(dam, out=tmp_path / "still.png", frame=-1)
    img = iio.imread(out)
    assert img.shape[:2] == (720, 1280)
    small = iio.imread(render_run(dam, out=tmp_path / "s.png", frame=-1, size=SMALL))
    last = iio.imread(pngs / f"frame_{N_FRAMES - 1:06d}.png")
    assert np.abs(small.astype(int) - last).mean() < 1.0  # the same picture (measured: identical)
    one = render_run(dam, out=tmp_path / "only", frame=0, size=SMALL)  # one PNG into a directory
    assert [f.name for f in one.iterdir()] == ["frame_000000.png"]


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_colour_range_is_fixed_over_the_animation(dam, tmp_path, monkeypatch):
    import pyvista as pv

    speeds = np.concatenate([np.linalg.norm(pv.read(f)["velocity"], axis=1)
                             for f in sorted((dam / "frames").glob("frame_*.vtp"))])
    lo, hi = colour_range(dam, "speed")
    assert (lo, hi) == pytest.approx(tuple(np.percentile(speeds, [1, 99])))
    assert lo == pytest.approx(0.0, abs=1e-6) and hi > 0.5  # measured (0, 1.09) m/s

    seen = []
    draw = render._Scene.draw

    def spy(self, cloud, walls=None, time=None):
        img = draw(self, cloud, walls, time)
        seen.append(tuple(self.cloud_actor.mapper.GetScalarRange()))
        return img

    monkeypatch.setattr(render._Scene, "draw", spy)
    render_run(dam, out=tmp_path / "a", size=SMALL)
    assert len(seen) == N_FRAMES and all(s == pytest.approx((lo, hi)) for s in seen)
    seen.clear()
    render_run(dam, out=tmp_path / "b", size=SMALL, clim=(0.0, 2.0))
    assert len(seen) == N_FRAMES and all(s == (0.0, 2.0) for s in seen)
    assert colour_range(dam, "pressure", clim="-10,500") == (-10.0, 500.0)


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_moving_wall_is_drawn_at_its_pose(dam, pngs):
    rows = list(csv.DictReader(open(dam / "wall_poses.csv")))
    assert len(rows) == N_FRAMES
    rise = float(rows[-1]["block.y"]) - float(rows[0]["block.y"])  # m
    assert rise == pytest.approx(OBSTACLE_SPEED * 0.1, rel=1e-3)
    first, last = (iio.imread(pngs / f"frame_{i:06d}.png")[..., :3] for i in (0, N_FRAMES - 1))
    tank_level, block_level = (round(255 * c[0]) for c in (render.WALL_COLOR_2D[True], render.WALL_COLOR_2D[False]))
    tank_rows = np.nonzero(_grey(_scene_part(first), tank_level).any(axis=1))[0]
    px_per_m = (tank_rows.max() - tank_rows.min()) / 0.4  # the tank is 0.4 m tall
    ys = []
    for img in (first, last):
        mask = _grey(_scene_part(img), block_level, tol=8)
        assert mask.sum() > 20
        ys.append(np.nonzero(mask)[0].mean())
    shift = ys[0] - ys[1]  # image rows grow downwards
    assert shift == pytest.approx(rise * px_per_m, rel=0.15)  # measured 41.0 px, 42.75 expected


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_walls_coloured_by_their_pressure(dam, tank3d, tmp_path):
    plain = iio.imread(render_run(dam, out=tmp_path / "plain.png", size=SMALL))
    loads = iio.imread(render_run(dam, out=tmp_path / "loads.png", size=SMALL, walls_field="pressure"))
    level = round(255 * render.WALL_COLOR_2D[True][0])
    grey_plain, grey_loads = _grey(plain, level).sum(), _grey(loads, level).sum()
    assert grey_loads < 0.2 * grey_plain  # the dark grey tank outline is coloured now: 1764 -> 115 px
    assert _chromatic(_scene_part(loads)).sum() > _chromatic(_scene_part(plain)).sum() + 1000  # 3341 -> 6976
    lo, hi = render.walls_colour_range(dam, "pressure")
    assert hi > 100.0 and lo >= 0.0  # Pa: the column pushes on the floor, measured (0, 409)
    with pytest.raises(RenderError, match=r"^--walls-field pressure: .* has no wall loads \(walls.pvd\)"):
        render_run(tank3d, out=tmp_path / "x.png", walls_field="pressure")


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_bad_arguments_raise_render_error(dam, tmp_path):
    with pytest.raises(RenderError) as exc:
        render_run(dam, field="temperature", out=tmp_path / "x.mp4")
    assert str(exc.value) == (f"--field temperature: no such field in the frames of {dam} "
                              f"(fields: speed, pressure, density, velocity, id)")
    with pytest.raises(RenderError) as exc:
        render_run(dam, field="presure", out=tmp_path / "x.mp4")
    assert "; did you mean 'pressure'? (fields: speed, pressure, density, velocity, id)" in str(exc.value)
    (tmp_path / "empty").mkdir()
    with pytest.raises(RenderError) as exc:
        render_run(tmp_path / "empty")
    assert str(exc.value) == f"{tmp_path / 'empty'}: no frames (particles.pvd) here: run a case first"
    cases = [
        (dict(out=tmp_path / "x.avi"), r"^--out .*x\.avi: expected a \.mp4, \.gif or \.png file or a directory"),
        (dict(out=tmp_path / "x.png", frame=11), r"^--frame 11: .* has 11 frames \(0\.\.10, or -11\.\.-1"),
        (dict(out=tmp_path / "x.png", frame=-12), r"^--frame -12: .* has 11 frames"),
        (dict(out=tmp_path / "x.mp4", frame=0), r"^--frame 0: a single frame goes to a \.png file"),
        (dict(size=(0, 100)), r"^--size"),
        (dict(size="big"), r"^--size 'big': expected WIDTHxHEIGHT"),
        (dict(clim=(2.0, 1.0)), r"^--clim"),
        (dict(clim="a,b"), r"^--clim"),
        (dict(camera="xz"), r"^--camera xz: a 2D run is seen from \+z only"),
        (dict(camera="up"), r"^--camera 'up': expected one of xy, xz, yz, iso"),
        (dict(fps=0), r"^--fps"),
    ]
    for kwargs, pattern in cases:
        with pytest.raises(RenderError, match=pattern):
            render_run(dam, **kwargs)
    assert issubclass(RenderError, ValueError)
    assert not list(tmp_path.glob("x.*"))


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_3d_still_and_odd_size_video(tank3d, tmp_path):
    img = iio.imread(render_run(tank3d, out=tmp_path / "iso.png", size=SMALL))
    part = _scene_part(img)
    assert _not_background(part) > 0.2  # the translucent tank: measured 0.44
    assert _chromatic(part).mean() > 0.004  # the elements inside: measured 0.017
    side = iio.imread(render_run(tank3d, out=tmp_path / "xz.png", size=SMALL, camera="xz"))
    assert _chromatic(_scene_part(side)).mean() > 0.004  # measured 0.033
    with pytest.warns(RenderWarning, match=r"--size 161x121: rounded up to 162x122"):
        out = render_run(tank3d, out=tmp_path / "odd.mp4", size="161x121")
    assert iio.imread(out, plugin="FFMPEG", index=None).shape == (2, 122, 162, 3)


@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_renders_in_a_process_without_display(dam, tmp_path):
    out = tmp_path / "sub.png"
    code = textwrap.dedent(f"""
        from taichi_sph.render import render_run
        render_run({str(dam)!r}, field="pressure", out={str(out)!r}, frame=5, size=(160, 120))
    """)
    res = subprocess.run([sys.executable, "-c", code], env=_no_display_env(), capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert "bad X server" not in res.stderr
    assert iio.imread(out).shape[:2] == (120, 160)


def test_picture_of_arrays():
    pts = np.array([[x, y] for x in np.arange(0.01, 0.1, 0.02) for y in np.arange(0.01, 0.2, 0.02)])
    tank = (np.array([[0, 0], [0.4, 0], [0.4, 0.4], [0, 0.4]]), np.array([[0, 1], [1, 2], [2, 3], [3, 0]]), True)
    kw = dict(dimension=2, element_size=0.02, domain=([-0.05, -0.05], [0.45, 0.45]), walls=[tank], size=SMALL)
    img = picture(pts, pts[:, 1], label="y [m]", title="live", time=0.25, **kw)
    assert img.shape == (SMALL[1], SMALL[0], 3) and img.dtype == np.uint8
    assert _chromatic(_scene_part(img)).mean() > 0.02
    plain = picture(pts, None, **kw)  # one colour, no bar
    assert _not_background(_scene_part(plain)) > 0.05
    values = pts[:, 1].copy()
    values[:10] = np.nan  # drawn grey
    assert picture(pts, values, **kw).shape == img.shape


# --- the command line and the live picture -------------------------------------------------------

@pytest.mark.validation  # renders the module's two runs: 62 s to run them (baseline)
def test_render_command(dam, tmp_path, capsys):
    """`taichi-sph render` writes the file it prints; a field the frames lack, or a folder
    without frames, is bad input: exit 2 and one line naming the argument."""
    from taichi_sph import cli

    out = tmp_path / "a.gif"
    assert cli.main(["render", str(dam), "--out", str(out), "--size", "160x120", "--quiet"]) == 0
    assert iio.improps(out, index=None).shape[:3] == (N_FRAMES, 120, 160)
    assert cli.main(["render", str(dam), "--field", "temperature", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "--field temperature: no such field in the frames of" in err and "\n" not in err.strip() and "Traceback" not in err
    assert cli.main(["render", str(tmp_path), "--quiet"]) == 2
    assert "no frames (particles.pvd) here" in capsys.readouterr().err


@pytest.mark.validation  # a run and its animation: 11 s (baseline)
def test_run_with_render(tmp_path):
    """`taichi-sph run CASE --render` renders the animation when the run ends: OUT/animation.mp4
    with one picture per frame."""
    from conftest import write_case
    from taichi_sph import cli

    case = write_case(tmp_path / "tiny.toml", TINY_CASE)
    out = tmp_path / "run"
    assert cli.main(["run", case, "--out", str(out), "--render", "--quiet"]) == 0
    frames = len(list((out / "frames").glob("frame_*.vtp")))
    assert iio.imread(out / "animation.mp4", plugin="FFMPEG", index=None).shape[0] == frames == 3


def test_picture_of_is_a_picture_of_the_live_state(shared_simulation):
    """render.picture_of(sim): the current state as an (H, W, 3) uint8 picture, not blank, the
    walls at their pose; a field the simulation lacks is a ValueError."""
    sim = shared_simulation("tiny_2d", tiny_2d)["sim"]  # TINY_CASE at t = 0 (reset when stepped)
    img = render.picture_of(sim, size=(320, 240))
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    assert _not_background(img) > 0.03 and _chromatic(_scene_part(img)).mean() > 0.005
    with pytest.raises(ValueError, match="temperature"):
        render.picture_of(sim, "temperature")


def test_a_still_at_a_time_picks_the_nearest_frame():
    from taichi_sph.render import _frame_at

    run = SimpleNamespace(dir=Path("runs/x"), frames=[(0.1 * k, f"f{k}.vtp") for k in range(11)])
    assert _frame_at(0.5, run) == 5
    with pytest.warns(RenderWarning, match=r"--time 0.47: the nearest frame is frame 5 at t = 0.5 s"):
        assert _frame_at(0.47, run) == 5
    assert _frame_at(1.04, run) == 10  # within half a spacing of the last
    for bad, text in [(1.2, "has frames from t = 0 to 1 s"), ("soon", "expected a simulated time in seconds")]:
        with pytest.raises(RenderError, match=text):
            _frame_at(bad, run)
