"""What a case needs, worked out on the host before anything is compiled: the element
count, the cell grid, the wall fields' size, memory and the time-step limits.

``taichi-sph info`` prints :func:`case_info` in about a second: no Taichi fields, no kernel
compilation and no voxelising.  A mesh wall's field is read from the cache when an
earlier run built it on the same grid; otherwise its band is estimated from one distance
per brick, and the elements it removes from the lattice are found from exact
point-triangle distances (the run samples the voxelised field instead, so the count may
differ by the few elements that lie within a voxel of the s0/2 clearance).
:meth:`Simulation.info` returns the same numbers from the built run.
"""

from __future__ import annotations

import contextlib
import math
import os
import time

import numpy as np

from .checkpoint import bytes_per_element as checkpoint_bytes_per_element
from .errors import CaseError, WallInputError
from .integrator import time_step_limits
from .kernels import SmoothingKernel
from .neighbors import GRID_BYTES_PER_PARTICLE, cell_counts, cell_grid_bytes
from .openings.patches import INLET, check_clear_of_walls, patches_of, state_capacity, with_buffers
from .output import WALL_LAW_COLUMNS, frame_bytes
from .parameters import ETA2_FACTOR, Constants
from .seeding import block_box, lattice_counts, seed
from .state import particle_bytes
from .walls import geometry as geo
from .walls.build import band_width, grid_nodes, prepare_walls
from .walls.contact import stiffness
from .walls.law_registry import THERMAL_WALLS, WALL_LAWS
from .walls.sdf import band_estimate, cached_mesh_grid, default_cache_dir
from .walls.wall_laws import p_function, thermal_sublayer_y_plus

REAL_BYTES = {"f32": 4, "f64": 8}
HOST_BYTES_PER_NODE = 8 * 4 * 6  # float64 closest-point temporaries while voxelising, per node
HOST_BYTES_PER_ELEMENT = 400  # seeding arrays (float64) plus the Taichi fields, per element
MEMORY_FRACTION = 0.8  # a case may plan for at most this share of the machine's memory
EXACT_PAIR_LIMIT = 20_000_000  # point-triangle pairs info may spend on a mesh's elements (~10 s)
CSV_BYTES_PER_VALUE = 12  # a number as the CSV files write it (9 significant digits), with its comma
CHECKPOINT_OVERHEAD_BYTES = 10_000  # a checkpoint's meta data, the case and the zip entries


def kernel_of(cfg) -> SmoothingKernel:
    """The case's smoothing kernel (host side: h and R, no Taichi needed)."""
    return SmoothingKernel(cfg.method.kernel, cfg.case.dimension, cfg.method.kernel_distance_factor
                           * cfg.method.element_size)


def contact_reach(cfg, kernel) -> float:
    """[m] the farthest an element feels a wall or a neighbour: what the wall grids cover."""
    s0 = cfg.method.element_size
    return max([kernel.radius] + [max(w.normal_distance_factor, w.tangential_distance_factor) * s0
                                  for w in cfg.walls])


def constants_of(cfg, kernel, lattice_moment: bool = True) -> Constants:
    """The build-time numbers of the case (:class:`Constants`).  The lattice moment is
    evaluated by the kernel's own Taichi function; ``lattice_moment=False`` leaves it NaN
    (for host-only plans, which do not start Taichi)."""
    s0 = cfg.method.element_size
    thermal = bool(cfg.thermal.enabled)
    return Constants(dim=cfg.case.dimension, element_size=s0, mass=cfg.fluid.density * s0 ** cfg.case.dimension,
                     rho0=cfg.fluid.density, h=kernel.h, radius=kernel.radius, eos=cfg.fluid.equation_of_state,
                     tait_exponent=float(cfg.fluid.tait_exponent),
                     lattice_moment=(-kernel.lattice_second_moment(s0, ETA2_FACTOR * kernel.h ** 2)
                                     if lattice_moment else float("nan")),
                     thermal=thermal,
                     # temperatures relative to the fluid's initial temperature: the small
                     # increments of slow heating would otherwise round away in f32
                     t_ref=float(cfg.fluid.initial_temperature) if thermal else 0.0)


def rest_limits(cfg, consts) -> dict:
    """The time-step limits [s] of the case at rest under gravity (what info prints)."""
    fl = cfg.fluid
    return time_step_limits(consts, fl.sound_speed, fl.viscosity,
                            fl.specific_heat if consts.thermal else 0.0,
                            fl.thermal_conductivity if consts.thermal else 0.0,
                            cfg.method.time_step_factor, 0.0, float(np.linalg.norm(fl.gravity)), cfg.walls)


def read_cached_fields(walls, reach: float, cache_dir) -> None:
    """Give every mesh surface not voxelised yet the field an earlier run cached for its grid
    (seeding and field_report then use it, as a run would); builds nothing."""
    for w in walls:
        band = band_width(w.config, reach)
        for s in w.surfaces:
            if isinstance(s.shape, geo.TriangleMesh) and s.grid is None:
                s.grid = cached_mesh_grid(s.shape, s.lo, s.hi, w.config.voxel_size, band, cache_dir)
                s.cached = s.grid is not None


def field_report(wall, reach: float) -> dict:
    """The size of a wall's distance fields: from its grids (built or read from the cache),
    else estimated (band_estimate).  Keys: stored_nodes (grid nodes in stored bricks),
    grid_nodes, node_slots (memory, bricks padded), bricks, source, seconds, estimated."""
    if all(s.grid is not None for s in wall.surfaces):
        rep = wall.field_report()
        grids = [s.grid for s in wall.surfaces]
        rep.update(node_slots=int(sum(g.n_nodes for g in grids)), bricks=int(sum(len(g.slot) for g in grids)),
                   estimated=False)
        return rep
    t0 = time.perf_counter()
    band = band_width(wall.config, reach)
    out = {"stored_nodes": 0, "grid_nodes": 0, "node_slots": 0, "bricks": 0}
    sources = set()
    for s in wall.surfaces:
        shape = s.shape
        if isinstance(shape, geo.TriangleMesh):
            shape = geo.TriangleMesh(shape.vertices, shape.faces, closed=False)  # unsigned: no winding numbers
            sources.add("mesh not voxelised yet, band estimated")
        else:
            sources.add("exact primitive, band estimated")
        est = band_estimate(lambda pts, sh=shape: sh.closest(pts)[1], s.lo, s.hi, wall.config.voxel_size, band)
        for k, e in (("stored_nodes", "band_nodes"), ("grid_nodes", "grid_nodes"), ("node_slots", "node_slots"),
                     ("bricks", "bricks")):
            out[k] += int(est[e])
    out.update(source=", ".join(sorted(sources)), seconds=time.perf_counter() - t0, estimated=True)
    return out


def wall_field_bytes(reports, dim: int, real_bytes: int, kernel_volume: bool = False) -> int:
    """Device memory of the wall fields: distance and offset per node slot (with the pressure
    correction also its field P and moment B), a slot per brick."""
    per_node = 1 + dim + (dim + dim * dim if kernel_volume else 0)
    return sum(r["node_slots"] * real_bytes * per_node + 4 * r["bricks"] for r in reports)


def wall_law_text(cfg, k: int) -> str:
    """One line on wall k's tangential law and thermal type."""
    w = cfg.walls[k]
    thermal = bool(cfg.thermal.enabled)
    text = w.boundary_type
    turbulent = w.boundary_type == "no_slip_turbulent"
    if turbulent:
        text += f" (kappa {w.kappa:g}, E {w.log_law_e:g}, y+_v {w.viscous_sublayer_y_plus:g}"
        text += f", k_s {w.roughness:g} m)" if w.roughness > 0 else ", smooth)"
    if thermal and THERMAL_WALLS[w.thermal_boundary_type].heats:
        text += f", fixed temperature {w.temperature:g} K"
        if turbulent:
            ypt = thermal_sublayer_y_plus(prandtl(cfg), w.wall_prandtl_number, w.kappa, w.log_law_e)
            text += (f" (Pr_w {w.wall_prandtl_number:g}, "
                     f"P = {p_function(prandtl(cfg), w.wall_prandtl_number, w.kappa):.4g}, y+_T = {ypt:.4g})")
    elif thermal:
        text += ", adiabatic"
    return text


def prandtl(cfg) -> float:
    """Pr = mu c_p / k of the fluid [-]."""
    fl = cfg.fluid
    return fl.viscosity * fl.specific_heat / fl.thermal_conductivity


def thermal_info(cfg):
    """None without the thermal model, else Pr and the thermal diffusivity [m2/s]."""
    if not cfg.thermal.enabled:
        return None
    fl = cfg.fluid
    return {"prandtl": prandtl(cfg), "diffusivity_m2_s": fl.thermal_conductivity / (fl.density * fl.specific_heat)}


def wall_stiffness(cfg, name: str) -> float:
    """K of eq. (2-50) at the reference density [N/m (3D), N/m per m (2D)]."""
    w = next(w for w in cfg.walls if w.name == name)
    return stiffness(w.stiffness_factor, cfg.fluid.density, cfg.fluid.sound_speed, cfg.method.element_size,
                     cfg.case.dimension)


def _times(end: float, interval: float) -> int:
    """Output times in [0, end] of a run [s] writing every `interval` [s] and at the end."""
    n = math.floor(end / interval * (1 + 1e-9)) + 1
    return n + (0 if abs(end - (n - 1) * interval) <= 1e-9 * end else 1)


def output_estimate(cfg, particles: int, real_bytes: int) -> dict:
    """Disk space a run of the case takes [bytes] (host only): frames, CSV histories and
    the checkpoints kept (none without [output] checkpoint_interval; a SIGTERM writes one of
    `checkpoint_each_bytes`).  Wall-load maps ([output] wall_loads) are not counted."""
    dim, case, out = cfg.case.dimension, cfg.case, cfg.output
    thermal = bool(cfg.thermal.enabled)
    no_slip = any(WALL_LAWS[w.boundary_type].no_slip for w in cfg.walls)
    n_frames = _times(case.end_time, case.output_interval) if out.frames else 0
    poses = len(cfg.walls) * 12 * CSV_BYTES_PER_VALUE + 2 * CSV_BYTES_PER_VALUE if cfg.walls else 0
    int_arrays = 2 if (cfg.inlets or cfg.outlets) else 1  # id (and zone)
    frame = frame_bytes(particles, real_bytes, int(thermal) + int(no_slip), int_arrays) + poses
    probe_cols = sum(dim if p.quantity == "velocity" else 1 for p in cfg.probes) + len(cfg.wall_probes)
    wall_cols = len(cfg.walls) * (dim + 3 + 1 + len(WALL_LAW_COLUMNS))
    rows = _times(case.end_time, case.history_interval)
    history = rows * (2 + probe_cols + wall_cols) * CSV_BYTES_PER_VALUE
    verlet = cfg.method.time_integrator == "verlet"
    each = (checkpoint_bytes_per_element(dim, thermal, no_slip, real_bytes, history=verlet) * particles
            + CHECKPOINT_OVERHEAD_BYTES)
    kept = min(out.checkpoint_keep, _times(case.end_time, out.checkpoint_interval)) if out.checkpoint_interval else 0
    return {"frames": n_frames, "frame_bytes": frame, "history_bytes": history, "checkpoints": kept,
            "checkpoint_each_bytes": each, "total_bytes": n_frames * frame + history + kept * each}


def open_boundary_info(cfg, patches, n_start: int) -> dict:
    """{"capacity", "capacity_source", "boundaries": {name: {...}}} of a case's open boundaries
    (n_start elements at the start, buffers included)."""
    cap = state_capacity(cfg, patches, n_start)
    return {
        "capacity": cap,
        "capacity_source": "[domain] capacity" if cfg.domain.capacity is not None else
        ("estimate: the start plus the inflow by the end time" + (", at most the domain's volume" if cfg.outlets
                                                                     else "")),
        "boundaries": {p.name: {"kind": "inlet" if p.kind == INLET else "outlet", "shape": p.shape, "area": p.area,
                                "lattice_points": len(p.lattice), "layers": p.layers,
                                "buffer_length_m": p.buffer_length} for p in patches},
    }


def info_numbers(cfg, backend_name: str, precision: str, particles: int, particles_note: str | None,
                 walls, reach: float, openings: dict | None = None) -> dict:
    """The derived numbers of a case (what ``taichi-sph info`` prints) for `particles`
    elements and the prepared `walls` (built or not); openings: :func:`open_boundary_info`
    (the memory is then that of its capacity)."""
    kernel = kernel_of(cfg)
    consts = constants_of(cfg, kernel, lattice_moment=False)
    real_bytes = REAL_BYTES[precision]
    lim = rest_limits(cfg, consts)
    cells = cell_counts(cfg.domain.min, cfg.domain.max, kernel.radius)
    per_particle = particle_bytes(cfg.case.dimension, consts.thermal, real_bytes,
                                  history=cfg.method.time_integrator == "verlet",
                                  zoned=openings is not None) + GRID_BYTES_PER_PARTICLE
    held = openings["capacity"] if openings is not None else int(particles)
    if cfg.method.particle_shifting > 0.0:  # C and grad C (taichi_sph.equations.shifting)
        per_particle += (cfg.case.dimension + 1) * real_bytes
    reports = {w.name: field_report(w, reach) for w in walls}
    return {
        "case": cfg.case.name,
        "dimension": cfg.case.dimension,
        "backend": backend_name,
        "precision": precision,
        "particles": int(particles),
        "particles_note": particles_note,  # how the count was found when not as the run seeds
        "element_size_m": cfg.method.element_size,
        "element_mass_kg": consts.mass,
        "kernel": cfg.method.kernel,
        "smoothing_length_m": kernel.h,
        "kernel_radius_m": kernel.radius,
        "cells": list(cells),
        "time_step_limits_s": lim,
        "time_step_s": cfg.method.fixed_time_step or min(lim.values()),
        "fixed_time_step": cfg.method.fixed_time_step is not None,
        "wall_stiffness": {w.name: wall_stiffness(cfg, w.name) for w in cfg.walls},
        "wall_fields": reports,
        "wall_laws": {w.name: wall_law_text(cfg, k) for k, w in enumerate(cfg.walls)},
        "free_bodies": free_body_info(cfg, walls),
        "thermal": thermal_info(cfg),
        "memory_bytes": {
            "particles": per_particle * held,
            "per_particle": per_particle,
            "cells": cell_grid_bytes(int(np.prod(cells))),
            "walls": wall_field_bytes(reports.values(), cfg.case.dimension, real_bytes,
                                      bool(cfg.method.wall_pressure_correction)),
        },
        "output": output_estimate(cfg, held, real_bytes),
        **({"open_boundaries": openings} if openings is not None else {}),
    }


def free_body_info(cfg, walls) -> dict:
    """{wall name: {"mass_kg", "volume_m3", "density_ratio", "center_of_mass_m", "inertia_kg_m2"}}
    of the free bodies (2D: per m depth; 3D inertia a 3x3 list)."""
    from .walls.mass_properties import body_properties

    out = {}
    for w in walls:
        if getattr(w.config.motion, "type", None) == "free":
            volume, mass, c0, inertia = body_properties(w, w.config.motion, cfg.case.dimension)
            out[w.name] = {"mass_kg": mass, "volume_m3": volume, "density_ratio": mass / volume / cfg.fluid.density,
                           "center_of_mass_m": c0.tolist(), "inertia_kg_m2": np.asarray(inertia).tolist()}
    return out


def prepared_walls(cfg, warnings: list):
    """(kernel, contact reach [m], walls): the case's walls read and checked, and the memory
    checks of a build, all before Taichi allocates anything (a build and info share them)."""
    kernel = kernel_of(cfg)
    reach = contact_reach(cfg, kernel)
    with wall_input_errors():
        walls = prepare_walls(cfg, reach, warnings)
    check_element_count(cfg, walls)
    check_wall_memory(cfg, walls)
    return kernel, reach, walls


def case_info(cfg, arch: str = "auto", precision: str = "f32", wall_cache=None) -> tuple[dict, list[str]]:
    """(info numbers, warnings) of the validated case `cfg` without building it: the
    checks of a build that need no Taichi run (geometry, memory, seeding) and raise
    CaseError as a build would."""
    from . import backend
    from .report import case_warnings

    warnings: list[str] = []
    kernel, reach, walls = prepared_walls(cfg, warnings)
    read_cached_fields(walls, reach, default_cache_dir() if wall_cache is None else wall_cache)
    unbuilt = [w for w in walls if any(isinstance(s.shape, geo.TriangleMesh) and s.grid is None
                                       for s in w.surfaces)]
    note = None
    if unbuilt and _mesh_pairs(cfg, walls) > EXACT_PAIR_LIMIT:
        warnings.append(f"{cfg.source}: the elements inside the mesh walls "
                        f"{', '.join(repr(w.name) for w in unbuilt)} are not subtracted (too many to measure "
                        f"without the voxelised field; run once to cache it): the count is an upper bound")
        note = "an upper bound: the elements inside the mesh walls not voxelised yet are not subtracted"
        walls_for_seed = [w for w in walls if w not in unbuilt]
    else:
        if unbuilt:
            note = ("mesh walls from exact triangle distances: the run's voxelised field may keep a few "
                    "more or fewer")
        walls_for_seed = walls
    seeded = seed(cfg, walls_for_seed, warnings)
    openings = None
    if cfg.inlets or cfg.outlets:
        patches = patches_of(cfg)
        check_clear_of_walls(cfg, patches, walls_for_seed)
        seeded = with_buffers(cfg, patches, *seeded, warnings)
        openings = open_boundary_info(cfg, patches, len(seeded[0]))
    warnings += case_warnings(cfg, rest_limits(cfg, constants_of(cfg, kernel, lattice_moment=False)))
    info = info_numbers(cfg, backend.resolve(arch), precision, len(seeded[0]), note, walls, reach, openings)
    return info, warnings


def _mesh_pairs(cfg, walls) -> int:
    """Point-triangle pairs of seeding against the unbuilt mesh walls (an upper bound:
    every lattice point of every block against every triangle)."""
    faces = sum(len(s.shape.faces) for w in walls for s in w.surfaces
                if isinstance(s.shape, geo.TriangleMesh) and s.grid is None)
    if not faces:
        return 0
    s0 = cfg.method.element_size
    n = 0
    for b in cfg.fluid_blocks:
        lo, hi = block_box(cfg, b, walls)
        n += int(np.prod(lattice_counts(lo, np.maximum(hi, lo + s0), s0)))
    return n * faces * (2 if any(s.shape.closed for w in walls for s in w.surfaces
                                 if isinstance(s.shape, geo.TriangleMesh)) else 1)


# --- the checks of a build before Taichi allocates anything --------------------------------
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
