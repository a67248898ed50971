"""Every exception of taichi_sph, in one place.

Imports nothing of Taichi or numpy, so that the CLI, the case-file checks and anything
that only catches these can import them before (or without) Taichi.

Input errors (:class:`CaseError`, :class:`BackendUnavailable`, :class:`WallInputError`,
:class:`MeshError`, :class:`RenderError`) are ValueErrors with a one-line message; the CLI
prints it and exits with status 2.  :class:`SimulationError` and
:class:`ViewerUnavailable` are RuntimeErrors.  The old import paths
(``taichi_sph.config.CaseError``, ``taichi_sph.walls.mesh.MeshError``, ...) name the
same classes.
"""

from __future__ import annotations


class CaseError(ValueError):
    """A case file (or dict) that cannot be run; the message names file and key."""


class BackendUnavailable(ValueError):
    """The asked-for arch cannot run here (bad input, not a run failure)."""


class WallInputError(ValueError):
    """A wall that cannot be built; the message names the file and the key."""


class MeshError(ValueError):
    """A wall mesh file that cannot be used; the message names the file."""


class SimulationError(RuntimeError):
    """The run cannot go on (non-finite values, every element lost)."""


class RenderError(ValueError):
    """Bad arguments or an unusable run directory; the one-line message names the argument."""


class RenderWarning(UserWarning):
    """Something adjusted on the way, e.g. the size rounded up to even numbers for an mp4."""


class ViewerUnavailable(RuntimeError):
    """No window can be shown (no display, or the window system refused); one-line message."""
