"""The study file: a base case, the parameters to vary, the outputs to collect.

    [study]
    name = "paddle_speed"
    case = "../rotating_paddle_2d.toml"   # relative to the study file
    set = ["case.end_time=3.0"]           # optional: --set overrides of every run

    [vary]                                # the runs are the grid (product) of these
    "walls.paddle.motion.angular_velocity" = [1.0, 2.0, 3.0, 4.0]
    # a range: { start = 0.04, stop = 0.02, num = 3 } (stop included) or { start, stop, step }
    # [zip]: lists of equal length, taken together (combined with [vary] as one more axis)

    [[collect]]
    name = "torque"
    file = "walls.csv"                    # "walls.csv", "probes.csv", "summary.json", "validation"
    column = "paddle.tz"                  # summary.json / validation: the key (dotted for nested)
    reduce = "mean"                       # CSV files: "last" (default), "mean", "max", "min"
    window = [1.0, 3.0]                   # s, CSV files, optional

Every varied key is a ``--set`` key of the base case (checked here: the section, the entry
and the key must exist); a value that the case then rejects fails that run only.  Errors
are :class:`StudyError` (a CaseError: the CLI exits 2) naming the file and the key.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..config import SECTION_BY_NAME, apply_overrides, load, toml_value, tomllib
from ..errors import CaseError, StudyError, did_you_mean
from ..schema import MOTION

FILES = ("walls.csv", "probes.csv", "summary.json", "validation")
CSV_FILES = ("walls.csv", "probes.csv")
REDUCES = ("last", "mean", "max", "min")
RESERVED = ("run", "status", "message", "wall_clock_s", "run_dir")  # results' columns besides keys and outputs
MAX_RUNS = 10_000  # a study larger than this is almost certainly a mistyped range step
RANGE_KEYS = {"start", "stop", "num", "step"}
_NAME_RE = re.compile(r"^[A-Za-z0-9_\-]+$")
STUDY_KEYS = ("name", "case", "set")
COLLECT_KEYS = ("name", "file", "column", "reduce", "window")


@dataclass(frozen=True)
class Collect:
    """One output of every run: `column` of `file`, reduced over `window` [s] (CSV files)."""

    name: str
    file: str
    column: str
    reduce: str = "last"
    window: tuple | None = None


@dataclass
class Study:
    """A parsed study: its runs are :meth:`points` (one dict of key: value each)."""

    name: str
    case: Path  # the base case file, absolute
    source: str  # the study file, as named in errors
    fixed: list = field(default_factory=list)  # --set overrides of every run
    vary: dict = field(default_factory=dict)  # key: list of values (the grid)
    zip: dict = field(default_factory=dict)  # key: list of values (taken together)
    collect: list = field(default_factory=list)

    @property
    def keys(self) -> list:
        return [*self.vary, *self.zip]

    def points(self) -> list[dict]:
        """The runs' parameter values, grid order (the last [vary] key fastest), then the zip."""
        axes = [[(k, v) for v in vals] for k, vals in self.vary.items()]
        if self.zip:
            axes.append([tuple(zip(self.zip, vals)) for vals in zip(*self.zip.values())])
        points = []
        for combo in itertools.product(*axes):
            point = {}
            for item in combo:
                point.update(dict(item) if isinstance(item[0], tuple) else {item[0]: item[1]})
            points.append(point)
        return points

    def overrides(self, point: dict) -> list[str]:
        return [*self.fixed, *(f"{k}={toml_value(v)}" for k, v in point.items())]


def _fail(source: str, where: str, text: str):
    raise StudyError(f"{source}: {where}: {text}")


def _value_ok(v) -> bool:
    """A value a --set override can carry: a number, string, boolean or a list of them."""
    if isinstance(v, list):
        return all(_value_ok(x) for x in v)
    if isinstance(v, float):
        return math.isfinite(v)
    return isinstance(v, (bool, int, str))


def _tidy(x: float):
    """A range value without the float noise of start + i * step (0.30000000000000004 -> 0.3)."""
    return float(f"{x:.12g}")


def _values(source: str, table: str, key: str, spec) -> list:
    where = f"[{table}] \"{key}\""
    if isinstance(spec, list):
        if not spec:
            _fail(source, where, "expected a non-empty list of values")
        bad = next((v for v in spec if not _value_ok(v)), None)
        if bad is not None:
            _fail(source, where, f"expected numbers, strings, booleans or lists of them, got {bad!r}")
        return spec
    if isinstance(spec, dict):
        extra = set(spec) - RANGE_KEYS
        if extra:
            _fail(source, where, f"unknown range key '{sorted(extra)[0]}' (a range has start, stop and num or step)")
        nums = {k: spec.get(k) for k in ("start", "stop", "num", "step") if k in spec}
        for k, v in nums.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                _fail(source, f"{where} {k}", f"expected a number, got {v!r}")
        if "start" not in nums or "stop" not in nums or (("num" in nums) == ("step" in nums)):
            _fail(source, where, "a range needs start, stop and exactly one of num (count, stop included) or step")
        start, stop = nums["start"], nums["stop"]
        if "num" in nums:
            num = nums["num"]
            if not isinstance(num, int) or num < 1:
                _fail(source, f"{where} num", f"expected a whole number >= 1, got {num!r}")
            if num > MAX_RUNS:
                _fail(source, f"{where} num", f"expected at most {MAX_RUNS} values, got {num}")
            if num == 1:
                return [start]
            values = [start + (stop - start) * i / (num - 1) for i in range(num)]
            whole = all(isinstance(v, int) for v in (start, stop)) and (stop - start) % (num - 1) == 0
            return [int(round(v)) for v in values] if whole else [_tidy(v) for v in values]
        step = nums["step"]
        if step == 0 or (stop - start) * step < 0:
            _fail(source, f"{where} step", f"expected a step towards stop ({start:g} -> {stop:g}), got {step:g}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_RUNS:
            _fail(source, f"{where} step", f"expected at most {MAX_RUNS} values, got {count} (step {step:g})")
        if all(isinstance(v, int) for v in (start, stop, step)):
            return [start + i * step for i in range(count)]
        return [_tidy(start + i * step) for i in range(count)]
    _fail(source, where, f"expected a list of values or a range table, got {spec!r}")


def _flatten(table: dict, prefix: str = "") -> dict:
    """``method.element_size = [...]`` written without quotes parses as nested tables: the
    dotted keys again (a table of start/stop/num/step only is a range, not a level)."""
    flat = {}
    for k, v in table.items():
        key = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict) and v and not set(v) <= RANGE_KEYS:
            flat.update(_flatten(v, key))
        else:
            flat[key] = v
    return flat


def _check_key(source: str, table: str, key: str, raw_case: dict, case_path: Path) -> None:
    """A --set key that exists in the base case's schema (section, entry, key)."""
    where = f"[{table}] \"{key}\""
    try:
        apply_overrides(raw_case, [f"{key}=0"], str(case_path))
    except CaseError as exc:
        _fail(source, where, str(exc).removeprefix("--set "))
    parts = key.split(".")
    sec = SECTION_BY_NAME[parts[0]]
    if len(parts) == 4:
        if not (parts[0] == "walls" and parts[2] == "motion"):
            _fail(source, where, f"'{parts[2]}' is no sub-table of [[{parts[0]}]] (walls have 'motion')")
        sec = MOTION
    leaf = parts[-1]
    if sec.key(leaf) is None:
        names = [k.name for k in sec.keys]
        _fail(source, where, f"no key '{leaf}' in [{sec.name}]{did_you_mean(leaf, names)}")


def _collects(source: str, items, case) -> list[Collect]:
    if not isinstance(items, list) or not items:
        _fail(source, "[[collect]]", "expected at least one [[collect]] table (the outputs of each run)")
    out, names = [], set()
    for i, item in enumerate(items):
        here = f"[[collect]] #{i + 1}"
        if not isinstance(item, dict):
            _fail(source, here, "expected a table")
        for k in item:
            if k not in COLLECT_KEYS:
                _fail(source, f"{here} {k}", f"unknown key{did_you_mean(k, COLLECT_KEYS)} (keys: {', '.join(COLLECT_KEYS)})")
        for k in ("name", "file", "column"):
            if not isinstance(item.get(k), str) or not item.get(k):
                _fail(source, f"{here} {k}", f"expected a string, got {item.get(k)!r}")
        name, file, column = item["name"], item["file"], item["column"]
        if not _NAME_RE.match(name) or name in RESERVED or name in names:
            _fail(source, f"{here} name", f"expected a unique name of letters, digits, _ or - (not one of "
                                          f"{', '.join(RESERVED)}), got {name!r}")
        names.add(name)
        if file not in FILES:
            _fail(source, f"{here} file", f"expected one of {', '.join(FILES)}, got {file!r}{did_you_mean(file, FILES)}")
        if file == "validation":
            from ..validation import COMPARISONS

            if not any(case.case.name.startswith(c) for c in COMPARISONS):
                _fail(source, f"{here} file", f"'validation' needs a validation case (one of "
                                              f"{', '.join(COMPARISONS)}); {case.case.name} is none")
        reduce, window = item.get("reduce"), item.get("window")
        if file in CSV_FILES:
            reduce = "last" if reduce is None else reduce
            if reduce not in REDUCES:
                _fail(source, f"{here} reduce", f"expected one of {', '.join(REDUCES)}, got {reduce!r}"
                                                f"{did_you_mean(reduce, REDUCES)}")
            if window is not None:
                ok = (isinstance(window, list) and len(window) == 2
                      and all(isinstance(w, (int, float)) and not isinstance(w, bool) for w in window)
                      and window[0] < window[1])
                if not ok:
                    _fail(source, f"{here} window", f"expected [t0, t1] in s with t0 < t1, got {window!r}")
                window = (float(window[0]), float(window[1]))
            owner = column.split(".")[0]
            known = [w.name for w in case.walls] if file == "walls.csv" else \
                [p.name for p in case.probes] + [g.name for g in case.wall_probes]
            if column == "time" or owner not in known:
                what = "wall" if file == "walls.csv" else "probe"
                _fail(source, f"{here} column", f"no {what} '{owner}' in {case.case.name}"
                                                f"{did_you_mean(owner, known)} ({what}s: {', '.join(known) or 'none'}; "
                                                f"columns are NAME.QUANTITY)")
        else:
            for k, v in (("reduce", reduce), ("window", window)):
                if v is not None:
                    _fail(source, f"{here} {k}", f"applies to {' and '.join(CSV_FILES)} only, not {file}")
            reduce = None
        out.append(Collect(name, file, column, reduce, window))
    return out


def load_study(path, overrides=()) -> Study:
    """Read and check a study file; `overrides`: more --set strings for every run (after
    ``[study] set``)."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise StudyError(f"{source}: no such study file")
    try:
        raw = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise StudyError(f"{source}: not valid TOML: {exc}") from None
    return parse_study(raw, source, path.resolve().parent, overrides)


def parse_study(raw: dict, source: str = "<dict>", base_dir=None, overrides=()) -> Study:
    """A study from its parsed TOML (`base_dir`: where the case path is relative to)."""
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    for k in raw:
        if k not in ("study", "vary", "zip", "collect"):
            _fail(source, f"[{k}]", f"unknown section{did_you_mean(k, ('study', 'vary', 'zip', 'collect'))} "
                                    f"(sections: study, vary, zip, collect)")
    head = raw.get("study")
    if not isinstance(head, dict):
        _fail(source, "[study]", "expected a [study] table with name and case")
    for k in head:
        if k not in STUDY_KEYS:
            _fail(source, f"[study] {k}", f"unknown key{did_you_mean(k, STUDY_KEYS)} (keys: {', '.join(STUDY_KEYS)})")
    name = head.get("name")
    if not isinstance(name, str) or not _NAME_RE.match(name):
        _fail(source, "[study] name", f"expected a name of letters, digits, _ or -, got {name!r}")
    case_rel = head.get("case")
    if not isinstance(case_rel, str) or not case_rel:
        _fail(source, "[study] case", f"expected the base case file (relative to the study file), got {case_rel!r}")
    case_path = (base_dir / case_rel).resolve()
    if not case_path.is_file():
        _fail(source, "[study] case", f"no such case file {case_path}")
    fixed = head.get("set", [])
    if not isinstance(fixed, list) or not all(isinstance(s, str) for s in fixed):
        _fail(source, "[study] set", f"expected a list of \"section.key=value\" strings, got {fixed!r}")
    fixed = [*fixed, *overrides]
    try:
        case = load(case_path, fixed)
    except CaseError as exc:
        _fail(source, "[study] case", f"the base case does not load: {exc}")
    raw_case = case.raw
    tables = {}
    for table in ("vary", "zip"):
        t = raw.get(table, {})
        if not isinstance(t, dict):
            _fail(source, f"[{table}]", "expected a table of \"section.key\" = values")
        tables[table] = {}
        for key, spec in _flatten(t).items():
            _check_key(source, table, key, raw_case, case_path)
            tables[table][key] = _values(source, table, key, spec)
    both = set(tables["vary"]) & set(tables["zip"])
    if both:
        _fail(source, f"[zip] \"{sorted(both)[0]}\"", "is also in [vary]: vary each key in one table only")
    if tables["zip"]:
        lengths = {k: len(v) for k, v in tables["zip"].items()}
        if len(set(lengths.values())) > 1:
            _fail(source, "[zip]", "expected lists of equal length, got " + ", ".join(f"{k}: {n}" for k, n in lengths.items()))
    if not tables["vary"] and not tables["zip"]:
        _fail(source, "[vary]", "expected at least one key to vary ([vary] or [zip])")
    count = math.prod(len(v) for v in tables["vary"].values()) * (len(next(iter(tables["zip"].values())))
                                                                   if tables["zip"] else 1)
    if count > MAX_RUNS:
        _fail(source, "[vary]", f"expected at most {MAX_RUNS} runs, got {count}")
    collect = _collects(source, raw.get("collect"), case)
    clash = {c.name for c in collect} & set(tables["vary"]) | {c.name for c in collect} & set(tables["zip"])
    if clash:
        _fail(source, "[[collect]] name", f"'{sorted(clash)[0]}' is also a varied key")
    return Study(name, case_path, source, fixed, tables["vary"], tables["zip"], collect)
