"""Checkpoints: the complete state of a run in one ``.npz`` file, written atomically, with a checksum.

    RUN_DIR/checkpoints/checkpoint_<steps, 10 digits>.npz     newest = most steps

Format (numpy reads it without this package: ``np.load(path, allow_pickle=False)``):

- ``meta``: uint8, the UTF-8 bytes of a JSON object: ``format`` (:data:`FORMAT`),
  ``format_version`` (:data:`FORMAT_VERSION`), ``package_version``, ``time_s`` [s],
  ``steps``, ``dimension``, ``precision``, ``backend``, ``case_toml`` (the case as run, file
  paths absolute), ``providers`` (the state providers' names) and, from a run directory,
  ``output`` (its bookkeeping: frames, CSV rows, wall clock; :mod:`taichi_sph.runner`).
- ``<provider>/<array>``: the arrays of each state provider, in SI units; element arrays
  hold the live elements only, in their current (cell) order, which the next step's stable
  binning depends on.
- ``sha256``: uint8, the ASCII hex SHA-256 over every other entry in sorted name order, each
  as its name, NUL, ``dtype.str``, NUL, ``repr(shape)``, NUL, then its bytes in C order
  (:func:`checksum`).  A truncated or corrupted file fails to load or fails this sum.

A checkpoint is written to ``<name>.tmp``, flushed to the disk (fsync) and renamed, so a
crash mid-write never leaves a broken newest checkpoint; the oldest beyond ``keep`` are
removed only after the new one is in place.

State providers
---------------
Whatever carries state from one step to the next is a named *state provider*: an object with
``save() -> {name: np.ndarray}`` and ``restore({name: np.ndarray})``.  A Simulation registers
its own (:mod:`taichi_sph.providers`: ``clock``: time, steps, the next adaptive step;
``particles``: every element array; ``stepper``: the step control's fields; ``walls``: poses,
velocities and loads) in :attr:`taichi_sph.simulation.Simulation.state_providers`.  A part added later (inlets and
outlets with their bookkeeping, free bodies with their momentum, accumulating probes)
registers one more with :meth:`~taichi_sph.simulation.Simulation.register_state`: checkpoints
then carry it, and a restore refuses a checkpoint whose providers differ from the build's,
naming the provider.  :class:`FieldState` saves and restores Taichi fields for a provider.

This module imports no Taichi (``taichi-sph info`` uses :func:`bytes_per_element`).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

import numpy as np

from .errors import CheckpointError, OutputError

FORMAT = "taichi-sph checkpoint"
FORMAT_VERSION = 1
DIR_NAME = "checkpoints"
DEFAULT_KEEP = 2
_NAME = "checkpoint_{:010d}.npz"
_NAME_RE = re.compile(r"checkpoint_(\d+)\.npz$")
META, DIGEST = "meta", "sha256"


# --- the file ---------------------------------------------------------------------------
def checksum(entries: dict) -> str:
    """Hex SHA-256 of the entries {name: array} (every entry but ``sha256``), see the module text."""
    h = hashlib.sha256()
    for name in sorted(entries):
        a = np.asarray(entries[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape!r}\0".encode())
        h.update(a.tobytes())  # C order whatever the layout
    return h.hexdigest()


def _bytes_entry(text: str) -> np.ndarray:
    return np.frombuffer(text.encode(), np.uint8)


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return  # not every system opens folders; the rename stands either way
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write(path, arrays: dict, meta: dict) -> int:
    """Write one checkpoint file atomically (tmp, fsync, rename); return its size [bytes].

    arrays: {"<provider>/<name>": array}; meta: JSON-able.  Raises OutputError naming the
    path when it cannot be written (disk full, no permission); no .tmp file is left then."""
    path = Path(path)
    entries = {k: np.asarray(v) for k, v in arrays.items()}
    entries[META] = _bytes_entry(json.dumps(meta, sort_keys=True))
    entries[DIGEST] = _bytes_entry(checksum(entries))
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **entries)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write the checkpoint: {exc.strerror or exc}") from None
    _fsync_dir(path.parent)
    return path.stat().st_size


def read(path) -> tuple[dict, dict]:
    """(arrays {"<provider>/<name>": array}, meta) of a checkpoint file.

    Raises CheckpointError naming the file when it is unreadable, truncated, fails its
    checksum, or is not a checkpoint of a format this version reads."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            entries = {k: z[k] for k in z.files}
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint file") from None
    except Exception as exc:  # a damaged zip fails in many ways (BadZipFile, CRC, EOF, ValueError)
        raise CheckpointError(f"{path}: unreadable, truncated or corrupt ({type(exc).__name__}: {exc})") from None
    digest = entries.pop(DIGEST, None)
    if digest is None or META not in entries:
        raise CheckpointError(f"{path}: not a taichi-sph checkpoint (no '{META}' and '{DIGEST}' entries)")
    if bytes(digest).decode("ascii", "replace") != checksum(entries):
        raise CheckpointError(f"{path}: checksum mismatch: the file is corrupt")
    meta = json.loads(bytes(entries.pop(META)).decode())
    if meta.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a taichi-sph checkpoint (format {meta.get('format')!r})")
    if int(meta.get("format_version", 0)) > FORMAT_VERSION:
        raise CheckpointError(f"{path}: checkpoint format {meta['format_version']} is newer than this "
                              f"version reads ({FORMAT_VERSION}); resume it with the version that wrote it "
                              f"({meta.get('package_version')})")
    return entries, meta


def read_file_or_newest(path) -> tuple[Path, dict, dict, list[str]]:
    """(file, arrays, meta, warnings) of a checkpoint file, or of a run directory's newest
    usable checkpoint (:meth:`CheckpointStore.newest_valid`)."""
    path = Path(path)
    if path.is_dir():
        return CheckpointStore(path).newest_valid()
    arrays, meta = read(path)
    return path, arrays, meta, []


def split(arrays: dict) -> dict:
    """{"<provider>/<name>": array} -> {provider: {name: array}}."""
    out: dict = {}
    for key, a in arrays.items():
        provider, _, name = key.partition("/")
        out.setdefault(provider, {})[name] = a
    return out


def bytes_per_element(dim: int, thermal: bool, no_slip: bool, real_bytes: int, history: bool = False) -> int:
    """Checkpoint bytes per element (host only; :meth:`Simulation.checkpoint_arrays` saves
    x, v, a (D each), rho, drho, p, T with the thermal model, y+ with a no-slip wall, the
    i32 id, and with the Verlet integrator (`history`) v(n-1), rho(n-1) and dT/dt)."""
    extra = (dim + 1 + (1 if thermal else 0)) if history else 0
    return real_bytes * (3 * dim + 3 + (1 if thermal else 0) + (1 if no_slip else 0) + extra) + 4


# --- providers --------------------------------------------------------------------------
class FieldState:
    """A state provider over Taichi fields.

    fields: {name: field} saved whole (0-d counters, per-wall arrays, struct fields, whose
    members are saved as ``name.member``); elements: {name: field} saved up to the live
    count ``count()`` [elements], which `fields` restores first (e.g. ``n_active``);
    constants: {name: int} of the build (e.g. the element capacity), saved, and on restore
    required to be the same (another value means the case builds differently now)."""

    def __init__(self, fields: dict | None = None, elements: dict | None = None, count=None,
                 constants: dict | None = None):
        self.fields = dict(fields or {})
        self.elements = dict(elements or {})
        self.count = count
        self.constants = dict(constants or {})

    def save(self) -> dict:
        out = {name: np.int64(v) for name, v in self.constants.items()}
        for name, f in self.fields.items():
            a = f.to_numpy()
            if isinstance(a, dict):  # a struct field: one array per member
                out.update({f"{name}.{m}": v for m, v in a.items()})
            else:
                out[name] = a
        n = self.count() if self.elements else 0
        for name, f in self.elements.items():
            out[name] = f.to_numpy()[:n]
        return out

    def restore(self, arrays: dict) -> None:
        for name, value in self.constants.items():
            if int(_get(name, arrays)) != value:
                raise CheckpointError(f"'{name}': {int(arrays[name])} in the checkpoint, {value} in this build "
                                      f"(does the case build differently now, e.g. a changed mesh file?)")
        for name, f in self.fields.items():
            current = f.to_numpy()
            if isinstance(current, dict):
                f.from_numpy({m: _like(f"{name}.{m}", arrays, v) for m, v in current.items()})
            else:
                f.from_numpy(_like(name, arrays, current))
        n = self.count() if self.elements else 0
        for name, f in self.elements.items():
            full = f.to_numpy()
            a = _get(name, arrays)
            if len(a) != n or a.shape[1:] != full.shape[1:] or a.dtype != full.dtype or n > len(full):
                raise CheckpointError(f"'{name}': expected {n} rows of shape {full.shape[1:]} {full.dtype} "
                                      f"(capacity {len(full)}), got {a.shape} {a.dtype}")
            full[:n] = a
            f.from_numpy(full)


def _get(name: str, arrays: dict) -> np.ndarray:
    if name not in arrays:
        raise CheckpointError(f"'{name}': missing")
    return arrays[name]


def _like(name: str, arrays: dict, current: np.ndarray) -> np.ndarray:
    """arrays[name], checked against the field's current contents (shape and dtype)."""
    a = _get(name, arrays)
    if a.shape != current.shape or a.dtype != current.dtype:
        raise CheckpointError(f"'{name}': expected shape {current.shape} {current.dtype}, got {a.shape} {a.dtype}")
    return a


# --- the checkpoints of a run directory --------------------------------------------------
class CheckpointStore:
    """The checkpoints in ``RUN_DIR/checkpoints/``, by step count; `keep` [files] are kept."""

    def __init__(self, run_dir, keep: int = DEFAULT_KEEP):
        self.run_dir = Path(run_dir)
        self.dir = self.run_dir / DIR_NAME
        self.keep = max(1, int(keep))

    def paths(self) -> list[Path]:
        """The checkpoint files, oldest first."""
        if not self.dir.is_dir():
            return []
        found = [(int(m.group(1)), p) for p in self.dir.iterdir() if (m := _NAME_RE.fullmatch(p.name))]
        return [p for _, p in sorted(found)]

    def write(self, arrays: dict, meta: dict, steps: int) -> Path:
        """Write the checkpoint of step `steps`, then remove the oldest beyond `keep`."""
        try:
            self.dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{self.dir}: cannot create the folder: {exc.strerror or exc}") from None
        path = self.dir / _NAME.format(int(steps))
        write(path, arrays, meta)
        for old in self.paths()[:-self.keep]:
            old.unlink(missing_ok=True)
        return path

    def newest_valid(self) -> tuple[Path, dict, dict, list[str]]:
        """(path, arrays, meta, warnings) of the newest checkpoint that reads back whole; each
        one skipped on the way is a warning.  CheckpointError when there is none."""
        skipped = []
        for path in reversed(self.paths()):
            try:
                arrays, meta = read(path)
            except CheckpointError as exc:
                skipped.append(str(exc))
                continue
            return path, arrays, meta, [f"{text}; skipped, resuming from {path.name} (t = {meta['time_s']:.6g} s, "
                                        f"step {meta['steps']})" for text in skipped]
        if skipped:
            raise CheckpointError(f"{self.run_dir}: no usable checkpoint to resume from ({'; '.join(skipped)})")
        raise CheckpointError(f"{self.run_dir}: no checkpoint to resume from ({self.dir} has none; a run writes "
                              f"them every [output] checkpoint_interval, and one when it is stopped by "
                              f"SIGTERM or Ctrl-C)")

    def clear(self) -> None:
        """Remove every checkpoint (a fresh run in this directory)."""
        for p in [*self.paths(), *self._temporaries()]:
            p.unlink(missing_ok=True)

    def discard_after(self, path: Path) -> None:
        """After resuming from `path`: remove the newer checkpoints (corrupt ones, or a future
        the resumed run writes again) and leftover temporaries."""
        names = [p.name for p in self.paths()]
        newer = self.paths()[names.index(Path(path).name) + 1:] if Path(path).name in names else []
        for p in [*newer, *self._temporaries()]:
            p.unlink(missing_ok=True)

    def _temporaries(self) -> list[Path]:
        return sorted(self.dir.glob("*.tmp")) if self.dir.is_dir() else []
