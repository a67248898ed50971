"""Free rigid bodies: walls with ``[walls.motion] type = "free"`` (host side, float64).

docs/bodies.md has the equations.  World frame, SI, 2D per m depth (rotation about z):

    m dV/dt = F_fluid + m g + F_contact + F_spring (+ the constraints' reaction)
    dL/dt   = T_fluid + T_contact + T_spring,   L = I(t) Omega,   I(t) = R I_0 R^T
    dc/dt = V,   dR/dt = [Omega]x R

with the torques about the centre of mass c.  The integration follows the fluid's
kick-drift-kick (:mod:`taichi_sph.integrator`): ``predict`` kicks V and L by half a step
with the loads of the last evaluation and drifts c and R (a unit quaternion turned by
exp(Omega dt), Omega taken at the pose turned by half the step); the fluid step then sees
the new pose and the wall velocity
V + Omega x (x - c); ``correct`` reads the new loads and kicks the second half.  Integrating
the angular momentum L (not Omega) keeps it exactly when no torque acts.

Constraints: locked degrees of freedom (world axes) have their velocity components set to
zero after each kick (locked rotations: Omega solved in the free axes); a hinge keeps only
the rotation about its axis through its point (Omega = w n, V = Omega x (c - p), w kicked by
the torque about the pivot over the inertia about the axis).  Their reaction over a step is
the momentum change less the applied impulse (``reaction_force``, ``reaction_torque``).

Contact with the other walls: spring-dashpots at surface points s0/2 apart (in the body's
frame), against the other walls' distances (:meth:`.build.Wall.own_frame_distance`: exact
for primitives, the voxel grid for meshes), with Coulomb friction; the reactions go to
those walls (:attr:`BodySet.wall_force`), and move them when they are free bodies.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import BodyLeftDomain
from ..integrator import CONTACT_DENSITY_MARGIN, CONTACT_STEP_FACTOR
from .contact import stiffness
from .mass_properties import body_properties
from .motion import _J2, _rot2, _rot3, _skew3

MAX_ROTATION_PER_STEP = 0.01  # [rad] a body turns at most this much in one step
POINT_SPACING_FACTOR = 0.5  # contact points s0/2 apart on the body's surface
FRICTION_SPEED = 1e-4  # [m/s] below this slip speed the friction force grows linearly (regularised Coulomb) ...
FRICTION_STEP_FACTOR = 2.0  # ... or below 2 mu F_n dt / m_eff, so that friction damps the slip by at most half
                            # per step (m_eff: the smallest effective mass of a surface point, rotation included)
BAND_DEPTH_FACTOR = 2.0  # [s0] points deeper than this on a wall's solid side have no contact with it
NORMAL_STEP_FACTOR = 0.25  # central differences of the distance over 0.25 voxel for the contact normal
# below this density ratio rho_b / rho_f the explicit coupling went unstable in the rising-box
# measurement (docs/bodies.md, "Light bodies": stable at 0.005, blew up at 0.003): warned about
LIGHT_BODY_RATIO = 0.005


def _quat_mul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def _quat_of_rotvec(v):
    theta = float(np.linalg.norm(v))
    if theta == 0.0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(0.5 * theta)], math.sin(0.5 * theta) * np.asarray(v) / theta])


def _quat_matrix(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _moment(r, f):
    """Sum of r x f over rows (N, D) as a 3-vector (2D: z only)."""
    if r.shape[1] == 2:
        return np.array([0.0, 0.0, float(np.sum(r[:, 0] * f[:, 1] - r[:, 1] * f[:, 0]))])
    return np.cross(r, f).sum(axis=0)


def surface_points(points, cells, spacing: float):
    """Points on a wall's outline at most `spacing` apart and the surface each stands for:
    2D segments (points (P, 2), cells (S, 2)) cut into equal pieces, their midpoints and
    lengths [m]; 3D triangles cut into n^2 equal ones, their centroids and areas [m2]."""
    points, cells = np.asarray(points, float), np.asarray(cells, np.int64)
    out, share = [], []
    if cells.shape[1] == 2:
        for a, b in points[cells]:
            n = max(1, math.ceil(np.linalg.norm(b - a) / spacing))
            s = (np.arange(n) + 0.5) / n
            out.append(a + s[:, None] * (b - a))
            share.append(np.full(n, np.linalg.norm(b - a) / n))
    else:
        for a, b, c in points[cells]:
            n = max(1, math.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - b), np.linalg.norm(a - c)) / spacing))
            area = 0.5 * np.linalg.norm(np.cross(b - a, c - a)) / (n * n)
            pts = []
            for i in range(n):  # sub-triangles of the barycentric grid: n^2 of them, all congruent
                for j in range(n - i):
                    pts.append((i + 1 / 3, j + 1 / 3))
                    if j < n - i - 1:
                        pts.append((i + 2 / 3, j + 2 / 3))
            ij = np.array(pts) / n
            out.append(a + ij[:, :1] * (b - a) + ij[:, 1:] * (c - a))
            share.append(np.full(len(ij), area))
    return np.concatenate(out), np.concatenate(share)


class RigidBody:
    """One free body: its mass properties (from its wall and its motion keys), its state,
    and the loads of the last evaluation.  ``index`` is its place in [[walls]]."""

    def __init__(self, index: int, wall, spec, dim: int, element_size: float, outline):
        self.index, self.name, self.spec, self.dim = index, wall.name, spec, dim
        # volume [m3] (2D: m2), mass, centre of mass and inertia about it (axes at t = 0)
        self.volume, self.mass, self.c0, self.inertia0 = body_properties(wall, spec, dim)
        self.density = self.mass / self.volume
        names = ("x", "y", "z")[:dim]
        self.lock_lin = np.array([n in spec.locked for n in names])
        self.lock_rot = np.array([n in spec.locked for n in ("rx", "ry", "rz")]) if dim == 3 else \
            np.array(["rz" in spec.locked])
        self.hinge = spec.hinge
        self.constrained = bool(self.hinge is not None or self.lock_lin.any() or self.lock_rot.any())
        self.points0, self.point_area = surface_points(*outline, POINT_SPACING_FACTOR * element_size)
        self.radius = float(np.linalg.norm(self.points0 - self.c0, axis=1).max())  # [m] about c0
        i_min = float(self.inertia0) if dim == 2 else float(np.linalg.eigvalsh(self.inertia0)[0])
        # [1/kg] an upper bound on 1/m_eff of a surface point pushed along any direction
        self.inverse_contact_mass = 1.0 / self.mass + self.radius ** 2 / i_min
        sp = spec.spring
        if sp is not None:  # the body point the spring holds (geometry as written), its rest length
            self._attachment0 = self.c0 if sp["attachment"] is None else np.asarray(sp["attachment"], float)
            self.rest_length = (sp["rest_length"] if sp["rest_length"] is not None  # default: its length at t = 0
                                else float(np.linalg.norm(self._attachment0 - sp["anchor"])))
        self.reset()

    # --- state ----------------------------------------------------------------------
    STATE = ("c", "v", "q", "angle", "omega", "L", "force", "torque", "fluid_force", "fluid_torque",
             "contact_force", "contact_torque", "reaction_force", "reaction_torque", "released")

    def reset(self) -> None:
        s, d = self.spec, self.dim
        self.c = self.c0.copy()                       # centre of mass [m]
        self.q = np.array([1.0, 0.0, 0.0, 0.0])       # rotation since t = 0 (3D)
        self.angle = 0.0                              # rotation since t = 0 [rad] (2D, counter-clockwise)
        self.released = 0.0  # 1 once the start time has come (a float for the checkpoint)
        self.v = np.zeros(d)          # velocity of the centre of mass [m/s]
        self.omega = np.zeros(3)      # angular velocity [rad/s], world (2D: z only)
        self.L = np.zeros(3)          # angular momentum about c [kg m2/s] (2D: z only)
        if s.start_time <= 0.0:
            self.release()
        for k in ("force", "fluid_force", "contact_force", "reaction_force"):
            setattr(self, k, np.zeros(d))
        for k in ("torque", "fluid_torque", "contact_torque", "reaction_torque"):
            setattr(self, k, np.zeros(3))

    def release(self) -> None:
        """From rest to the initial velocities of the motion keys (at the start time)."""
        s = self.spec
        self.released = 1.0
        self.v = np.asarray(s.velocity, float).copy()
        self.omega = (np.array([0.0, 0.0, float(s.angular_velocity)]) if self.dim == 2
                      else np.asarray(s.angular_velocity, float).copy())
        if self.hinge is not None:  # only the rotation about the axis, and the lever's velocity
            n, r, _ = self._hinge_terms()
            self.omega = float(self.omega @ n) * n
            self.v = np.cross(self.omega, r)[: self.dim]
        else:
            self.v[self.lock_lin] = 0.0
            if self.dim == 2:
                self.omega[2] *= 0.0 if self.lock_rot[0] else 1.0
            else:
                self.omega[self.lock_rot] = 0.0
        self.L = self._inertia_world() @ self.omega

    def save(self) -> dict:
        return {f"{self.name}.{k}": np.asarray(getattr(self, k), np.float64) for k in self.STATE}

    def restore(self, arrays: dict) -> None:
        from ..errors import CheckpointError

        for k in self.STATE:
            key = f"{self.name}.{k}"
            ref = np.asarray(getattr(self, k), np.float64)
            if key not in arrays or np.shape(arrays[key]) != ref.shape:
                raise CheckpointError(f"'{key}': expected an array of shape {ref.shape}, got "
                                      f"{np.shape(arrays[key]) if key in arrays else 'none'}")
            value = np.array(arrays[key], np.float64)
            setattr(self, k, float(value) if k in ("angle", "released") else value)

    @property
    def rotation(self) -> np.ndarray:
        """R (D, D): x_world = R (x_0 - c0) + c."""
        if self.dim == 2:
            return _rot2(self.angle)
        return _quat_matrix(self.q)

    def _inertia_world(self) -> np.ndarray:
        if self.dim == 2:
            return np.diag([1.0, 1.0, float(self.inertia0)])  # only the z entry is used
        r = self.rotation
        return r @ self.inertia0 @ r.T

    def pose(self):
        """(rot, trans, lin, spin, ref) in the conventions of :mod:`.motion`."""
        rot = self.rotation
        trans = self.c - rot @ self.c0
        spin = self.omega[2] * _J2 if self.dim == 2 else _skew3(self.omega)
        return rot, trans, self.v - spin @ self.c, spin, self.c.copy()

    def world_points(self):
        return (self.points0 - self.c0) @ self.rotation.T + self.c

    def point_velocities(self, x):
        r = x - self.c
        if self.dim == 2:
            return self.v + self.omega[2] * np.stack([-r[:, 1], r[:, 0]], axis=1)
        return self.v + np.cross(self.omega, r)

    def kinetic_energy(self) -> float:
        rot = 0.5 * self.omega[2] ** 2 * float(self.inertia0) if self.dim == 2 else \
            0.5 * float(self.omega @ self._inertia_world() @ self.omega)
        return 0.5 * self.mass * float(self.v @ self.v) + rot

    # --- the step -------------------------------------------------------------------
    def begin_step(self) -> None:
        """Remember the momenta and loads at the start of a step (for the reactions)."""
        self._start = (self.mass * self.v.copy(), self.L.copy(), self.force.copy(), self.torque.copy())

    def end_step(self, dt: float) -> None:
        """The constraints' reaction over the step: the momentum change less the impulse of
        the applied loads (trapezoidal, as the two half kicks), per second."""
        if not self.constrained or dt <= 0:
            return
        p0, l0, f0, t0 = self._start
        self.reaction_force = (self.mass * self.v - p0) / dt - 0.5 * (f0 + self.force)
        self.reaction_torque = (self.L - l0) / dt - 0.5 * (t0 + self.torque)
        if self.dim == 2:
            self.reaction_torque[:2] = 0.0

    def kick(self, h: float) -> None:
        """Half a kick of V and L by the loads of the last evaluation, then the constraints."""
        self.v = self.v + h * self.force / self.mass
        if self.hinge is not None:
            self._kick_hinge(h)
        else:
            self.L = self.L + h * self.torque  # 2D: the torque's x and y are zero
            self.omega = self._omega_of(self.L)
            self.v[self.lock_lin] = 0.0
        if self.constrained:
            self.L = self._inertia_world() @ self.omega

    def _omega_of(self, L, iw=None):
        iw = self._inertia_world() if iw is None else iw
        if self.dim == 2:
            return np.array([0.0, 0.0, 0.0 if self.lock_rot[0] else L[2] / iw[2, 2]])
        free = ~self.lock_rot
        omega = np.zeros(3)
        if free.all():
            omega = np.linalg.solve(iw, L)
        elif free.any():
            b = np.eye(3)[:, free]
            omega = b @ np.linalg.solve(b.T @ iw @ b, b.T @ L)
        return omega

    def _hinge_terms(self):
        """(axis n (3,), lever r = c - p (3,), inertia about the axis [kg m2])."""
        n = self.hinge["axis"]
        r = np.zeros(3)
        r[: self.dim] = self.c - self.hinge["point"]
        i_axis = float(n @ self._inertia_world() @ n) + self.mass * float(np.sum(np.cross(n, r) ** 2))
        return n, r, i_axis

    def _kick_hinge(self, h):
        n, r, i_axis = self._hinge_terms()
        f3 = np.zeros(3)
        f3[: self.dim] = self.force
        w = float(self.omega @ n) + h * float(n @ (self.torque + np.cross(r, f3))) / i_axis
        self.omega = w * n
        self.v = np.cross(self.omega, r)[: self.dim]

    def drift(self, dt: float) -> None:
        """c and R over dt with the velocities after the first half kick."""
        if self.hinge is not None:
            n, r, _ = self._hinge_terms()
            turn = _rot3(self.omega * dt)
            self.c = self.hinge["point"] + (turn @ r)[: self.dim]
            self.v = np.cross(self.omega, turn @ r)[: self.dim]  # a rigid turn about the pivot
        else:
            self.c = self.c + dt * self.v
        if self.dim == 2:
            self.angle += self.omega[2] * dt
            return
        if self.hinge is None:
            # midpoint rule: Omega of L at the pose turned by half the step (second order;
            # the pose at the step's start alone makes the energy drift in proportion to dt)
            half = _quat_mul(_quat_of_rotvec(0.5 * dt * self.omega), self.q)
            r = _quat_matrix(half / np.linalg.norm(half))
            self.omega = self._omega_of(self.L, r @ self.inertia0 @ r.T)
        self.q = _quat_mul(_quat_of_rotvec(self.omega * dt), self.q)
        self.q /= np.linalg.norm(self.q)

    def set_loads(self, fluid_force, fluid_torque, contact_force, contact_torque, gravity) -> None:
        """The loads of this evaluation (torques about c); the spring's are added here."""
        self.fluid_force, self.fluid_torque = np.asarray(fluid_force, float), np.asarray(fluid_torque, float)
        self.contact_force, self.contact_torque = contact_force, contact_torque
        spring_f, spring_t = self._spring()
        self.force = self.fluid_force + self.contact_force + spring_f + self.mass * np.asarray(gravity, float)
        self.torque = self.fluid_torque + self.contact_torque + spring_t

    def _spring(self):
        sp = self.spec.spring
        if sp is None:
            return np.zeros(self.dim), np.zeros(3)
        a = self.rotation @ (self._attachment0 - self.c0) + self.c
        d = a - sp["anchor"]
        length = float(np.linalg.norm(d))
        rest = self.rest_length
        if length == 0.0 or (length <= rest and not sp["compression"]):
            return np.zeros(self.dim), np.zeros(3)
        e = d / length
        va = self.point_velocities(a[None])[0]
        f = -(sp["stiffness"] * (length - rest) + sp["damping"] * float(va @ e)) * e
        return f, _moment((a - self.c)[None], f[None])


class BodySet:
    """The free bodies of a run and their contacts with the other walls.

    walls: the run's :class:`.host.WallHost` (its config gives gravity and sound speed,
    which ``Simulation.set`` may change); consts: the build's constants."""

    def __init__(self, walls, consts):
        self.host = walls
        self.consts = consts
        self.dim = consts.dim
        outlines = walls.outlines()
        self.bodies = [RigidBody(k, wg, wg.config.motion, self.dim, consts.element_size, outlines[wg.name])
                       for k, wg in enumerate(walls.geometry) if getattr(wg.config.motion, "type", None) == "free"]
        self.by_index = {b.index: b for b in self.bodies}
        self.by_name = {b.name: b for b in self.bodies}
        n = len(walls.geometry)
        self.wall_force = np.zeros((n, self.dim))  # contact loads of free bodies on each wall [N] (2D: N/m)
        self.wall_torque = np.zeros((n, 3))       # ... about each wall's reference point [N m]
        self.contacts = np.zeros(n, np.int64)      # body surface points touching each wall
        self._limit = math.inf
        self._dt = 0.0  # the step under way (friction's regularisation)

    def __bool__(self) -> bool:
        return bool(self.bodies)

    def reset(self) -> None:
        for b in self.bodies:
            b.reset()
        self.wall_force[:] = 0.0
        self.wall_torque[:] = 0.0
        self.contacts[:] = 0
        self._dt = 0.0

    def release_due(self, t: float) -> bool:
        """Release the bodies whose start time has come (before the step's size is chosen, so
        that their initial rotation limits it); whether any was."""
        released = False
        for b in self.bodies:
            if not b.released and t >= b.spec.start_time:
                b.release()
                released = True
        if released:
            self._limit = self._step_limit()
        return released

    # --- the step, around the fluid's kernel ------------------------------------------
    def predict(self, t: float, dt: float) -> None:
        """First half kick and drift over [t, t + dt] of every body released (by
        :meth:`release_due`, which the caller runs before it chooses dt)."""
        self._dt = dt
        for b in self.bodies:
            b.begin_step()
            if b.released:
                b.kick(0.5 * dt)
                b.drift(dt)

    def correct(self, t: float, dt: float) -> None:
        """The loads at the end of the step (time t) and the second half kick."""
        self.update_loads()
        for b in self.bodies:
            if b.released:
                b.kick(0.5 * dt)
            b.end_step(dt)
        self._check_domain(t)

    def update_loads(self) -> None:
        """Each body's loads at the current poses: fluid (the wall loads of the kernel's last
        evaluation), contact with the other walls, spring, gravity."""
        force, torque = self.host.fluid_loads()
        self.wall_force[:] = 0.0
        self.wall_torque[:] = 0.0
        self.contacts[:] = 0
        gravity = self.host.config.fluid.gravity
        for b in self.bodies:
            self._contact(b)
        for b in self.bodies:  # its contacts, and the reactions of those of the bodies listed before it
            b.set_loads(force[b.index], torque[b.index], self.wall_force[b.index].copy(),
                        self.wall_torque[b.index].copy(), gravity)
        self._limit = self._step_limit()

    # --- contact with the other walls ------------------------------------------------
    def _contact(self, body):
        """The contacts of `body`'s surface points with the other walls: the force and its
        torque about c into its own entry of :attr:`wall_force` / :attr:`wall_torque`, the
        reactions into the other walls' (about their reference points; a free body's is its
        centre of mass, so the reaction moves it).  Two free bodies touch once, through the
        points of the one listed first against the other's field."""
        dim, cs = self.dim, self.consts
        rot_all, trans_all, lin_all, spin_all, ref_all = self.host.current_poses()
        x = None
        for k, wg in enumerate(self.host.geometry):
            if k == body.index or (k in self.by_index and k < body.index):
                continue  # itself, or a body whose points took this pair already
            wc = self.host.config.walls[k]  # the runtime values (Simulation.set may change them)
            reach = wc.normal_distance_factor * cs.element_size
            # broad phase: a distance changes by at most the distance moved, so no point of
            # the body can touch a wall farther than its radius plus the reach from its centre
            # (a mesh's grid has no distance beyond its band: inf there says nothing, test the points)
            centre = wg.own_frame_distance(((body.c - trans_all[k]) @ rot_all[k])[None])[0]
            if np.isfinite(centre) and centre > body.radius + reach:
                continue
            if x is None:
                x = body.world_points()
            x0 = (x - trans_all[k]) @ rot_all[k]  # into wall k's frame
            d = wg.own_frame_distance(x0)
            # deeper than the band of the walls' fields an element feels no wall either: a body
            # beyond a tank's outer face (in the air beside it) is not pulled in
            touch = np.nonzero((d < reach) & (d > -BAND_DEPTH_FACTOR * cs.element_size))[0]
            if touch.size == 0:
                continue
            xt, x0t, dt_ = x[touch], x0[touch], d[touch]
            n = self._normals(wg, x0t) @ rot_all[k].T
            v_rel = body.point_velocities(xt) - (lin_all[k] + xt @ spin_all[k].T)
            k_pt = (body.spec.contact_stiffness_factor
                    * stiffness(wc.stiffness_factor, cs.rho0, self.host.config.fluid.sound_speed,
                                cs.element_size, dim)
                    * body.point_area[touch] / cs.element_size ** (dim - 1))
            other = self.by_index.get(k)
            # a pair of free bodies: the reduced mass of the two (both move)
            mass = body.mass if other is None else body.mass * other.mass / (body.mass + other.mass)
            c_pt = body.spec.contact_damping_factor * 2.0 * np.sqrt(mass * k_pt / touch.size)
            v_n = np.sum(v_rel * n, axis=1)
            f_n = np.maximum(0.0, k_pt * (reach - dt_) - c_pt * v_n)
            v_t = v_rel - v_n[:, None] * n
            slip = np.linalg.norm(v_t, axis=1)
            # regularised Coulomb: linear in the slip below a speed that the whole friction force
            # would not reverse within a step (explicit friction at rest would flip sign each step)
            inv_mass = body.inverse_contact_mass + (0.0 if other is None else other.inverse_contact_mass)
            v_reg = max(FRICTION_SPEED, FRICTION_STEP_FACTOR * body.spec.friction * float(f_n.sum()) * self._dt
                        * inv_mass)
            f = f_n[:, None] * n - (body.spec.friction * f_n / np.maximum(slip, v_reg))[:, None] * v_t
            ftot = f.sum(axis=0)
            self.wall_force[body.index] += ftot
            self.wall_torque[body.index] += _moment(xt - body.c, f)
            self.wall_force[k] -= ftot
            self.wall_torque[k] -= _moment(xt - ref_all[k], f)
            self.contacts[k] += touch.size
            self.contacts[body.index] += touch.size

    @staticmethod
    def _normals(wg, x0):
        """Unit gradients of wall wg's fluid-side distance at points of its frame (central
        differences)."""
        eps = NORMAL_STEP_FACTOR * wg.config.voxel_size
        g = np.zeros_like(x0)
        for a in range(x0.shape[1]):
            e = np.zeros(x0.shape[1])
            e[a] = eps
            g[:, a] = (wg.own_frame_distance(x0 + e) - wg.own_frame_distance(x0 - e)) / (2 * eps)
        norm = np.linalg.norm(g, axis=1)
        return g / np.where(norm > 0, norm, 1.0)[:, None]

    # --- step limits, domain ---------------------------------------------------------------
    def static_limit(self, sound_speed: float) -> float:
        """[s] The body's springs against its mass: the fluid elements' on its surface (one
        per s0^(D-1) of it, each of (2-50)), and its contact points' against the other walls
        (all of them at once: an upper bound on what touches)."""
        best = math.inf
        cs = self.consts

        def over_surface(b, factor, density):  # springs of (2-50) on the whole surface [N/m]
            faces = b.point_area.sum() / cs.element_size ** (self.dim - 1)
            return stiffness(factor, density, sound_speed, cs.element_size, self.dim) * faces

        for b in self.bodies:
            wc = self.host.config.walls[b.index]
            k_fluid = over_surface(b, wc.stiffness_factor, CONTACT_DENSITY_MARGIN * cs.rho0)
            best = min(best, CONTACT_STEP_FACTOR / (math.sqrt(k_fluid / b.mass) * (1.0 + wc.damping_factor)))
            fk = max((w.stiffness_factor for k, w in enumerate(self.host.config.walls) if k != b.index),
                     default=0.0)
            if fk == 0.0:
                continue
            k_all = b.spec.contact_stiffness_factor * over_surface(b, fk, cs.rho0)
            best = min(best, CONTACT_STEP_FACTOR / (math.sqrt(k_all / b.mass) * (1.0 + b.spec.contact_damping_factor)))
        return best

    def warnings(self, source: str, fluid_limit: float) -> list[str]:
        """Warnings about the bodies of a case: too light for the explicit coupling, or light
        enough that their springs cut the step below the fluid's own limit `fluid_limit` [s]."""
        out = []
        rho_f = self.consts.rho0
        for b in self.bodies:
            ratio = b.density / rho_f
            if ratio < LIGHT_BODY_RATIO:
                out.append(f"{source}: [[walls]] '{b.name}' motion: a free body of {ratio:.3g} times the fluid's "
                           f"density; below {LIGHT_BODY_RATIO:g} the explicit coupling is known to go unstable "
                           f"(docs/bodies.md): make it heavier or model it as a prescribed motion")
        limit = self.static_limit(self.host.config.fluid.sound_speed)
        fixed = self.host.config.method.fixed_time_step
        if fixed is not None and fixed > limit:
            out.append(f"{source}: [method] fixed_time_step = {fixed:g} s exceeds the free bodies' step limit "
                       f"{limit:.3g} s (their mass against the springs on their surface): the run is likely to "
                       f"blow up")
        elif limit < fluid_limit:
            out.append(f"{source}: free bodies: their mass against the springs on their surface limits the time "
                       f"step to {limit:.3g} s (the fluid alone: {fluid_limit:.3g} s)")
        return out

    def _step_limit(self) -> float:
        best = math.inf
        for b in self.bodies:
            w = float(np.linalg.norm(b.omega))
            if w > 0:
                best = min(best, MAX_ROTATION_PER_STEP / w)
        return best

    @property
    def step_limit(self) -> float:
        """[s] the rotation limit of the current angular velocities."""
        return self._limit

    def _check_domain(self, t: float) -> None:
        dom = self.host.config.domain
        lo, hi = np.asarray(dom.min, float), np.asarray(dom.max, float)
        periodic = np.asarray(dom.periodic, bool) if dom.periodic is not None else np.zeros(self.dim, bool)
        for b in self.bodies:
            out = ((b.c < lo) | (b.c > hi)) & ~periodic
            if out.any():
                raise BodyLeftDomain(f"free body '{b.name}' left the domain at t = {t:.6g} s: centre of mass at "
                                     f"{np.round(b.c, 6).tolist()} m, domain {lo.tolist()}..{hi.tolist()} m")

    # --- read-out, checkpoints ----------------------------------------------------------
    def columns(self, name: str) -> list[str]:
        """The walls.csv columns of a free body (empty for other walls)."""
        b = self.by_name.get(name)
        if b is None:
            return []
        ax = "xyz"[: self.dim]
        cols = [f"c{a}" for a in ax] + [f"v{a}" for a in ax] + ["wx", "wy", "wz"]
        cols += ["angle"] if self.dim == 2 else ["qw", "qx", "qy", "qz"]
        if b.constrained:
            cols += [f"rf{a}" for a in ax] + ([f"rt{a}" for a in "xyz"] if self.dim == 3 else ["rtz"])
        return cols

    def values(self, name: str) -> list[float]:
        b = self.by_name[name]
        out = list(b.c) + list(b.v) + list(b.omega)
        out += [math.degrees(b.angle)] if self.dim == 2 else list(b.q)
        if b.constrained:
            out += list(b.reaction_force) + (list(b.reaction_torque) if self.dim == 3 else [b.reaction_torque[2]])
        return [float(v) for v in out]

    def save(self) -> dict:
        out = {}
        for b in self.bodies:
            out.update(b.save())
        out.update({"wall_force": self.wall_force.copy(), "wall_torque": self.wall_torque.copy(),
                    "contacts": self.contacts.copy(), "step_limit": np.float64(self._limit)})
        return out

    def restore(self, arrays: dict) -> None:
        from ..errors import CheckpointError

        for b in self.bodies:
            b.restore(arrays)
        for key in ("wall_force", "wall_torque", "contacts", "step_limit"):
            if key not in arrays or np.shape(arrays[key]) != np.shape(getattr(self, key if key != "step_limit"
                                                                                 else "_limit")):
                raise CheckpointError(f"'{key}': missing or of another shape")
        self.wall_force = np.array(arrays["wall_force"], float)
        self.wall_torque = np.array(arrays["wall_torque"], float)
        self.contacts = np.array(arrays["contacts"], np.int64)
        self._limit = float(arrays["step_limit"])
