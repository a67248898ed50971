"""Build a run from a validated case: host-side checks, wall geometry and voxelisation,
seeding, then the Taichi fields and the objects of the step (a two-phase build: count and
check everything before Taichi allocates anything).

:func:`build` returns :class:`Parts`; :class:`taichi_sph.simulation.Simulation` steps them.
"""

from __future__ import annotations

import contextlib
import math
import os
from dataclasses import dataclass

import numpy as np

from . import backend
from .config import CaseError
from .equations.scheme import WeaklyCompressibleScheme
from .integrator import Midpoint, Stepper
from .neighbors import CellGrid
from .kernels import SmoothingKernel
from .parameters import Constants, Parameters
from .plan import constants_of, contact_reach, kernel_of
from .probes import ProbeSet
from .seeding import block_box, lattice_counts, seed
from .state import ParticleState
from .walls.build import WallInputError, grid_nodes, prepare_walls, voxelise_walls
from .walls.cutting import ThinWalls
from .walls.field import WallSet
from .walls.host import WallHost
from .walls.interaction import WallInteraction
from .walls.snapshot import ContactSnapshot

MEMORY_FRACTION = 0.8  # a case may plan for at most this share of the machine's memory
HOST_BYTES_PER_ELEMENT = 400  # seeding arrays (float64) plus the Taichi fields, per element
HOST_BYTES_PER_NODE = 8 * 4 * 6  # float64 closest-point temporaries while voxelising, per node
SNAPSHOT_CONTACTS_PER_ELEMENT = 3  # room for wall-load contacts: an element in a corner touches <= 3 walls


@dataclass
class InitialState:
    """The seeded elements (numpy, SI): positions (N, D) [m], velocities (N, D) [m/s],
    densities (N,) [kg/m^3], temperatures (N,) [K] or None."""

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    temperature: np.ndarray | None


@dataclass
class Parts:
    """Everything a built run consists of."""

    backend: str
    consts: Constants
    params: Parameters
    kernel: SmoothingKernel
    state: ParticleState
    grid: CellGrid
    walls: WallHost
    scheme: WeaklyCompressibleScheme
    stepper: Stepper
    probes: ProbeSet
    initial: InitialState
    reach: float  # [m] contact range the wall grids were built for
    warnings: list


def build(cfg, arch: str = "auto", precision: str = "f32", wall_cache=None,
          scheme_class=WeaklyCompressibleScheme) -> Parts:
    """All parts of a run of the validated case `cfg` (see Simulation for the arguments)."""
    dim = cfg.case.dimension
    warnings: list[str] = []
    kernel = kernel_of(cfg)
    reach = contact_reach(cfg, kernel)
    with wall_input_errors():
        geometry = prepare_walls(cfg, reach, warnings)
    check_element_count(cfg, geometry)
    check_wall_memory(cfg, geometry)

    arch_name = backend.init(arch, precision)
    real = backend.real_dtype()
    voxelise_walls(geometry, reach, cache_dir=wall_cache)
    x0, v0, rho0, temp0 = seed(cfg, geometry, warnings)
    n = len(x0)
    consts = constants_of(cfg, kernel)
    thermal = consts.thermal
    state = ParticleState(dim, n, real, thermal=thermal)
    # on the CPU a stable (serial) binning pass costs ~2 % and makes runs repeatable
    grid = CellGrid(dim, cfg.domain.min, cfg.domain.max, kernel.radius, cfg.domain.periodic, n,
                    stable=arch_name in ("x64", "arm64"))
    params = Parameters(dim, real, len(cfg.walls))
    params.fill(consts, cfg.fluid, cfg.method, cfg.walls)

    surfaces = [(sf, k) for k, wg in enumerate(geometry) for sf in wg.surfaces]
    motions = [w.motion for w in cfg.walls]
    wall_set = WallSet(dim, [sf.grid for sf, _ in surfaces], [sf.side for sf, _ in surfaces],
                       [k for _, k in surfaces], len(cfg.walls), real, moving=any(m is not None for m in motions))
    interaction = None
    snapshot = None
    if wall_set.n_surfaces:
        boxes = [None if geometry[k].moving else (sf.lo, sf.hi) for sf, k in surfaces]
        interaction = WallInteraction(consts, params, state, grid, kernel, wall_set, cfg.walls, cfg.method, real,
                                      surface_boxes=boxes)
        if cfg.output.wall_loads:
            snapshot = ContactSnapshot(interaction, state, SNAPSHOT_CONTACTS_PER_ELEMENT * n, real)
    walls = WallHost(cfg, geometry, wall_set, interaction, snapshot)
    midpoint = Midpoint(state, real)
    thin_walls = ThinWalls(dim, state, wall_set, cfg.walls, real)
    scheme = scheme_class(consts, params, state, grid, kernel, real, midpoint, thin_walls, interaction)
    stepper = Stepper(consts, params, state, grid, scheme, midpoint, real, interaction)
    probes = ProbeSet(dim, cfg.probes, state, grid, kernel, consts.mass, real, t_ref=consts.t_ref)
    initial = InitialState(x0, v0, rho0, temp0 if thermal else None)
    return Parts(backend=arch_name, consts=consts, params=params, kernel=kernel, state=state, grid=grid,
                 walls=walls, scheme=scheme, stepper=stepper, probes=probes, initial=initial, reach=reach,
                 warnings=warnings)


def _memory_bytes() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not POSIX: assume a laptop
        return 8 << 30


@contextlib.contextmanager
def wall_input_errors():
    """Bad wall input (WallInputError) surfaces as the CaseError it is."""
    try:
        yield
    except WallInputError as exc:
        raise CaseError(str(exc)) from None


def check_element_count(cfg, walls) -> None:
    """CaseError when the fluid blocks need more memory than the machine has."""
    s0 = cfg.method.element_size
    n = 0
    for b in cfg.fluid_blocks:
        lo, hi = block_box(cfg, b, walls)
        n += math.prod(lattice_counts(lo, np.maximum(hi, lo + s0), s0))
    need = n * HOST_BYTES_PER_ELEMENT
    if need > MEMORY_FRACTION * _memory_bytes():
        raise CaseError(f"{cfg.source}: [method] element_size: expected a spacing whose {n:.3g} elements fit in "
                        f"memory (~{need / 2**30:.3g} GiB needed, {_memory_bytes() / 2**30:.3g} GiB here), "
                        f"got {cfg.method.element_size!r}")


def check_wall_memory(cfg, walls) -> None:
    """CaseError for a wall whose grid does not fit in memory while it is built."""
    for k, w in enumerate(walls):
        nodes = grid_nodes([w])
        need = nodes * HOST_BYTES_PER_NODE
        if need > MEMORY_FRACTION * _memory_bytes():
            raise CaseError(f"{cfg.source}: [[walls]] #{k + 1} ('{w.name}') voxel_size: expected a voxel whose "
                            f"{nodes:.3g} grid nodes fit in memory (~{need / 2**30:.3g} GiB needed, "
                            f"{_memory_bytes() / 2**30:.3g} GiB here), got {w.config.voxel_size!r}")
