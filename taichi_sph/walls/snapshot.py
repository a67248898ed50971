"""Every element-wall contact of the current state, for the per-face wall loads
(:mod:`.loads`): wall, contact point, normal and force on the wall."""

import taichi as ti


@ti.data_oriented
class ContactSnapshot:
    def __init__(self, interaction, state, size: int, real):
        """size: room for that many contacts (the rest are counted, not stored)."""
        dim = interaction.dim
        self.interaction = interaction
        self.state = state
        self.size = int(size)
        self.count = ti.field(ti.i32, ())
        self.wall = ti.field(ti.i32, self.size)
        self.point = ti.Vector.field(dim, real, self.size)  # contact point x_i - d n [m]
        self.normal = ti.Vector.field(dim, real, self.size)  # towards the fluid
        self.force = ti.Vector.field(dim, real, self.size)  # on the wall [N]

    @ti.kernel
    def take(self, half_dt: float) -> ti.i32:
        """Store the contacts; return how many there were.  half_dt [s]: half the last step
        (the step's forces saw v(n+1/2) = v(n+1) - dt/2 a(n+1); with the Verlet integrator's
        history they saw v(n-1), the state's v_prev)."""
        self.count[None] = 0
        st = self.state
        walls = self.interaction.walls
        for i in range(st.n_active[None]):
            if ti.static(st.zoned):
                if st.zone[i] >= 0:  # an open boundary's buffer: the walls leave it alone
                    continue
            v_half = st.v[i] - half_dt * st.a[i]
            if ti.static(st.history):
                v_half = st.v_prev[i]
            for surface in range(walls.n_surfaces):
                c = self.interaction.contact(i, surface, v_half)
                if c.touching or c.sheared or c.force.norm_sqr() > 0.0:
                    k = ti.atomic_add(self.count[None], 1)
                    if k < self.size:
                        self.wall[k] = walls.owner[surface]
                        self.point[k] = st.x[i] - c.d * c.n
                        self.normal[k] = c.n
                        self.force[k] = -c.force
        return self.count[None]

    def arrays(self, count: int):
        """(wall (M,), point (M, D), normal (M, D), force (M, D)) of the first stored contacts."""
        m = min(count, self.size)
        return (self.wall.to_numpy()[:m], self.point.to_numpy()[:m].astype(float),
                self.normal.to_numpy()[:m].astype(float), self.force.to_numpy()[:m].astype(float))
