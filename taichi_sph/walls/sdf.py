"""Voxelisation: a wall shape sampled on a regular node grid, stored as a narrow band.

Each node stores the signed distance ``phi`` to the surface and the offset vector from
the node to the closest surface point.  The normal comes from the interpolated offset:
exact for a flat wall, and across an open surface the offset turns smoothly through
zero, so the normal flips to the element's side by itself.  Near a vertex the offset
field bends inside a voxel cell and the normal errs by roughly 14 deg * voxel / r at a
distance r from it (tests/test_wall_field.py); the distance stays within half a voxel.

Storage is sparse: the node grid is cut into bricks of ``BRICK``^D nodes and only the
bricks holding a node within ``band`` of the surface are kept (``band`` is at least the
contact reach plus a margin, so every cell an element can touch the wall from is
stored).  A brick that is not kept is marked as lying wholly on the positive
(``ABSENT_POSITIVE``) or negative (``ABSENT_NEGATIVE``) side, so that host queries
still know inside from outside away from the surface.  Memory therefore grows with the
wall's area, not with the volume of its bounding box.

Primitives are evaluated exactly on the host (numpy, float64); meshes come from
:mod:`.mesh_sdf` (Taichi kernels).  Mesh fields are cached on disk (:func:`cache_path`).
"""

from __future__ import annotations

import hashlib
import json
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .geometry import Plane, Shape

BRICK = 4  # nodes per brick edge
ABSENT_POSITIVE = -1  # brick not stored, all its nodes have phi > band
ABSENT_NEGATIVE = -2  # brick not stored, all its nodes have phi < -band
CACHE_VERSION = 2  # bump when the stored layout or the algorithm changes
FAR = float(np.float32(1e20))  # [m] distance stored for a node whose distance was not computed
                               # (float32-exact, so a cached field reads back identical)


@dataclass
class VoxelGrid:
    origin: np.ndarray  # (D,) position of node 0 [m]
    voxel: float  # node spacing [m]
    shape: tuple  # nodes per axis
    bricks: tuple  # bricks per axis
    slot: np.ndarray  # (prod(bricks),) int32: stored brick index, or ABSENT_* ; x fastest
    phi: np.ndarray  # (n_stored * BRICK^D,) signed distance [m], per brick x fastest
    offset: np.ndarray  # (n_stored * BRICK^D, D) closest point minus node position [m]
    meta: dict = field(default_factory=dict)  # how it was built (for info and the cache)

    @property
    def dim(self) -> int:
        return len(self.shape)

    @property
    def n_nodes(self) -> int:
        """Nodes held in memory (stored bricks)."""
        return len(self.phi)

    @property
    def n_grid_nodes(self) -> int:
        """Nodes of the full (dense) grid."""
        return int(np.prod(self.shape))

    @property
    def n_band_nodes(self) -> int:
        """Grid nodes that lie in stored bricks (n_nodes less the padding of the bricks
        that reach past the grid's last nodes): at most n_grid_nodes."""
        return int(np.sum(brick_node_counts(self.shape)[self.slot >= 0]))

    def node_positions(self) -> np.ndarray:
        """(prod(shape), D) positions of the dense grid nodes, x index fastest."""
        return node_positions(self.origin, self.voxel, self.shape)

    def bytes(self, real_bytes: int) -> int:
        return self.n_nodes * real_bytes * (1 + self.dim) + 4 * len(self.slot)

    # --- host queries (seeding, wall-load maps) --------------------------------------
    def node_index(self, idx: np.ndarray) -> np.ndarray:
        """Storage index of dense node indices idx (M, D) (-1 or -2 where not stored)."""
        b = idx // BRICK
        loc = idx % BRICK
        blin = np.zeros(len(idx), np.int64)
        llin = np.zeros(len(idx), np.int64)
        for a in reversed(range(self.dim)):
            blin = blin * self.bricks[a] + b[:, a]
            llin = llin * BRICK + loc[:, a]
        s = self.slot[blin].astype(np.int64)
        return np.where(s >= 0, s * BRICK ** self.dim + llin, s)

    def sample_host(self, pts: np.ndarray):
        """Trilinear phi [m] at points (N, D): (phi, state) with state 1 where all cell
        corners are stored, 0 outside the grid, and ABSENT_* where the point is in a
        brick away from the surface (phi is then +-inf)."""
        pts = np.asarray(pts, float)
        u = (pts - self.origin) / self.voxel
        base = np.floor(u).astype(np.int64)
        inside = np.all((base >= 0) & (base < np.array(self.shape) - 1), axis=1)
        base = np.clip(base, 0, np.array(self.shape) - 2)
        frac = u - base
        phi = np.zeros(len(pts))
        state = np.where(inside, 1, 0)
        for corner in np.ndindex(*([2] * self.dim)):
            c = np.array(corner)
            k = self.node_index(base + c)
            wgt = np.prod(np.where(c == 1, frac, 1.0 - frac), axis=1)
            phi += wgt * np.where(k >= 0, self.phi[np.maximum(k, 0)], 0.0)
            missing = inside & (k < 0) & (state == 1)
            state = np.where(missing, k, state)
        phi = np.where(state == ABSENT_POSITIVE, np.inf, np.where(state == ABSENT_NEGATIVE, -np.inf, phi))
        return phi, state


def node_positions(origin, voxel, shape) -> np.ndarray:
    axes = [origin[a] + voxel * np.arange(n) for a, n in enumerate(shape)]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.stack([m.ravel(order="F") for m in mesh], axis=1)


def brick_node_counts(shape) -> np.ndarray:
    """Grid nodes in each brick (x fastest, as ``slot``): BRICK^D, fewer at the far faces."""
    per_axis = [np.minimum(BRICK, n - BRICK * np.arange(-(-n // BRICK))) for n in shape]
    mesh = np.meshgrid(*per_axis, indexing="ij")
    return np.prod(np.stack([m.ravel(order="F") for m in mesh]), axis=0)


def band_estimate(shape_fn, lo, hi, voxel: float, band: float) -> dict:
    """The narrow band of a surface on [lo, hi] estimated from one distance per brick,
    without voxelising: a brick counts as stored when the unsigned distance of its centre,
    ``shape_fn(points) -> (N,)`` [m], is within `band` plus the brick's half diagonal (an
    upper bound of what :func:`compress` keeps, as distances change by at most the step).
    Returns stored bricks, all bricks, band nodes (grid nodes in stored bricks) and the
    node slots the stored bricks take in memory."""
    lo = np.asarray(lo, float)
    n = grid_shape(lo, np.asarray(hi, float), voxel)
    dim = len(n)
    bricks = tuple(-(-k // BRICK) for k in n)
    first = [BRICK * np.arange(b) for b in bricks]
    last = [np.minimum(f + BRICK - 1, k - 1) for f, k in zip(first, n)]
    centre = [lo[a] + voxel * 0.5 * (first[a] + last[a]) for a in range(dim)]
    half = [0.5 * voxel * (last[a] - first[a]) for a in range(dim)]
    mc = np.meshgrid(*centre, indexing="ij")
    mh = np.meshgrid(*half, indexing="ij")
    pts = np.stack([m.ravel(order="F") for m in mc], axis=1)
    reach = band + np.sqrt(np.sum(np.stack([m.ravel(order="F") for m in mh], axis=1) ** 2, axis=1))
    keep = np.abs(shape_fn(pts)) <= reach
    return {"stored_bricks": int(keep.sum()), "bricks": int(keep.size),
            "band_nodes": int(np.sum(brick_node_counts(n)[keep])),
            "node_slots": int(keep.sum()) * BRICK ** dim, "grid_nodes": int(np.prod(n))}


def brick_diagonal(dim: int, voxel: float) -> float:
    """[m] the farthest two nodes of one brick are apart."""
    return float(np.sqrt(dim)) * (BRICK - 1) * voxel


def grid_shape(lo, hi, voxel) -> tuple:
    n = tuple(int(np.ceil((b - a) / voxel - 1e-9)) + 1 for a, b in zip(lo, hi))
    return tuple(max(2, k) for k in n)


def grid_extent(shape: Shape, domain_lo, domain_hi, margin: float, clip: bool = True):
    """Box to voxelise: the surface's bounds grown by `margin` [m], cut to the domain
    (grown by the margin too) unless `clip` is False (a moving wall may enter it)."""
    dlo = np.asarray(domain_lo, float) - margin
    dhi = np.asarray(domain_hi, float) + margin
    b = shape.bounds()
    if b is None:
        lo, hi = dlo.copy(), dhi.copy()
        if isinstance(shape, Plane):
            for a, na in enumerate(shape.normal):
                if abs(na) > 0.999:  # axis-aligned plane: a thin slab is enough
                    lo[a] = shape.point[a] - margin
                    hi[a] = shape.point[a] + margin
        return lo, hi
    lo = b[0] - margin
    hi = b[1] + margin
    if clip:
        lo = np.maximum(lo, dlo)
        hi = np.minimum(hi, dhi)
    return lo, np.maximum(hi, lo)


def compress(origin, voxel, shape, phi, offset, band: float | None, meta=None) -> VoxelGrid:
    """A VoxelGrid from dense node arrays (x fastest), keeping the bricks with a node
    within `band` [m] of the surface (every brick when band is None)."""
    dim = len(shape)
    bricks = tuple(-(-n // BRICK) for n in shape)
    padded = tuple(b * BRICK for b in bricks)
    # (x, y, z) index order -> padded array indexed [z, y, x] in C order = x fastest
    rev = tuple(reversed(shape))
    # keep the input precision (float32 from the mesh voxeliser: half the memory)
    dtype = np.float32 if np.asarray(phi).dtype == np.float32 else np.float64
    phi_d = np.full(tuple(reversed(padded)), np.inf, dtype)
    phi_d[tuple(slice(0, n) for n in rev)] = np.asarray(phi, dtype).reshape(rev)
    off_d = np.zeros(tuple(reversed(padded)) + (dim,), dtype)
    off_d[tuple(slice(0, n) for n in rev)] = np.asarray(offset, dtype).reshape(rev + (dim,))
    del phi, offset
    # split into bricks: axes (bz, lz, by, ly, bx, lx) -> (bz, by, bx, lz, ly, lx)
    split = []
    for b in reversed(bricks):
        split += [b, BRICK]
    perm = [2 * a for a in range(dim)] + [2 * a + 1 for a in range(dim)]
    phi_b = phi_d.reshape(split).transpose(perm).reshape(-1, BRICK ** dim)
    off_b = off_d.reshape(split + [dim]).transpose(perm + [2 * dim]).reshape(-1, BRICK ** dim, dim)
    finite = np.where(np.isfinite(phi_b), np.abs(phi_b), np.inf)
    keep = np.ones(len(phi_b), bool) if band is None else np.min(finite, axis=1) <= band
    slot = np.full(len(phi_b), ABSENT_POSITIVE, np.int32)
    slot[keep] = np.arange(int(keep.sum()), dtype=np.int32)
    first = phi_b[:, 0]
    slot[~keep & (first < 0)] = ABSENT_NEGATIVE
    # nodes without a distance (beyond a mesh's computed band; padding, which the sampling
    # never reads) are stored as far away on their side: no contact from cells touching them
    phi_k = phi_b[keep].reshape(-1)
    off_k = off_b[keep].reshape(-1, dim)
    phi_k = np.where(np.isfinite(phi_k), phi_k, np.where(phi_k < 0, -FAR, FAR))
    return VoxelGrid(origin=np.asarray(origin, float), voxel=float(voxel), shape=tuple(shape), bricks=bricks,
                     slot=slot, phi=phi_k, offset=off_k, meta=dict(meta or {}))


def voxelise(shape: Shape, lo, hi, voxel: float, band: float | None = None) -> VoxelGrid:
    """Sample a primitive exactly at the nodes of [lo, hi] (spacing `voxel` [m]); keep the
    bricks within `band` [m] of it (all when None)."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    n = grid_shape(lo, hi, voxel)
    nodes = node_positions(lo, voxel, n)
    q, phi = shape.closest(nodes)
    return compress(lo, voxel, n, phi, q - nodes, band)


def voxelise_mesh(mesh, lo, hi, voxel: float, band: float, cache_dir: Path | None = None):
    """Narrow-band field of a triangle mesh (walls.geometry.TriangleMesh) on [lo, hi];
    signed when the mesh is closed.  Returns (grid, cached: bool).  With a cache folder
    the field is read from it when the mesh content and grid parameters match."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    n = grid_shape(lo, hi, voxel)
    key = _cache_key(mesh.content_hash(), lo, voxel, n, band)
    path = None if cache_dir is None else Path(cache_dir) / f"{key}.npz"
    grid = cached_mesh_grid(mesh, lo, hi, voxel, band, cache_dir)
    if grid is not None:
        return grid, True
    from .mesh_sdf import mesh_distance_grid

    # exact distances over every brick that is kept: the band plus a brick diagonal
    phi, off = mesh_distance_grid(mesh.vertices, mesh.faces, lo, voxel, n, band + brick_diagonal(len(n), voxel),
                                  mesh.closed)
    grid = compress(lo, voxel, n, phi, off, band, meta={"key": key})
    if path is not None:
        _write_cache(path, grid)
    return grid, False


def cached_mesh_grid(mesh, lo, hi, voxel: float, band: float, cache_dir: Path | None) -> VoxelGrid | None:
    """The cached field of :func:`voxelise_mesh`'s arguments, or None (no cache folder,
    never built on this grid, or an unreadable file); builds nothing."""
    if cache_dir is None:
        return None
    lo = np.asarray(lo, float)
    n = grid_shape(lo, np.asarray(hi, float), voxel)
    path = Path(cache_dir) / f"{_cache_key(mesh.content_hash(), lo, voxel, n, band)}.npz"
    return _read_cache(path) if path.is_file() else None


def default_cache_dir() -> Path:
    """Where mesh fields are cached: $TAICHI_SPH_CACHE_DIR, else ~/.cache/taichi-sph/walls."""
    env = os.environ.get("TAICHI_SPH_CACHE_DIR")
    if env:
        return Path(env)
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "taichi-sph" / "walls"


def _cache_key(mesh_hash: str, lo, voxel, n, band) -> str:
    text = json.dumps({"v": CACHE_VERSION, "mesh": mesh_hash, "lo": [float(x) for x in lo], "voxel": float(voxel),
                       "n": list(n), "band": float(band), "brick": BRICK}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _write_cache(path: Path, grid: VoxelGrid) -> None:
    """Write atomically; a cache that cannot be written only costs time next run."""
    tmp = path.with_name(path.name + f".{os.getpid()}.{threading.get_ident()}.tmp.npz")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez(tmp, origin=grid.origin, voxel=grid.voxel, shape=np.array(grid.shape), bricks=np.array(grid.bricks),
                 slot=grid.slot, phi=grid.phi.astype(np.float32), offset=grid.offset.astype(np.float32),
                 key=grid.meta.get("key", ""))
        os.replace(tmp, path)
    except OSError:
        tmp.unlink(missing_ok=True)


def _read_cache(path: Path) -> VoxelGrid | None:
    try:
        with np.load(path) as z:
            return VoxelGrid(origin=z["origin"], voxel=float(z["voxel"]), shape=tuple(int(x) for x in z["shape"]),
                             bricks=tuple(int(x) for x in z["bricks"]), slot=z["slot"],
                             phi=z["phi"], offset=z["offset"],
                             meta={"key": str(z["key"]), "cached": str(path)})
    except Exception:  # noqa: BLE001 - truncated, corrupt or foreign file: build it again
        return None
