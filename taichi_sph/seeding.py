"""Initial particles: fluid blocks filled on a lattice of spacing s0.

The first layer sits s0/2 inside each block face, so a block that touches a wall starts
with its elements s0/2 from it (docs/walls.md: in contact equilibrium with f_n = 0.5).
Lattice points closer than s0/2 to a wall, or on a wall's solid side, are dropped (walls
are measured where they are at t = 0); a block with ``inside_wall`` fills that closed wall
from its bounds (cut to the domain, and to min/max when given).
With ``hydrostatic = true`` the density follows the hydrostatic pressure of a column
whose free surface is the top of the block (along gravity), inverted through the EOS.
"""

from __future__ import annotations

import numpy as np

from .errors import CaseError, where

WALL_CLEARANCE = 0.5  # lattice points kept at >= 0.5 s0 from every wall
CLEARANCE_TOLERANCE = 1e-6  # relative to s0: a point exactly s0/2 away is kept


WHOLE_TOLERANCE = 1e-6  # relative: a block this close to a whole number of spacings is whole


def lattice_counts(lo, hi, s0) -> list[int]:
    """Elements per axis of a block [lo, hi] filled at spacing s0."""
    return [max(1, int(np.floor((b - a) / s0 + WHOLE_TOLERANCE))) for a, b in zip(lo, hi)]


def lattice(lo, hi, s0):
    counts = lattice_counts(lo, hi, s0)
    axes = [a + s0 * (np.arange(n) + 0.5) for a, n in zip(lo, counts)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel() for m in mesh], axis=1)


def density_from_pressure(p, rho0, c, eos, gamma):
    if eos == "tait":
        b = rho0 * c * c / gamma
        return rho0 * np.power(1.0 + p / b, 1.0 / gamma)
    return rho0 + p / (c * c)


def block_box(cfg, block, walls):
    """The lattice box of a fluid block: min/max, or the inside wall's bounds cut to the domain."""
    if block.min is not None:
        return np.asarray(block.min, float), np.asarray(block.max, float)
    wall = next(w for w in walls if w.name == block.inside_wall)
    b = wall.bounds()
    lo, hi = np.asarray(cfg.domain.min, float), np.asarray(cfg.domain.max, float)
    if b is None:
        return lo, hi
    return np.maximum(b[0], lo), np.minimum(b[1], hi)


def _at(config, k, key=None) -> str:
    """'<case file>: [[fluid_blocks]] #k key', the start of the messages about block k."""
    return f"{config.source}: {where('fluid_blocks', k, key=key, array=True)}"


def seed(config, walls, warnings: list | None = None):
    """(positions, velocities, densities, temperatures [K]) as float64 arrays (the
    temperatures: each block's `temperature`, else the fluid's initial one, else NaN when
    the fluid has none); `walls` are the built
    walls (:class:`taichi_sph.walls.build.Wall`), which answer ``fluid_distance``.

    Raises CaseError for a block that keeps no element; appends to `warnings` for a
    block that is not a whole number of spacings long (its far faces get a wider gap)."""
    dim = config.case.dimension
    s0 = config.method.element_size
    fl = config.fluid
    g = np.asarray(fl.gravity, float)
    gnorm = np.linalg.norm(g)
    xs, vs, rs, ts = [], [], [], []
    for k, block in enumerate(config.fluid_blocks):
        lo, hi = block_box(config, block, walls)
        if block.inside_wall is not None and np.any(hi - lo < s0 * (1 - WHOLE_TOLERANCE)):
            raise CaseError(f"{_at(config, k, 'inside_wall')}: expected a wall whose inside within the domain is at "
                            f"least one element_size ({s0:g} m) wide on every axis")
        counts = lattice_counts(lo, hi, s0)
        gaps = [(b - a) - n * s0 for a, b, n in zip(lo, hi, counts)]
        if warnings is not None and block.inside_wall is None and any(
                g > WHOLE_TOLERANCE * s0 * n for g, n in zip(gaps, counts)):
            warnings.append(f"{_at(config, k)}: the block is not a whole number of element_size ({s0:g} m) long "
                            f"(left over per axis: {', '.join(f'{g:.3g}' for g in gaps)} m); the gap at its "
                            f"max faces is wider than s0/2")
        pts = lattice(lo, hi, s0)
        keep = np.ones(len(pts), bool)
        for wall in walls:
            d = wall.fluid_distance(pts)
            keep &= d >= (WALL_CLEARANCE - CLEARANCE_TOLERANCE) * s0
        pts = pts[keep]
        if len(pts) == 0:
            raise CaseError(f"{_at(config, k, 'min/max')}: expected a block with room for fluid, but every lattice "
                            f"point is within s0/2 of a wall or on its solid side")
        rho = np.full(len(pts), fl.density)
        if block.hydrostatic and gnorm > 0 and len(pts):
            up = -g / gnorm
            if block.inside_wall is None:
                corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(dim, -1).T
                top = np.max(corners @ up)
            else:  # a filled container: half a spacing above its top layer
                top = np.max(pts @ up) + 0.5 * s0
            p = fl.density * gnorm * (top - pts @ up)
            rho = density_from_pressure(p, fl.density, fl.sound_speed, fl.equation_of_state, fl.tait_exponent)
        v0 = np.zeros(dim) if block.initial_velocity is None else np.asarray(block.initial_velocity, float)
        xs.append(pts)
        vs.append(np.tile(v0, (len(pts), 1)))
        rs.append(rho)
        t0 = block.temperature if block.temperature is not None else fl.initial_temperature
        ts.append(np.full(len(pts), np.nan if t0 is None else t0))
    return np.concatenate(xs), np.concatenate(vs), np.concatenate(rs), np.concatenate(ts)
