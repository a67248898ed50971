"""Narrow-band distance field of a triangle mesh on a 3D node grid, in Taichi kernels.

:func:`mesh_distance_grid` gives, for every node within ``band`` of the mesh, the exact
distance to the closest point of the mesh and the offset vector to that point; farther
nodes get ``phi = +-inf``.  With ``signed=True`` (a watertight mesh) ``phi < 0`` inside
the solid at every node of the grid, however far from the surface.

Algorithm (in node units, ``x_local = (x - origin) / voxel``, float64 throughout):

1. Seed.  Each triangle visits the nodes of its bounding box that lie within
   ``SEED_RADIUS`` voxels of its plane, computes the exact closest point (Ericson's
   region method) and keeps the nearest triangle per node by ``atomic_min`` on an int64
   key: the float32 bits of the squared distance (non-negative floats order like
   integers) high, the triangle id low (ties go to the lower id: deterministic).  A
   node within ``SEED_RADIUS`` of the mesh has then tried every triangle that can be
   its nearest.  The grid need not contain the mesh: a triangle outside it but within
   ``band + SWEEP_SLACK`` seeds the grid's boundary layer next to it.
2. Propagate.  ``SWEEP_ROUNDS`` rounds of axis sweeps (+x, -x, +y, -y, +z, -z): a node
   takes its predecessor's triangle when that one is nearer.  Each line is swept by one
   thread, so the result does not depend on the thread count.  Triangles farther than
   ``band + SWEEP_SLACK`` are not carried, which keeps the work in the band.
3. Polish.  Sweeps alone often end on a neighbouring facet of a curved surface (errors
   up to a voxel on icospheres), so every reached node walks the mesh: steepest descent
   over the triangles that share a vertex with its current one, comparing float64
   distances.  Then each node is offered the nearest of its 26 neighbours' triangles and
   walks again from it, which catches nodes whose nearest triangle's basin the sweeps
   never brought to them (thin Voronoi cones of spiky meshes, medial ridges).  What can
   remain is a node whose nearest triangle is nearest to none of its neighbours:
   measured on spheres, boxes, cylinders, a torus and a triangle soup, none; on spiky
   random meshes (vertices displaced by 25 % of the radius) about 1 node in 20000 of the
   band, its |phi| too large by up to 5e-3 voxel.
4. Sign.  ``signed=True``: ray parity along +z.  Every triangle marks the grid columns
   whose (x, y) lies in its projection by the top-left tie rule on edge functions
   computed from lexicographically ordered endpoints, so two triangles sharing an edge
   evaluate exactly negated values and a column through a shared edge or vertex is
   counted once (it is the parity of a ray shifted by a fixed infinitesimal; vertical
   triangles, of zero projected area, are skipped consistently).  A crossing counts into
   the first node above it (below the grid: node 0, above: dropped); a prefix parity
   along each column gives odd = inside.  ``signed=False``: the side of the closest
   triangle's face normal (right-hand rule on its vertex order).

Accuracy: |phi| and offset come from the chosen triangle in float64 and are rounded to
float32 metres at the end: measured within half a float32 ulp of |phi| (2e-9 m for a
0.06 m band), closest points within 5e-9 m (tests/test_mesh_sdf.py), 2.4e-7 voxel on
the 1.3M-triangle sphere of benchmarks/voxelise.py.  A node closer to the surface than
the rounding has phi ~ 0 and either sign.

Memory: per node the int64 key, the outputs (float32 phi, which doubles as scratch, and
float32 x 3 offset) and an int8 parity when signed: 25 bytes, 420 MB for 256^3 nodes.
Per triangle about 25 bytes kept (float64 local vertices, int32 faces) and up to ~100
while the vertex-to-triangle table is built, when only the key grid exists.  Grids up to
2**31 - 1 nodes, meshes up to (2**31 - 1) // 3 triangles.

Taichi must be initialised by the caller (:func:`taichi_sph.backend.init`); the kernels
take numpy arrays as ``ndarray`` arguments, so a new grid or mesh size does not
recompile.
"""

import gc

import numpy as np
import taichi as ti

from .. import backend

SEED_RADIUS = 1.5  # [voxels] nodes seeded exactly by each triangle: covers the node nearest to any surface point
SWEEP_SLACK = 2.0  # [voxels] a sweep carries a triangle up to band + this, so that it reaches the band's rim
SWEEP_ROUNDS = 2  # rounds of the six axis sweeps: one leaves ~1 % of a sphere's band unreached
PROPOSAL_ROUNDS = 1  # rounds of (26-neighbour proposal + walk) after the first walk
WALK_STEPS = 64  # cap on the mesh-walk steps per node (a step moves to the nearest one-ring triangle)
MAX_NODES = 2**31 - 1  # node indices are int32 in the kernels
MAX_FACES = (2**31 - 1) // 3  # triangle ids and the vertex-to-triangle table (3 per face) are int32

_collected = {"generation": None}  # the Taichi generation whose first launches were cleaned up

EMPTY = np.iinfo(np.int64).max  # key of a node no triangle has reached
LOW32 = 0xFFFFFFFF  # the key's low half: the triangle id

vec3 = ti.types.vector(3, ti.f64)


# ---------------------------------------------------------------------------------------
# exact closest point on a triangle


@ti.func
def _closest_on_segment(p, a, b):
    ab = b - a
    den = ab.dot(ab)
    t = ti.f64(0.0)
    if den > 0:
        t = ti.math.clamp((p - a).dot(ab) / den, 0.0, 1.0)
    return a + t * ab


@ti.func
def _closest_on_triangle(p, a, b, c):
    """Ericson, Real-Time Collision Detection, 5.1.5, with a fallback to the edges for a
    degenerate (zero-area) triangle."""
    ab = b - a
    ac = c - a
    ap = p - a
    d1 = ab.dot(ap)
    d2 = ac.dot(ap)
    q = a
    done = d1 <= 0 and d2 <= 0  # vertex a
    if not done:
        bp = p - b
        d3 = ab.dot(bp)
        d4 = ac.dot(bp)
        if d3 >= 0 and d4 <= d3:  # vertex b
            q = b
            done = True
        else:
            vc = d1 * d4 - d3 * d2
            if vc <= 0 and d1 >= 0 and d3 <= 0:  # edge ab
                q = a + (d1 / (d1 - d3)) * ab
                done = True
            else:
                cp = p - c
                d5 = ab.dot(cp)
                d6 = ac.dot(cp)
                if d6 >= 0 and d5 <= d6:  # vertex c
                    q = c
                    done = True
                else:
                    vb = d5 * d2 - d1 * d6
                    if vb <= 0 and d2 >= 0 and d6 <= 0:  # edge ac
                        q = a + (d2 / (d2 - d6)) * ac
                        done = True
                    else:
                        va = d3 * d6 - d5 * d4
                        if va <= 0 and d4 - d3 >= 0 and d5 - d6 >= 0:  # edge bc
                            q = b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b)
                            done = True
                        elif va + vb + vc > 0:  # face
                            den = 1.0 / (va + vb + vc)
                            q = a + ab * (vb * den) + ac * (vc * den)
                            done = True
    if not done:  # degenerate triangle: the nearest of its edges
        q = _closest_on_segment(p, a, b)
        q2 = _closest_on_segment(p, b, c)
        if (q2 - p).norm_sqr() < (q - p).norm_sqr():
            q = q2
        q3 = _closest_on_segment(p, c, a)
        if (q3 - p).norm_sqr() < (q - p).norm_sqr():
            q = q3
    return q


@ti.func
def _vertex(P: ti.template(), v):
    return vec3(P[v, 0], P[v, 1], P[v, 2])


@ti.func
def _corners(P: ti.template(), faces: ti.template(), t):
    return _vertex(P, faces[t, 0]), _vertex(P, faces[t, 1]), _vertex(P, faces[t, 2])


@ti.func
def _dist2(P: ti.template(), faces: ti.template(), t, p):
    a, b, c = _corners(P, faces, t)
    return (_closest_on_triangle(p, a, b, c) - p).norm_sqr()


@ti.func
def _pack(d2, t):
    """Orderable key: float32 bits of d2 (>= 0) high, triangle id low."""
    return (ti.cast(ti.bit_cast(ti.cast(d2, ti.f32), ti.i32), ti.i64) << 32) | ti.cast(t, ti.i64)


@ti.func
def _tri(key):
    return ti.cast(key & ti.i64(LOW32), ti.i32)


@ti.func
def _node(idx, nx, ny):
    i = idx % nx
    j = (idx // nx) % ny
    k = idx // (nx * ny)
    return vec3(i, j, k)


# ---------------------------------------------------------------------------------------
# 1. seeding


@ti.kernel
def _seed(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
          key: ti.types.ndarray(dtype=ti.i64, ndim=1), nx: ti.i32, ny: ti.i32, nz: ti.i32, radius: ti.f64,
          reach: ti.f64):
    dims = ti.Vector([nx, ny, nz])
    for t in range(faces.shape[0]):
        a, b, c = _corners(P, faces, t)
        nrm = (b - a).cross(c - a)
        lo = ti.min(a, b, c)
        hi = ti.max(a, b, c)
        ilo = ti.Vector([0, 0, 0])
        ihi = ti.Vector([0, 0, 0])
        near = True  # within `reach` of the grid's box, per axis
        clamped = False  # the seed box, grown by `radius`, misses the grid: seed its boundary layer
        for d in ti.static(range(3)):
            near = near and lo[d] <= dims[d] - 1 + reach and hi[d] >= -reach
            clamped = clamped or lo[d] - radius > dims[d] - 1 or hi[d] + radius < 0
            # (clamped to [-1, n] before the cast so that far vertices cannot overflow int32)
            ilo[d] = ti.cast(ti.ceil(ti.math.clamp(lo[d] - radius, -1.0, dims[d] + 0.0)), ti.i32)
            ihi[d] = ti.cast(ti.floor(ti.math.clamp(hi[d] + radius, -1.0, dims[d] + 0.0)), ti.i32)
            ilo[d] = ti.math.clamp(ilo[d], 0, dims[d] - 1)
            ihi[d] = ti.math.clamp(ihi[d], 0, dims[d] - 1)
        if near:
            # march along the normal's dominant axis w: only the slab within `radius` of the plane
            w = 0
            if ti.abs(nrm[1]) > ti.abs(nrm[w]):
                w = 1
            if ti.abs(nrm[2]) > ti.abs(nrm[w]):
                w = 2
            u = (w + 1) % 3
            v = (w + 2) % 3
            half = radius * nrm.norm() / ti.max(ti.abs(nrm[w]), 1e-300)
            limit2 = radius * radius
            if clamped:  # a triangle just outside the grid: its nearest grid nodes may be farther
                limit2 = reach * reach
            for iu in range(ilo[u], ihi[u] + 1):
                for iv in range(ilo[v], ihi[v] + 1):
                    wlo = ilo[w]
                    whi = ihi[w]
                    if nrm[w] != 0 and not clamped:
                        xw = a[w] - (nrm[u] * (iu - a[u]) + nrm[v] * (iv - a[v])) / nrm[w]
                        wlo = ti.max(wlo, ti.cast(ti.ceil(ti.max(xw - half, -1.0)), ti.i32))
                        whi = ti.min(whi, ti.cast(ti.floor(ti.min(xw + half, dims[w] + 0.0)), ti.i32))
                    for iw in range(wlo, whi + 1):
                        ijk = ti.Vector([0, 0, 0])
                        ijk[u] = iu
                        ijk[v] = iv
                        ijk[w] = iw
                        p = ti.cast(ijk, ti.f64)
                        d2 = (_closest_on_triangle(p, a, b, c) - p).norm_sqr()
                        if d2 <= limit2:
                            idx = ijk[0] + nx * (ijk[1] + ny * ijk[2])
                            kk = _pack(d2, t)
                            if kk < key[idx]:  # read first: most candidates lose, skip their atomic
                                ti.atomic_min(key[idx], kk)


# ---------------------------------------------------------------------------------------
# 2. propagation by axis sweeps


@ti.func
def _take(P: ti.template(), faces: ti.template(), key: ti.template(), idx, prev, p, limit2):
    """Node idx (at p) takes the triangle of node prev if it is nearer and within reach."""
    kp = key[prev]
    if kp != ti.i64(EMPTY):
        kc = key[idx]
        tp = _tri(kp)
        if tp != _tri(kc):
            d2 = _dist2(P, faces, tp, p)
            if d2 <= limit2:
                kn = _pack(d2, tp)
                if kn < kc:
                    key[idx] = kn


@ti.kernel
def _sweep(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
           key: ti.types.ndarray(dtype=ti.i64, ndim=1), nx: ti.i32, ny: ti.i32, nz: ti.i32,
           axis: ti.template(), step: ti.i32, limit2: ti.f64):
    # one thread per line (x) or per plane (y, z: the inner i loop runs along memory)
    if ti.static(axis == 0):
        for col in range(ny * nz):
            j = col % ny
            k = col // ny
            for s in range(1, nx):
                i = s if step > 0 else nx - 1 - s
                idx = i + nx * col
                _take(P, faces, key, idx, idx - step, vec3(i, j, k), limit2)
    elif ti.static(axis == 1):
        for k in range(nz):
            for s in range(1, ny):
                j = s if step > 0 else ny - 1 - s
                for i in range(nx):
                    idx = i + nx * (j + ny * k)
                    _take(P, faces, key, idx, idx - step * nx, vec3(i, j, k), limit2)
    else:
        for j in range(ny):
            for s in range(1, nz):
                k = s if step > 0 else nz - 1 - s
                for i in range(nx):
                    idx = i + nx * (j + ny * k)
                    _take(P, faces, key, idx, idx - step * nx * ny, vec3(i, j, k), limit2)


# ---------------------------------------------------------------------------------------
# 3. polish: walk over the mesh, then offer every node its 26 neighbours' triangles


@ti.func
def _walk(P: ti.template(), faces: ti.template(), cfaces: ti.template(), ring_start: ti.template(),
          ring: ti.template(), p, best, best_d2, steps):
    """Steepest descent over the triangles sharing a vertex with the current one.
    Compares float64 distances, not float32 keys: near a minimum d grows only
    quadratically along the surface, and the key's resolution would leave the closest
    point uncertain by ~3e-3 voxel at 8 voxels."""
    for _ in range(steps):
        t = best
        v0 = cfaces[t, 0]
        v1 = cfaces[t, 1]
        for m in range(3):  # a runtime loop: unrolled, the inlined distance code triples the compile time
            v = cfaces[t, m]
            for r in range(ring_start[v], ring_start[v + 1]):
                f = ring[r]
                a = cfaces[f, 0]
                b = cfaces[f, 1]
                c = cfaces[f, 2]
                # skip t and the triangles already met in the ring of an earlier vertex of t
                has_v0 = a == v0 or b == v0 or c == v0
                has_v1 = a == v1 or b == v1 or c == v1
                seen = f == t or (m > 0 and has_v0) or (m > 1 and has_v1)
                if not seen:
                    d2 = _dist2(P, faces, f, p)
                    if d2 < best_d2 or (d2 == best_d2 and f < best):
                        best = f
                        best_d2 = d2
        if best == t:
            break
    return best, best_d2


@ti.kernel
def _polish(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
            cfaces: ti.types.ndarray(dtype=ti.i32, ndim=2), ring_start: ti.types.ndarray(dtype=ti.i32, ndim=1),
            ring: ti.types.ndarray(dtype=ti.i32, ndim=1), key: ti.types.ndarray(dtype=ti.i64, ndim=1),
            proposal: ti.types.ndarray(dtype=ti.i32, ndim=1), use_proposal: ti.i32,
            nx: ti.i32, ny: ti.i32, steps: ti.i32):
    # Walks from the node's own triangle, or (use_proposal) from the proposed one where
    # there is one.  A node reads and writes only its own entries: order-independent.
    for idx in range(key.shape[0]):
        start = -1
        if key[idx] != ti.i64(EMPTY):
            start = _tri(key[idx])
            if use_proposal:  # (nested: Taichi's `and` does not short-circuit)
                start = proposal[idx]
        if start >= 0:
            p = _node(idx, nx, ny)
            best, best_d2 = _walk(P, faces, cfaces, ring_start, ring, p, start, _dist2(P, faces, start, p), steps)
            key[idx] = _pack(best_d2, best)


@ti.kernel
def _propose(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
             key: ti.types.ndarray(dtype=ti.i64, ndim=1), proposal: ti.types.ndarray(dtype=ti.i32, ndim=1),
             nx: ti.i32, ny: ti.i32, nz: ti.i32, exact2: ti.f64):
    # The nearest of the 26 neighbours' triangles when it beats the node's own, else -1.
    # Catches the nodes whose nearest triangle's basin the sweeps never brought to them
    # (thin Voronoi cones of spikes, medial ridges).  Reads keys only: order-independent.
    for idx in range(key.shape[0]):
        proposal[idx] = -1
        kk = key[idx]
        # within the seed radius every candidate triangle was tried by the seeding
        if kk != ti.i64(EMPTY) and ti.bit_cast(ti.cast(kk >> 32, ti.i32), ti.f32) > exact2:
            p = _node(idx, nx, ny)
            own = _tri(kk)
            best = own
            best_d2 = _dist2(P, faces, own, p)
            last = own
            i = idx % nx
            j = (idx // nx) % ny
            k = idx // (nx * ny)
            for nb in range(27):  # a runtime loop: unrolled 26 times, the kernel takes a minute to compile
                di = nb % 3 - 1
                dj = nb // 3 % 3 - 1
                dk = nb // 9 - 1
                if nb != 13 and 0 <= i + di < nx and 0 <= j + dj < ny and 0 <= k + dk < nz:
                    kn = key[idx + di + nx * (dj + ny * dk)]
                    if kn != ti.i64(EMPTY):
                        f = _tri(kn)
                        if f != last and f != own:  # neighbours often share a triangle
                            last = f
                            d2 = _dist2(P, faces, f, p)
                            if d2 < best_d2 or (d2 == best_d2 and f < best):
                                best = f
                                best_d2 = d2
            if best != own:
                proposal[idx] = best


# ---------------------------------------------------------------------------------------
# 4. sign by ray parity along +z


@ti.func
def _edge(pa, pb, x, y):
    """Edge function cross(pb - pa, (x, y) - pa) of the projected edge, evaluated from
    the lexicographically smaller endpoint and negated if needed, so that the two
    triangles sharing an edge get bitwise opposite values (consistent rounding)."""
    swap = pb[0] < pa[0] or (pb[0] == pa[0] and (pb[1] < pa[1] or (pb[1] == pa[1] and pb[2] < pa[2])))
    lo = pa
    hi = pb
    if swap:
        lo = pb
        hi = pa
    e = (hi[0] - lo[0]) * (y - lo[1]) - (hi[1] - lo[1]) * (x - lo[0])
    if swap:
        e = -e
    return e


@ti.func
def _claims(e, pa, pb):
    """Point strictly left of the counter-clockwise edge pa -> pb, or on it and the edge
    is one the infinitesimally shifted ray (+x, then +y) still crosses."""
    dx = pb[0] - pa[0]
    dy = pb[1] - pa[1]
    return e > 0 or (e == 0 and (dy < 0 or (dy == 0 and dx > 0)))


@ti.kernel
def _raster_z(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
              cnt: ti.types.ndarray(dtype=ti.i8, ndim=1), nx: ti.i32, ny: ti.i32, nz: ti.i32):
    for t in range(faces.shape[0]):
        a, b, c = _corners(P, faces, t)
        area = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        if area != 0:  # a vertical triangle: no column crosses it (the rule handles its edges)
            if area < 0:  # make the projection counter-clockwise
                b, c = c, b
            nrm = (b - a).cross(c - a)
            zlo = ti.min(a[2], b[2], c[2])
            zhi = ti.max(a[2], b[2], c[2])
            i0 = ti.max(0, ti.cast(ti.ceil(ti.max(ti.min(a[0], b[0], c[0]), -1.0)), ti.i32))
            i1 = ti.min(nx - 1, ti.cast(ti.floor(ti.min(ti.max(a[0], b[0], c[0]), nx + 0.0)), ti.i32))
            j0 = ti.max(0, ti.cast(ti.ceil(ti.max(ti.min(a[1], b[1], c[1]), -1.0)), ti.i32))
            j1 = ti.min(ny - 1, ti.cast(ti.floor(ti.min(ti.max(a[1], b[1], c[1]), ny + 0.0)), ti.i32))
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    x = ti.cast(i, ti.f64)
                    y = ti.cast(j, ti.f64)
                    if (_claims(_edge(a, b, x, y), a, b) and _claims(_edge(b, c, x, y), b, c)
                            and _claims(_edge(c, a, x, y), c, a)):
                        z = a[2] - (nrm[0] * (x - a[0]) + nrm[1] * (y - a[1])) / nrm[2]
                        z = ti.math.clamp(z, zlo, zhi)
                        k = 0
                        if z >= 0:
                            k = ti.cast(ti.min(ti.floor(z) + 1.0, nz + 0.0), ti.i32)  # first node above
                        if k < nz:
                            ti.atomic_xor(cnt[i + nx * (j + ny * k)], ti.i8(1))


@ti.kernel
def _prefix_parity(cnt: ti.types.ndarray(dtype=ti.i8, ndim=1), nx: ti.i32, ny: ti.i32, nz: ti.i32):
    for j in range(ny):
        for k in range(1, nz):
            for i in range(nx):
                idx = i + nx * (j + ny * k)
                cnt[idx] ^= cnt[idx - nx * ny]


# ---------------------------------------------------------------------------------------
# 5. outputs


@ti.kernel
def _finish(P: ti.types.ndarray(dtype=ti.f64, ndim=2), faces: ti.types.ndarray(dtype=ti.i32, ndim=2),
            key: ti.types.ndarray(dtype=ti.i64, ndim=1), cnt: ti.types.ndarray(dtype=ti.i8, ndim=1),
            phi: ti.types.ndarray(dtype=ti.f32, ndim=1), offset: ti.types.ndarray(dtype=ti.f32, ndim=2),
            nx: ti.i32, ny: ti.i32, voxel: ti.f64, band2: ti.f64, signed: ti.i32, inf: ti.f32):
    # inf comes in as an argument: a literal inf in a kernel compiles to a dropped store (Taichi 1.7.4)
    for idx in range(phi.shape[0]):
        sign = 1.0
        if signed:  # (nested: Taichi's `and` does not short-circuit, cnt has 1 entry when unsigned)
            if cnt[idx] != 0:
                sign = -1.0
        kk = key[idx]
        far = True
        if kk != ti.i64(EMPTY):
            p = _node(idx, nx, ny)
            a, b, c = _corners(P, faces, _tri(kk))
            q = _closest_on_triangle(p, a, b, c)
            d = q - p
            if d.norm_sqr() <= band2:
                far = False
                if not signed and d.dot((b - a).cross(c - a)) > 0:  # the node is behind the face
                    sign = -1.0
                phi[idx] = ti.cast(sign * d.norm() * voxel, ti.f32)
                for m in ti.static(range(3)):
                    offset[idx, m] = ti.cast(d[m] * voxel, ti.f32)
        if far:
            phi[idx] = ti.cast(sign, ti.f32) * inf
            for m in ti.static(range(3)):
                offset[idx, m] = ti.f32(0.0)


# ---------------------------------------------------------------------------------------


def _check(vertices, faces, origin, voxel, shape, band):
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3 or len(v) == 0:
        raise ValueError(f"mesh_distance_grid: vertices must be a non-empty (V, 3) array, got shape {v.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0:
        raise ValueError(f"mesh_distance_grid: faces must be a non-empty (F, 3) array, got shape {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"mesh_distance_grid: faces must be integer vertex indices, got dtype {f.dtype}")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"mesh_distance_grid: face vertex indices must lie in [0, {len(v) - 1}], "
                         f"got [{f.min()}, {f.max()}]")
    if len(f) > MAX_FACES:
        raise ValueError(f"mesh_distance_grid: at most {MAX_FACES} faces, got {len(f)}")
    if not np.all(np.isfinite(v)):
        raise ValueError("mesh_distance_grid: vertices must be finite")
    o = np.asarray(origin, dtype=np.float64)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise ValueError(f"mesh_distance_grid: origin must be 3 finite numbers, got {origin!r}")
    if not (np.isfinite(voxel) and voxel > 0):
        raise ValueError(f"mesh_distance_grid: voxel must be > 0, got {voxel!r}")
    if not (np.isfinite(band) and band >= 0):
        raise ValueError(f"mesh_distance_grid: band must be a finite distance >= 0, got {band!r}")
    if len(shape) != 3 or any(int(n) != n or n < 1 for n in shape):
        raise ValueError(f"mesh_distance_grid: shape must be 3 positive node counts, got {shape!r}")
    n = tuple(int(k) for k in shape)
    if n[0] * n[1] * n[2] > MAX_NODES:
        raise ValueError(f"mesh_distance_grid: grid of {n[0] * n[1] * n[2]} nodes {n}; at most {MAX_NODES} "
                         "(2**31 - 1) nodes are supported: coarsen the voxel or split the grid")
    return v, f.astype(np.int32), o, n


def _merged_faces(P: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Faces on merged vertex ids (bitwise-equal positions), so the walk also crosses
    the seams of a triangle soup."""
    order = np.lexsort(P.T[::-1])
    s = P[order]
    new = np.ones(len(P), bool)
    new[1:] = np.any(s[1:] != s[:-1], axis=1)
    if new.all():
        return faces
    canon = np.empty(len(P), np.int32)
    canon[order] = order[np.flatnonzero(new)][np.cumsum(new) - 1]  # representative: the first of each run
    return np.ascontiguousarray(canon[faces])


def _vertex_rings(faces: np.ndarray, n_vertices: int):
    """CSR table vertex -> triangles that use it."""
    flat = faces.ravel()
    order = np.argsort(flat, kind="stable")
    ring = (order // 3).astype(np.int32)
    start = np.zeros(n_vertices + 1, np.int32)
    np.cumsum(np.bincount(flat, minlength=n_vertices), out=start[1:])
    return start, ring


def mesh_distance_grid(vertices, faces, origin, voxel, shape, band, signed):
    """vertices (V,3) float64 [m], faces (F,3) int; grid nodes at origin + voxel*(i,j,k),
    shape = (nx, ny, nz) nodes, node index = i + nx*(j + ny*k) (x fastest).

    Returns (phi, offset): phi (nx*ny*nz,) float32 [m], offset (nx*ny*nz, 3) float32 [m].
    For every node whose distance to the mesh is <= band [m]: |phi| = the exact distance
    to the closest point on the mesh (up to float32), offset = closest point - node.
    Nodes farther than band: phi = +inf or -inf, offset = 0.

    signed=True (watertight mesh): phi < 0 inside the solid at every node, by ray parity
    (a mesh with holes, duplicated faces or self-intersections gives wrong signs along
    the grid columns through the defect).  signed=False (open surface): phi is
    signed by the side of the closest triangle's face normal (right-hand rule on its
    vertex order), +inf beyond the band.

    Peak memory: 25 bytes per node (int64 key, int8 parity, the float32 outputs) plus
    about 25 bytes per triangle: 420 MB for 256^3 nodes (module docstring).  Raises ValueError for an empty
    mesh, face indices out of range, non-finite input or more than 2**31 - 1 nodes.
    Taichi must be initialised (:func:`taichi_sph.backend.init`).
    """
    v, f, o, (nx, ny, nz) = _check(vertices, faces, origin, voxel, shape, band)
    voxel = float(voxel)
    n_nodes = nx * ny * nz
    P = np.ascontiguousarray((v - o) / voxel)  # node units: float64 keeps ~1e-12 voxel here
    f = np.ascontiguousarray(f)
    band_n = float(band) / voxel

    key = np.full(n_nodes, EMPTY, np.int64)
    _seed(P, f, key, nx, ny, nz, SEED_RADIUS, band_n + SWEEP_SLACK)
    limit2 = (band_n + SWEEP_SLACK) ** 2
    for _ in range(SWEEP_ROUNDS):
        for axis, n_axis in ((0, nx), (1, ny), (2, nz)):
            if n_axis > 1:
                for step in (1, -1):
                    _sweep(P, f, key, nx, ny, nz, axis, step, limit2)
    cf = _merged_faces(P, f)
    start, ring = _vertex_rings(cf, len(P))
    phi = np.empty(n_nodes, np.float32)
    proposal = phi.view(np.int32)  # phi's memory serves as scratch until the end
    _polish(P, f, cf, start, ring, key, proposal, 0, nx, ny, WALK_STEPS)
    for _ in range(PROPOSAL_ROUNDS):
        _propose(P, f, key, proposal, nx, ny, nz, SEED_RADIUS**2)
        _polish(P, f, cf, start, ring, key, proposal, 1, nx, ny, WALK_STEPS)
    del start, ring, cf, proposal

    cnt = np.zeros(n_nodes if signed else 1, np.int8)
    if signed:
        _raster_z(P, f, cnt, nx, ny, nz)
        _prefix_parity(cnt, nx, ny, nz)
    offset = np.empty((n_nodes, 3), np.float32)
    _finish(P, f, key, cnt, phi, offset, nx, ny, voxel, band_n * band_n, int(bool(signed)), np.inf)
    del key, cnt
    if _collected["generation"] != backend.generation():
        # A kernel's first launch (compile or cache load) leaves a reference cycle that
        # holds its ndarray arguments: collect it, or the key and parity grids (and the
        # outputs, once the caller drops them) stay allocated until Python's next full GC.
        gc.collect()
        _collected["generation"] = backend.generation()
    return phi, offset
