"""Reading one output of a finished run: a CSV column reduced over a time window, a
summary.json value or a number of the validation comparison."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

from ..errors import CollectError
from .spec import Collect

__all__ = ["CollectError", "collect", "reduce_column"]


def _dig(data, dotted: str, what: str):
    """``data["a"]["b"]`` for ``"a.b"``; the value must be a number (or a bool)."""
    value = data
    for part in dotted.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            keys = ", ".join(sorted(map(str, value))) if isinstance(value, dict) else "none"
            raise CollectError(f"{what} has no key '{dotted}' (at '{part}'; keys there: {keys})")
    if isinstance(value, bool):
        return float(value)
    if not isinstance(value, (int, float)):
        raise CollectError(f"{what} key '{dotted}' is not a number: {value!r}")
    return float(value)


def reduce_column(path: Path, column: str, reduce: str, window=None) -> float:
    """`reduce` ("last", "mean", "max", "min") of a history column over the rows with
    window[0] <= time <= window[1] [s] (all rows without a window)."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if column not in (reader.fieldnames or []):
            cols = [c for c in (reader.fieldnames or []) if c != "time"]
            raise CollectError(f"{path.name} has no column '{column}' (columns: {', '.join(cols)})")
        values = []
        for row in reader:
            try:
                t = float(row["time"])
                if window is None or window[0] - 1e-9 <= t <= window[1] + 1e-9:
                    values.append(float(row[column]))
            except (TypeError, ValueError):
                raise CollectError(f"{path.name}: row {reader.line_num}: not a number in 'time' or '{column}'") from None
    if not values:
        span = f"in {window[0]:g} s <= t <= {window[1]:g} s" if window else "at all"
        raise CollectError(f"{path.name} has no rows {span}")
    if reduce == "last":
        return values[-1]
    if reduce == "mean":
        return math.fsum(values) / len(values)
    return max(values) if reduce == "max" else min(values)


def collect(run_dir, item: Collect, validation_result: dict | None = None) -> float:
    """The value of `item` for the finished run in `run_dir`.  `validation_result`: the
    ``result`` of :func:`taichi_sph.validation.evaluate` (computed here when None and needed)."""
    run_dir = Path(run_dir)
    where = f"[[collect]] '{item.name}'"
    try:
        if item.file == "summary.json":
            return _dig(json.loads((run_dir / "summary.json").read_text()), item.column, f"{where}: summary.json")
        if item.file == "validation":
            if validation_result is None:
                from ..validation import evaluate

                validation_result = evaluate(run_dir).result
            return _dig(validation_result, item.column, f"{where}: the validation result")
        return reduce_column(run_dir / item.file, item.column, item.reduce, item.window)
    except CollectError as exc:
        text = str(exc)
        raise CollectError(text if text.startswith(where) else f"{where}: {text}") from None
    except FileNotFoundError as exc:
        raise CollectError(f"{where}: the run has no {Path(exc.filename).name}") from None
    except (ValueError, OSError, KeyError) as exc:  # a validation that cannot compare, a corrupt file
        raise CollectError(f"{where}: {type(exc).__name__}: {exc}") from None
