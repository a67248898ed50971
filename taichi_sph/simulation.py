"""A simulation built from a validated case: the Python API the CLI and tests use.

    sim = Simulation.from_file("cases/dam_break_2d.toml", arch="cpu")
    sim.run(until=0.5)
    x = sim.positions()            # (N, D) numpy, metres
    sim.wall_forces()["tank"]      # force on the wall [N] (2D: N per m depth)
    sim.set("fluid.viscosity", 1e-3); sim.run(until=1.0)

``step()`` never prints; progress and files are the runner's business.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from . import backend
from .config import CaseError, apply_overrides, load, toml_value, validate
from .fluid import FluidModel
from .integrator import NO_PARTICLES, Stepper
from .kernels import SmoothingKernel
from .neighbors import CellGrid
from .probes import ProbeSet
from .seeding import block_box, lattice_counts, seed
from .state import ParticleState
from .walls.build import WallInputError, grid_nodes, outline, prepare_walls, voxelise_walls
from .walls.field import WallSet
MEMORY_FRACTION = 0.8  # a case may plan for at most this share of the machine's memory
HOST_BYTES_PER_ELEMENT = 400  # seeding arrays (float64) plus the Taichi fields, per element
HOST_BYTES_PER_NODE = 8 * 4 * 6  # float64 closest-point temporaries while voxelising, per node

SNAPSHOT_CONTACTS_PER_ELEMENT = 3  # room for wall-load contacts: an element in a corner touches <= 3 walls

# keys that `set()` may change on a built simulation (no recompilation, no reallocation)
RUNTIME_KEYS = {
    ("case", "end_time"), ("case", "output_interval"), ("case", "history_interval"),
    ("fluid", "viscosity"), ("fluid", "sound_speed"), ("fluid", "gravity"),
    ("method", "delta_sph"), ("method", "artificial_viscosity"), ("method", "time_step_factor"),
    ("method", "fixed_time_step"),
    ("walls", "stiffness_factor"), ("walls", "damping_factor"), ("walls", "normal_distance_factor"),
    ("walls", "tangential_distance_factor"), ("walls", "temperature"),
    ("fluid", "specific_heat"), ("fluid", "thermal_conductivity"),
}
STATIC_LIMITS = ("viscous", "wall_contact", "wall_shear", "thermal")  # time-step limits fixed during a run


class SimulationError(RuntimeError):
    """The run cannot go on (non-finite values, every element lost)."""


class Simulation:
    def __init__(self, config, arch: str = "auto", precision: str = "f32", wall_cache=None):
        """wall_cache: folder for cached mesh distance fields (default
        $TAICHI_SPH_CACHE_DIR or ~/.cache/taichi-sph/walls; False: no cache)."""
        self.config = config
        cfg = config
        dim = cfg.case.dimension
        self.dim = dim
        s0 = cfg.method.element_size
        self.element_size = s0
        self.mass = cfg.fluid.density * s0 ** dim  # [kg] (2D: kg per m depth)
        self.warnings: list[str] = []  # things the user should know; the CLI prints them

        # host side first: sizes and geometry are checked before Taichi allocates anything
        self.kernel = SmoothingKernel(cfg.method.kernel, dim, cfg.method.kernel_distance_factor * s0)
        reach = max([self.kernel.radius] + [max(w.normal_distance_factor, w.tangential_distance_factor) * s0
                                             for w in cfg.walls])
        self._reach = reach  # [m] contact range the wall grids were built for
        try:
            self.wall_geometry = prepare_walls(cfg, reach, self.warnings)
        except WallInputError as exc:
            raise CaseError(str(exc)) from None
        _check_element_count(cfg, self.wall_geometry)
        _check_wall_memory(cfg, self.wall_geometry)
        self.backend = backend.init(arch, precision)
        self._generation = backend.generation()
        real = backend.real_dtype()
        voxelise_walls(self.wall_geometry, reach, cache_dir=wall_cache)
        surfaces = [(sf, k) for k, wg in enumerate(self.wall_geometry) for sf in wg.surfaces]
        x0, v0, rho0, temp0 = seed(cfg, self.wall_geometry, self.warnings)
        self.n_initial = len(x0)
        self.thermal = bool(cfg.thermal.enabled)
        self.state = ParticleState(dim, self.n_initial, real, thermal=self.thermal)
        # on the CPU a stable (serial) binning pass costs ~2 % and makes runs repeatable
        self.grid = CellGrid(dim, cfg.domain.min, cfg.domain.max, self.kernel.radius,
                             cfg.domain.periodic, self.n_initial, stable=self.backend in ("x64", "arm64"))
        self.motions = [w.motion for w in cfg.walls]
        self._outlines = {}  # wall index -> (points, cells) for load maps, built on first use
        self.walls = WallSet(dim, [sf.grid for sf, _ in surfaces], [sf.side for sf, _ in surfaces], [k for _, k in surfaces],
                             len(cfg.walls), real, moving=any(m is not None for m in self.motions))
        self.fluid = FluidModel(dim=dim, state=self.state, grid=self.grid, kernel=self.kernel,
                                walls=self.walls, real=real, rho0=cfg.fluid.density, mass=self.mass,
                                element_size=s0, eos=cfg.fluid.equation_of_state,
                                tait_exponent=cfg.fluid.tait_exponent, fluid=cfg.fluid,
                                method=cfg.method, wall_configs=cfg.walls, thermal=cfg.thermal,
                                snapshot_size=(SNAPSHOT_CONTACTS_PER_ELEMENT * self.n_initial
                                               if cfg.output.wall_loads and cfg.walls else 0),
                                surface_boxes=[None if self.wall_geometry[k].moving else (sf.lo, sf.hi)
                                               for sf, k in surfaces])
        self.stepper = Stepper(self.fluid, self.grid, self.state)
        self.probes = ProbeSet(dim, cfg.probes, self.state, self.grid, self.kernel, self.mass, real,
                               t_ref=self.fluid.t_ref)

        npr = backend.numpy_real()
        self.state.x.from_numpy(x0.astype(npr))
        self.state.v.from_numpy(v0.astype(npr))
        self.state.rho.from_numpy(rho0.astype(npr))
        if self.thermal:
            self.state.T.from_numpy((temp0 - self.fluid.t_ref).astype(npr))
        self.state.n_active[None] = self.n_initial

        self.time = 0.0  # simulated time [s]
        self.steps = 0
        self._apply_poses(0.0, force=True)
        self._update_static_limit()
        self._warn_about_steps()
        self._warn_about_unused()
        self.grid.rebuild(self.state)
        self.fluid.compute_density_rate()
        self.fluid.compute_acceleration()
        self._dt = self._next_dt()

    def wall_poses(self, t: float):
        """Per wall at time t [s]: (rot (W,D,D), trans (W,D), lin (W,D), spin (W,D,D), ref (W,D)),
        x_world = rot x_0 + trans, velocity lin + spin x, torque reference point ref."""
        dim, nw = self.dim, max(1, len(self.motions))
        rot = np.tile(np.eye(dim), (nw, 1, 1))
        trans = np.zeros((nw, dim))
        lin = np.zeros((nw, dim))
        spin = np.zeros((nw, dim, dim))
        ref = np.zeros((nw, dim))
        for k, m in enumerate(self.motions):
            if m is not None:
                sliding = self.wall_geometry[k].sliding  # a sliding plane stays where it is
                if not sliding:
                    rot[k], trans[k] = m.pose(t)
                lin[k], spin[k] = m.velocity_field(t)
                ref[k] = m.reference_point(0.0 if sliding else t)
        return rot, trans, lin, spin, ref

    def _apply_poses(self, t: float, force: bool = False) -> None:
        if not (force or self.walls.moving):
            return
        poses = self.wall_poses(t)
        last = getattr(self, "_last_poses", None)
        if not force and last is not None and all(np.array_equal(a, b) for a, b in zip(poses, last)):
            return  # e.g. planes sliding at a constant speed: nothing to send to the device
        rot, trans, lin, spin, ref = poses
        self.walls.set_poses(rot, trans, lin, spin)
        self.fluid.wall_ref.from_numpy(ref.astype(backend.numpy_real()))
        self._last_poses = poses

    def _warn_about_unused(self):
        cfg = self.config
        if cfg.thermal.enabled:
            return
        where = [f"[[walls]] '{w.name}' thermal_boundary_type" for w in cfg.walls
                 if w.thermal_boundary_type != "adiabatic"]
        where += [f"[[fluid_blocks]] #{k + 1} temperature" for k, b in enumerate(cfg.fluid_blocks)
                  if b.temperature is not None]
        if where:
            self.warnings.append(f"{cfg.source}: {', '.join(where)}: no effect while [thermal] enabled is false")

    def _warn_about_steps(self):
        cfg = self.config
        for w in cfg.walls:
            if w.motion is not None:
                vmax = w.motion.max_speed(np.asarray(cfg.domain.min), np.asarray(cfg.domain.max))
                if vmax > 0.1 * cfg.fluid.sound_speed:
                    self.warnings.append(f"{cfg.source}: [[walls]] '{w.name}' motion: the wall moves at up to "
                                         f"{vmax:.3g} m/s within the domain, over 0.1 of the sound speed "
                                         f"({cfg.fluid.sound_speed:g} m/s): raise sound_speed")
        lim = self.fluid.time_step_limits(cfg.method.time_step_factor, 0.0, float(np.linalg.norm(cfg.fluid.gravity)),
                                          cfg.walls)
        name, smallest = min(lim.items(), key=lambda kv: kv[1])
        if cfg.method.fixed_time_step is not None and cfg.method.fixed_time_step > smallest:
            self.warnings.append(f"{cfg.source}: [method] fixed_time_step = {cfg.method.fixed_time_step:g} s exceeds the "
                                 f"{name} limit {smallest:.3g} s at rest: the run is likely to blow up")
        if cfg.case.end_time < cfg.case.output_interval:
            self.warnings.append(f"{cfg.source}: [case] output_interval ({cfg.case.output_interval:g} s) is longer than "
                                 f"end_time ({cfg.case.end_time:g} s): frames at the start and the end only")

    # --- construction -------------------------------------------------------------
    @classmethod
    def from_file(cls, path, overrides=None, **kwargs):
        """Build from a TOML case file; `overrides` are ``section.key=value`` strings."""
        return cls(load(path, overrides), **kwargs)

    @classmethod
    def from_dict(cls, raw: dict, base_dir=None, **kwargs):
        return cls(validate(raw, "<dict>", Path(base_dir) if base_dir else None), **kwargs)

    def _check_alive(self):
        if backend.generation() != self._generation:
            raise RuntimeError("Taichi was re-initialised (another arch or precision) after this simulation "
                               "was built; build it again")

    # --- stepping -----------------------------------------------------------------
    def _update_static_limit(self):
        lim = self.fluid.time_step_limits(self.config.method.time_step_factor, 0.0, 0.0, self.config.walls)
        self._static_limit = min([v for k, v in lim.items() if k in STATIC_LIMITS], default=math.inf)

    def _next_dt(self) -> float:
        m = self.config.method
        return self._accept_dt(self.fluid.next_time_step(m.time_step_factor, min(self._static_limit, 1e30)))

    def _accept_dt(self, dt: float) -> float:
        """The next step from the kernel's answer, or the reason the run cannot go on."""
        if dt == NO_PARTICLES:
            raise SimulationError(f"every element has left the domain at t = {self.time:.6g} s")
        if not dt > 0:
            n_bad = int(self.fluid.n_bad[None])
            raise SimulationError(f"non-finite velocity, acceleration or density in {n_bad} element(s) "
                                  f"at t = {self.time:.6g} s (step {self.steps})")
        m = self.config.method
        return m.fixed_time_step if m.fixed_time_step is not None else dt

    @property
    def time_step(self) -> float:
        """The step [s] the next call to step() takes (before clipping)."""
        return self._dt

    def step(self, max_dt: float | None = None) -> float:
        """Advance one step (see :mod:`taichi_sph.integrator`); return the step taken [s]."""
        self._check_alive()
        dt = self._dt if max_dt is None else min(self._dt, max_dt)
        m = self.config.method
        self._apply_poses(self.time + dt)  # the forces of this step act at its end
        next_dt = self.stepper.step(dt, m.time_step_factor, min(self._static_limit, 1e30))
        self.time += dt
        self.steps += 1
        self._dt = self._accept_dt(next_dt)
        return dt

    def run(self, until: float, callback=None) -> None:
        """Step until the simulated time reaches `until` [s] (landing on it exactly).

        callback(sim) is called after each step; returning True stops the run.
        """
        while self.time < until * (1 - 1e-12):
            remaining = until - self.time
            # avoid a sliver of a step at the end: split the last two evenly
            max_dt = remaining if remaining < 2 * self._dt else None
            if max_dt is not None and remaining > self._dt:
                max_dt = 0.5 * remaining
            self.step(max_dt)
            if callback is not None and callback(self):
                break

    # --- parameters ---------------------------------------------------------------
    def set(self, key: str, value) -> None:
        """Change a parameter between steps, e.g. ``set("fluid.viscosity", 1e-3)``.

        Only the keys in RUNTIME_KEYS can change on a built simulation; the change is
        validated like a case file.
        """
        parts = key.split(".")
        section, name = parts[0], parts[-1]
        if (section, name) not in RUNTIME_KEYS:
            allowed = ", ".join(sorted(f"{s}.{k}" for s, k in RUNTIME_KEYS))
            raise CaseError(f"{self.config.source}: {key}: cannot change on a built simulation "
                            f"(rebuild it); changeable keys: {allowed}")
        text = toml_value(value)
        raw = apply_overrides(self.config.raw, [f"{key}={text}"], self.config.source)
        new = validate(raw, self.config.source, self.config.base_dir)
        for w in new.walls:
            if max(w.normal_distance_factor, w.tangential_distance_factor) * self.element_size > self._reach:
                raise CaseError(f"{new.source}: {key}: expected a contact range within the {self._reach:g} m the "
                                f"wall grids were built for (rebuild the simulation for more)")
        self.config = new
        self.fluid.set_parameters(new.fluid, new.method, new.walls)
        self._update_static_limit()
        self._dt = self._next_dt()

    # --- read-out -----------------------------------------------------------------
    @property
    def n_particles(self) -> int:
        return int(self.state.n_active[None])

    @property
    def n_lost(self) -> int:
        return self.n_initial - self.n_particles

    def positions(self) -> np.ndarray:
        """(N, D) positions [m] of the live elements (cell order, changes every step)."""
        return self.state.to_numpy("x")

    def velocities(self) -> np.ndarray:
        return self.state.to_numpy("v")

    def densities(self) -> np.ndarray:
        return self.state.to_numpy("rho")

    def pressures(self) -> np.ndarray:
        return self.state.to_numpy("p")

    def accelerations(self) -> np.ndarray:
        return self.state.to_numpy("a")

    def wall_forces(self) -> dict:
        """{wall name: force on the wall [N] (2D: N per m depth)} from the last step."""
        f = self.fluid.wall_force.to_numpy()
        return {w.name: f[k].astype(float) for k, w in enumerate(self.config.walls)}

    def wall_torques(self) -> dict:
        """{wall name: torque on the wall [N m] (2D: N m per m depth, about z)} from the last
        step, about the wall's reference point (its motion's center, else the origin)."""
        t = self.fluid.wall_torque.to_numpy()
        return {w.name: t[k].astype(float) for k, w in enumerate(self.config.walls)}

    def wall_load_maps(self) -> dict:
        """{wall name: surface with the loads of the last step per face}: a dict of
        ``points`` (P, D) [m] and ``cells`` (F, 3 triangles | 2 segments in 2D) in the wall's
        current position, and per face ``pressure`` [Pa] (normal push on the wall over the
        face area; 2D: over the segment length), ``shear`` (F, D) [Pa] (tangential
        traction, zero with free slip), ``force`` (F, D) [N] (2D: N/m) and ``contacts``.
        Each contact goes to the face nearest its contact point."""
        if not self.fluid.snapshot_size:
            raise RuntimeError("wall load maps need [output] wall_loads = true when the simulation is built")
        from .walls.loads import face_loads

        count = int(self.fluid.contact_snapshot())
        if count > self.fluid.snapshot_size:
            self.warnings.append(f"wall loads at t = {self.time:.6g} s: {count} contacts, only the first "
                                 f"{self.fluid.snapshot_size} mapped")
        m = min(count, self.fluid.snapshot_size)
        wall = self.fluid.snap_wall.to_numpy()[:m]
        point = self.fluid.snap_point.to_numpy()[:m].astype(float)
        normal = self.fluid.snap_normal.to_numpy()[:m].astype(float)
        force = self.fluid.snap_force.to_numpy()[:m].astype(float)
        rot, trans, _, _, _ = self.wall_poses(self.time)
        out = {}
        outlines = self.wall_outlines()
        for k, wg in enumerate(self.wall_geometry):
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

    def wall_outlines(self) -> dict:
        """{wall name: (points (P, D) [m], cells (F, 3) triangles | (F, 2) segments in 2D)}: each
        wall's surface (its mesh, or the primitive tessellated; a plane clipped to the domain)
        in the wall's own frame, i.e. where it stands at t = 0 before its motion's pose."""
        out = {}
        for k, wg in enumerate(self.wall_geometry):
            if k not in self._outlines:
                self._outlines[k] = outline(wg, self.dim, self.config.domain.min, self.config.domain.max)
            out[wg.name] = self._outlines[k]
        return out

    def wall_contacts(self) -> dict:
        """{wall name: elements within the normal spring's reach h_n} of the last step."""
        c = self.fluid.wall_contacts.to_numpy()
        return {w.name: int(c[k]) for k, w in enumerate(self.config.walls)}

    def wall_heat(self) -> dict:
        """{wall name: heat rate into the fluid [W] (2D: W per m depth)} of the last step
        (0 without the thermal model or for an adiabatic wall)."""
        q = self.fluid.wall_heat.to_numpy()
        return {w.name: float(q[k]) if self.thermal else 0.0 for k, w in enumerate(self.config.walls)}

    def wall_shear(self) -> dict:
        """{wall name: {"shear": mean wall shear stress [Pa], "u_tau": mean friction velocity
        [m/s], "y_plus": mean y+, "contacts": elements in shear contact}} of the last step,
        means over the elements within h_t of the wall. A free-slip wall has shear 0 and
        u_tau, y+ NaN; a no-slip wall without contacts NaN for all three."""
        fl = self.fluid
        n = fl.wall_shear_contacts.to_numpy()
        sums = [fl.wall_shear_sum.to_numpy(), fl.wall_utau_sum.to_numpy(), fl.wall_yplus_sum.to_numpy()]
        out = {}
        for k, w in enumerate(self.config.walls):
            if w.boundary_type == "free_slip":
                out[w.name] = {"shear": 0.0, "u_tau": math.nan, "y_plus": math.nan, "contacts": 0}
            elif n[k] == 0:
                out[w.name] = {"shear": math.nan, "u_tau": math.nan, "y_plus": math.nan, "contacts": 0}
            else:
                out[w.name] = {"shear": float(sums[0][k] / n[k]), "u_tau": float(sums[1][k] / n[k]),
                               "y_plus": float(sums[2][k] / n[k]), "contacts": int(n[k])}
        return out

    def temperatures(self) -> np.ndarray:
        """(N,) temperatures [K] (thermal model only)."""
        if not self.thermal:
            raise RuntimeError(f"{self.config.source}: temperatures need [thermal] enabled = true")
        return self.state.to_numpy("T").astype(float) + self.fluid.t_ref

    def thermal_energy(self) -> float:
        """sum m c_p T over the live elements [J] (2D: J per m depth)."""
        return float(self.mass * self.config.fluid.specific_heat * np.sum(self.temperatures().astype(float)))

    def y_plus(self) -> np.ndarray:
        """(N,) y+ of each element's nearest no-slip wall contact of the last step, NaN for
        elements touching none (all NaN when every wall is free slip)."""
        if not self.fluid.no_slip:
            return np.full(self.n_particles, np.nan)
        y = self.fluid.y_plus.to_numpy()[: self.n_particles].astype(float)
        y[y < 0] = np.nan
        return y

    def probe_values(self) -> dict:
        return self.probes.sample()

    def field_values(self, field: str) -> np.ndarray:
        """(N,) values of a field of the current state: speed [m/s], pressure [Pa], density
        [kg/m3], temperature [K] (thermal model), y_plus (NaN away from no-slip walls)."""
        getters = {"speed": lambda: np.linalg.norm(self.velocities(), axis=1), "pressure": self.pressures,
                   "density": self.densities, "y_plus": self.y_plus}
        if self.thermal:
            getters["temperature"] = self.temperatures
        if field not in getters:
            raise ValueError(f"field {field!r}: expected one of {', '.join(getters)}")
        return np.asarray(getters[field](), float)

    def show(self, field: str = "speed", size=(960, 540), clim=None, **kwargs):
        """A picture of the current state, (H, W, 3) uint8 (offscreen, no display needed):
        the elements coloured by `field` (see field_values) and the walls where they are now.
        In a notebook: ``PIL.Image.fromarray(sim.show())``, or matplotlib's ``imshow``."""
        from .render import field_label, picture

        rot, trans, *_ = self.wall_poses(self.time)
        walls = [(pts @ rot[k].T + trans[k], cells, wg.side == "inside")
                 for k, (wg, (pts, cells)) in enumerate(zip(self.wall_geometry, self.wall_outlines().values()))]
        return picture(self.positions(), self.field_values(field), dimension=self.dim,
                       element_size=self.element_size, domain=(self.config.domain.min, self.config.domain.max),
                       walls=walls, title=self.config.case.name, time=self.time, label=field_label(field),
                       size=size, clim=clim, gravity=self.config.fluid.gravity, **kwargs)

    def max_mach(self) -> float:
        """Largest element speed seen so far over the sound speed (WCSPH wants < 0.1)."""
        return float(self.fluid.max_speed_seen[None]) / float(self.fluid.c[None])

    def total_mass(self) -> float:
        return self.mass * self.n_particles

    def info(self) -> dict:
        """Derived numbers of the case (what `taichi-sph info` prints)."""
        cfg = self.config
        real_bytes = 4 if backend.precision() == "f32" else 8
        lim = self.fluid.time_step_limits(cfg.method.time_step_factor, 0.0, float(np.linalg.norm(cfg.fluid.gravity)),
                                          cfg.walls)
        k_walls = {w.name: self.wall_stiffness(w.name) for w in cfg.walls}
        particle_bytes = self.state.bytes_per_particle(real_bytes) + self.grid.bytes_per_particle()
        return {
            "case": cfg.case.name,
            "dimension": self.dim,
            "backend": self.backend,
            "precision": backend.precision(),
            "particles": self.n_initial,
            "element_size_m": self.element_size,
            "element_mass_kg": self.mass,
            "kernel": cfg.method.kernel,
            "smoothing_length_m": self.kernel.h,
            "kernel_radius_m": self.kernel.radius,
            "cells": list(self.grid.n),
            "time_step_limits_s": lim,
            "time_step_s": cfg.method.fixed_time_step or min(lim.values()),
            "fixed_time_step": cfg.method.fixed_time_step is not None,
            "wall_stiffness": k_walls,
            "wall_fields": {w.name: w.field_report() for w in self.wall_geometry},
            "wall_laws": {w.name: self._wall_law_text(w) for w in cfg.walls},
            "thermal": self._thermal_info(),
            "memory_bytes": {
                "particles": particle_bytes * self.n_initial,
                "per_particle": particle_bytes,
                "cells": (2 * self.grid.num_cells + 3) * 4,
                "walls": self.walls.bytes(real_bytes),
            },
        }

    def _wall_law_text(self, w) -> str:
        text = w.boundary_type
        if w.boundary_type == "no_slip_turbulent":
            text += f" (kappa {w.kappa:g}, E {w.log_law_e:g}, y+_v {w.viscous_sublayer_y_plus:g}"
            text += f", k_s {w.roughness:g} m)" if w.roughness > 0 else ", smooth)"
        if self.thermal and w.thermal_boundary_type == "fixed_temperature":
            text += f", fixed temperature {w.temperature:g} K"
            if w.boundary_type == "no_slip_turbulent":
                from .walls.wall_laws import p_function

                k = list(self.config.walls).index(w)
                text += (f" (Pr_w {w.wall_prandtl_number:g}, P = {p_function(self._prandtl(), w.wall_prandtl_number, w.kappa):.4g}, "
                         f"y+_T = {float(self.fluid.wall_ypt[k]):.4g})")
        elif self.thermal:
            text += ", adiabatic"
        return text

    def _prandtl(self) -> float:
        fl = self.config.fluid
        return fl.viscosity * fl.specific_heat / fl.thermal_conductivity

    def _thermal_info(self):
        """None without the thermal model, else Pr and the thermal diffusivity [m2/s]."""
        if not self.thermal:
            return None
        fl = self.config.fluid
        return {"prandtl": self._prandtl(), "diffusivity_m2_s": fl.thermal_conductivity / (fl.density * fl.specific_heat)}

    def wall_stiffness(self, name: str) -> float:
        """K of eq. (2-50) at the reference density [N/m (3D), N/m per m (2D)]."""
        from .walls.contact import stiffness

        w = next(w for w in self.config.walls if w.name == name)
        return stiffness(w.stiffness_factor, self.config.fluid.density, self.config.fluid.sound_speed,
                         self.element_size, self.dim)


def _memory_bytes() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # not POSIX: assume a laptop
        return 8 << 30


def _check_element_count(cfg, walls) -> None:
    """CaseError when the fluid blocks need more memory than the machine has."""
    s0 = cfg.method.element_size
    n = 0
    for b in cfg.fluid_blocks:
        lo, hi = block_box(cfg, b, walls)
        n += math.prod(lattice_counts(lo, np.maximum(hi, lo + s0), s0))
    need = n * HOST_BYTES_PER_ELEMENT
    if need > MEMORY_FRACTION * _memory_bytes():
        raise CaseError(f"{cfg.source}: [method] element_size: expected a spacing whose {n:.3g} elements fit in "
                        f"memory (~{need / 2**30:.3g} GiB needed, {_memory_bytes() / 2**30:.3g} GiB here), "
                        f"got {cfg.method.element_size!r}")


def _check_wall_memory(cfg, walls) -> None:
    """CaseError for a wall whose grid does not fit in memory while it is built."""
    for k, w in enumerate(walls):
        nodes = grid_nodes([w])
        need = nodes * HOST_BYTES_PER_NODE
        if need > MEMORY_FRACTION * _memory_bytes():
            raise CaseError(f"{cfg.source}: [[walls]] #{k + 1} ('{w.name}') voxel_size: expected a voxel whose "
                            f"{nodes:.3g} grid nodes fit in memory (~{need / 2**30:.3g} GiB needed, "
                            f"{_memory_bytes() / 2**30:.3g} GiB here), got {w.config.voxel_size!r}")
