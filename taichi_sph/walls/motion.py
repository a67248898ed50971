"""Prescribed rigid motion of a wall (host side, numpy): the `[walls.motion]` table.

A wall's distance field stays in the wall's own frame: the geometry as written in the case
file. A motion maps that frame to the world at time t [s] and gives the wall's velocity there.

Conventions (D = 2 or 3, all SI)
--------------------------------
- Pose: ``x_world = rot @ x_0 + trans``, x_0 a point of the wall as written in the case file.
  ``rot`` (D, D) is a proper rotation (det +1), ``trans`` (D,) [m].
- Velocity field: the wall's velocity at a world point x is ``v(x) = lin + spin @ x`` [m/s];
  ``spin`` = Rdot R^T is the skew matrix of the angular velocity w: 3D ``spin @ r = w x r``,
  2D ``spin = omega * [[0, -1], [1, 0]]`` (omega > 0 counter-clockwise).
- Every motion is a rotation R(t) about ``center`` c plus a displacement d(t):
  ``x_world = R(t) (x_0 - c) + c + d(t)``, so ``rot = R``, ``trans = c - R c + d``.
- Reference point (torques): ``c + d(t)``, the center carried with the wall's translation; for
  a ``rotation`` it stays at ``center``; without a ``center`` it is the origin moved with the wall.
- Angles: right-handed about the axis; 2D counter-clockwise positive. 3D table angles are
  intrinsic x-y-z Euler angles, ``R = Rx(rx) @ Ry(ry) @ Rz(rz)`` (as the mesh ``rotate`` key).
- Clock: ``tau = t - start_time``. Before ``start_time`` the wall rests (zero velocity) in the
  pose of its motion at tau = 0, which is the geometry as written for translation and rotation,
  for an oscillation with phase 0, and for a table whose first row is zero.
- A wall without motion (``Motion.static(dim)``): rot = I, trans = 0, lin = 0, spin = 0.

Types (`[walls.motion]` ``type``)
---------------------------------
The keys of each type, their units and defaults, and which are required, are those of the
schema, :data:`taichi_sph.schema.MOTION` (``taichi-sph schema`` prints it); ``Motion.KEYS``
lists them per type. What they do:

- ``translation``: constant velocity, ``d = velocity * tau``; ``center`` is only the torque
  reference.
- ``rotation``: constant angular velocity about an axis through ``center``,
  ``R = R(axis, angular_velocity * tau)``, d = 0. ``axis`` may have any length > 0; in 2D it
  may only be [0, 0, 1] or [0, 0, -1] (the latter turns clockwise for angular_velocity > 0).
- ``oscillation``: sinusoidal translation,
  ``d = amplitude * sin(2 pi frequency tau + phase) * direction``, ``phase`` in degrees,
  ``direction`` of any length > 0 (normalised); ``center`` is only the torque reference.
- ``table``: poses read from the CSV ``file``, relative to the case file's folder;
  ``center`` is the point the angles turn about.

  The file: blank lines and lines starting with ``#`` are skipped; then a header row of the
  column names (a unit suffix such as ``time [s]`` is allowed); then comma-separated numeric
  rows, at least 2, all finite, times strictly increasing.
  Columns 2D: ``time, x, y, angle``; 3D: ``time, x, y, z, rx, ry, rz`` - time [s] on the
  motion's clock (tau), displacement d [m], rotation [deg] about ``center`` (3D: intrinsic x-y-z
  Euler angles; each angle may change by less than 180 deg from one row to the next).
  Between rows the displacement is linear in time and the rotation turns at a constant
  angular velocity from one row's orientation to the next (2D: the angle is linear in time;
  3D: the shortest rotation, w = log(R1 R0^T) / (t1 - t0)); the velocity is the slope of the
  current row interval [t_k, t_k+1). Before the first time the first pose is held, from the
  last time on the last pose, both with zero velocity.
- ``free``: a rigid body moved by the fluid (:mod:`.bodies`, docs/bodies.md). Its motion
  object here only holds the validated keys (:class:`FreeBody`); the pose and velocity come
  from the body's state, which the run integrates. At t = 0 its pose is the geometry as
  written.
- ``start_time`` (every type): the clock above (a free body is held until then).

Unknown keys and missing required keys raise :class:`taichi_sph.errors.CaseError` with a
one-line message naming the file, the wall, the key and what is expected.
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path

import numpy as np

from ..errors import Checker, did_you_mean, where
from ..schema import MOTION_KEYS, MOTION_TYPES

_J2 = np.array([[0.0, -1.0], [1.0, 0.0]])

_TABLE_COLUMNS = {2: ("time", "x", "y", "angle"), 3: ("time", "x", "y", "z", "rx", "ry", "rz")}
_UNIT_SUFFIX = re.compile(r"\s*[\[(][^\])]*[\])]\s*$")


def _skew3(w) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rot2(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _rot3(rotvec) -> np.ndarray:
    """Rodrigues: the rotation by |rotvec| [rad] about rotvec (right-handed)."""
    rotvec = np.asarray(rotvec, dtype=float)
    theta = float(np.linalg.norm(rotvec))
    if theta == 0.0:
        return np.eye(3)
    k = _skew3(rotvec / theta)
    return np.eye(3) + math.sin(theta) * k + (1.0 - math.cos(theta)) * (k @ k)


def _corners(lo, hi) -> np.ndarray:
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    return np.array([[(lo, hi)[b][i] for i, b in enumerate(bits)]
                     for bits in itertools.product((0, 1), repeat=lo.size)])


# --------------------------------------------------------------------------- validation

class _MotionCheck(Checker):
    """The checks of one wall's motion table; messages '<source>: [[walls]] #2 ('name') motion.key: ...'
    (without the number when it is not known: '[[walls]] 'name' motion.key')."""

    def __init__(self, source: str, wall_name, index: int | None = None):
        super().__init__(source)
        self.wall_name, self.index = wall_name or None, index

    def at(self, key: str | None = None) -> str:
        return where("walls", self.index, self.wall_name, f"motion.{key}" if key else "motion", array=True)

    def refuse(self, key: str | None, text: str):
        self.error(self.at(key), text)

    def expected(self, key: str, what: str, got):
        self.fail(self.at(key), what, got)

    @staticmethod
    def is_number(v) -> bool:
        return (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
                and math.isfinite(float(v)))

    def number(self, cfg, key, unit, positive=False, nonneg=False, default=None):
        v = cfg.get(key, default)
        cond = " > 0" if positive else " >= 0" if nonneg else ""
        if not self.is_number(v):
            self.expected(key, f"a number{cond} [{unit}]", v)
        v = float(v)
        if (positive and not v > 0) or (nonneg and not v >= 0):
            self.expected(key, f"a number{cond} [{unit}]", v)
        return v

    def vector(self, cfg, key, n, unit, nonzero=False):
        v = cfg.get(key)
        what = f"a list of {n} numbers [{unit}]" + (" of length > 0" if nonzero else "")
        if isinstance(v, np.ndarray):
            v = v.tolist()
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(self.is_number(c) for c in v):
            self.expected(key, what, cfg.get(key))
        out = np.array([float(c) for c in v])
        if nonzero and not np.linalg.norm(out) > 0:
            self.expected(key, what, cfg.get(key))
        return out


def _plain(cfg) -> dict:
    """The motion table as a dict of the keys that were given (None = not given)."""
    if isinstance(cfg, Mapping):
        items = dict(cfg)
    elif is_dataclass(cfg) and not isinstance(cfg, type):
        items = asdict(cfg)
    elif hasattr(cfg, "__dict__"):
        items = dict(vars(cfg))
    else:
        return None
    return {k: v for k, v in items.items() if v is not None}


# --------------------------------------------------------------------------- motions

class Motion:
    """A prescribed rigid motion; build one with :meth:`from_config` or :meth:`static`.

    Attributes: ``type`` (str), ``dim``, ``start_time`` [s], ``center`` ((D,) [m] or None).
    """

    #: type -> (required keys, optional keys) of the `[walls.motion]` table, from the schema
    KEYS = MOTION_KEYS
    TYPES = MOTION_TYPES

    type = "static"

    def __init__(self, dim: int, start_time: float = 0.0, center=None):
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim!r}")
        self.dim = dim
        self.start_time = float(start_time)
        self.center = None if center is None else np.asarray(center, dtype=float).copy()
        self._c = np.zeros(dim) if center is None else self.center

    def __repr__(self) -> str:
        return f"<Motion {self.type} dim={self.dim} start_time={self.start_time:g}>"

    # ---- construction
    @classmethod
    def static(cls, dim: int) -> "Motion":
        """A wall that stands still: rot = I, trans = 0, lin = 0, spin = 0 at all times."""
        return cls(dim)

    @classmethod
    def from_config(cls, cfg, dim: int, base_dir=None, source: str = "<dict>",
                    wall_name: str | None = None, index: int | None = None) -> "Motion":
        """Validate a `[walls.motion]` table (a dict, or an object with the keys as attributes)
        and build its motion. ``base_dir``: the case file's folder (``table`` files are relative
        to it; default the working directory); ``source``, ``wall_name`` and ``index`` (the
        wall's place in [[walls]], from 0) name it in messages. Raises :class:`CaseError`."""
        w = _MotionCheck(source, wall_name, index)
        if dim not in (2, 3):
            w.refuse(None, f"expected dimension 2 or 3, got {dim!r}")
        raw = cfg
        cfg = _plain(cfg)
        if cfg is None:
            w.refuse(None, f"expected a [walls.motion] table, got {raw!r}")
        kind = cfg.get("type")
        if kind not in cls.KEYS:
            w.refuse("type", "expected one of " + ", ".join(f"'{t}'" for t in cls.TYPES)
                   + (f", got {kind!r}{did_you_mean(kind, cls.TYPES)}" if "type" in cfg else ", missing"))
        required, optional = cls.KEYS[kind]
        known = required + optional
        for key in cfg:
            if key not in known:
                w.refuse(str(key), f"unknown key for type '{kind}'{did_you_mean(key, known)} (known keys: "
                         + ", ".join(known) + ")")
        for key in required:
            if key not in cfg:
                w.refuse(key, f"missing: required for type '{kind}' (required keys: {', '.join(required)})")

        start = w.number(cfg, "start_time", "s", nonneg=True, default=0.0)
        if kind == "free":
            return FreeBody.from_config(cfg, dim, start, w)
        center = w.vector(cfg, "center", dim, "m") if "center" in cfg else None
        if kind == "translation":
            return _Translation(dim, start, center, w.vector(cfg, "velocity", dim, "m/s"))
        if kind == "rotation":
            omega = w.number(cfg, "angular_velocity", "rad/s")
            if "axis" in cfg:
                axis = w.vector(cfg, "axis", 3, "-", nonzero=True)
                axis = axis / np.linalg.norm(axis)
                if dim == 2:
                    if abs(axis[0]) > 1e-12 or abs(axis[1]) > 1e-12:
                        w.expected("axis", "[0, 0, 1] or [0, 0, -1] in 2D (or no axis)", cfg["axis"])
                    omega = omega * float(np.sign(axis[2]))
            else:
                axis = np.array([0.0, 0.0, 1.0])
            return _Rotation(dim, start, center, axis, omega)
        if kind == "oscillation":
            amp = w.number(cfg, "amplitude", "m", positive=True)
            freq = w.number(cfg, "frequency", "Hz", positive=True)
            direction = w.vector(cfg, "direction", dim, "-", nonzero=True)
            phase = w.number(cfg, "phase", "deg", default=0.0)
            return _Oscillation(dim, start, center, amp, freq, direction / np.linalg.norm(direction), phase)
        # table
        f = cfg["file"]
        if not isinstance(f, (str, Path)) or not str(f).strip():
            w.expected("file", "a CSV file path (relative to the case file)", f)
        path = Path(f)
        if not path.is_absolute():
            path = Path(base_dir if base_dir is not None else Path.cwd()) / path
        times, disp, angles = _read_table(path, dim, w)
        return _Table(dim, start, center, times, disp, angles, path, w)

    # ---- the motion of one type on its own clock (overridden)
    def _local(self, tau: float):
        """(R, d, W, d_dot) at tau >= 0: rotation about the center, displacement, spin, d'."""
        d = self.dim
        return np.eye(d), np.zeros(d), np.zeros((d, d)), np.zeros(d)

    def _state(self, t):
        t = float(t)
        if not math.isfinite(t):
            raise ValueError(f"time must be finite, got {t!r}")
        tau = t - self.start_time
        if tau < 0.0:
            R, d, _, _ = self._local(0.0)
            n = self.dim
            return R, d, np.zeros((n, n)), np.zeros(n)
        return self._local(tau)

    # ---- public API
    def pose(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(rot, trans)`` at time t [s]: ``x_world = rot @ x_0 + trans``."""
        R, d, _, _ = self._state(t)
        c = self._c
        return R, c - R @ c + d

    def velocity_field(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(lin, spin)`` at time t [s]: the wall's velocity at world point x is ``lin + spin @ x``."""
        _, d, W, d_dot = self._state(t)
        return d_dot - W @ (self._c + d), W

    def reference_point(self, t) -> np.ndarray:
        """The torque reference point at time t: ``center`` carried with the wall's translation
        (fixed for a rotation); without a center, the origin moved with the wall."""
        _, d, _, _ = self._state(t)
        return self._c + d

    def max_speed(self, lo, hi) -> float:
        """An upper bound on |v| [m/s] over all times for the points of the box lo..hi, read
        either as world points (e.g. the domain) or as wall points in the wall's own frame."""
        corners = _corners(lo, hi)
        if corners.shape[1] != self.dim:
            raise ValueError(f"lo, hi must have {self.dim} components")
        return float(self._max_speed(corners))

    def _max_speed(self, corners) -> float:
        return 0.0

    @property
    def moving(self) -> bool:
        return self.type != "static"

    def slides_along(self, normal, tol: float = 1e-9) -> bool:
        """Whether the motion keeps every plane of this unit normal in place (a plate sliding
        along itself: the geometry stays, only its surface velocity acts)."""
        return False


SLIDING_TOLERANCE = 1e-9  # |cos| between a sliding motion and the plane normal counted as 0


class _Translation(Motion):
    type = "translation"

    def __init__(self, dim, start_time, center, velocity):
        super().__init__(dim, start_time, center)
        self.velocity = np.asarray(velocity, dtype=float)

    def _local(self, tau):
        n = self.dim
        return np.eye(n), self.velocity * tau, np.zeros((n, n)), self.velocity.copy()

    def _max_speed(self, corners):
        return np.linalg.norm(self.velocity)

    def slides_along(self, normal, tol=SLIDING_TOLERANCE):
        speed = np.linalg.norm(self.velocity)
        return speed == 0.0 or abs(float(np.dot(self.velocity, normal))) <= tol * speed


class _Rotation(Motion):
    type = "rotation"

    def __init__(self, dim, start_time, center, axis, omega):
        super().__init__(dim, start_time, center)
        self.axis = np.asarray(axis, dtype=float)  # unit; 2D: the sign is folded into omega
        self.angular_velocity = float(omega)
        self._W = omega * _J2 if dim == 2 else omega * _skew3(self.axis)

    def _local(self, tau):
        angle = self.angular_velocity * tau
        R = _rot2(angle) if self.dim == 2 else _rot3(self.axis * angle)
        return R, np.zeros(self.dim), self._W.copy(), np.zeros(self.dim)

    def _max_speed(self, corners):
        # |W (x - c)| is convex in x, so its maximum over the box is at a corner; the same
        # bound holds for wall points (a rotation about the axis keeps the distance to it)
        return max(np.linalg.norm(self._W @ (x - self._c)) for x in corners)

    def slides_along(self, normal, tol=SLIDING_TOLERANCE):
        # 3D: turning about an axis along the normal keeps the plane; in 2D a line cannot turn in place
        return self.dim == 3 and abs(abs(float(np.dot(self.axis, normal))) - 1.0) <= tol


class _Oscillation(Motion):
    type = "oscillation"

    def __init__(self, dim, start_time, center, amplitude, frequency, direction, phase_deg):
        super().__init__(dim, start_time, center)
        self.amplitude, self.frequency = float(amplitude), float(frequency)
        self.direction = np.asarray(direction, dtype=float)
        self.phase = float(phase_deg)

    def _local(self, tau):
        n = self.dim
        w = 2.0 * math.pi * self.frequency
        arg = w * tau + math.radians(self.phase)
        return (np.eye(n), self.amplitude * math.sin(arg) * self.direction, np.zeros((n, n)),
                self.amplitude * w * math.cos(arg) * self.direction)

    def _max_speed(self, corners):
        return 2.0 * math.pi * self.frequency * self.amplitude

    def slides_along(self, normal, tol=SLIDING_TOLERANCE):
        return abs(float(np.dot(self.direction, normal))) <= tol


def _read_table(path: Path, dim: int, w: _MotionCheck):
    """Parse a motion CSV; returns times (n,), displacements (n, D), angles (n,) or (n, 3) [deg]."""
    names = _TABLE_COLUMNS[dim]
    head = ", ".join(names)

    def fail(line, text):
        place = f"{path}" + (f", line {line}" if line else "")
        w.refuse("file", f"{place}: {text}")

    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        w.refuse("file", f"expected an existing CSV file, no such file: {path}")
    except (IsADirectoryError, PermissionError, UnicodeDecodeError, OSError) as exc:
        w.refuse("file", f"expected a readable CSV text file, cannot read {path}: {type(exc).__name__}")

    header_seen = False
    rows, lines = [], []
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        cells = [c.strip() for c in s.split(",")]
        if not header_seen:
            got = [_UNIT_SUFFIX.sub("", c).lower() for c in cells]
            if got != list(names):
                if all(_MotionCheck.is_number(_to_float(c)) for c in cells):
                    fail(n, f"expected a header row '{head}' before the numbers, got {s!r}")
                fail(n, f"expected the header row '{head}' ({dim}D), got {s!r}")
            header_seen = True
            continue
        if len(cells) != len(names):
            fail(n, f"expected {len(names)} comma-separated numbers ({head}), got {len(cells)} columns: {s!r}")
        vals = []
        for name, c in zip(names, cells):
            v = _to_float(c)
            if v is None:
                fail(n, f"column '{name}': expected a number, got {c!r}")
            if not math.isfinite(v):
                fail(n, f"column '{name}': expected a finite number, got {c!r}")
            vals.append(v)
        if rows and not vals[0] > rows[-1][0]:
            fail(n, f"times must be strictly increasing: time {vals[0]:g} s after {rows[-1][0]:g} s "
                    f"(line {lines[-1]})")
        rows.append(vals)
        lines.append(n)
    if not header_seen:
        fail(None, f"expected a header row '{head}' and at least 2 rows of numbers, found none")
    if len(rows) < 2:
        fail(None, f"expected at least 2 rows of numbers after the header, got {len(rows)}")
    a = np.array(rows, dtype=float)
    if dim == 3:
        jump = np.abs(np.diff(a[:, 4:7], axis=0)).max(axis=1)
        bad = np.nonzero(jump >= 180.0)[0]
        if bad.size:
            k = int(bad[0])
            fail(lines[k + 1], f"expected each Euler angle to change by less than 180 deg from the previous "
                               f"row (line {lines[k]}), got {jump[k]:g} deg; add rows in between")
    return a[:, 0].copy(), a[:, 1:1 + dim].copy(), (a[:, 3].copy() if dim == 2 else a[:, 4:7].copy())


def _to_float(c: str):
    try:
        return float(c)
    except ValueError:
        return None


class _Table(Motion):
    type = "table"

    def __init__(self, dim, start_time, center, times, disp, angles_deg, path, w: _MotionCheck | None = None):
        super().__init__(dim, start_time, center)
        self.file = Path(path)
        self.times = np.asarray(times, dtype=float)
        self.displacements = np.asarray(disp, dtype=float)
        self.angles = np.asarray(angles_deg, dtype=float)  # [deg], (n,) in 2D, (n, 3) Euler x-y-z in 3D
        dt = np.diff(self.times)
        self._d_dot = np.diff(self.displacements, axis=0) / dt[:, None]
        if dim == 2:
            theta = np.radians(self.angles)
            self._theta = theta
            self._omega = np.diff(theta) / dt                       # (n-1,) [rad/s]
            self._W = self._omega[:, None, None] * _J2               # (n-1, 2, 2)
        else:
            from scipy.spatial.transform import Rotation

            rot = Rotation.from_euler("XYZ", self.angles, degrees=True)  # R = Rx Ry Rz
            self._R = rot.as_matrix()                                # (n, 3, 3)
            step = rot[1:] * rot[:-1].inv()                          # R_k+1 R_k^T (world frame)
            self._omega = step.as_rotvec() / dt[:, None]             # (n-1, 3) [rad/s]
            self._W = np.array([_skew3(o) for o in self._omega])     # (n-1, 3, 3)

    def _rot_at(self, k, s):
        if self.dim == 2:
            return _rot2(self._theta[k] + s * self._omega[k])
        if s == 0.0:
            return self._R[k].copy()
        return _rot3(self._omega[k] * s) @ self._R[k]

    def _local(self, tau):
        n, t = self.dim, self.times
        zero_w, zero_v = np.zeros((n, n)), np.zeros(n)
        if tau < t[0]:
            return self._rot_at(0, 0.0), self.displacements[0].copy(), zero_w, zero_v
        if tau >= t[-1]:
            last = len(t) - 1
            R = _rot2(self._theta[last]) if n == 2 else self._R[last].copy()
            return R, self.displacements[last].copy(), zero_w, zero_v
        k = int(np.searchsorted(t, tau, side="right")) - 1
        s = tau - t[k]
        d = self.displacements[k] + s * self._d_dot[k]
        return self._rot_at(k, s), d, self._W[k].copy(), self._d_dot[k].copy()

    def _max_speed(self, corners):
        # within row interval k, v(x) = d' + W (x - c - d(t)) is affine in (x, t): its norm is
        # largest at a box corner and an end of the interval. For wall points in the wall's
        # frame |v| <= |d'| + |w| |x_0 - c|.
        best = 0.0
        c = self._c
        reach = max(np.linalg.norm(x - c) for x in corners)
        for k in range(len(self.times) - 1):
            W, v0 = self._W[k], self._d_dot[k]
            wnorm = math.sqrt(0.5 * float(np.sum(W * W)))  # |w| from its skew matrix
            best = max(best, float(np.linalg.norm(v0)) + wnorm * reach)
            for d in (self.displacements[k], self.displacements[k + 1]):
                for x in corners:
                    best = max(best, float(np.linalg.norm(v0 + W @ (x - c - d))))
        return best


# --------------------------------------------------------------------------- free bodies

DOF_NAMES = {2: ("x", "y", "rz"), 3: ("x", "y", "z", "rx", "ry", "rz")}
_HINGE_KEYS = {2: ("point", "axis"), 3: ("point", "axis")}
_SPRING_KEYS = ("anchor", "stiffness", "damping", "rest_length", "attachment", "compression")


class FreeBody(Motion):
    """The keys of a ``free`` motion, validated (units SI; 2D masses and inertias per m depth).

    Attributes: ``density`` [kg/m3] or ``mass`` [kg] (one of them, the other None),
    ``center_of_mass`` ((D,) [m] or None), ``inertia`` (2D float, 3D (3, 3) [kg m2], or None),
    ``velocity`` ((D,) [m/s]), ``angular_velocity`` (2D float, 3D (3,) [rad/s]), ``locked``
    (tuple of names from :data:`DOF_NAMES`), ``hinge`` (None or {"point": (D,), "axis": (3,)
    unit}), ``spring`` (None or {"anchor", "stiffness", "damping", "rest_length" (None: the
    initial length), "attachment" (None: the centre of mass), "compression"}),
    ``contact_stiffness_factor``, ``contact_damping_factor``, ``friction``.

    As a :class:`Motion` it is the pose at t = 0 (the geometry as written, at rest); the
    run's :class:`.bodies.BodySet` gives the pose and velocity of each step.
    """

    type = "free"

    @classmethod
    def from_config(cls, cfg, dim, start, w: _MotionCheck) -> "FreeBody":
        b = cls(dim, start)
        if ("density" in cfg) == ("mass" in cfg):
            w.refuse("density", "expected exactly one of 'density' [kg/m3] and 'mass' [kg"
                     + (" per m depth" if dim == 2 else "") + "] for type 'free'"
                     + (", got both" if "density" in cfg else ", got neither"))
        b.density = w.number(cfg, "density", "kg/m3", positive=True) if "density" in cfg else None
        b.mass = w.number(cfg, "mass", "kg", positive=True) if "mass" in cfg else None
        b.center_of_mass = w.vector(cfg, "center_of_mass", dim, "m") if "center_of_mass" in cfg else None
        b.inertia = cls._inertia(cfg, dim, w) if "inertia" in cfg else None
        b.velocity = w.vector(cfg, "velocity", dim, "m/s") if "velocity" in cfg else np.zeros(dim)
        if dim == 2:
            b.angular_velocity = w.number(cfg, "angular_velocity", "rad/s", default=0.0)
        else:
            b.angular_velocity = (w.vector(cfg, "angular_velocity", 3, "rad/s") if "angular_velocity" in cfg
                                  else np.zeros(3))
        names = DOF_NAMES[dim]
        locked = cfg.get("locked", [])
        if not isinstance(locked, (list, tuple)) or not all(isinstance(n, str) for n in locked):
            w.expected("locked", "a list of degree-of-freedom names (" + ", ".join(names) + ")", locked)
        for n in locked:
            if n not in names:
                w.refuse("locked", f"expected names from {', '.join(names)} ({dim}D), got {n!r}{did_you_mean(n, names)}")
        if len(set(locked)) != len(locked):
            w.refuse("locked", f"expected each name once, got {list(locked)}")
        b.locked = tuple(locked)
        b.hinge = cls._hinge(cfg, dim, w) if "hinge" in cfg else None
        if b.hinge is not None and b.locked:
            w.refuse("hinge", "expected either 'hinge' or 'locked', not both (a hinge locks every other degree "
                              "of freedom)")
        if b.hinge is not None and "velocity" in cfg:
            w.refuse("velocity", "not with a hinge: a hinged body's velocity follows from its angular velocity "
                                 "about the axis (give angular_velocity)")
        if b.hinge is not None and dim == 3 and np.linalg.norm(np.cross(b.angular_velocity, b.hinge["axis"])) > \
                1e-12 * max(1.0, float(np.linalg.norm(b.angular_velocity))):
            w.refuse("angular_velocity", "expected an initial angular velocity along the hinge axis "
                                         f"{b.hinge['axis'].round(6).tolist()}, got {b.angular_velocity.tolist()}")
        for axis, name in enumerate(names):
            initial = (b.velocity[axis] if axis < dim else
                       b.angular_velocity if dim == 2 else b.angular_velocity[axis - 3])
            if name in b.locked and initial != 0.0:
                w.refuse("locked", f"'{name}' is locked but the initial "
                         f"{'velocity' if axis < dim else 'angular_velocity'} has a non-zero {name} component")
        b.spring = cls._spring(cfg, dim, w) if "spring" in cfg else None
        b.contact_stiffness_factor = w.number(cfg, "contact_stiffness_factor", "-", positive=True, default=1.0)
        b.contact_damping_factor = w.number(cfg, "contact_damping_factor", "-", nonneg=True, default=0.5)
        b.friction = w.number(cfg, "friction", "-", nonneg=True, default=0.3)
        return b

    @staticmethod
    def _inertia(cfg, dim, w):
        v = cfg["inertia"]
        if dim == 2:
            return w.number(cfg, "inertia", "kg m2 per m", positive=True)
        what = "three principal moments [kg m2] or a symmetric positive definite 3x3 matrix"
        if isinstance(v, (list, tuple)) and len(v) == 3 and all(w.is_number(c) for c in v):
            m = np.diag([float(c) for c in v])
        elif (isinstance(v, (list, tuple)) and len(v) == 3
              and all(isinstance(r, (list, tuple)) and len(r) == 3 and all(w.is_number(c) for c in r) for r in v)):
            m = np.array(v, dtype=float)
        else:
            w.expected("inertia", what, v)
        if not np.allclose(m, m.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(m).max()))) or \
                not np.all(np.linalg.eigvalsh(0.5 * (m + m.T)) > 0):
            w.expected("inertia", what, v)
        return 0.5 * (m + m.T)

    @staticmethod
    def _table(cfg, key, known, w):
        t = cfg[key]
        if not isinstance(t, Mapping):
            w.expected(key, "a table {" + ", ".join(known) + "}", t)
        for k in t:
            if k not in known:
                w.refuse(f"{key}.{k}", f"unknown key{did_you_mean(k, known)} (known keys: {', '.join(known)})")
        return dict(t)

    @classmethod
    def _hinge(cls, cfg, dim, w):
        t = cls._table(cfg, "hinge", _HINGE_KEYS[dim], w)
        sub = _SubCheck(w, "hinge")
        if "point" not in t:
            w.refuse("hinge.point", "missing: the point the hinge axis passes through [m]")
        point = sub.vector(t, "point", dim, "m")
        if dim == 2:
            if "axis" in t:
                axis = sub.vector(t, "axis", 3, "-", nonzero=True)
                if abs(axis[0]) > 1e-12 * np.linalg.norm(axis) or abs(axis[1]) > 1e-12 * np.linalg.norm(axis):
                    w.expected("hinge.axis", "[0, 0, 1] or [0, 0, -1] in 2D (or no axis)", t["axis"])
            return {"point": point, "axis": np.array([0.0, 0.0, 1.0])}
        if "axis" not in t:
            w.refuse("hinge.axis", "missing: the hinge's axis direction (3D)")
        axis = sub.vector(t, "axis", 3, "-", nonzero=True)
        return {"point": point, "axis": axis / np.linalg.norm(axis)}

    @classmethod
    def _spring(cls, cfg, dim, w):
        t = cls._table(cfg, "spring", _SPRING_KEYS, w)
        sub = _SubCheck(w, "spring")
        for k in ("anchor", "stiffness"):
            if k not in t:
                w.refuse(f"spring.{k}", "missing: required in a spring (anchor [m], stiffness [N/m])")
        out = {"anchor": sub.vector(t, "anchor", dim, "m"),
               "stiffness": sub.number(t, "stiffness", "N/m", positive=True),
               "damping": sub.number(t, "damping", "N s/m", nonneg=True, default=0.0),
               "rest_length": sub.number(t, "rest_length", "m", nonneg=True) if "rest_length" in t else None,
               "attachment": sub.vector(t, "attachment", dim, "m") if "attachment" in t else None,
               "compression": t.get("compression", False)}
        if not isinstance(out["compression"], bool):
            w.expected("spring.compression", "true or false", out["compression"])
        return out

    def _max_speed(self, corners) -> float:
        return 0.0  # not known before the run: no fast-wall warning


class _SubCheck(_MotionCheck):
    """The checks of a sub-table of a motion (motion.hinge.point, ...)."""

    def __init__(self, parent: _MotionCheck, table: str):
        super().__init__(parent.source, parent.wall_name, parent.index)
        self.table = table

    def at(self, key: str | None = None) -> str:
        return super().at(f"{self.table}.{key}" if key else self.table)
