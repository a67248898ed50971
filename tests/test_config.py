"""Case validation (taichi_sph.config): schema defaults, one-line CaseError messages that name
the source and the offending key, TOML loading and ``--set`` overrides.  No Taichi needed."""

import copy
import math

import pytest

from conftest import CASE_3D, TINY_CASE, write_case
from taichi_sph.config import CaseError, apply_overrides, load, validate
from taichi_sph.errors import did_you_mean
from taichi_sph.schema import REQUIRED, SECTION_BY_NAME

SRC = "my_case.toml"  # the source name every message must start with


def _case(**changes):
    raw = copy.deepcopy(TINY_CASE)
    for path, value in changes.items():
        sec, key = path.split("__")
        raw[sec][key] = value
    return raw


def _error(raw, source=SRC) -> str:
    with pytest.raises(CaseError) as exc:
        validate(raw, source)
    msg = str(exc.value)
    assert "\n" not in msg, f"message is not one line: {msg!r}"
    assert msg.startswith(source + ": "), msg
    return msg


# --- defaults --------------------------------------------------------------------------------------
def test_minimal_case_gets_the_schema_defaults():
    raw = copy.deepcopy(TINY_CASE)
    del raw["case"]["history_interval"]
    raw["walls"].append({"name": "floor", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 2.0]})
    raw["walls"].append({"name": "lip", "shape": "polyline", "points": [[0.3, 0.0], [0.3, 0.1]]})
    before = copy.deepcopy(raw)
    cfg = validate(raw, SRC)
    assert raw == before and cfg.raw == before  # the input is not modified, and kept
    assert cfg.source == SRC
    m = cfg.method
    assert m.kernel == "wendland"
    assert m.kernel_distance_factor == 2.6
    assert m.time_step_factor == 0.25
    assert m.delta_sph == 0.1
    assert m.artificial_viscosity == 0.0
    assert m.fixed_time_step is None
    assert cfg.fluid.equation_of_state == "tait" and cfg.fluid.tait_exponent == 7.0
    assert cfg.case.history_interval == cfg.case.output_interval == 0.01
    assert cfg.domain.periodic == (False, False)
    assert cfg.output.frames is True
    assert cfg.fluid_blocks[0].initial_velocity is None and cfg.fluid_blocks[0].hydrostatic is True
    tank, floor, lip = cfg.walls
    assert tank.fluid_side == "inside"  # box: a tank
    assert floor.fluid_side == "outside"  # plane: the side the normal points to
    assert lip.fluid_side == "both"  # polyline
    for w in cfg.walls:
        assert w.voxel_size == pytest.approx(0.5 * m.element_size, rel=1e-15)  # s0/2 = 0.01 m
        assert (w.boundary_type, w.stiffness_factor, w.damping_factor) == ("free_slip", 0.5, 0.0)
        assert (w.normal_distance_factor, w.tangential_distance_factor) == (0.5, 1.0)
    # types: numbers become floats, vectors tuples of floats
    assert cfg.domain.min == (-0.05, -0.05) and isinstance(cfg.method.element_size, float)
    # every default with a value in the schema arrives unchanged in the config
    for name in ("case", "domain", "fluid", "method", "output"):
        sec = SECTION_BY_NAME[name]
        for key in sec.keys:
            if key.default is not REQUIRED and key.default is not None and key.name not in raw.get(name, {}):
                assert getattr(getattr(cfg, name), key.name) == key.default, f"[{name}] {key.name}"


def test_explicit_values_win_over_defaults():
    cfg = validate(_case(method__kernel="quintic", method__delta_sph=0.0, case__history_interval=0.005), SRC)
    assert (cfg.method.kernel, cfg.method.delta_sph, cfg.case.history_interval) == ("quintic", 0.0, 0.005)


# --- errors: one line, source name, offending key ---------------------------------------------------
def _with(section, index, **keys):
    raw = copy.deepcopy(TINY_CASE)
    raw[section][index].update(keys)
    return raw


def _append(section, item, base=None):
    raw = copy.deepcopy(base or TINY_CASE)
    raw.setdefault(section, []).append(item)
    return raw


ERRORS = {
    # id: (raw case, strings the message must contain)
    "unknown_section": (dict(copy.deepcopy(TINY_CASE), solver={"x": 1}), ["[solver]", "no such section"]),
    "unknown_key_method": (_case(method__cfl=0.3), ["[method] cfl", "no such key"]),
    "unknown_key_wall": (_with("walls", 0, colour="red"), ["[[walls]] #1 ('tank') colour", "no such key"]),
    "string_for_number": (_case(fluid__density="1000"), ["[fluid] density", "a number", "'1000'"]),
    "bool_for_number": (_case(fluid__sound_speed=True), ["[fluid] sound_speed", "a number", "True"]),
    "bool_for_integer": (_case(case__dimension=True), ["[case] dimension", "an integer"]),
    "negative_density": (_case(fluid__density=-1000.0), ["[fluid] density", "> 0", "-1000.0"]),
    "zero_element_size": (_case(method__element_size=0.0), ["[method] element_size", "> 0"]),
    "nan_number": (_case(fluid__viscosity=math.nan), ["[fluid] viscosity", "a number"]),
    "vector_too_long": (_case(fluid__gravity=[0.0, -9.81, 0.0]), ["[fluid] gravity", "a list of 2 numbers"]),
    "vector_too_short": (_case(domain__min=[0.0]), ["[domain] min", "a list of 2 numbers"]),
    "domain_max_below_min": (_case(domain__max=[0.45, -0.1]), ["[domain] max", "greater than [domain] min"]),
    "domain_max_equal_min": (_case(domain__max=[-0.05, 0.45]), ["[domain] max", "greater than [domain] min"]),
    "block_outside_domain": (_with("fluid_blocks", 0, max=[0.1, 0.5]), ["[[fluid_blocks]] #1 min/max", "inside the domain"]),
    "overlapping_blocks": (_append("fluid_blocks", {"min": [0.05, 0.1], "max": [0.2, 0.3]}),
                           ["[[fluid_blocks]] #2", "does not overlap fluid block #1"]),
    "duplicate_wall_name": (_append("walls", {"name": "tank", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 1.0]}),
                            ["[[walls]] #2 ('tank') name", "not used by another wall"]),
    "polygon_in_3d": (_append("walls", {"name": "w", "shape": "polygon", "points": [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                        "fluid_side": "inside"}, CASE_3D),
                      ["[[walls]] #1 ('w') shape", "in 3D", "'polygon'"]),
    "plane_zero_normal": (_append("walls", {"name": "floor", "shape": "plane", "point": [0.0, 0.0], "normal": [0.0, 0.0]}),
                          ["[[walls]] #2 ('floor') normal", "non-zero"]),
    "key_of_another_shape": (_with("walls", 0, points=[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
                             ["[[walls]] #1 ('tank') points", "shape 'box'", "polygon, polyline"]),
    "box_missing_max": (_append("walls", {"name": "b", "shape": "box", "min": [0.0, 0.0]}), ["[[walls]] #2 ('b') max", "to be set"]),
    "polygon_without_side": (_append("walls", {"name": "g", "shape": "polygon", "points": [[0, 0], [1, 0], [0, 1]]}),
                             ["[[walls]] #2 ('g') fluid_side", "'inside'"]),
    "probe_outside_domain": (_with("probes", 1, position=[0.3, 0.5]), ["[[probes]] #2 ('u_air') position", "inside the domain"]),
    "bad_choice": (_case(method__kernel="gauss"), ["[method] kernel", "'wendland'", "'gauss'"]),
    "missing_section": ({k: v for k, v in copy.deepcopy(TINY_CASE).items() if k != "fluid"}, ["[fluid]", "present"]),
    "missing_key": ({**copy.deepcopy(TINY_CASE),
                     "fluid": {"density": 1000.0, "sound_speed": 20.0, "gravity": [0.0, -9.81]}},
                    ["[fluid] viscosity", "to be set"]),
}


@pytest.mark.parametrize("case_id", sorted(ERRORS))
def test_invalid_case_raises_one_line_error_naming_source_and_key(case_id):
    raw, needles = ERRORS[case_id]
    source = "c3.toml" if case_id == "polygon_in_3d" else SRC
    msg = _error(copy.deepcopy(raw), source)
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


def test_3d_reference_case_is_valid():
    """The 3D base of the polygon error is itself valid (so that the error is the polygon)."""
    cfg = validate(copy.deepcopy(CASE_3D), "c3.toml")
    assert cfg.case.dimension == 3 and cfg.domain.periodic == (False, False, False)


def test_polygon_with_2d_points_in_3d_case_names_the_dimension():
    raw = _append("walls", {"name": "w", "shape": "polygon", "points": [[0, 0], [1, 0], [0, 1]], "fluid_side": "inside"},
                  CASE_3D)
    msg = _error(raw, "c3.toml")
    assert "[[walls]] #1 ('w')" in msg
    assert "2D" in msg or "3D" in msg, msg


# --- files -----------------------------------------------------------------------------------------
def test_load_reads_a_toml_file(tmp_path):
    path = write_case(tmp_path / "tiny.toml", TINY_CASE)
    cfg = load(path)
    assert cfg.source == path and cfg.base_dir == tmp_path.resolve()
    assert cfg.method.element_size == 0.02 and cfg.walls[0].name == "tank"


def test_load_invalid_toml_syntax(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[case]\nname = "x"\ndimension = = 2\n')
    with pytest.raises(CaseError) as exc:
        load(path)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{path}: not valid TOML") and "line 3" in msg, msg


def test_load_missing_file(tmp_path):
    path = tmp_path / "nope.toml"
    with pytest.raises(CaseError, match=r"nope\.toml: no such case file$"):
        load(path)


def test_load_validation_error_names_the_file(tmp_path):
    path = write_case(tmp_path / "bad.toml", _case(fluid__density=-1.0))
    with pytest.raises(CaseError) as exc:
        load(path)
    assert str(exc.value).startswith(f"{path}: [fluid] density")


# --- overrides -------------------------------------------------------------------------------------
def test_override_element_size_also_moves_the_voxel_default():
    raw = apply_overrides(TINY_CASE, ["method.element_size=0.01"], SRC)
    assert TINY_CASE["method"]["element_size"] == 0.02  # the input is not modified
    cfg = validate(raw, SRC)
    assert cfg.method.element_size == 0.01
    assert cfg.walls[0].voxel_size == pytest.approx(0.005, rel=1e-15)


def test_override_wall_by_name_and_by_index():
    cfg = validate(apply_overrides(TINY_CASE, ["walls.tank.damping_factor=0.2"], SRC), SRC)
    assert cfg.walls[0].damping_factor == 0.2
    cfg = validate(apply_overrides(TINY_CASE, ["walls.0.damping_factor=0.3"], SRC), SRC)
    assert cfg.walls[0].damping_factor == 0.3
    # several, applied in order; values are TOML literals (vectors, booleans, strings)
    raw = apply_overrides(TINY_CASE, ["walls.tank.damping_factor=0.2", "walls.0.damping_factor=0.4",
                                      "fluid.gravity=[0, -1.62]", "output.frames=false", "method.kernel=cubic"], SRC)
    cfg = validate(raw, SRC)
    assert cfg.walls[0].damping_factor == 0.4 and cfg.fluid.gravity == (0.0, -1.62)
    assert cfg.output.frames is False and cfg.method.kernel == "cubic"


def test_load_applies_overrides(tmp_path):
    path = write_case(tmp_path / "tiny.toml", TINY_CASE)
    cfg = load(path, ["method.element_size=0.01", "walls.tank.damping_factor=0.2"])
    assert cfg.method.element_size == 0.01 and cfg.walls[0].damping_factor == 0.2


BAD_OVERRIDES = {
    "no_equals": ("method.element_size", ["--set 'method.element_size'", "section.key=value"]),
    "unknown_section": ("solver.cfl=0.3", ["--set solver.cfl", "no such section 'solver'"]),
    "too_many_parts": ("method.a.b=1", ["--set method.a.b", "method.key=value"]),
    "wall_without_name": ("walls.damping_factor=0.2", ["--set walls.damping_factor", "walls.NAME_OR_INDEX.key=value"]),
    "unknown_wall": ("walls.lid.damping_factor=0.2", ["--set walls.lid.damping_factor", "'lid'"]),
    "index_out_of_range": ("walls.3.damping_factor=0.2", ["--set walls.3.damping_factor", "'3'"]),
}


@pytest.mark.parametrize("case_id", sorted(BAD_OVERRIDES))
def test_bad_override_raises(case_id):
    item, needles = BAD_OVERRIDES[case_id]
    with pytest.raises(CaseError) as exc:
        apply_overrides(TINY_CASE, [item], SRC)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith("--set "), msg  # the override, not the file, is wrong
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


@pytest.mark.parametrize("item,needles", [
    ("method.element_size=abc", ["[method] element_size", "a number", "'abc'"]),  # a bare word: a string
    ("method.cfl=0.3", ["[method] cfl", "no such key"]),
    ("walls.tank.damping_factor=-1", ["[[walls]] #1 ('tank') damping_factor", ">= 0"]),
])
def test_override_with_an_invalid_value_fails_validation(item, needles):
    msg = _error(apply_overrides(TINY_CASE, [item], SRC))
    for needle in needles:
        assert needle in msg, f"{needle!r} not in {msg!r}"


# --- what a user mistyped: the override named, the nearest name offered ---------------------------
@pytest.mark.parametrize("override, message", [
    ("method.element_sise=0.01", "--set method.element_sise=0.01: [method] element_sise: no such key; "
                                 "did you mean 'element_size'? (known keys: element_size, "),
    ("method.element_size=-1", "--set method.element_size=-1: [method] element_size: expected a number > 0 [m], "
                               "got -1"),
    ("method.kernel=wendlnd", "--set method.kernel=wendlnd: [method] kernel: expected one of 'wendland', 'cubic', "
                              "'quintic', got 'wendlnd'; did you mean 'wendland'?"),
    ("walls.tank.boundary_type=free-slip", "; did you mean 'free_slip'?"),
    ("metod.element_size=0.01", "--set metod.element_size: no such section 'metod'; did you mean 'method'?"),
    ("walls.tnk.damping_factor=1", "--set walls.tnk.damping_factor: no walls entry named or numbered 'tnk'; "
                                   "did you mean 'tank'? (entries: tank; numbers 0..0)"),
])
def test_a_bad_override_is_named_with_a_suggestion(tmp_path, override, message):
    path = write_case(tmp_path / "tiny.toml", TINY_CASE)
    with pytest.raises(CaseError) as exc:
        load(path, ["case.end_time=0.5", override])  # a good override before it is not blamed
    text = str(exc.value)
    assert "\n" not in text and message in text, text
    if override.startswith("method."):
        assert text.startswith(message)


def test_a_bad_file_is_named_even_with_overrides(tmp_path):
    raw = copy.deepcopy(TINY_CASE)
    raw["fluid"]["viscosty"] = 1e-3
    path = write_case(tmp_path / "typo.toml", raw)
    with pytest.raises(CaseError) as exc:
        load(path, ["case.end_time=0.5"])
    assert str(exc.value).startswith(f"{path}: [fluid] viscosty: no such key; did you mean 'viscosity'? (known keys: ")


def test_no_suggestion_when_nothing_is_close():
    assert did_you_mean("zzz", ["speed", "pressure"]) == ""
    assert did_you_mean("Free-Slip", ["free_slip", "no_slip_laminar"]) == "; did you mean 'free_slip'?"
