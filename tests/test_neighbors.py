"""Cell-grid neighbour search (taichi_sph.neighbors.CellGrid) against a brute-force numpy search.

Random particles (seeded) in a box with dyadic bounds (exact in float32), some axes periodic.
For each configuration one ParticleState + CellGrid is built and rebuilt once (module-scoped);
a small Taichi kernel writes every particle's neighbour list (index, x_ij, r2) through
``grid.for_each_neighbor`` into fixed-size fields, and the tests compare with numpy:

- neighbour sets identical to the brute-force search with the minimum-image convention on
  periodic axes (pairs whose distance is within 2e-6 m of the radius may go either way:
  float32 rounding; the seeded data have 0, 0 and 2 such pairs out of 27350, 23190 and 33946),
- x_ij equal to the minimum-image displacement x_i - x_j to 1e-5 m (measured <= 3e-8 m),
  r2 = |x_ij|^2 to 1e-5 m^2, and x_ji = -x_ij,
- the same for query points that are not particles (i = -1, as the probes call it),
- rebuild drops exactly the particles outside the domain (below min / at or above max on a
  non-periodic axis, NaN), carries every field with its particle, and leaves the particles
  ordered by cell (x-index fastest) with start[] delimiting each cell.

Taichi: arch cpu, float32 (the solver's default precision).
"""


import numpy as np
import pytest
import taichi as ti

from taichi_sph import backend
from taichi_sph.neighbors import CellGrid
from taichi_sph.state import ParticleState

MAX_NBR = 192  # list length per particle; the densest configuration averages ~45
DIST_TOL = 1e-5  # [m] float32 positions of O(1) m: rounding ~1e-7 m
BORDER = 2e-6  # [m] pairs with | |x_ij| - R | < BORDER may be in or out (float32 r2 < R^2)
N_QUERY = 200

CONFIGS = {
    # name: dim, lo, hi, radius, periodic, particles inside, particles outside (non-periodic axis)
    "2d_periodic_x": (2, (-0.25, 0.125), (0.75, 0.875), 0.12, (True, False), 700, 12),
    "2d_periodic_y": (2, (0.0, 0.0), (0.625, 0.5), 0.1, (False, True), 500, 9),
    "3d_periodic_yz": (3, (-0.5, 0.0, 0.0), (0.0, 0.5, 0.375), 0.12, (False, True, True), 700, 8),
    "3d_periodic_xz": (3, (0.0, -0.125, 0.0), (0.5, 0.5, 0.5), 0.14, (True, False, True), 900, 10),
    "2d_bounded": (2, (0.0, -0.2), (0.6, 0.4), 0.1, (False, False), 600, 10),
    "3d_bounded": (3, (0.0, 0.0, -0.1), (0.4, 0.5, 0.4), 0.12, (False, False, False), 800, 10),
}
PARAMS = sorted(CONFIGS)


@ti.data_oriented
class Collector:
    """Neighbour lists: rows 0..n-1 for the particles, rows capacity.. for the query points."""

    def __init__(self, grid, state, n_query):
        dim, cap = state.dim, state.capacity
        real = backend.real_dtype()
        self.grid, self.state, self.cap = grid, state, cap
        rows = cap + n_query
        self.count = ti.field(ti.i32, rows)
        self.nbr = ti.field(ti.i32, (rows, MAX_NBR))
        self.disp = ti.Vector.field(dim, real, (rows, MAX_NBR))
        self.r2 = ti.field(real, (rows, MAX_NBR))
        self.q = ti.Vector.field(dim, real, n_query)

    @ti.func
    def _pair(self, i, j, xij, r2, acc: ti.template()):
        row, k = acc[1], acc[0]
        if k < MAX_NBR:
            self.nbr[row, k] = j
            self.disp[row, k] = xij
            self.r2[row, k] = r2
        acc[0] += 1

    @ti.kernel
    def collect(self, n_query: ti.i32):
        # one call site: the neighbour loop is unrolled over the cells, compile once
        n = self.state.n_active[None]
        for r in range(n + n_query):
            i = r
            row = r
            xi = self.state.x[0]
            if r < n:
                xi = self.state.x[r]
            else:
                i = -1  # a query point, as the probes call it
                row = self.cap + r - n
                xi = self.q[r - n]
            acc = ti.Vector([0, row])
            self.grid.for_each_neighbor(i, xi, self.state.x, self._pair, acc)
            self.count[row] = acc[0]


def _outside_points(rng, dim, lo, hi, periodic, n_out):
    """Points outside the domain along a non-periodic axis, plus one exactly at max there."""
    pts = rng.uniform(lo, hi, (n_out, dim))
    a = periodic.index(False)
    length = hi[a] - lo[a]
    for k in range(n_out):
        if k == 0:
            pts[k, a] = hi[a]  # max is excluded: x < max
        elif k % 2:
            pts[k, a] = lo[a] - rng.uniform(1e-3, 0.5) * length
        else:
            pts[k, a] = hi[a] + rng.uniform(1e-3, 0.5) * length
    return pts


@pytest.fixture(scope="module", params=PARAMS)
def built(request):
    backend.init("cpu")
    name = request.param
    dim, lo, hi, radius, periodic, n_in, n_out = CONFIGS[name]
    lo, hi = np.array(lo), np.array(hi)
    rng = np.random.default_rng(20240611 + len(name))
    x_in = rng.uniform(lo, hi, (n_in, dim))
    x_in[0] = lo  # min is included
    x_in[1, -1] = lo[-1]
    x_out = _outside_points(rng, dim, lo, hi, periodic, n_out) if n_out else np.zeros((0, dim))
    if n_out:
        x_out = np.vstack([x_out, np.full((1, dim), np.nan)])  # NaN: dropped too
    x0 = np.vstack([x_in, x_out]).astype(np.float32)
    n0 = len(x0)
    order = rng.permutation(n0)  # mix kept and dropped particles
    x0 = x0[order]
    keep0 = order < n_in  # original index -> inside the domain
    ids = np.arange(n0, dtype=np.float32)

    state = ParticleState(dim, n0, backend.real_dtype())
    grid = CellGrid(dim, lo, hi, radius, periodic, n0)
    v0 = np.zeros((n0, dim), np.float32)
    v0[:, 0], v0[:, 1] = ids, -ids  # the tag: velocity = (id, -id, 0)
    a0 = np.zeros((n0, dim), np.float32)
    a0[:, -1] = 2 * ids + 1
    state.x.from_numpy(x0)
    state.v.from_numpy(v0)
    state.a.from_numpy(a0)
    state.rho.from_numpy(1000.0 + ids)
    state.drho.from_numpy(-3.0 * ids)
    state.n_active[None] = n0
    grid.rebuild(state)

    col = Collector(grid, state, N_QUERY)
    q = rng.uniform(lo, hi, (N_QUERY, dim))
    q[0] = lo  # on the periodic seam / the lower corner
    col.q.from_numpy(q.astype(np.float32))
    col.collect(N_QUERY)
    return dict(name=name, dim=dim, lo=lo, hi=hi, radius=radius, periodic=periodic, n0=n0, n_in=n_in,
                x0=x0, v0=v0, a0=a0, keep0=keep0, state=state, grid=grid, col=col, q=q.astype(np.float32))


def _min_image(d, lo, hi, periodic):
    d = np.array(d, np.float64)
    for a, p in enumerate(periodic):
        if p:
            L = hi[a] - lo[a]
            d[..., a] -= L * np.round(d[..., a] / L)
    return d


def _check_lists(rows, count, nbr, disp, x_rows, x, b, self_index):
    """Compare Taichi lists with brute force; return (#pairs, #borderline pairs)."""
    R = b["radius"]
    n_pairs = n_border = 0
    for r in range(rows):
        assert count[r] <= MAX_NBR, f"row {r}: {count[r]} neighbours overflow the test's list"
        got = nbr[r, : count[r]]
        assert len(set(got.tolist())) == len(got), f"row {r}: a neighbour listed twice"
        d = _min_image(x_rows[r] - x, b["lo"], b["hi"], b["periodic"])
        dist = np.linalg.norm(d, axis=1)
        if self_index is not None:
            dist[r] = np.inf  # j != i
        border = np.abs(dist - R) < BORDER
        want = set(np.nonzero((dist < R) & ~border)[0].tolist())
        got_set = set(got.tolist())
        allowed = want | set(np.nonzero(border)[0].tolist())
        assert want <= got_set <= allowed, (
            f"row {r}: missing {sorted(want - got_set)}, extra {sorted(got_set - allowed)}")
        err = np.abs(disp[r, : count[r]] - d[got]).max(initial=0.0)
        assert err < DIST_TOL, f"row {r}: x_ij differs from the minimum image by {err} m"
        n_pairs += len(got)
        n_border += int(border.sum())
    return n_pairs, n_border


def test_rebuild_drops_exactly_the_particles_outside(built):
    st = built["state"]
    n_out = CONFIGS[built["name"]][6]
    assert built["n0"] == built["n_in"] + n_out + 1  # + the NaN particle
    assert int(st.n_active[None]) == built["n_in"]
    ids = st.to_numpy("v")[:, 0].round().astype(int)
    assert sorted(ids.tolist()) == sorted(np.nonzero(built["keep0"])[0].tolist())


def test_rebuild_carries_every_field_with_its_particle(built):
    st = built["state"]
    ids = st.to_numpy("v")[:, 0].round().astype(int)
    np.testing.assert_array_equal(st.to_numpy("x"), built["x0"][ids])
    np.testing.assert_array_equal(st.to_numpy("v"), built["v0"][ids])
    np.testing.assert_array_equal(st.to_numpy("a"), built["a0"][ids])
    np.testing.assert_array_equal(st.to_numpy("rho"), (1000.0 + ids).astype(np.float32))
    np.testing.assert_array_equal(st.to_numpy("drho"), (-3.0 * ids).astype(np.float32))


def test_rebuild_orders_particles_by_cell(built):
    """Host cell index (x fastest) non-decreasing along the particles and equal to the cell
    whose start[c]..start[c+1] range holds them; particles within 1e-6 cell widths of a cell
    face are skipped (the float32 floor may go either way there)."""
    g, st = built["grid"], built["state"]
    x = st.to_numpy("x").astype(np.float64)
    n = len(x)
    u = (x - built["lo"]) / np.array(g.cell)
    cell = np.clip(np.floor(u).astype(int), 0, np.array(g.n) - 1)
    flat = np.zeros(n, int)
    for a in reversed(range(built["dim"])):
        flat = flat * g.n[a] + cell[:, a]
    sure = np.all(np.abs(u - np.round(u)) > 1e-6, axis=1)
    assert sure.sum() > 0.95 * n
    fs = flat[sure]
    assert np.all(np.diff(fs) >= 0), "particles are not sorted by cell"
    start = g.start.to_numpy()
    assert start[0] == 0 and start[g.num_cells] == n
    owner = np.searchsorted(start[: g.num_cells + 1], np.arange(n), side="right") - 1
    np.testing.assert_array_equal(owner[sure], fs)


def test_neighbour_lists_match_brute_force(built):
    col, st = built["col"], built["state"]
    n = int(st.n_active[None])
    x = st.to_numpy("x").astype(np.float64)
    count = col.count.to_numpy()[:n]
    nbr = col.nbr.to_numpy()[:n]
    disp = col.disp.to_numpy()[:n]
    n_pairs, n_border = _check_lists(n, count, nbr, disp, x, x, built, self_index=True)
    assert n_pairs > 20 * n  # a real test: tens of neighbours per particle
    assert n_border <= 1e-3 * n_pairs
    # r2 handed to the callback is |x_ij|^2
    r2 = col.r2.to_numpy()[:n]
    for i in range(n):
        k = count[i]
        np.testing.assert_allclose(r2[i, :k], np.sum(disp[i, :k].astype(np.float64) ** 2, axis=1), atol=DIST_TOL)
    # the pair relation is symmetric, with x_ji = -x_ij
    pairs = {(i, j): disp[i, k] for i in range(n) for k, j in enumerate(nbr[i, : count[i]])}
    for (i, j), d in pairs.items():
        if (j, i) in pairs:
            assert np.abs(pairs[(j, i)] + d).max() < DIST_TOL
    asym = sum((j, i) not in pairs for (i, j) in pairs)
    assert asym <= 2 * n_border


def test_periodic_pairs_are_found_across_the_seam(built):
    """At least some pairs are only neighbours through a periodic image."""
    if not any(built["grid"].periodic):
        pytest.skip("no periodic axis")
    col, st = built["col"], built["state"]
    n = int(st.n_active[None])
    x = st.to_numpy("x").astype(np.float64)
    count, nbr = col.count.to_numpy()[:n], col.nbr.to_numpy()[:n]
    wrapped = 0
    for i in range(n):
        raw = np.linalg.norm(x[i] - x[nbr[i, : count[i]]], axis=1)
        wrapped += int(np.sum(raw > built["radius"] + DIST_TOL))
    assert wrapped > 10


def test_query_points_match_brute_force(built):
    """for_each_neighbor with i = -1 (a probe): every particle within the radius, none skipped."""
    col, st = built["col"], built["state"]
    n = int(st.n_active[None])
    x = st.to_numpy("x").astype(np.float64)
    rows = slice(col.cap, col.cap + N_QUERY)
    n_pairs, _ = _check_lists(N_QUERY, col.count.to_numpy()[rows], col.nbr.to_numpy()[rows],
                              col.disp.to_numpy()[rows], built["q"].astype(np.float64), x, built, self_index=None)
    assert n_pairs > 10 * N_QUERY


def test_periodic_axis_shorter_than_three_radii_is_refused():
    """A periodic axis 2 R long (< 3 R, where the minimum image and the cell wrap break down)."""
    backend.init("cpu")
    with pytest.raises(ValueError, match="periodic axis 1 needs at least"):
        CellGrid(2, (0.0, 0.0), (1.0, 0.2), 0.1, (False, True), 10)
