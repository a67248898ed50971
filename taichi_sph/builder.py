"""Build a run from a validated case: host-side checks, wall geometry and voxelisation,
seeding, then the Taichi fields and the objects of the step (a two-phase build: count and
check everything before Taichi allocates anything).

:func:`build` returns :class:`Parts`; :class:`taichi_sph.simulation.Simulation` steps them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import backend
from .errors import CaseError, where
from .equations.scheme import WeaklyCompressibleScheme
from .equations.shifting import ParticleShifting
from .integrator import Midpoint, Stepper
from .kernels import SmoothingKernel
from .neighbors import CellGrid
from .openings.patch_heat import PatchConduction
from .openings.patches import check_clear_of_walls, patches_of, state_capacity, with_buffers
from .openings.zones import OpenBoundaries
from .parameters import Constants, Parameters
from .plan import constants_of, prepared_walls
from .probes import ProbeSet
from .seeding import seed
from .state import ParticleState
from .walls.bodies import BodySet
from .walls.build import voxelise_walls
from .walls.cutting import ThinWalls
from .walls.field import WallSet
from .walls.kernel_volume import fill_kernel_volume
from .walls.host import WallHost
from .walls.interaction import WallInteraction
from .walls.snapshot import ContactSnapshot
from .walls.wall_probes import WallProbeSet, patch

SNAPSHOT_CONTACTS_PER_ELEMENT = 3  # room for wall-load contacts: an element in a corner touches <= 3 walls


@dataclass
class InitialState:
    """The seeded elements (numpy, SI): positions (N, D) [m], velocities (N, D) [m/s],
    densities (N,) [kg/m^3], temperatures (N,) [K] or None, zones (N,) (FLUID or the open
    boundary whose buffer holds the element) or None without open boundaries."""

    x: np.ndarray
    v: np.ndarray
    rho: np.ndarray
    temperature: np.ndarray | None
    zone: np.ndarray | None = None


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
    wall_probes: WallProbeSet | None
    initial: InitialState
    reach: float  # [m] contact range the wall grids were built for
    warnings: list
    openings: OpenBoundaries | None = None
    patches: list | None = None  # the open boundaries' taichi_sph.openings.patches.Patch


def build(cfg, arch: str = "auto", precision: str = "f32", wall_cache=None,
          scheme_class=WeaklyCompressibleScheme) -> Parts:
    """All parts of a run of the validated case `cfg` (see Simulation for the arguments)."""
    dim = cfg.case.dimension
    warnings: list[str] = []
    kernel, reach, geometry = prepared_walls(cfg, warnings)

    arch_name = backend.init(arch, precision)
    real = backend.real_dtype()
    voxelise_walls(geometry, reach, cache_dir=wall_cache)
    x0, v0, rho0, temp0 = seed(cfg, geometry, warnings)
    patches = patches_of(cfg)
    check_clear_of_walls(cfg, patches, geometry)
    zone0 = None
    if patches:
        x0, v0, rho0, temp0, zone0 = with_buffers(cfg, patches, x0, v0, rho0, temp0, warnings)
    n = state_capacity(cfg, patches, len(x0))
    consts = constants_of(cfg, kernel)
    thermal = consts.thermal
    verlet = cfg.method.time_integrator == "verlet"
    state = ParticleState(dim, n, real, thermal=thermal, history=verlet, zoned=bool(patches))
    # on the CPU a stable (serial) binning pass costs ~2 % and makes runs repeatable
    grid = CellGrid(dim, cfg.domain.min, cfg.domain.max, kernel.radius, cfg.domain.periodic, n,
                    stable=arch_name in ("x64", "arm64"))
    params = Parameters(dim, real, len(cfg.walls))
    params.fill(consts, cfg.fluid, cfg.method, cfg.walls)

    surfaces = [(sf, k) for k, wg in enumerate(geometry) for sf in wg.surfaces]
    motions = [w.motion for w in cfg.walls]
    grids, sides, owners = [sf.grid for sf, _ in surfaces], [sf.side for sf, _ in surfaces], [k for _, k in surfaces]
    corrected = bool(cfg.method.wall_pressure_correction)
    wall_set = WallSet(dim, grids, sides, owners, len(cfg.walls), real, moving=any(m is not None for m in motions),
                       kernel_volume=corrected)
    if corrected and wall_set.n_surfaces:
        for k, seconds in zip(owners, fill_kernel_volume(wall_set, [sf for sf, _ in surfaces], owners, kernel, dim)):
            geometry[k].build_seconds += seconds
    interaction = None
    snapshot = None
    if wall_set.n_surfaces:
        boxes = [None if geometry[k].moving else (sf.lo, sf.hi) for sf, k in surfaces]
        interaction = WallInteraction(consts, params, state, grid, kernel, wall_set, cfg.walls, cfg.method, real,
                                      surface_boxes=boxes)
        if cfg.output.wall_loads:
            snapshot = ContactSnapshot(interaction, state, SNAPSHOT_CONTACTS_PER_ELEMENT * n, real)
    walls = WallHost(cfg, geometry, wall_set, interaction, snapshot)
    if any(getattr(m, "type", None) == "free" for m in motions):
        walls.bodies = BodySet(walls, consts)
    midpoint = None if verlet else Midpoint(state, real)
    thin_walls = ThinWalls(dim, state, wall_set, cfg.walls, real)
    shifting = None
    if cfg.method.particle_shifting > 0.0:
        shifting = ParticleShifting(consts, state, grid, kernel, interaction, cfg.method.particle_shifting, real)
    extras = {"shifting": shifting} if shifting is not None else {}
    if patches and thermal:
        extras["patch_heat"] = PatchConduction(len(patches), consts, params, state, real)
    scheme = scheme_class(consts, params, state, grid, kernel, real, midpoint, thin_walls, interaction, **extras)
    openings = None
    if patches:
        openings = OpenBoundaries(consts, state, grid, kernel, scheme.eos, patches, cfg, real)
    stepper = Stepper(consts, params, state, grid, scheme, midpoint, real, interaction,
                      integrator=cfg.method.time_integrator, euler_interval=cfg.method.verlet_euler_interval,
                      openings=openings)
    probes = ProbeSet(dim, cfg.probes, state, grid, kernel, consts.mass, real, t_ref=consts.t_ref)
    gauges = _wall_probes(cfg, walls, interaction, state, consts.element_size, real)
    initial = InitialState(x0, v0, rho0, temp0 if thermal else None, zone0)
    return Parts(backend=arch_name, consts=consts, params=params, kernel=kernel, state=state, grid=grid,
                 walls=walls, scheme=scheme, stepper=stepper, probes=probes, wall_probes=gauges, initial=initial,
                 reach=reach, warnings=warnings, openings=openings, patches=patches)


def _wall_probes(cfg, walls, interaction, state, s0, real) -> WallProbeSet | None:
    """The [[wall_probes]] gauges, their patches measured on the walls' outlines; a CaseError
    for a gauge that is not on its wall."""
    if not cfg.wall_probes:
        return None
    outlines = walls.outlines()
    index = {w.name: k for k, w in enumerate(cfg.walls)}
    patches = []
    for i, g in enumerate(cfg.wall_probes):
        points, cells = outlines[g.wall]
        wall = walls.geometry[index[g.wall]]
        area, normal, distance, signed = patch(points, cells, g.position, g.radius, wall.own_frame_distance)
        at = f"{cfg.source}: {where('wall_probes', i, g.name, 'position', array=True)}"
        if distance > 0.5 * s0:
            raise CaseError(f"{at}: expected a point on the surface of wall '{g.wall}' (within s0/2 = "
                            f"{0.5 * s0:g} m of it), got {list(g.position)}, {distance:.4g} m from it")
        if interaction is None or area <= 0.0:
            raise CaseError(f"{at}: expected a point where wall '{g.wall}' has a surface the fluid touches")
        patches.append((area, normal, distance, signed))
    return WallProbeSet(cfg.wall_probes, [index[g.wall] for g in cfg.wall_probes], patches, interaction, state,
                        walls, real)
