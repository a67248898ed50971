"""Case files: TOML in SI units, validated strictly against :mod:`taichi_sph.schema`.

Everything is checked here, before any kernel compiles: unknown sections and keys, wrong
types, non-physical values and inconsistent geometry raise :class:`CaseError` with a
one-line message naming the file, the key and what is expected.
"""

from __future__ import annotations

import copy
import math
import re
import sys
from dataclasses import make_dataclass
from functools import partial
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .errors import BackendUnavailable, CaseError, Checker, did_you_mean, where  # noqa: F401  (also their old import paths)
from .schema import REQUIRED, SECTION_BY_NAME, SECTIONS, Section
from .walls.law_registry import THERMAL_WALLS, WALL_LAWS

_NAME_RE = re.compile(r"^[A-Za-z0-9_\-]+$")

# One frozen dataclass per section, generated from the schema so the two cannot drift.
_CLASSES = {
    s.name: make_dataclass(s.name.title().replace("_", "") + "Config",
                           [(k.name, object) for k in s.keys], frozen=True)
    for s in SECTIONS
}


CaseConfig = make_dataclass(
    "CaseConfig",
    [("source", str), ("base_dir", object), ("raw", dict)]
    + [(s.name, object) for s in SECTIONS],
    frozen=True,
)
CaseConfig.__doc__ = ("A validated case: one attribute per schema section (tuples for [[arrays]]), "
                      "plus `source` (file name or '<dict>'), `base_dir` and the `raw` dict.")


def _where(section: Section, index: int | None, item, key: str | None = None) -> str:
    """:func:`where` for an entry of a schema section as given (its name shown if it is a string)."""
    name = item.get("name") if isinstance(item, dict) else None
    return where(section.name, index, name if isinstance(name, str) else None, key, section.array)


class _Checker(Checker):
    """The checks of the schema's key kinds, on top of the shared message format."""

    @staticmethod
    def _is_number(v) -> bool:
        return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)

    def value(self, where: str, key, v, dim: int):
        kind = key.kind
        if kind == "name":
            if not isinstance(v, str) or not _NAME_RE.match(v):
                self.fail(where, "a name of letters, digits, '_' or '-'", v)
            return v
        if kind in ("int", "pos_int"):
            if not isinstance(v, int) or isinstance(v, bool):
                self.fail(where, "an integer", v)
            if kind == "pos_int" and v < 1:
                self.fail(where, "an integer >= 1", v)
            if key.choices and v not in key.choices:
                self.fail(where, "one of " + ", ".join(map(str, key.choices)), v)
            return v
        if kind == "float":
            if not self._is_number(v):
                self.fail(where, f"a number [{key.unit}]", v)
            return float(v)
        if kind == "path":
            if not isinstance(v, str) or not v.strip():
                self.fail(where, "a file path (relative to the case file)", v)
            return v
        if kind == "motion":
            if not isinstance(v, dict):
                self.fail(where, "a [walls.motion] table", v)
            return dict(v)
        if kind in ("pos_float", "nonneg_float"):
            if not self._is_number(v):
                self.fail(where, f"a number [{key.unit}]", v)
            if kind == "pos_float" and not v > 0:
                self.fail(where, f"a number > 0 [{key.unit}]", v)
            if kind == "nonneg_float" and not v >= 0:
                self.fail(where, f"a number >= 0 [{key.unit}]", v)
            return float(v)
        if kind == "bool":
            if not isinstance(v, bool):
                self.fail(where, "true or false", v)
            return v
        if kind == "choice":
            if not isinstance(v, str) or v not in key.choices:
                self.fail(where, "one of " + ", ".join(f"'{c}'" for c in key.choices), v, options=key.choices)
            return v
        if kind in ("vec", "vec3"):
            n = 3 if kind == "vec3" else dim
            if (not isinstance(v, list) or len(v) != n
                    or not all(self._is_number(c) for c in v)):
                self.fail(where, f"a list of {n} numbers [{key.unit}]", v)
            return tuple(float(c) for c in v)
        if kind == "vec_bool":
            if not isinstance(v, list) or len(v) != dim or not all(isinstance(c, bool) for c in v):
                self.fail(where, f"a list of {dim} booleans", v)
            return tuple(v)
        if kind == "pair":
            if not isinstance(v, list) or len(v) != 2 or not all(self._is_number(c) and c > 0 for c in v):
                self.fail(where, f"a list of 2 numbers > 0 [{key.unit}]", v)
            return tuple(float(c) for c in v)
        if kind == "table2":
            ok = isinstance(v, list) and len(v) >= 1 and all(
                isinstance(r, list) and len(r) == 2 and all(self._is_number(c) for c in r) for r in v)
            if not ok or any(b[0] <= a[0] for a, b in zip(v, v[1:])):
                self.fail(where, f"a list of [t, value] pairs [{key.unit}] with increasing t", v)
            return tuple((float(a), float(b)) for a, b in v)
        if kind == "points":
            ok = isinstance(v, list) and all(
                isinstance(p, list) and len(p) == dim and all(self._is_number(c) for c in p) for p in v)
            if not ok:
                self.fail(where, f"a list of [x, y] points [{key.unit}]", v)
            return tuple(tuple(float(c) for c in p) for p in v)
        raise AssertionError(kind)  # a schema kind without a checker

    def table(self, section: Section, item, index: int | None, dim: int) -> dict:
        where0 = _where(section, index, item if isinstance(item, dict) else None, None)
        if not isinstance(item, dict):
            self.fail(where0, "a table of keys", item)
        shape_key = section.key("shape")
        shape = item.get("shape") if shape_key is not None else None
        walls = section.name == "walls"
        if walls and shape in ("polygon", "polyline") and dim != 2:
            self.fail(_where(section, index, item, "shape"), "a shape that exists in 3D (polygons and polylines are 2D)", shape)
        if walls and shape == "cylinder" and dim != 3:
            self.fail(_where(section, index, item, "shape"), "a 2D shape (a cylinder is 3D; use 'sphere' for a circle)",
                      shape)
        if not walls and shape in getattr(shape_key, "choices", ()) and (shape == "segment") != (dim == 2):
            self.fail(_where(section, index, item, "shape"), "'segment' in 2D" if dim == 2 else
                      "'disc', 'rectangle' or 'polygon' in 3D", shape)
        out = {}
        for name in item:
            key = section.key(name)
            if key is None:
                known = [k.name for k in section.keys]
                self.error(_where(section, index, item, name),
                           f"no such key{did_you_mean(name, known)} (known keys: {', '.join(known)})")
            if key.shapes and shape in shape_key.choices and shape not in key.shapes:
                self.fail(_where(section, index, item, name),
                          f"a key that applies to shape '{shape}' (this one is for {', '.join(key.shapes)})",
                          show_got=False)
        for key in section.keys:
            at = _where(section, index, item, key.name)
            if key.name in item:
                out[key.name] = self.value(at, key, item[key.name], dim)
            elif key.default is REQUIRED and (not key.shapes or shape in key.shapes):
                self.fail(at, f"this key to be set ({key.doc})", show_got=False)
            elif key.shapes and shape not in key.shapes:
                out[key.name] = None  # a key of another shape
            else:
                out[key.name] = key.default
        return out


def validate(raw: dict, source: str = "<dict>", base_dir: Path | None = None) -> "CaseConfig":
    """Check a case given as a dict (as parsed from TOML) and return a :class:`CaseConfig`."""
    chk = _Checker(source)
    if not isinstance(raw, dict):
        chk.fail("top level", "a table of sections", raw)
    for name in raw:
        if name not in SECTION_BY_NAME:
            known = ", ".join(s.name for s in SECTIONS)
            chk.fail(where(name), f"no such section (known sections: {known})", show_got=False)
    case_raw = raw.get("case")
    if not isinstance(case_raw, dict):
        chk.fail(where("case"), "a [case] table with name, dimension, end_time, output_interval", case_raw)
    dim_key = SECTION_BY_NAME["case"].key("dimension")
    if "dimension" not in case_raw:
        chk.fail(where("case", key="dimension"), "this key to be set (2 or 3)", show_got=False)
    dim = chk.value(where("case", key="dimension"), dim_key, case_raw["dimension"], 2)

    values = {}
    for s in SECTIONS:
        item = raw.get(s.name)
        if s.array:
            if item is None:
                if s.required:
                    chk.fail(where(s.name, array=True), "at least one entry", show_got=False)
                item = []
            if not isinstance(item, list):
                chk.fail(where(s.name, array=True), "an array of tables ([[...]])", item)
            values[s.name] = tuple(_CLASSES[s.name](**chk.table(s, it, i, dim)) for i, it in enumerate(item))
        else:
            if item is None:
                if s.required:
                    chk.fail(where(s.name), "this section to be present", show_got=False)
                item = {}
            values[s.name] = chk.table(s, item, None, dim)

    base_dir = Path(base_dir or Path.cwd())
    _cross_check(chk, values, dim, base_dir)
    for s in SECTIONS:
        if not s.array:
            values[s.name] = _CLASSES[s.name](**values[s.name])
    return CaseConfig(source=source, base_dir=base_dir, raw=copy.deepcopy(raw), **values)


def _cross_check(chk: _Checker, v: dict, dim: int, base_dir: Path) -> None:
    case, dom, method = v["case"], v["domain"], v["method"]
    if case["history_interval"] is None:
        case["history_interval"] = case["output_interval"]
    lo, hi = dom["min"], dom["max"]
    for a in range(dim):
        if not hi[a] > lo[a]:
            chk.fail(where("domain", key="max"), f"each component greater than [domain] min {list(lo)}", list(hi))
    if dom["periodic"] is None:
        dom["periodic"] = (False,) * dim
    s0 = method["element_size"]
    radius = method["kernel_distance_factor"] * s0
    if method["kernel_distance_factor"] < 1.0:
        chk.fail(where("method", key="kernel_distance_factor"),
                 "a factor >= 1 (the support must reach the nearest neighbours)", method["kernel_distance_factor"])
    for a in range(dim):
        if hi[a] - lo[a] < s0:
            chk.fail(where("method", key="element_size"), f"a spacing smaller than the domain extent along "
                                                          f"axis {a} ({hi[a] - lo[a]:g} m)", s0)
        if dom["periodic"][a] and (hi[a] - lo[a]) < 3 * radius:
            chk.fail(where("domain", key="periodic"), f"a periodic axis at least 3 kernel radii long "
                                                      f"({3 * radius:g} m) along axis {a}", list(dom["periodic"]))

    blocks = v["fluid_blocks"]
    sec = SECTION_BY_NAME["fluid_blocks"]
    wall_names = {w.name: w for w in v["walls"]}
    for i, b in enumerate(blocks):
        at = partial(_where, sec, i, None)  # at(key): the location of this block's key
        if b.inside_wall is not None:
            w = wall_names.get(b.inside_wall)
            if w is None:
                chk.fail(at("inside_wall"), "the name of a wall of this case (" +
                         (", ".join(wall_names) or "there are none") + ")", b.inside_wall)
            if w.fluid_side not in (None, "inside") or w.shape in ("plane", "polyline"):
                chk.fail(at("inside_wall"), f"a closed wall holding fluid inside (wall '{w.name}' has "
                         f"shape '{w.shape}', fluid_side {w.fluid_side or 'default'!r})", b.inside_wall)
            if w.shape in ("sphere", "cylinder", "mesh", "polygon") and w.fluid_side is None:
                chk.fail(at("inside_wall"), f"wall '{w.name}' to declare fluid_side = \"inside\"", b.inside_wall)
            if (b.min is None) != (b.max is None):
                chk.fail(at("min/max"), "both or neither of min and max with inside_wall", show_got=False)
            if b.min is None:
                continue
        elif b.min is None or b.max is None:
            chk.fail(at("min" if b.min is None else "max"),
                     "this key to be set (or inside_wall, to fill a closed wall)", show_got=False)
        for a in range(dim):
            if not b.max[a] > b.min[a]:
                chk.fail(at("max"), f"each component greater than min {list(b.min)}", list(b.max))
            tol = 1e-9 * (hi[a] - lo[a])
            if b.min[a] < lo[a] - tol or b.max[a] > hi[a] + tol:
                chk.fail(at("min/max"), f"a block inside the domain {list(lo)}..{list(hi)}",
                         f"{list(b.min)}..{list(b.max)}")
        if any((b.max[a] - b.min[a]) < s0 * (1 - 1e-6) for a in range(dim)):
            chk.fail(at("min/max"), f"a block at least one element_size ({s0:g} m) wide on every axis",
                     f"{list(b.min)}..{list(b.max)}")
        for j in range(i):
            c = blocks[j]
            if c.min is None or b.inside_wall is not None or c.inside_wall is not None:
                continue
            if all(b.min[a] < c.max[a] - 1e-12 and c.min[a] < b.max[a] - 1e-12 for a in range(dim)):
                chk.fail(at(), f"a block that does not overlap fluid block #{j + 1}", show_got=False)

    walls = v["walls"]
    sec = SECTION_BY_NAME["walls"]
    names = set()
    for i, w in enumerate(walls):
        at = partial(_where, sec, i, {"name": w.name})
        if w.name in names:
            chk.fail(at("name"), "a name not used by another wall", w.name)
        names.add(w.name)
        side = w.fluid_side
        changes = {}
        if w.shape == "box":
            for a in range(dim):
                if not w.max[a] > w.min[a]:
                    chk.fail(at("max"), f"each component greater than min {list(w.min)}", list(w.max))
            side = side or "inside"
        elif w.shape == "plane":
            if math.sqrt(sum(c * c for c in w.normal)) == 0.0:
                chk.fail(at("normal"), "a non-zero vector pointing to the fluid", list(w.normal))
            side = side or "outside"
            if side == "inside":
                chk.fail(at("fluid_side"), "'outside' (the side the normal points to) or 'both' for a plane",
                         side)
        elif w.shape in ("sphere", "cylinder"):
            side = side or "outside"
            if side == "both":
                chk.fail(at("fluid_side"), f"'inside' or 'outside' for a {w.shape} (a closed surface)", side)
            if w.shape == "cylinder" and math.sqrt(sum(c * c for c in w.axis)) == 0.0:
                chk.fail(at("axis"), "a non-zero direction", list(w.axis))
        elif w.shape == "mesh":
            path = Path(w.file)
            if not path.is_absolute():
                path = (base_dir / path)
            if not path.is_file():
                chk.fail(at("file"), f"an existing mesh file (relative to the case file's folder {base_dir})",
                         w.file)
            changes["file"] = str(path.resolve())
            changes["rotate"] = w.rotate or (0.0, 0.0, 0.0)
            changes["translate"] = w.translate or (0.0, 0.0, 0.0)
            # side None: decided when the mesh is read (watertight: outside, open: both)
        elif w.shape == "polygon":
            if len(w.points) < 3:
                chk.fail(at("points"), "at least 3 vertices for a polygon", [list(p) for p in w.points])
            if side not in ("inside", "outside"):
                chk.fail(at("fluid_side"), "'inside' (container) or 'outside' (obstacle) for a polygon", side)
        elif w.shape == "polyline":
            if len(w.points) < 2:
                chk.fail(at("points"), "at least 2 vertices for a polyline", [list(p) for p in w.points])
            side = side or "both"
            if side != "both":
                chk.fail(at("fluid_side"), "'both' for an open polyline", side)
        if w.shape in ("polygon", "polyline"):
            for p, q in zip(w.points, w.points[1:]):
                if p == q:
                    chk.fail(at("points"), "no two consecutive vertices equal", [list(p) for p in w.points])
        if w.voxel_size is not None and w.voxel_size > s0:
            chk.fail(at("voxel_size"), f"a voxel no larger than element_size ({s0:g} m)", w.voxel_size)
        if w.motion is not None:
            from .walls.motion import Motion

            motion = Motion.from_config(w.motion, dim, base_dir, chk.source, w.name, index=i)
            periodic = [a for a in range(dim) if dom["periodic"][a]]
            free_axes = [a for a in periodic if "xyz"[a] not in getattr(motion, "locked", ())]
            if motion.type == "free" and motion.hinge is None and free_axes:
                chk.fail(at("motion.locked"), f"the periodic axes {', '.join('xyz'[a] for a in free_axes)} locked "
                         "for a free body (its field is not imaged across a periodic boundary)",
                         list(motion.locked))
            if motion.type == "free" and w.shape in ("plane", "polyline"):
                chk.fail(at("motion.type"), "a closed wall for a free body (a box, sphere, cylinder, polygon or "
                         f"watertight mesh with fluid_side = \"outside\"), not a {w.shape}", show_got=False)
            if w.shape == "plane":
                # its field covers the domain only, so it may move only along itself (a sliding plate)
                n = [c / math.sqrt(sum(x * x for x in w.normal)) for c in w.normal]
                if not motion.slides_along(n):
                    chk.fail(at("motion"), "a motion that slides the plane along itself (translation or "
                             "oscillation perpendicular to its normal; in 3D a rotation about an axis along it); "
                             "model a plate that moves otherwise as a box", show_got=False)
            changes["motion"] = motion
        heats = THERMAL_WALLS[w.thermal_boundary_type].heats
        if heats and w.temperature is None:
            chk.fail(at("temperature"), "this key to be set with thermal_boundary_type = \"fixed_temperature\" "
                     "(the wall temperature [K])", show_got=False)
        if not heats and w.temperature is not None:
            chk.fail(at("thermal_boundary_type"), "\"fixed_temperature\" where a wall temperature is set "
                     "(an adiabatic wall has none)", w.thermal_boundary_type)
        if w.distance_floor_factor > w.tangential_distance_factor:
            chk.fail(at("distance_floor_factor"), f"a floor no larger than tangential_distance_factor "
                     f"({w.tangential_distance_factor:g})", w.distance_floor_factor)
        walls = walls[:i] + (_replace(w, fluid_side=side, voxel_size=w.voxel_size or 0.5 * s0, **changes),) \
            + walls[i + 1:]
    v["walls"] = walls

    fluid = v["fluid"]
    for i, w in enumerate(walls):
        if WALL_LAWS[w.boundary_type].no_slip and fluid["viscosity"] <= 0.0:
            chk.fail(_where(sec, i, {"name": w.name}, "boundary_type"),
                     "'free_slip' with [fluid] viscosity = 0 (the no-slip laws need mu > 0)", w.boundary_type)
    if v["thermal"]["enabled"]:
        for key in ("specific_heat", "thermal_conductivity", "initial_temperature"):
            if fluid[key] is None:
                k = SECTION_BY_NAME["fluid"].key(key)
                chk.fail(where("fluid", key=key), f"this key to be set with [thermal] enabled = true "
                         f"({k.doc.split(';')[0]} [{k.unit}])", show_got=False)
        for i, w in enumerate(walls):
            if THERMAL_WALLS[w.thermal_boundary_type].heats and w.boundary_type == "no_slip_turbulent":
                from .walls.wall_laws import thermal_sublayer_y_plus

                pr = fluid["viscosity"] * fluid["specific_heat"] / fluid["thermal_conductivity"]
                try:
                    thermal_sublayer_y_plus(pr, w.wall_prandtl_number, w.kappa, w.log_law_e)
                except ValueError as exc:
                    chk.fail(_where(sec, i, {"name": w.name}, "wall_prandtl_number"),
                             f"a wall Prandtl number for which the two T+ branches of (2-56) meet at Pr = {pr:.3g} "
                             f"({exc})", w.wall_prandtl_number)
    else:
        for i, p in enumerate(v["probes"]):
            if p.quantity == "temperature":
                chk.fail(_where(SECTION_BY_NAME["probes"], i, {"name": p.name}, "quantity"),
                         "a quantity other than 'temperature' while [thermal] enabled is false", p.quantity)

    sec = SECTION_BY_NAME["probes"]
    names = set()
    for i, p in enumerate(v["probes"]):
        at = partial(_where, sec, i, {"name": p.name})
        if p.name in names or p.name == "time":
            chk.fail(at("name"), "a name not used by another probe, nor 'time' (the first column of probes.csv)",
                     p.name)
        names.add(p.name)
        if any(not lo[a] <= p.position[a] <= hi[a] for a in range(dim)):
            chk.fail(at("position"), f"a point inside the domain {list(lo)}..{list(hi)}", list(p.position))

    if method["particle_shifting"] > 0.0 and v["walls"] and not method["wall_pressure_correction"]:
        chk.fail(where("method", key="particle_shifting"), "0 unless wall_pressure_correction = true (the shifting "
                 "completes the concentration at walls with that correction's cut-off kernel field)",
                 method["particle_shifting"])

    sec = SECTION_BY_NAME["wall_probes"]
    wall_names = [w.name for w in v["walls"]]
    radius = method["kernel_distance_factor"] * method["element_size"]
    gauges = []
    for i, g in enumerate(v["wall_probes"]):
        at = partial(_where, sec, i, {"name": g.name})
        if g.name in names or g.name == "time":
            chk.fail(at("name"), "a name not used by another probe or wall probe, nor 'time' (all are columns of "
                     "probes.csv)", g.name)
        names.add(g.name)
        if g.wall not in wall_names:
            chk.fail(at("wall"), f"the name of a wall of the case ({', '.join(wall_names) or 'none'})"
                     f"{did_you_mean(g.wall, wall_names)}", g.wall)
        gauges.append(_replace(g, radius=g.radius or radius))
    v["wall_probes"] = tuple(gauges)

    from .openings.patches import check_open_boundaries

    check_open_boundaries(chk, v, dim)


def _replace(obj, **changes):
    from dataclasses import replace

    return replace(obj, **changes)


def load(path: str | Path, overrides: list[str] | None = None) -> "CaseConfig":
    """Read, override (``section.key=value`` strings) and validate a TOML case file."""
    path = Path(path)
    if not path.is_file():
        raise CaseError(f"{path}: no such case file")
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise CaseError(f"{path}: not a text file") from None
    return loads(text, str(path), path.resolve().parent, overrides)


def loads(text: str, source: str, base: Path, overrides: list[str] | None = None) -> "CaseConfig":
    """Parse, override and validate a case given as TOML text (`source` names it in errors;
    relative file paths are relative to `base`)."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{source}: not valid TOML: {exc}") from None
    if not overrides:
        return validate(raw, source, base)
    try:
        return validate(apply_overrides(raw, overrides, source), source, base)
    except CaseError as exc:
        error = exc
    raise _blame_override(raw, overrides, source, base, error) from None


def _blame_override(raw, overrides, source, base, error: CaseError) -> CaseError:
    """The error of a case that fails only with its --set overrides, naming the first
    override that breaks it (``--set method.element_size=-1: [method] element_size: ...``);
    `error` as it is when the file fails without them, or only their combination does."""
    try:
        validate(raw, source, base)
    except CaseError:
        return error
    partial = raw
    for item in overrides:
        partial = apply_overrides(partial, [item], source)
        try:
            validate(partial, source, base)
        except CaseError as exc:
            text = str(exc)
            return CaseError(f"--set {item}: {text[len(source) + 2:] if text.startswith(source + ': ') else text}")
    return error


def _parse_value(text: str):
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text  # a bare word: taken as a string


def apply_overrides(raw: dict, overrides: list[str], source: str = "<dict>") -> dict:
    """Apply ``section.key=value`` (or ``walls.NAME.key=value`` / ``walls.INDEX.key=value``,
    ``walls.NAME.motion.key=value``)."""
    raw = copy.deepcopy(raw)
    for item in overrides:
        if "=" not in item:
            raise CaseError(f"--set {item!r}: expected section.key=value")
        path, text = item.split("=", 1)
        parts = path.strip().split(".")
        value = _parse_value(text.strip())
        sec = SECTION_BY_NAME.get(parts[0])
        if sec is None:
            raise CaseError(f"--set {path}: no such section '{parts[0]}'{did_you_mean(parts[0], SECTION_BY_NAME)} "
                            f"(sections: {', '.join(SECTION_BY_NAME)})")
        if sec.array:
            if len(parts) not in (3, 4):
                raise CaseError(f"--set {path}: expected {parts[0]}.NAME_OR_INDEX.key=value "
                                f"(or {parts[0]}.NAME_OR_INDEX.table.key=value for a sub-table)")
            items = raw.get(parts[0], [])
            target = None
            if parts[1].isdigit() and int(parts[1]) < len(items):
                target = items[int(parts[1])]
            else:
                target = next((it for it in items if isinstance(it, dict) and it.get("name") == parts[1]), None)
            if target is None:
                names = [str(it.get("name")) for it in items if isinstance(it, dict) and it.get("name") is not None]
                raise CaseError(f"--set {path}: no {parts[0]} entry named or numbered '{parts[1]}'"
                                f"{did_you_mean(parts[1], names)} (entries: "
                                f"{', '.join(names) if names else 'none named'}; numbers 0..{len(items) - 1})")
            if len(parts) == 4:
                sub = target.setdefault(parts[2], {})
                if not isinstance(sub, dict):
                    raise CaseError(f"--set {path}: '{parts[2]}' is not a table")
                target = sub
            target[parts[-1]] = value
        else:
            if len(parts) != 2:
                raise CaseError(f"--set {path}: expected {parts[0]}.key=value")
            raw.setdefault(parts[0], {})[parts[1]] = value
    return raw


def _file_tables(raw: dict):
    """The tables of a raw case that name a file (a wall's mesh, a motion's table)."""
    for item in raw.get("walls", []):
        for table in (item, item.get("motion")):
            if isinstance(table, dict) and isinstance(table.get("file"), str):
                yield table


def absolute_paths(config) -> dict:
    """The raw case with file paths made absolute, so that a copy elsewhere (the run folder,
    a checkpoint) still runs."""
    raw = copy.deepcopy(config.raw)
    for table in _file_tables(raw):
        f = Path(table["file"])
        table["file"] = str(f if f.is_absolute() else (Path(config.base_dir) / f).resolve())
    return raw


def input_files(config) -> list[Path]:
    """Every file the case reads besides itself, absolute."""
    return [Path(t["file"]) for t in _file_tables(absolute_paths(config))]


def first_difference(a, b, at: str = "") -> str | None:
    """The first key (``section.key``, ``walls.#2.key``) where two raw cases differ, or None."""
    if isinstance(a, dict) and isinstance(b, dict):
        for k in [*a, *(k for k in b if k not in a)]:
            found = first_difference(a.get(k), b.get(k), f"{at}.{k}" if at else k)
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_difference(x, y, f"{at}.#{i + 1}")
            if found:
                return found
        return None
    return None if a == b else (at or "the case")


def toml_value(v) -> str:
    """A Python value (bool, number, string, list, dict; numpy scalars too) as a TOML literal."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items()) + " }"
    if hasattr(v, "__len__"):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if hasattr(v, "item"):  # numpy scalar
        v = v.item()
    return repr(v) if isinstance(v, float) else str(v)


def to_toml(raw: dict) -> str:
    """Serialise a raw case dict back to TOML (for copying the effective case into the run)."""

    lines = []
    for name, sec in raw.items():
        if isinstance(sec, list):
            for item in sec:
                lines.append(f"[[{name}]]")
                lines += [f"{k} = {toml_value(x)}" for k, x in item.items()]
                lines.append("")
        else:
            lines.append(f"[{name}]")
            lines += [f"{k} = {toml_value(x)}" for k, x in sec.items()]
            lines.append("")
    return "\n".join(lines)
