"""Validation of the new wall shapes and keys (sphere, cylinder, mesh, motion, cut_interactions),
of fluid blocks filling a wall (``inside_wall``) and of ``[output] wall_loads``.

Pure validation through taichi_sph.config.validate / load: no simulation, no Taichi kernels.
Every refusal is a one-line CaseError that starts with the source, names the key and says what
is expected.
"""

import copy
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from conftest import CASE_3D as CASE_3D_NO_WALLS
from conftest import TINY_CASE, write_case
from taichi_sph.config import CaseError, load, validate
from taichi_sph.schema import MOTION, SECTION_BY_NAME, markdown

SRC = "walls_case.toml"  # the source every message must start with
BOUNDARIES = Path(__file__).resolve().parent.parent / "boundaries"
CUBE = BOUNDARIES / "obstacle.stl"  # closed cube, edge 0.1 m, centred at the origin

CASE_3D = {**CASE_3D_NO_WALLS, "walls": [{"name": "tank", "shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 1.0]}]}


def _with_wall(base, wall, **block):
    """A copy of `base` with `wall` appended; `block` replaces the first fluid block when given."""
    raw = copy.deepcopy(base)
    raw["walls"].append(copy.deepcopy(wall))
    if block:
        raw["fluid_blocks"] = [block]
    return raw


def _error(raw, *needles, base_dir=None) -> str:
    """The CaseError message of `raw`; checks it is one line, starts with the source and holds
    every needle (a regular expression)."""
    with pytest.raises(CaseError) as exc:
        validate(raw, SRC, base_dir)
    msg = str(exc.value)
    assert "\n" not in msg, msg
    assert msg.startswith(SRC + ": "), msg
    for n in needles:
        assert re.search(n, msg), f"{n!r} not in {msg!r}"
    return msg


def _last_wall(cfg):
    return cfg.walls[-1]


# --- sphere and cylinder ----------------------------------------------------------------------------
SPHERE_2D = {"name": "ball", "shape": "sphere", "center": [0.2, 0.3], "radius": 0.05}
SPHERE_3D = {"name": "ball", "shape": "sphere", "center": [0.5, 0.5, 0.5], "radius": 0.1}
CYLINDER = {"name": "pipe", "shape": "cylinder", "center": [0.5, 0.5, 0.5], "radius": 0.1,
            "axis": [0.0, 0.0, 2.0], "length": 0.4}


@pytest.mark.parametrize("base, wall", [(TINY_CASE, SPHERE_2D), (CASE_3D, SPHERE_3D)], ids=["2d", "3d"])
def test_sphere_is_accepted_with_fluid_outside_by_default(base, wall):
    w = _last_wall(validate(_with_wall(base, wall), SRC))
    assert w.shape == "sphere"
    assert w.center == tuple(float(c) for c in wall["center"])
    assert w.radius == wall["radius"]
    assert w.fluid_side == "outside"  # an obstacle unless told otherwise
    assert w.motion is None and w.cut_interactions is False


def test_sphere_inside_is_kept():
    w = _last_wall(validate(_with_wall(CASE_3D, {**SPHERE_3D, "fluid_side": "inside"}), SRC))
    assert w.fluid_side == "inside"


def test_cylinder_in_3d_is_accepted():
    w = _last_wall(validate(_with_wall(CASE_3D, CYLINDER), SRC))
    assert (w.shape, w.radius, w.length, w.fluid_side) == ("cylinder", 0.1, 0.4, "outside")
    assert w.axis == (0.0, 0.0, 2.0)  # any length > 0: stored as given


def test_cylinder_in_2d_is_refused_and_suggests_a_sphere():
    wall = {"name": "pipe", "shape": "cylinder", "center": [0.2, 0.2], "radius": 0.05,
            "axis": [0.0, 0.0, 1.0], "length": 0.1}
    _error(_with_wall(TINY_CASE, wall), r"\('pipe'\) shape", "expected", "3D", "'sphere'")


def test_cylinder_with_zero_axis_is_refused():
    _error(_with_wall(CASE_3D, {**CYLINDER, "axis": [0.0, 0.0, 0.0]}), r"\('pipe'\) axis",
           "expected a non-zero direction")


def test_cylinder_axis_needs_three_numbers():
    _error(_with_wall(CASE_3D, {**CYLINDER, "axis": [0.0, 1.0]}), r"\('pipe'\) axis", "expected a list of 3 numbers")


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_closed_primitive_with_fluid_on_both_sides_is_refused(shape):
    wall = {**(SPHERE_3D if shape == "sphere" else CYLINDER), "fluid_side": "both"}
    _error(_with_wall(CASE_3D, wall), r"fluid_side", "expected 'inside' or 'outside'", "closed surface", "'both'")


@pytest.mark.parametrize("key, value", [("radius", 0.0), ("radius", -0.1), ("length", 0.0)])
def test_primitive_sizes_must_be_positive(key, value):
    _error(_with_wall(CASE_3D, {**CYLINDER, key: value}), rf"\('pipe'\) {key}", r"expected a number > 0 \[m\]")


def test_sphere_needs_its_radius():
    wall = {k: v for k, v in SPHERE_3D.items() if k != "radius"}
    _error(_with_wall(CASE_3D, wall), r"\('ball'\) radius", "expected this key to be set")


@pytest.mark.parametrize("key, value", [("radius", 0.1), ("center", [0.1, 0.1]), ("file", "x.stl"),
                                        ("scale", 2.0), ("axis", [0.0, 0.0, 1.0])])
def test_a_key_of_another_shape_is_refused(key, value):
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"][0][key] = value  # on the box tank
    _error(raw, rf"\('tank'\) {key}", "expected a key that applies to shape 'box'")


def test_a_box_key_on_a_sphere_is_refused():
    _error(_with_wall(TINY_CASE, {**SPHERE_2D, "min": [0.0, 0.0]}), r"\('ball'\) min",
           "applies to shape 'sphere'", r"this one is for box")


# --- mesh ---------------------------------------------------------------------------------------------
@pytest.fixture
def case_dir(tmp_path):
    """A case folder with the cube under meshes/ (so the path is relative to the case, not the cwd)."""
    d = tmp_path / "case"
    (d / "meshes").mkdir(parents=True)
    shutil.copy(CUBE, d / "meshes" / "cube.stl")
    return d


MESH = {"name": "cube", "shape": "mesh", "file": "meshes/cube.stl"}


@pytest.mark.parametrize("base", [TINY_CASE, CASE_3D], ids=["2d", "3d"])
def test_mesh_file_is_resolved_against_the_case_folder(case_dir, tmp_path, monkeypatch, base):
    monkeypatch.chdir(tmp_path)  # the cwd holds no meshes/ folder
    path = write_case(case_dir / "case.toml", _with_wall(base, MESH))
    w = _last_wall(load(path))
    assert Path(w.file).is_absolute() and Path(w.file).is_file()
    assert Path(w.file) == (case_dir / "meshes" / "cube.stl").resolve()
    # the defaults of the transform: no rotation, no translation, scale 1; side decided at build
    assert w.rotate == (0.0, 0.0, 0.0) and w.translate == (0.0, 0.0, 0.0) and w.scale == 1.0
    assert w.fluid_side is None
    # the same through validate with base_dir
    w2 = _last_wall(validate(_with_wall(base, MESH), SRC, case_dir))
    assert w2.file == w.file


def test_mesh_transform_keys_are_kept(case_dir):
    wall = {**MESH, "scale": 0.001, "rotate": [90, 0, 45.5], "translate": [0.1, 0.2, 0.0]}
    w = _last_wall(validate(_with_wall(TINY_CASE, wall), SRC, case_dir))
    assert w.scale == 0.001 and w.rotate == (90.0, 0.0, 45.5) and w.translate == (0.1, 0.2, 0.0)


def test_mesh_absolute_path_is_kept(tmp_path):
    w = _last_wall(validate(_with_wall(CASE_3D, {**MESH, "file": str(CUBE)}), SRC, tmp_path))
    assert w.file == str(CUBE.resolve())


def test_missing_mesh_file_is_refused_naming_file(case_dir):
    msg = _error(_with_wall(TINY_CASE, {**MESH, "file": "meshes/nope.stl"}), r"\('cube'\) file",
                 "expected an existing mesh file", "relative to the case file's folder", base_dir=case_dir)
    assert str(case_dir) in msg and "nope.stl" in msg


def test_mesh_without_file_is_refused_naming_file():
    _error(_with_wall(TINY_CASE, {"name": "cube", "shape": "mesh"}), r"\('cube'\) file", "expected this key to be set")


@pytest.mark.parametrize("value", ["", "   ", 3, ["a.stl"]])
def test_mesh_file_must_be_a_path_string(case_dir, value):
    _error(_with_wall(TINY_CASE, {**MESH, "file": value}), r"\('cube'\) file", "expected a file path",
           base_dir=case_dir)


@pytest.mark.parametrize("base", [TINY_CASE, CASE_3D], ids=["2d", "3d"])
@pytest.mark.parametrize("key, unit", [("rotate", "deg"), ("translate", "m")])
@pytest.mark.parametrize("value", [[0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, "x", 0.0], 1.0])
def test_mesh_rotate_and_translate_need_three_numbers_even_in_2d(case_dir, base, key, unit, value):
    _error(_with_wall(base, {**MESH, key: value}), rf"\('cube'\) {key}", rf"expected a list of 3 numbers \[{unit}\]",
           base_dir=case_dir)


@pytest.mark.parametrize("value", [0.0, -1.0, "big", True])
def test_mesh_scale_must_be_positive(case_dir, value):
    _error(_with_wall(TINY_CASE, {**MESH, "scale": value}), r"\('cube'\) scale", "expected a number",
           base_dir=case_dir)


def test_mesh_fluid_side_both_is_accepted(case_dir):
    w = _last_wall(validate(_with_wall(CASE_3D, {**MESH, "fluid_side": "both"}), SRC, case_dir))
    assert w.fluid_side == "both"


# --- cut_interactions ---------------------------------------------------------------------------------
def test_cut_interactions_is_a_bool():
    raw = copy.deepcopy(TINY_CASE)
    raw["walls"][0]["cut_interactions"] = True
    assert validate(raw, SRC).walls[0].cut_interactions is True
    raw["walls"][0]["cut_interactions"] = "yes"
    _error(raw, r"\('tank'\) cut_interactions", "expected true or false")


# --- motion -------------------------------------------------------------------------------------------
ROTATION = {"type": "rotation", "center": [0.2, 0.2], "angular_velocity": 2.0}


def _with_motion(motion, base=TINY_CASE):
    raw = copy.deepcopy(base)
    raw["walls"][0]["motion"] = copy.deepcopy(motion)
    return raw


def test_rotation_table_gives_a_motion_with_a_pose():
    m = validate(_with_motion(ROTATION), SRC).walls[0].motion
    assert m is not None and m.type == "rotation"
    rot, trans = m.pose(0.25)  # 0.5 rad counter-clockwise about (0.2, 0.2)
    c, s = np.cos(0.5), np.sin(0.5)
    np.testing.assert_allclose(rot, [[c, -s], [s, c]], atol=1e-12)
    np.testing.assert_allclose(rot @ [0.2, 0.2] + trans, [0.2, 0.2], atol=1e-12)  # the centre stays put
    rot0, trans0 = m.pose(0.0)
    np.testing.assert_allclose(rot0, np.eye(2), atol=1e-15)
    np.testing.assert_allclose(trans0, 0.0, atol=1e-15)


def test_3d_translation_motion():
    m = validate(_with_motion({"type": "translation", "velocity": [0.0, 0.1, 0.0]}, CASE_3D), SRC).walls[0].motion
    rot, trans = m.pose(2.0)
    np.testing.assert_allclose(rot, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(trans, [0.0, 0.2, 0.0], atol=1e-12)


@pytest.mark.parametrize("motion, needles", [
    ({**ROTATION, "speed": 1.0}, [r"motion\.speed", "unknown key for type 'rotation'", "known keys"]),
    ({"type": "spin", "center": [0.2, 0.2]}, [r"motion\.type", "expected one of 'translation', 'rotation'", "'spin'"]),
    ({"center": [0.2, 0.2], "angular_velocity": 1.0}, [r"motion\.type", "missing"]),
    ({"type": "rotation", "angular_velocity": 1.0}, [r"motion\.center", "required for type 'rotation'"]),
    ({**ROTATION, "angular_velocity": "fast"}, [r"motion\.angular_velocity", r"expected a number \[rad/s\]", "'fast'"]),
    ({**ROTATION, "center": [0.2, 0.2, 0.0]}, [r"motion\.center", r"expected a list of 2 numbers \[m\]"]),
    ({"type": "translation", "velocity": "up"}, [r"motion\.velocity", r"expected a list of 2 numbers \[m/s\]"]),
    ({"type": "oscillation", "amplitude": -0.1, "frequency": 1.0, "direction": [1.0, 0.0]},
     [r"motion\.amplitude", r"expected a number > 0 \[m\]"]),
    ({**ROTATION, "start_time": -1.0}, [r"motion\.start_time", r"expected a number >= 0 \[s\]"]),
    ({"type": "table", "file": "no_such.csv"}, [r"motion\.file", "expected an existing CSV file"]),
], ids=["unknown-key", "unknown-type", "no-type", "missing-center", "bad-omega", "center-3d-in-2d",
        "bad-velocity", "negative-amplitude", "negative-start", "missing-table"])
def test_bad_motion_is_refused_naming_the_motion_key(motion, needles):
    msg = _error(_with_motion(motion), r"\[\[walls\]\] .*'tank'.* motion", *needles)
    assert msg.count("motion") >= 1


def test_motion_that_is_not_a_table_is_refused():
    _error(_with_motion(3.0), r"\('tank'\) motion", r"expected a \[walls\.motion\] table", "got 3.0")


def test_motion_table_file_is_relative_to_the_case_folder(tmp_path, monkeypatch):
    d = tmp_path / "case"
    d.mkdir()
    (d / "poses.csv").write_text("# a table\ntime, x, y, angle\n0, 0, 0, 0\n1, 0.1, 0, 90\n")
    monkeypatch.chdir(tmp_path)
    path = write_case(d / "case.toml", _with_motion({"type": "table", "file": "poses.csv"}))
    m = load(path).walls[0].motion
    rot, trans = m.pose(0.5)  # halfway: 45 deg about the origin, x displaced 0.05 m
    c = np.cos(np.pi / 4)
    np.testing.assert_allclose(rot, [[c, -c], [c, c]], atol=1e-12)
    np.testing.assert_allclose(trans, [0.05, 0.0], atol=1e-12)


# --- fluid blocks inside a wall ------------------------------------------------------------------------
def test_block_inside_the_box_tank_needs_no_min_max():
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"] = [{"inside_wall": "tank"}]
    b = validate(raw, SRC).fluid_blocks[0]
    assert b.inside_wall == "tank" and b.min is None and b.max is None


def test_block_inside_a_sphere_with_fluid_inside_and_a_box_cut():
    raw = _with_wall(TINY_CASE, {**SPHERE_2D, "fluid_side": "inside"}, inside_wall="ball",
                     min=[0.15, 0.25], max=[0.25, 0.3])
    b = validate(raw, SRC).fluid_blocks[0]
    assert (b.inside_wall, b.min, b.max) == ("ball", (0.15, 0.25), (0.25, 0.3))


def test_block_inside_an_unknown_wall_is_refused():
    _error(_with_wall(TINY_CASE, SPHERE_2D, inside_wall="nope"), r"\[\[fluid_blocks\]\] #1 inside_wall",
           r"expected the name of a wall of this case \(tank, ball\)", "'nope'")


def test_block_inside_a_wall_without_walls_is_refused():
    raw = copy.deepcopy(TINY_CASE)
    del raw["walls"]
    raw["fluid_blocks"] = [{"inside_wall": "tank"}]
    _error(raw, "inside_wall", "there are none")


@pytest.mark.parametrize("wall", [
    {"name": "w", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]},
    {"name": "w", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0], "fluid_side": "both"},
    {"name": "w", "shape": "polyline", "points": [[0.0, 0.1], [0.4, 0.1]]},
    {**SPHERE_2D, "name": "w", "fluid_side": "outside"},
    {"name": "w", "shape": "polygon", "points": [[0.1, 0.1], [0.3, 0.1], [0.2, 0.3]], "fluid_side": "outside"},
    {"name": "w", "shape": "box", "min": [0.1, 0.1], "max": [0.3, 0.3], "fluid_side": "outside"},
], ids=["plane", "plane-both", "polyline", "sphere-outside", "polygon-outside", "box-outside"])
def test_block_inside_a_wall_without_an_inside_is_refused(wall):
    _error(_with_wall(TINY_CASE, wall, inside_wall="w"), r"\[\[fluid_blocks\]\] #1 inside_wall",
           "expected a closed wall holding fluid inside", rf"shape '{wall['shape']}'", "got 'w'")


@pytest.mark.parametrize("base, wall", [(TINY_CASE, SPHERE_2D), (CASE_3D, CYLINDER)], ids=["sphere", "cylinder"])
def test_block_inside_a_primitive_with_default_side_asks_for_inside(base, wall):
    _error(_with_wall(base, wall, inside_wall=wall["name"]), "inside_wall",
           rf"expected wall '{wall['name']}' to declare fluid_side = \"inside\"")


def test_block_inside_a_mesh_with_default_side_asks_for_inside(case_dir):
    raw = _with_wall(CASE_3D, MESH, inside_wall="cube")
    with pytest.raises(CaseError, match=r"inside_wall: expected wall 'cube' to declare fluid_side = \"inside\""):
        validate(raw, SRC, case_dir)
    raw["walls"][-1]["fluid_side"] = "inside"
    assert validate(raw, SRC, case_dir).fluid_blocks[0].inside_wall == "cube"


@pytest.mark.parametrize("given", [{"min": [0.0, 0.0]}, {"max": [0.1, 0.1]}], ids=["min-only", "max-only"])
def test_block_inside_a_wall_with_half_a_box_is_refused(given):
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"] = [{"inside_wall": "tank", **given}]
    _error(raw, r"\[\[fluid_blocks\]\] #1 min/max", "expected both or neither of min and max with inside_wall")


def test_block_without_box_or_wall_is_refused_naming_min():
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"] = [{"hydrostatic": True}]
    _error(raw, r"\[\[fluid_blocks\]\] #1 min: expected this key to be set", "inside_wall")


def test_block_with_max_only_is_refused_naming_min_and_min_only_naming_max():
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"] = [{"max": [0.1, 0.1]}]
    _error(raw, r"#1 min: expected this key to be set")
    raw["fluid_blocks"] = [{"min": [0.0, 0.0]}]
    _error(raw, r"#1 max: expected this key to be set")


def test_block_inside_a_wall_with_a_box_is_still_checked_against_the_domain():
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"] = [{"inside_wall": "tank", "min": [0.0, 0.0], "max": [0.6, 0.1]}]
    _error(raw, r"#1 min/max", "expected a block inside the domain")


def test_blocks_inside_walls_may_overlap_other_blocks():
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid_blocks"].append({"inside_wall": "tank"})  # overlaps block #1: a fill, not a box
    assert len(validate(raw, SRC).fluid_blocks) == 2


# --- [output] wall_loads --------------------------------------------------------------------------------
@pytest.mark.parametrize("value", [True, False])
def test_wall_loads_is_a_bool(value):
    raw = copy.deepcopy(TINY_CASE)
    raw["output"] = {"wall_loads": value}
    out = validate(raw, SRC).output
    assert out.wall_loads is value and out.frames is True


def test_wall_loads_defaults_to_false():
    assert validate(copy.deepcopy(TINY_CASE), SRC).output.wall_loads is False


@pytest.mark.parametrize("value", [1, 0, "true", [True], 1.0])
def test_wall_loads_refuses_non_bools(value):
    raw = copy.deepcopy(TINY_CASE)
    raw["output"] = {"wall_loads": value}
    _error(raw, r"\[output\] wall_loads: expected true or false", re.escape(repr(value)))


def test_wall_loads_from_a_toml_file(tmp_path):
    raw = copy.deepcopy(TINY_CASE)
    raw["output"] = {"wall_loads": True, "frames": False}
    out = load(write_case(tmp_path / "c.toml", raw)).output
    assert (out.wall_loads, out.frames) == (True, False)


# --- the schema reference ----------------------------------------------------------------------------
NEW_WALL_KEYS = ("center", "radius", "axis", "length", "file", "scale", "rotate", "translate",
                 "cut_interactions", "motion")


def _md_sections(md: str) -> dict:
    """{heading text: body} of the '#### `...`' blocks of the schema markdown."""
    parts = re.split(r"^#### `([^`]+)`.*$", md, flags=re.M)
    return {parts[i]: parts[i + 1] for i in range(1, len(parts), 2)}


def test_schema_markdown_lists_the_motion_table_and_every_new_key():
    md = markdown()
    sections = _md_sections(md)
    assert "[walls.motion]" in sections, list(sections)
    walls = sections["[[walls]]"]
    for shape in ("sphere", "cylinder", "mesh"):
        assert f"`{shape}`" in walls, shape
    for key in NEW_WALL_KEYS:
        assert re.search(rf"^\| `{key}` \|", walls, flags=re.M), key
    assert re.search(r"^\| `inside_wall` \|", sections["[[fluid_blocks]]"], flags=re.M)
    assert re.search(r"^\| `wall_loads` \|", sections["[output]"], flags=re.M)
    for key in ("type", "velocity", "center", "axis", "angular_velocity", "amplitude", "frequency", "direction",
                "phase", "file", "start_time"):
        assert re.search(rf"^\| `{key}` \|", sections["[walls.motion]"], flags=re.M), key


def test_schema_markdown_covers_every_schema_key():
    """Every key of every section (the motion table too) has its row under its own heading."""
    sections = _md_sections(markdown())
    for s in (*SECTION_BY_NAME.values(), MOTION):
        head = f"[[{s.name}]]" if s.array else f"[{s.name}]"
        assert head in sections, head
        for k in s.keys:
            assert re.search(rf"^\| `{k.name}` \|", sections[head], flags=re.M), (head, k.name)


def test_schema_markdown_marks_shape_keys_and_defaults():
    walls = _md_sections(markdown())["[[walls]]"]
    row = {m.group(1): m.group(0) for m in re.finditer(r"^\| `(\w+)` \|.*$", walls, flags=re.M)}
    assert "(mesh)" in row["file"] and "(mesh)" in row["scale"] and "`1.0`" in row["scale"]
    assert "(sphere/cylinder)" in row["radius"] and "(cylinder)" in row["axis"]
    assert "list of 3 numbers" in row["rotate"] and "list of 3 numbers" in row["translate"]
    assert "`false`" in row["cut_interactions"]
    assert "table" in row["motion"]


@pytest.mark.parametrize("motion", [
    {"type": "translation", "velocity": [0.1, 0.1]},  # leaves its plane
    {"type": "oscillation", "amplitude": 0.01, "frequency": 1.0, "direction": [0.0, 1.0]},
    {"type": "rotation", "center": [0.0, 0.1], "angular_velocity": 1.0},  # a line cannot turn in place in 2D
], ids=["translation-off-plane", "oscillation-normal", "rotation-2d"])
def test_a_plane_moving_off_itself_is_refused(motion):
    """A plane's field covers the domain only: it may slide along itself, nothing else."""
    raw = _with_wall(TINY_CASE, {"name": "p", "shape": "plane", "point": [0.0, 0.1], "normal": [0.0, 1.0],
                                 "motion": motion})
    with pytest.raises(CaseError, match=r"^walls_case\.toml: \[\[walls\]\] #2 \('p'\) motion: expected a motion "
                                        r"that slides the plane along itself"):
        validate(raw, SRC, BOUNDARIES)


def test_a_plane_may_slide_along_itself():
    raw = _with_wall(TINY_CASE, {"name": "p", "shape": "plane", "point": [0.0, 0.1], "normal": [0.0, 1.0],
                                 "motion": {"type": "translation", "velocity": [0.1, 0.0]}})
    assert validate(raw, SRC, BOUNDARIES).walls[1].motion.type == "translation"
