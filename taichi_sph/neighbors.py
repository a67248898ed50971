"""Uniform-grid neighbour search with a counting sort, rebuilt every step.

Cells are at least R/k wide (k = CELLS_PER_RADIUS), so the neighbours of a particle
lie in the (2k+1)^D block of cells around its own.  Each rebuild bins the particles (an extra bucket takes
the ones that left the domain), scans the counts, and reorders the particle fields by
cell so that neighbours sit near each other in memory.  Periodic axes wrap both the
cell indices and the pair displacement (minimum image); they need at least 3 cells.
"""


import math

import taichi as ti

SCAN_BLOCK = 256  # cells scanned serially per thread in the parallel prefix sum
CELLS_PER_RADIUS = 2  # cells of R/2: the (2k+1)^D block around a particle holds fewer
                      # non-neighbours than 3^D cells of R (measured: ~15 % faster in 2D)

GRID_BYTES_PER_PARTICLE = 3 * 4  # cell, rank and destination (i32) per particle


def cell_counts(lo, hi, radius: float) -> tuple:
    """Cells per axis of the grid over [lo, hi] [m] for a kernel radius [m] (host only)."""
    return tuple(max(1, int(math.floor((b - a) * CELLS_PER_RADIUS / radius))) for a, b in zip(lo, hi))


def cell_grid_bytes(num_cells: int) -> int:
    """Bytes of the per-cell arrays (count and start, i32)."""
    return (2 * num_cells + 3) * 4


@ti.data_oriented
class CellGrid:
    def __init__(self, dim, lo, hi, radius, periodic, capacity, stable: bool = False):
        """stable: rank the particles of a cell in index order (a serial binning pass),
        which makes a run repeatable bit for bit; the parallel pass ranks them in
        whatever order the threads reach the cell."""
        self.dim = dim
        self.stable = bool(stable)
        self.lo = tuple(float(c) for c in lo)
        self.hi = tuple(float(c) for c in hi)
        self.length = tuple(b - a for a, b in zip(self.lo, self.hi))
        self.periodic = tuple(bool(p) for p in periodic)
        self.radius = float(radius)
        self.radius2 = self.radius * self.radius
        k = CELLS_PER_RADIUS
        self.reach = k
        self.n = cell_counts(self.lo, self.hi, self.radius)
        for a in range(dim):
            if self.periodic[a] and self.n[a] < 2 * k + 1:
                raise ValueError(f"periodic axis {a} needs at least {2 * k + 1} cells of R/{k}")
        self.cell = tuple(L / n for L, n in zip(self.length, self.n))
        self.num_cells = math.prod(self.n)
        self.removed_bucket = self.num_cells
        m = self.num_cells + 1
        self.count = ti.field(ti.i32, m)
        self.start = ti.field(ti.i32, m + 1)
        self.n_blocks = (m + SCAN_BLOCK - 1) // SCAN_BLOCK
        self.block_offset = ti.field(ti.i32, self.n_blocks)
        self.running = ti.field(ti.i32, ())
        self.cell_of = ti.field(ti.i32, capacity)
        self.rank = ti.field(ti.i32, capacity)
        self.dest = ti.field(ti.i32, capacity)
        self.n_kept = ti.field(ti.i32, ())

    def bytes_per_particle(self) -> int:
        return GRID_BYTES_PER_PARTICLE

    # --- geometry -----------------------------------------------------------------
    @ti.func
    def in_domain(self, x):
        ok = True
        for a in ti.static(range(self.dim)):
            if not (x[a] >= self.lo[a] and x[a] < self.hi[a]):  # also false for NaN
                ok = False
        return ok

    @ti.func
    def wrap(self, x):
        """Bring x back into the domain along periodic axes."""
        y = x
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                y[a] = self.lo[a] + (x[a] - self.lo[a]) - self.length[a] * ti.floor((x[a] - self.lo[a]) / self.length[a])
                if y[a] >= self.hi[a]:  # rounding at the top edge
                    y[a] -= self.length[a]
        return y

    @ti.func
    def displacement(self, xi, xj):
        """x_i - x_j with the minimum image along periodic axes."""
        d = xi - xj
        for a in ti.static(range(self.dim)):
            if ti.static(self.periodic[a]):
                d[a] -= self.length[a] * ti.round(d[a] / self.length[a])
        return d

    @ti.func
    def cell_coord(self, x):
        c = ti.Vector([0] * self.dim)
        for a in ti.static(range(self.dim)):
            c[a] = ti.min(ti.max(ti.cast(ti.floor((x[a] - self.lo[a]) / self.cell[a]), ti.i32), 0), self.n[a] - 1)
        return c

    @ti.func
    def flat(self, c):
        idx = c[self.dim - 1]
        for a in ti.static(list(reversed(range(self.dim - 1)))):
            idx = idx * self.n[a] + c[a]
        return idx

    # --- rebuild ------------------------------------------------------------------
    @ti.kernel
    def _bin(self, x: ti.template(), n: ti.template()):
        self.bin_loop(x, n)

    @ti.func
    def bin_loop(self, x: ti.template(), n: ti.template()):
        """Cell of each particle (the removed bucket outside the domain), rank in it."""
        for c in self.count:
            self.count[c] = 0
        if ti.static(self.stable):
            ti.loop_config(serialize=True)
        for i in range(n[None]):
            c = self.removed_bucket
            if self.in_domain(x[i]):
                c = self.flat(self.cell_coord(x[i]))
            self.cell_of[i] = c
            self.rank[i] = ti.atomic_add(self.count[c], 1)

    @ti.kernel
    def _scan(self, n: ti.template()):
        self.scan_loop(n)

    @ti.func
    def scan_loop(self, n: ti.template()):
        """Exclusive prefix sum of the counts (blocked: parallel, serial, parallel),
        then each particle's destination; n_kept = particles left in the domain."""
        m = self.num_cells + 1
        for b in range(self.n_blocks):
            s = 0
            for k in range(b * SCAN_BLOCK, ti.min((b + 1) * SCAN_BLOCK, m)):
                self.start[k] = s
                s += self.count[k]
            self.block_offset[b] = s
        self.running[None] = 0
        ti.loop_config(serialize=True)
        for b in range(self.n_blocks):
            total = self.block_offset[b]
            self.block_offset[b] = self.running[None]
            self.running[None] += total
        for k in range(m):
            self.start[k] += self.block_offset[k // SCAN_BLOCK]
        self.start[m] = self.running[None]
        for i in range(n[None]):
            self.dest[i] = self.start[self.cell_of[i]] + self.rank[i]
        self.n_kept[None] = self.start[self.removed_bucket]

    def rebuild(self, state) -> None:
        """Bin, sort and reorder `state` by cell; drops particles outside the domain."""
        self._bin(state.x, state.n_active)
        self._scan(state.n_active)
        self._permute(state)

    def _permute(self, state):
        state.permute_by(self.dest, self.n_kept)

    # --- neighbour loop -----------------------------------------------------------
    @ti.func
    def for_each_neighbor(self, i, xi, x: ti.template(), fn: ti.template(), acc: ti.template()):
        """Call fn(i, j, x_ij, r2, acc) for every particle j != i with |x_ij| < radius.

        i = -1 for a point that is not a particle (a probe).  `acc` is passed by
        reference, so fn accumulates into it.
        """
        ci = self.cell_coord(xi)
        # rows along axis 0 are contiguous in the cell order: a non-periodic axis 0 is
        # scanned as one particle range per row.  Rows along axis 1 are unrolled (measured
        # +20 % in 2D), along axis 2 they stay a loop (unrolling all (2k+1)^2 rows of 3D
        # with the pair function inlined makes the kernels take minutes to compile)
        if ti.static(self.dim == 2):
            for oy in ti.static(range(-self.reach, self.reach + 1)):
                self._visit_row(i, xi, x, ci, ti.Vector([oy]), fn, acc)
        else:
            for oz in range(-self.reach, self.reach + 1):
                for oy in ti.static(range(-self.reach, self.reach + 1)):
                    self._visit_row(i, xi, x, ci, ti.Vector([oy, oz]), fn, acc)

    @ti.func
    def _visit_row(self, i, xi, x: ti.template(), ci, off, fn: ti.template(), acc: ti.template()):
        cj = ci
        for a in ti.static(range(1, self.dim)):
            cj[a] = ci[a] + off[a - 1]
        if self._wrap_cell(cj):
            if ti.static(self.periodic[0]):
                for ox in range(-self.reach, self.reach + 1):
                    cj[0] = ci[0] + ox
                    if cj[0] < 0:
                        cj[0] += self.n[0]
                    elif cj[0] >= self.n[0]:
                        cj[0] -= self.n[0]
                    c = self.flat(cj)
                    self._visit(i, xi, x, self.start[c], self.start[c + 1], fn, acc)
            else:
                lo = cj
                hi = cj
                lo[0] = ti.max(ci[0] - self.reach, 0)
                hi[0] = ti.min(ci[0] + self.reach, self.n[0] - 1)
                self._visit(i, xi, x, self.start[self.flat(lo)], self.start[self.flat(hi) + 1], fn, acc)

    @ti.func
    def _wrap_cell(self, cj: ti.template()):
        """Wrap cell cj in place along periodic axes 1..D-1; False when outside the grid."""
        valid = True
        for a in ti.static(range(1, self.dim)):
            if ti.static(self.periodic[a]):
                if cj[a] < 0:
                    cj[a] += self.n[a]
                elif cj[a] >= self.n[a]:
                    cj[a] -= self.n[a]
            elif cj[a] < 0 or cj[a] >= self.n[a]:
                valid = False
        return valid

    @ti.func
    def _visit(self, i, xi, x: ti.template(), j_begin, j_end, fn: ti.template(), acc: ti.template()):
        for j in range(j_begin, j_end):
            if j != i:
                xij = self.displacement(xi, x[j])
                r2 = xij.norm_sqr()
                if r2 < self.radius2:
                    fn(i, j, xij, r2, acc)
