"""From the case's [[walls]] to contact surfaces with their distance grids (host side).

Two phases, so that every input error surfaces before Taichi starts:

1. :func:`prepare_walls` reads and checks the geometry (meshes through trimesh, 2D
   sections of meshes), decides each surface's grid box, and checks memory: no Taichi.
2. :func:`voxelise_walls` builds the narrow-band grids: primitives exactly on the host,
   meshes with Taichi kernels (:mod:`.mesh_sdf`), read from the disk cache when the
   same mesh was voxelised on the same grid before.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import MeshError, WallInputError, where  # WallInputError: also its old import path
from . import geometry as geo
from .sdf import brick_diagonal, default_cache_dir, grid_extent, grid_shape, voxelise, voxelise_mesh

VOXEL_MARGIN_CELLS = 2  # extra voxels around a wall's grid beyond the contact/kernel range
CIRCLE_SEGMENTS = 96  # a 2D circle drawn for wall-load maps


@dataclass
class Surface:
    shape: object  # geo.Shape or geo.TriangleMesh (wall frame at t = 0)
    side: str  # "outside" | "inside" | "both"
    lo: np.ndarray  # grid box [m]
    hi: np.ndarray
    grid: object = None  # sdf.VoxelGrid once voxelised
    cached: bool = False

    def fluid_distance(self, pts: np.ndarray) -> np.ndarray:
        """Distance of points from the surface on its fluid side (< 0 on a solid side) [m]:
        a mesh's from its voxelised grid once built (what the run sees), before that exact
        (brute force, :meth:`TriangleMesh.closest`)."""
        if isinstance(self.shape, geo.TriangleMesh) and self.grid is not None:
            phi, state = self.grid.sample_host(pts)
            # outside the grid: away from the surface, on the outer side of a closed mesh
            phi = np.where(state == 0, np.inf, phi)
        else:
            _, phi = self.shape.closest(pts)
        if self.side == "outside":
            return phi
        if self.side == "inside":
            return -phi
        return np.abs(phi)


@dataclass
class Wall:
    name: str
    config: object
    side: str  # resolved fluid side
    surfaces: list = field(default_factory=list)
    mesh: object = None  # geo.TriangleMesh (3D mesh walls)
    chains: list = field(default_factory=list)  # 2D: [(points (K, 2), closed)] of the wall's outline
    build_seconds: float = 0.0  # time to voxelise (or read from the cache)

    def field_report(self) -> dict:
        """Stored and dense node counts of the wall's grids, and how they were made."""
        meshes = [s for s in self.surfaces if isinstance(s.shape, geo.TriangleMesh)]
        return {"stored_nodes": int(sum(s.grid.n_band_nodes for s in self.surfaces)),
                "grid_nodes": int(sum(s.grid.n_grid_nodes for s in self.surfaces)),
                "seconds": self.build_seconds,
                "source": ("cache" if meshes and all(s.cached for s in meshes)
                           else "voxelised mesh" if meshes else "exact primitive")}

    @property
    def moving(self) -> bool:
        """Whether the geometry moves (a plane that slides along itself does not: only its
        surface velocity acts, see :attr:`sliding`)."""
        return self.config.motion is not None and not self.sliding

    @property
    def sliding(self) -> bool:
        return self.config.motion is not None and self.config.shape == "plane"

    def to_wall_frame(self, pts) -> np.ndarray:
        """World points at t = 0 into the wall's own frame (its pose at t = 0 may differ
        from the geometry as written: an oscillation's phase, a table's first row)."""
        if not self.moving:
            return np.asarray(pts, float)
        rot, trans = self.config.motion.pose(0.0)
        return (np.asarray(pts, float) - trans) @ rot

    def fluid_distance(self, pts) -> np.ndarray:
        """Fluid-side distance [m] of world points at t = 0 to the nearest of the wall's
        surfaces (for seeding).

        A tank split into faces is measured as the whole box (a point beyond one face
        but inside the others is outside the tank)."""
        return self.own_frame_distance(self.to_wall_frame(pts))

    def own_frame_distance(self, pts) -> np.ndarray:
        """Fluid-side distance [m] of points given in the wall's own frame (the geometry as
        written) to the nearest of its surfaces, as :meth:`fluid_distance`."""
        pts = np.asarray(pts, float)
        if self.config.shape == "box" and self.side == "inside":
            return -geo.Box(self.config.min, self.config.max).closest(pts)[1]
        return np.min([s.fluid_distance(pts) for s in self.surfaces], axis=0)

    def bounds(self):
        """(lo, hi) of the wall's surfaces at t = 0 in the world, or None for a plane."""
        bs = [s.shape.bounds() for s in self.surfaces]
        if any(b is None for b in bs):
            return None
        lo, hi = np.min([b[0] for b in bs], axis=0), np.max([b[1] for b in bs], axis=0)
        if self.config.motion is not None:  # the box around the posed corners
            rot, trans = self.config.motion.pose(0.0)
            corners = np.array(np.meshgrid(*zip(lo, hi), indexing="ij")).reshape(len(lo), -1).T @ rot.T + trans
            lo, hi = corners.min(axis=0), corners.max(axis=0)
        return lo, hi


def _at(cfg, k, key=None) -> str:
    """'<case file>: [[walls]] #k ('name') key', the start of the messages about wall k."""
    return f"{cfg.source}: {where('walls', k, cfg.walls[k].name, key, array=True)}"


def _mesh_wall(cfg, k, dim, warnings):
    """(side, shapes, mesh, chains) of a mesh wall; WallInputError for bad files."""
    from .mesh import is_watertight, load_mesh, prepare, slice_z0

    w = cfg.walls[k]
    at_file = _at(cfg, k, "file")
    try:
        tm = load_mesh(w.file, w.scale, w.rotate, w.translate)
        side = w.fluid_side or ("outside" if is_watertight(tm) else "both")
        if w.fluid_side is None and side == "both":
            warnings.append(f"{at_file}: {w.file} is not watertight, so the wall is an open surface with fluid "
                            f"on both sides; set fluid_side = \"outside\" or \"inside\" to have it repaired into "
                            f"a solid (or refused)")
        tm, notes = prepare(tm, w.file, want_closed=side != "both")
        warnings.extend(f"{at_file}: {n}" for n in notes)
        if side != "both" and tm.body_count > 1:
            warnings.append(f"{at_file}: {w.file} has {tm.body_count} separate closed bodies; where bodies "
                            f"overlap, the overlap counts as outside the solid (the sign is the parity of "
                            f"crossings): merge overlapping parts into one solid")
        if dim == 3:
            mesh = geo.TriangleMesh.from_trimesh(tm, closed=side != "both")
            return side, [mesh], mesh, []
        chains = slice_z0(tm, w.file)
    except MeshError as exc:
        raise WallInputError(f"{at_file}: {exc}") from None
    shapes = []
    for pts, closed in chains:
        if side != "both" and not closed:
            raise WallInputError(f"{at_file}: expected the section z = 0 of a closed mesh to be closed loops; "
                                 f"it has an open chain (fluid_side = 'both' treats the mesh as an open surface)")
        shapes.append(geo.Polygon(pts) if closed else geo.Polyline(pts))
    if side != "both" and len(shapes) > 1:
        shapes = [geo.MultiPolygon([s.points for s in shapes])]
    return side, shapes, None, chains


def prepare_walls(cfg, reach: float, warnings: list) -> list[Wall]:
    """Every wall's surfaces and grid boxes, checked; raises WallInputError."""
    dim = cfg.case.dimension
    walls = []
    for k, w in enumerate(cfg.walls):
        margin = reach + VOXEL_MARGIN_CELLS * w.voxel_size
        if w.shape == "mesh":
            side, shapes, mesh, chains = _mesh_wall(cfg, k, dim, warnings)
            pairs = [(s, side) for s in shapes]
        else:
            side = w.fluid_side
            pairs = geo.contact_surfaces(w)
            mesh, chains = None, []
        if getattr(w.motion, "type", None) == "free" and (w.shape in ("plane", "polyline") or side != "outside"):
            raise WallInputError(f"{_at(cfg, k, 'motion.type')}: expected a closed wall with the fluid outside it "
                                 f"for a free body (a box, sphere, cylinder, polygon or watertight mesh with "
                                 f"fluid_side = \"outside\"), got shape '{w.shape}' with fluid_side '{side}'")
        wall = Wall(name=w.name, config=w, side=side, mesh=mesh, chains=chains)
        if getattr(w.motion, "type", None) == "free":
            _check_body(cfg, k, wall, dim)
        for shape, s_side in pairs:
            lo, hi = grid_extent(shape, cfg.domain.min, cfg.domain.max, margin, clip=not wall.moving)
            wall.surfaces.append(Surface(shape=shape, side=s_side, lo=lo, hi=hi))
        _check_reaches_domain(cfg, k, wall, margin)
        walls.append(wall)
    return walls


def _check_body(cfg, k, wall, dim) -> None:
    """A free body's mass properties can be computed: a volume > 0, a positive inertia."""
    from .mass_properties import body_properties

    try:
        volume, mass, _, inertia = body_properties(wall, wall.config.motion, dim)
    except ValueError as exc:
        raise WallInputError(f"{_at(cfg, k, 'motion.type')}: expected a free body that encloses a volume: "
                             f"{exc}") from None
    if not (volume > 0 and np.all(np.linalg.eigvalsh(np.atleast_2d(inertia)) > 0)):
        raise WallInputError(f"{_at(cfg, k, 'motion.type')}: expected a free body with a volume and inertia > 0, "
                             f"got volume {volume:g} and inertia {np.asarray(inertia).tolist()}")


def band_width(w, reach: float) -> float:
    """Half-width [m] of the stored band: the contact reach plus a margin, and at least
    a brick diagonal, so an absent brick never holds the surface."""
    margin = reach + VOXEL_MARGIN_CELLS * w.voxel_size
    return max(margin, brick_diagonal(3, w.voxel_size) + w.voxel_size)


def grid_nodes(walls) -> int:
    """Dense nodes of all wall grids (the voxelisation's working size)."""
    return sum(math.prod(grid_shape(s.lo, s.hi, w.config.voxel_size)) for w in walls for s in w.surfaces)


def voxelise_walls(walls, reach: float, cache_dir=None) -> None:
    """Build every surface's grid (Taichi must be initialised when there are meshes)."""
    cache = default_cache_dir() if cache_dir is None else cache_dir
    for w in walls:
        t0 = time.perf_counter()
        band = band_width(w.config, reach)
        for s in w.surfaces:
            if isinstance(s.shape, geo.TriangleMesh):
                s.grid, s.cached = voxelise_mesh(s.shape, s.lo, s.hi, w.config.voxel_size, band,
                                                 cache_dir=cache if cache else None)
            else:
                s.grid = voxelise(s.shape, s.lo, s.hi, w.config.voxel_size, band)
        w.build_seconds = time.perf_counter() - t0


def _check_reaches_domain(cfg, k, wall, margin) -> None:
    if wall.moving:
        return  # it may come in later
    dlo = np.asarray(cfg.domain.min) - margin
    dhi = np.asarray(cfg.domain.max) + margin
    for s in wall.surfaces:
        misses = bool(np.any(s.hi < dlo) or np.any(s.lo > dhi))
        if s.shape.bounds() is None:  # a plane: beside the domain when every corner is far on one side
            corners = np.array(np.meshgrid(*zip(dlo, dhi), indexing="ij")).reshape(len(dlo), -1).T
            _, phi = s.shape.closest(corners)
            misses = bool(np.all(phi > margin) or np.all(phi < -margin))
        if misses:
            raise WallInputError(f"{_at(cfg, k)}: expected a wall that reaches the domain {list(cfg.domain.min)}.."
                                 f"{list(cfg.domain.max)}; it is farther than the contact range from it")


def outline(wall, dim, domain_lo, domain_hi):
    """The wall's surface for load maps: 3D (vertices (V,3), triangles (F,3)); 2D
    (points (P,2), segments (S,2)).  Primitives are tessellated."""
    w = wall.config
    if dim == 3:
        if wall.mesh is not None:
            return wall.mesh.vertices, wall.mesh.faces
        from .mesh import primitive_mesh

        if w.shape == "box":
            tm = primitive_mesh("box", min=w.min, max=w.max)
        elif w.shape == "sphere":
            tm = primitive_mesh("sphere", center=w.center, radius=w.radius)
        elif w.shape == "cylinder":
            tm = primitive_mesh("cylinder", center=w.center, axis=w.axis, radius=w.radius, length=w.length)
        else:
            tm = primitive_mesh("plane", point=w.point, normal=w.normal, lo=domain_lo, hi=domain_hi)
        return np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64)
    chains = list(wall.chains)
    if not chains:
        if w.shape == "box":
            (x0, y0), (x1, y1) = w.min, w.max
            chains = [(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]), True)]
        elif w.shape == "sphere":
            t = np.linspace(0.0, 2 * np.pi, CIRCLE_SEGMENTS, endpoint=False)
            chains = [(np.asarray(w.center) + w.radius * np.stack([np.cos(t), np.sin(t)], axis=1), True)]
        elif w.shape == "polygon":
            chains = [(np.asarray(w.points), True)]
        elif w.shape == "polyline":
            chains = [(np.asarray(w.points), False)]
        else:  # plane: the line across the domain
            n = np.asarray(w.normal, float) / np.linalg.norm(w.normal)
            t = np.array([-n[1], n[0]])
            half = np.linalg.norm(np.asarray(domain_hi) - np.asarray(domain_lo))
            p = np.asarray(w.point, float)
            chains = [(np.stack([p - half * t, p + half * t]), False)]
    pts, segs = [], []
    base = 0
    for c, closed in chains:
        m = len(c)
        pts.append(np.asarray(c, float))
        idx = np.arange(m)
        nxt = (idx + 1) % m if closed else idx[1:]
        segs.append(np.stack([base + idx[:len(nxt)], base + nxt], axis=1))
        base += m
    return np.concatenate(pts), np.concatenate(segs).astype(np.int64)
