"""Every exception of taichi_sph, in one place.

Imports nothing of Taichi or numpy, so that the CLI, the case-file checks and anything
that only catches these can import them before (or without) Taichi.

Input errors (:class:`CaseError`, :class:`BackendUnavailable`, :class:`WallInputError`,
:class:`MeshError`, :class:`RenderError`, :class:`CheckpointError`, :class:`StudyError`) are ValueErrors with a
one-line message; the CLI prints it and exits with status 2.  :class:`SimulationError`,
:class:`OutputError` and :class:`ViewerUnavailable` are RuntimeErrors (exit status 1).  The old import paths
(``taichi_sph.config.CaseError``, ``taichi_sph.walls.mesh.MeshError``, ...) name the
same classes.

Input errors name where they are the same way, with :func:`where` (``[fluid] viscosity``,
``[[walls]] #2 ('tank') motion.type``) and :class:`Checker`.
"""

from __future__ import annotations

import difflib
from typing import NoReturn


class CaseError(ValueError):
    """A case file (or dict) that cannot be run; the message names file and key."""


class StudyError(CaseError):
    """A study file (or study directory) that cannot be used; the message names the file and the key."""


class CollectError(ValueError):
    """An output that a finished run of a study does not have; the message names the collect
    entry and the file."""


class BackendUnavailable(ValueError):
    """The asked-for arch cannot run here (bad input, not a run failure)."""


class WallInputError(ValueError):
    """A wall that cannot be built; the message names the file and the key."""


class MeshError(ValueError):
    """A wall mesh file that cannot be used; the message names the file."""


class SimulationError(RuntimeError):
    """The run cannot go on (non-finite values, every element lost)."""


class BodyLeftDomain(SimulationError):
    """A free body's centre of mass left the domain box (the run stops with files kept)."""
    stopped = "body_left_domain"  # summary.json's "stopped"


class CapacityFull(SimulationError):
    """An inlet found no room for a new element: the element capacity is full (files kept)."""
    stopped = "capacity_full"  # summary.json's "stopped"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (missing, corrupt, of another build); names the file."""


class OutputError(RuntimeError):
    """A file of the run could not be written (disk full, no permission); the message names
    the path, and the files written before it are intact."""


class RenderError(ValueError):
    """Bad arguments or an unusable run directory; the one-line message names the argument."""


class RenderWarning(UserWarning):
    """Something adjusted on the way, e.g. the size rounded up to even numbers for an mp4."""


class ViewerUnavailable(RuntimeError):
    """No window can be shown (no display, or the window system refused); one-line message."""


# --------------------------------------------------------------------------- suggestions

def did_you_mean(word, options) -> str:
    """``"; did you mean 'x'?"`` for the option closest to a mistyped `word` (difflib), or
    ``""`` when none is close.

    >>> did_you_mean("element_sise", ["element_size", "kernel"])
    "; did you mean 'element_size'?"
    >>> did_you_mean("zzz", ["speed"])
    ''
    """
    if not isinstance(word, str):
        return ""
    options = [str(o) for o in options]
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    if not close:  # a different case or separators ("Free-Slip")
        norm = {o.lower().replace("-", "_").replace(" ", "_"): o for o in options}
        close = [norm[k] for k in [word.lower().replace("-", "_").replace(" ", "_")] if k in norm]
    return f"; did you mean '{close[0]}'?" if close else ""


# --------------------------------------------------------------------------- locations

def where(section: str, index: int | None = None, name: str | None = None, key: str | None = None,
          array: bool = False) -> str:
    """Where in a case an input error is, as every message names it: the section, for an
    entry of an ``[[array]]`` section its number (``index + 1``) and name, then the key.

    >>> where("fluid", key="viscosity")
    '[fluid] viscosity'
    >>> where("walls", 1, "tank", "motion.type", array=True)
    "[[walls]] #2 ('tank') motion.type"
    >>> where("walls", name="tank", key="motion", array=True)  # the number unknown
    "[[walls]] 'tank' motion"
    >>> where("fluid_blocks", 0, array=True)
    '[[fluid_blocks]] #1'

    ``index`` and ``name`` (None: not shown) apply to array sections only.
    """
    if array:
        label = f"[[{section}]]"
        if index is not None:
            label += f" #{index + 1}" + (f" ('{name}')" if name is not None else "")
        elif name is not None:
            label += f" '{name}'"
    else:
        label = f"[{section}]"
    return f"{label} {key}" if key else label


class Checker:
    """Raises the one-line :class:`CaseError` of an input check, ``<source>: <where>: <text>``
    (``source``: the case file, or ``<dict>``; ``where``: usually from :func:`where`)."""

    def __init__(self, source: str):
        self.source = source

    def error(self, where: str, text: str) -> NoReturn:
        raise CaseError(f"{self.source}: {where}: {text}")

    def fail(self, where: str, expected: str, got=None, show_got: bool = True, options=None) -> NoReturn:
        """``<source>: <where>: expected <expected>, got <got!r>``; without ``, got ...`` when
        ``show_got`` is false; with ``; did you mean 'x'?`` when one of `options` is close to `got`."""
        self.error(where, f"expected {expected}" + (f", got {got!r}" if show_got else "")
                   + (did_you_mean(got, options) if options else ""))
