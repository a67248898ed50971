"""The output fields, named once: what a frame holds, what the renderer and the viewer colour by.

    from taichi_sph import fields
    fields.field_names(sim.config)        # ["speed", "pressure", "density"] (+ temperature, y_plus)
    fields.field_values(sim, "pressure")  # (N,) float [Pa] of the live elements
    fields.field_label("speed")           # "speed [m/s]"
    fields.frame_arrays(sim)              # {"velocity": (N, D), "pressure": (N,), ...} for a frame file

Per-element fields (:data:`FIELDS`, in this order):

    speed        [m/s]    |velocity|; the frames hold the vector, point array ``velocity``
    pressure     [Pa]     from the equation of state
    density      [kg/m3]
    temperature  [K]      with [thermal] enabled = true
    y_plus       [-]      y+ of the element's nearest no-slip wall contact of the last step,
                          NaN for elements touching none; listed (and written to the frames)
                          when a wall is not free slip, readable always (all NaN then)

Wall-surface fields (:data:`WALL_FIELDS`, the cell arrays of ``walls/<wall>_NNNNNN.vtp``
with ``[output] wall_loads = true``): pressure [Pa], shear [Pa] (a vector, coloured by its
magnitude), contacts [-].

Each field's values come from the Simulation's public read-out methods only
(``velocities()``, ``pressures()``, ``densities()``, ``temperatures()``, ``y_plus()``);
availability from its config.  This module imports neither Taichi nor pyvista.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .errors import did_you_mean
from .walls.law_registry import WALL_LAWS


def _always(config) -> bool:
    return True


def _thermal(config) -> bool:
    return bool(config.thermal.enabled)


def _no_slip_wall(config) -> bool:
    return any(WALL_LAWS[w.boundary_type].no_slip for w in config.walls)


@dataclass(frozen=True)
class Field:
    """One per-element output field.

    get(sim) -> (N,) values as the Simulation returns them (field_values makes them float);
    available(config): listed, written to the frames and shown for a case with this config;
    readable(config): field_values accepts it (None: the same as available);
    array: the name of the frame's point array that holds it; frame(sim): that array as the
    Simulation returns it, precision kept (None: get(sim))."""

    name: str
    unit: str
    description: str
    get: Callable
    available: Callable = _always
    readable: Callable | None = None
    array: str | None = None
    frame: Callable | None = None

    @property
    def array_name(self) -> str:
        return self.array or self.name

    def can_read(self, config) -> bool:
        return bool((self.readable or self.available)(config))

    def frame_values(self, sim) -> np.ndarray:
        return (self.frame or self.get)(sim)


@dataclass(frozen=True)
class WallField:
    """One per-face array of the wall-load surfaces; colour: offered by ``--walls-field``."""

    name: str
    unit: str
    description: str
    colour: bool = True


FIELDS: dict[str, Field] = {f.name: f for f in (
    Field("speed", "m/s", "element speed |velocity|", lambda sim: np.linalg.norm(sim.velocities(), axis=1),
          array="velocity", frame=lambda sim: sim.velocities()),
    Field("pressure", "Pa", "pressure (equation of state)", lambda sim: sim.pressures()),
    Field("density", "kg/m3", "density", lambda sim: sim.densities()),
    Field("temperature", "K", "temperature (thermal model)", lambda sim: sim.temperatures(), available=_thermal),
    Field("y_plus", "-", "y+ of the nearest no-slip wall contact (NaN away from no-slip walls)",
          lambda sim: sim.y_plus(), available=_no_slip_wall, readable=_always),
)}

WALL_FIELDS: dict[str, WallField] = {f.name: f for f in (
    WallField("pressure", "Pa", "normal push on the wall over the face area"),
    WallField("shear", "Pa", "tangential traction (coloured by its magnitude)"),
    WallField("contacts", "-", "contacts assigned to the face", colour=False),
)}

FIELD_ORDER = tuple(FIELDS)
# units by field name and by frame array name ("velocity")
UNITS = {**{f.name: f.unit for f in FIELDS.values()}, **{f.array_name: f.unit for f in FIELDS.values()}}
WALL_UNITS = {f.name: f.unit for f in WALL_FIELDS.values()}


def _config(obj):
    """A Simulation's config, or the config itself."""
    return getattr(obj, "config", obj)


def field_names(config) -> list[str]:
    """The fields of a case (its validated config, or a Simulation), in FIELD_ORDER: speed,
    pressure, density, then temperature with [thermal] and y_plus with a wall that is not free slip."""
    cfg = _config(config)
    return [name for name, f in FIELDS.items() if f.available(cfg)]


def field_label(name: str) -> str:
    """A field (or frame array) name with its unit: "speed [m/s]"; unknown names as they are."""
    unit = UNITS.get(name)
    return f"{name} [{unit}]" if unit else name


def wall_field_label(name: str) -> str:
    """The colour bar title of a wall-load array: "wall pressure [Pa]"."""
    unit = WALL_UNITS.get(name)
    return f"wall {name}" + (f" [{unit}]" if unit else "")


def wall_field_names() -> list[str]:
    """The wall-load arrays to colour walls by (``--walls-field``): pressure, shear."""
    return [name for name, f in WALL_FIELDS.items() if f.colour]


def array_name(name: str) -> str:
    """The frame point array that holds field `name` ("speed" -> "velocity"); other names unchanged."""
    f = FIELDS.get(name)
    return f.array_name if f is not None else name


def suggestion(name: str, names) -> str:
    """``"; did you mean 'speed'?"`` for a mistyped field name among `names` (a field given by
    its frame array's name, "velocity", points to the field that reads it, "speed")."""
    names = list(names)
    for n in names:
        f = FIELDS.get(n)
        if f is not None and f.array_name == name and n != name:
            return f"; did you mean '{n}' (the magnitude of the '{name}' array)?"
    return did_you_mean(name, names)


def field_values(sim, name: str) -> np.ndarray:
    """(N,) float values of field `name` for the live elements of `sim`.

    Raises ValueError("field 'x': expected one of ...") for a field the simulation cannot give."""
    cfg = sim.config
    names = [n for n, f in FIELDS.items() if f.can_read(cfg)]
    if name not in names:
        raise ValueError(f"field {name!r}: no such field for this case{suggestion(name, names)} "
                         f"(fields: {', '.join(names)})")
    return np.asarray(FIELDS[name].get(sim), float)


def frame_arrays(sim) -> dict:
    """{point array name: array} of the available fields for one frame file, precision kept:
    velocity (N, D) [m/s], pressure, density, then temperature and y_plus where available."""
    cfg = sim.config
    return {f.array_name: f.frame_values(sim) for f in FIELDS.values() if f.available(cfg)}


def help_text(names=None) -> str:
    """ "speed [m/s], pressure [Pa], ..." for help texts (default: every field)."""
    return ", ".join(field_label(n) for n in (FIELD_ORDER if names is None else names))
