"""Particle state: Taichi structure-of-arrays fields, allocated once at build.

Capacity is the initial particle count; the live particles are the first
``n_active[None]`` entries.  Removed particles are sorted past the end by the
neighbour grid and dropped.
"""


import numpy as np
import taichi as ti


ID_BYTES = 2 * 4  # the i32 id and its scratch for the reorder


ZONE_BYTES = 2 * 4  # the i32 open-boundary zone and its scratch


def particle_bytes(dim: int, thermal: bool, real_bytes: int, history: bool = False, zoned: bool = False) -> int:
    """Bytes of the particle fields per particle (host only, for memory checks and info).
    history: the Verlet integrator's v(n-1) and rho(n-1) in place of the midpoint
    integrator's rho(n+1/2) (:mod:`taichi_sph.integrator`); zoned: the case has open boundaries."""
    vec = 3 + 1 + (1 if history else 0)  # x, v, a + scratch (+ v(n-1))
    scl = 5 + 1 + (2 if thermal else 0)  # rho, drho, p, p/rho^2, rho(n+1/2) or rho(n-1) + scratch (+ T, dT/dt)
    return real_bytes * (vec * dim + scl) + ID_BYTES + (ZONE_BYTES if zoned else 0)


@ti.data_oriented
class ParticleState:
    """Fields (index = particle, after each sort in cell order):

    - ``x``    position [m], vector(D)
    - ``v``    velocity [m/s], vector(D)
    - ``a``    acceleration from the last force evaluation [m/s^2], vector(D)
    - ``rho``  density [kg/m^3]
    - ``drho`` density rate from the last force evaluation [kg/(m^3 s)]
    - ``p``    pressure from the equation of state [Pa]
    - ``T``    temperature minus the reference temperature T_ref [K] and ``dTdt`` its rate
               [K/s] (thermal model only; Constants.t_ref)
    - ``v_prev``, ``rho_prev``  v and rho one step back (``history``: the Verlet integrator)
    - ``id``   the element's number (i32): the seeded order, then the order inlets create them in,
               never reused; carried through every reorder, so an element can be followed through
               :meth:`Simulation.ids`, the frames' ``id`` array and across a restart
    - ``zone`` (``zoned``: a case with open boundaries, i32) FLUID (-1), or the open boundary whose
               buffer holds the element (:mod:`taichi_sph.openings`)
    """

    def __init__(self, dim: int, capacity: int, real, thermal: bool = False, history: bool = False,
                 zoned: bool = False):
        self.dim = dim
        self.capacity = capacity
        self.x = ti.Vector.field(dim, real, capacity)
        self.v = ti.Vector.field(dim, real, capacity)
        self.a = ti.Vector.field(dim, real, capacity)
        self.rho = ti.field(real, capacity)
        self.drho = ti.field(real, capacity)
        self.p = ti.field(real, capacity)
        self.n_active = ti.field(ti.i32, ())
        self.thermal = bool(thermal)
        # fields carried through a reorder; p is recomputed from rho after each sort; dTdt is
        # used before the next sort (midpoint: in the step that computes it; Verlet: by the
        # next step's update, which runs before its sort)
        self.vector_fields = [self.x, self.v, self.a]
        self.scalar_fields = [self.rho, self.drho]
        if self.thermal:
            self.T = ti.field(real, capacity)
            self.dTdt = ti.field(real, capacity)
            self.scalar_fields.append(self.T)
        self.history = bool(history)
        if self.history:
            self.v_prev = ti.Vector.field(dim, real, capacity)
            self.rho_prev = ti.field(real, capacity)
            self.vector_fields.append(self.v_prev)
            self.scalar_fields.append(self.rho_prev)
        self.id = ti.field(ti.i32, capacity)
        self.int_fields = [self.id]
        self.zoned = bool(zoned)
        if self.zoned:
            self.zone = ti.field(ti.i32, capacity)
            self.int_fields.append(self.zone)
        self._id_tmp = ti.field(ti.i32, capacity)
        self._vec_tmp = ti.Vector.field(dim, real, capacity)
        self._scl_tmp = ti.field(real, capacity)

    def bytes_per_particle(self, real_bytes: int) -> int:
        return particle_bytes(self.dim, self.thermal, real_bytes, self.history, self.zoned)

    @ti.kernel
    def permute_by(self, dest: ti.template(), n_new: ti.template()):
        self.permute_loops(dest, n_new)

    @ti.func
    def permute_loops(self, dest: ti.template(), n_new: ti.template()):
        """Move particle i to dest[i] in every carried field; keep the first n_new[None]."""
        for f in ti.static(self.vector_fields):
            for i in range(self.n_active[None]):
                self._vec_tmp[dest[i]] = f[i]
            for i in range(n_new[None]):
                f[i] = self._vec_tmp[i]
        for f in ti.static(self.scalar_fields):
            for i in range(self.n_active[None]):
                self._scl_tmp[dest[i]] = f[i]
            for i in range(n_new[None]):
                f[i] = self._scl_tmp[i]
        for f in ti.static(self.int_fields):
            for i in range(self.n_active[None]):
                self._id_tmp[dest[i]] = f[i]
            for i in range(n_new[None]):
                f[i] = self._id_tmp[i]
        self.n_active[None] = n_new[None]

    def live(self):
        """Rows of the first n_active entries that are live elements (None: all are): an open
        boundary's removal makes a position NaN until the next binning drops the element."""
        if not self.zoned:
            return None
        x = self.x.to_numpy()[: int(self.n_active[None])]
        keep = np.isfinite(x[:, 0])
        return None if keep.all() else keep

    def to_numpy(self, name: str):
        n = int(self.n_active[None])
        a = getattr(self, name).to_numpy()[:n]
        keep = self.live()
        return a if keep is None else a[keep]
