"""The walls of a built run on the host side: their poses in time (sent to the device
before each step), their outlines, and the loads of the last step read back per wall and
per face.  A checkpoint saves the poses last sent (:meth:`WallHost.pose_state`), so that
a restart needs no motion to be a function of time alone."""

from __future__ import annotations

import math

import numpy as np

from ..backend import numpy_real
from ..errors import CheckpointError
from .build import outline
from .law_registry import WALL_LAWS
from .loads import face_loads


class WallHost:
    def __init__(self, cfg, geometry, wall_set, interaction=None, snapshot=None):
        """geometry: the prepared walls (:func:`.build.prepare_walls`); wall_set: their
        grids on the device; interaction: the step's wall interaction (None without
        surfaces); snapshot: the contact snapshot for load maps (None: not asked for)."""
        self.config = cfg
        self.dim = cfg.case.dimension
        self.names = [w.name for w in cfg.walls]
        self.geometry = geometry
        self.device = wall_set
        self.interaction = interaction
        self.snapshot = snapshot
        self.motions = [w.motion for w in cfg.walls]
        self._outlines = {}  # wall index -> (points, cells), built on first use
        self._last_poses = None
        self.bodies = None  # the free bodies (.bodies.BodySet), set by the builder when there are any

    # --- poses ---------------------------------------------------------------------
    def poses(self, t: float):
        """Per wall at time t [s]: (rot (W,D,D), trans (W,D), lin (W,D), spin (W,D,D), ref (W,D)),
        x_world = rot x_0 + trans, velocity lin + spin x, torque reference point ref.  A free
        body's entry is its current state (t is not read for it)."""
        dim, nw = self.dim, max(1, len(self.motions))
        rot = np.tile(np.eye(dim), (nw, 1, 1))
        trans = np.zeros((nw, dim))
        lin = np.zeros((nw, dim))
        spin = np.zeros((nw, dim, dim))
        ref = np.zeros((nw, dim))
        for k, m in enumerate(self.motions):
            if self.bodies and k in self.bodies.by_index:  # a free body: its state, whatever t
                rot[k], trans[k], lin[k], spin[k], ref[k] = self.bodies.by_index[k].pose()
            elif m is not None:
                sliding = self.geometry[k].sliding  # a sliding plane stays where it is
                if not sliding:
                    rot[k], trans[k] = m.pose(t)
                lin[k], spin[k] = m.velocity_field(t)
                ref[k] = m.reference_point(0.0 if sliding else t)
        return rot, trans, lin, spin, ref

    def apply_poses(self, t: float, force: bool = False) -> None:
        """Send the poses at time t [s] to the device when they changed (or `force`)."""
        if not (force or self.device.moving):
            return
        poses = self.poses(t)
        last = self._last_poses
        if not force and last is not None and all(np.array_equal(a, b) for a, b in zip(poses, last)):
            return  # e.g. planes sliding at a constant speed: nothing to send to the device
        rot, trans, lin, spin, ref = poses
        self.device.set_poses(rot, trans, lin, spin)
        if self.interaction is not None:
            self.interaction.ref.from_numpy(ref.astype(numpy_real()))
        self._last_poses = poses

    def current_poses(self):
        """The poses last sent to the device (those the last kernel step saw)."""
        return self._last_poses

    POSE_KEYS = ("rot", "trans", "lin", "spin", "ref")

    def pose_state(self) -> dict:
        """{"rot", "trans", "lin", "spin", "ref"}: the poses on the device now (those of the last
        step's end time, see :meth:`poses`), float64, for a checkpoint."""
        return {k: np.asarray(a, np.float64) for k, a in zip(self.POSE_KEYS, self._last_poses)}

    def restore_pose_state(self, arrays: dict) -> None:
        """Put the poses of :meth:`pose_state` back on the device."""
        shapes = [a.shape for a in self.poses(0.0)]
        for key, shape in zip(self.POSE_KEYS, shapes):
            if key not in arrays or arrays[key].shape != shape:
                raise CheckpointError(f"'{key}': expected wall poses of shape {shape}, got "
                                      f"{arrays[key].shape if key in arrays else 'none'}")
        poses = tuple(np.array(arrays[k], np.float64) for k in self.POSE_KEYS)
        rot, trans, lin, spin, ref = poses
        self.device.set_poses(rot, trans, lin, spin)
        if self.interaction is not None:
            self.interaction.ref.from_numpy(ref.astype(numpy_real()))
        self._last_poses = poses

    def outlines(self) -> dict:
        """{wall name: (points (P, D) [m], cells (F, 3) triangles | (F, 2) segments in 2D)} in
        each wall's own frame (where it stands at t = 0, before its motion's pose)."""
        out = {}
        for k, wg in enumerate(self.geometry):
            if k not in self._outlines:
                self._outlines[k] = outline(wg, self.dim, self.config.domain.min, self.config.domain.max)
            out[wg.name] = self._outlines[k]
        return out

    # --- loads of the last step ----------------------------------------------------
    def _loads(self, member: str) -> np.ndarray | None:
        if self.interaction is None:
            return None
        return getattr(self.interaction.loads, member).to_numpy()

    def fluid_loads(self):
        """(force (W, D) [N], torque (W, 3) [N m]) of the fluid on each wall in the last step,
        float64 (zeros without surfaces)."""
        f, t = self._loads("force"), self._loads("torque")
        n = len(self.names)
        return (np.zeros((n, self.dim)) if f is None else f.astype(float),
                np.zeros((n, 3)) if t is None else t.astype(float))

    def _with_bodies(self, fluid, member: str) -> dict:
        """{wall name: fluid's load + the free bodies' contact load `member` of BodySet}."""
        extra = getattr(self.bodies, member) if self.bodies else np.zeros_like(fluid)
        return {name: fluid[k] + extra[k] for k, name in enumerate(self.names)}

    def forces(self) -> dict:
        """{wall name: force on the wall [N] (2D: N per m depth)}: from the fluid, and from the
        free bodies that touch it (a free body's own: the other walls' contact on it)."""
        return self._with_bodies(self.fluid_loads()[0], "wall_force")

    def torques(self) -> dict:
        """{wall name: torque [N m] (2D: N m per m, about z) about the wall's reference point},
        with the free bodies' contacts as in :meth:`forces`."""
        return self._with_bodies(self.fluid_loads()[1], "wall_torque")

    def contacts(self) -> dict:
        """{wall name: elements within the normal spring's reach h_n, plus the surface points of
        free bodies touching it}."""
        c = self._loads("contacts")
        counts = self._with_bodies(np.zeros(len(self.names)) if c is None else c.astype(float), "contacts")
        return {name: int(v) for name, v in counts.items()}

    def heat(self, thermal: bool) -> dict:
        """{wall name: heat rate into the fluid [W] (2D: W per m depth)}; 0 without the thermal model."""
        q = self._loads("heat")
        return {name: (float(q[k]) if thermal and q is not None else 0.0) for k, name in enumerate(self.names)}

    def shear(self) -> dict:
        """{wall name: {"shear" [Pa], "u_tau" [m/s], "y_plus", "contacts"}}: means over the
        elements within h_t; free slip: shear 0, u_tau and y+ NaN; no contacts: NaN."""
        n = self._loads("shear_contacts")
        sums = [self._loads(m) for m in ("shear_sum", "utau_sum", "yplus_sum")]
        out = {}
        for k, w in enumerate(self.config.walls):
            if not WALL_LAWS[w.boundary_type].no_slip:
                out[w.name] = {"shear": 0.0, "u_tau": math.nan, "y_plus": math.nan, "contacts": 0}
            elif n is None or n[k] == 0:
                out[w.name] = {"shear": math.nan, "u_tau": math.nan, "y_plus": math.nan, "contacts": 0}
            else:
                out[w.name] = {"shear": float(sums[0][k] / n[k]), "u_tau": float(sums[1][k] / n[k]),
                               "y_plus": float(sums[2][k] / n[k]), "contacts": int(n[k])}
        return out

    def load_maps(self, t: float, half_dt: float, warnings: list) -> dict:
        """{wall name: surface with the loads per face} at time t [s] (see
        Simulation.wall_load_maps); half_dt [s]: half the last step."""
        if self.snapshot is None:
            raise RuntimeError("wall load maps need [output] wall_loads = true when the simulation is built")
        count = int(self.snapshot.take(half_dt))
        if count > self.snapshot.size:
            warnings.append(f"wall loads at t = {t:.6g} s: {count} contacts, only the first "
                            f"{self.snapshot.size} mapped")
        wall, point, normal, force = self.snapshot.arrays(count)
        rot, trans, _, _, _ = self.poses(t)
        out = {}
        outlines = self.outlines()
        for k, wg in enumerate(self.geometry):
            pts0, cells = outlines[wg.name]
            sel = wall == k
            # into the wall's frame at t = 0, where its outline lives
            p0 = (point[sel] - trans[k]) @ rot[k]
            n0 = normal[sel] @ rot[k]
            f0 = force[sel] @ rot[k]
            loads = face_loads(pts0, cells, p0, n0, f0)
            loads = {name: (v @ rot[k].T if v.ndim == 2 else v) for name, v in loads.items()}
            out[wg.name] = {"points": pts0 @ rot[k].T + trans[k], "cells": cells, **loads}
        return out
