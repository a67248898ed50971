"""A simulation built from a validated case: the Python API the CLI and tests use.

    sim = Simulation.from_file("cases/dam_break_2d.toml", arch="cpu")
    sim.run(until=0.5)
    x = sim.positions()            # (N, D) numpy, metres
    sim.wall_forces()["tank"]      # force on the wall [N] (2D: N per m depth)
    sim.set("fluid.viscosity", 1e-3); sim.run(until=1.0)
    sim.reset()                    # back to t = 0 without recompiling
    sim.save_checkpoint("state.npz"); sim = Simulation.from_checkpoint("state.npz")  # continue later

Building is :mod:`taichi_sph.builder`'s job; the walls' poses and loads are
:class:`taichi_sph.walls.host.WallHost`'s, the info numbers :mod:`taichi_sph.plan`'s.
``step()`` never prints; progress and files are the runner's business.  What a checkpoint
holds is the registered state providers' (:mod:`taichi_sph.checkpoint`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import backend, checkpoint, fields, plan, report
from ._version import __version__
from .builder import build
from .config import (absolute_paths, apply_overrides, first_difference, load, loads, to_toml, toml_value, tomllib,
                     validate)
from .errors import CapacityFull, CaseError, CheckpointError, SimulationError
from .integrator import CAPACITY_FULL, NO_PARTICLES
from .openings.balance import Balance
from .openings.patches import INLET, speed
from .providers import own_providers

# keys that `set()` may change on a built simulation (no recompilation, no reallocation)
RUNTIME_KEYS = {
    ("case", "end_time"), ("case", "output_interval"), ("case", "history_interval"),
    ("fluid", "viscosity"), ("fluid", "sound_speed"), ("fluid", "gravity"),
    ("method", "delta_sph"), ("method", "artificial_viscosity"), ("method", "time_step_factor"),
    ("method", "fixed_time_step"),
    ("walls", "stiffness_factor"), ("walls", "damping_factor"), ("walls", "normal_distance_factor"),
    ("walls", "tangential_distance_factor"), ("walls", "temperature"),
    ("fluid", "specific_heat"), ("fluid", "thermal_conductivity"),
    ("output", "checkpoint_interval"), ("output", "checkpoint_keep"),
}
# sections whose keys leave the next time step as it is (a restore keeps the saved one)
_STEP_NEUTRAL_SECTIONS = ("case", "output")
NO_STATIC_LIMIT = 1e30  # [s] passed to the step when no static limit applies


class Simulation:
    def __init__(self, config, arch: str = "auto", precision: str = "f32", wall_cache=None, scheme=None):
        """config: a validated case (:func:`taichi_sph.config.load`); arch: auto | cpu | gpu;
        precision: f32 | f64; wall_cache: folder for cached mesh distance fields (default
        $TAICHI_SPH_CACHE_DIR or ~/.cache/taichi-sph/walls; False: no cache); scheme: a
        subclass of :class:`taichi_sph.equations.scheme.WeaklyCompressibleScheme` with more
        or other terms (None: the standard one)."""
        self.config = config
        parts = build(config, arch, precision, wall_cache, **({"scheme_class": scheme} if scheme else {}))
        self._generation = backend.generation()
        self.backend = parts.backend
        self.consts = parts.consts
        self.params = parts.params
        self.kernel = parts.kernel
        self.state = parts.state
        self.grid = parts.grid
        self.walls = parts.walls
        self.stepper = parts.stepper
        self.probes = parts.probes
        self.wall_probes = parts.wall_probes
        self._initial = parts.initial
        self.openings = parts.openings  # taichi_sph.openings.zones.OpenBoundaries, or None
        self.patches = parts.patches or []
        self.balance = Balance(self.openings, self.patches, self.consts, self.params) if self.openings else None
        self._patch_heat = getattr(parts.scheme, "patch_heat", None)  # thermal runs with open boundaries
        self._speeds = None  # the inlet speeds last sent to the device
        self._reach = parts.reach
        self.warnings: list[str] = parts.warnings  # things the user should know; the CLI prints them
        self.state_providers: dict = {}  # name -> provider (taichi_sph.checkpoint): what a checkpoint holds
        for name, provider in own_providers(self).items():
            self.register_state(name, provider)
        self.checkpoint_path = None  # the checkpoint this simulation was restored from (from_checkpoint)
        self.checkpoint_meta = None
        self.reset()
        limits = plan.rest_limits(self.config, self.consts)
        self.warnings += report.case_warnings(self.config, limits)
        if self.bodies:
            self.warnings += self.bodies.warnings(self.config.source, min(limits.values()))

    # --- construction -------------------------------------------------------------
    @classmethod
    def from_file(cls, path, overrides=None, **kwargs):
        """Build from a TOML case file; `overrides` are ``section.key=value`` strings."""
        return cls(load(path, overrides), **kwargs)

    @classmethod
    def from_dict(cls, raw: dict, base_dir=None, **kwargs):
        return cls(validate(raw, "<dict>", Path(base_dir) if base_dir else None), **kwargs)

    @classmethod
    def from_checkpoint(cls, path, overrides=None, arch: str = "auto", precision: str | None = None,
                        wall_cache=None, scheme=None) -> "Simulation":
        """Build the case a checkpoint holds and restore its state, so that stepping on
        continues the run (on the CPU bit for bit as if it had not stopped).

        path: a checkpoint file, or a run directory (the newest checkpoint in its
        ``checkpoints/`` that reads back whole; each skipped one is in :attr:`warnings`);
        overrides: ``section.key=value`` strings of :data:`RUNTIME_KEYS` only (any other key
        is a CaseError naming it); precision: None for the checkpoint's own (another is a
        CheckpointError).  The checkpoint's path and meta data are kept in
        :attr:`checkpoint_path` and :attr:`checkpoint_meta`.  The case is the checkpoint's:
        a run directory's ``case.toml`` edited since is a warning naming the first key that
        differs (it is not read)."""
        run_dir = Path(path) if Path(path).is_dir() else None
        path, arrays, meta, notes = checkpoint.read_file_or_newest(path)
        if precision is not None and precision != meta["precision"]:
            raise CheckpointError(f"--precision {precision}: {path} was written in {meta['precision']}; "
                                  f"resume it in {meta['precision']}")
        overrides = list(overrides or [])
        for item in overrides:
            key = item.split("=", 1)[0].strip()
            parts = key.split(".")
            if (parts[0], parts[-1]) not in RUNTIME_KEYS:
                raise CaseError(f"--set {key}: cannot change when resuming (the checkpoint holds a state of "
                                f"the case as built); changeable keys: {_runtime_key_list()}")
        config = loads(meta["case_toml"], str(path), path.parent, overrides)
        saved = arrays.get("particles/capacity")
        if (config.inlets or config.outlets) and config.domain.capacity is None and saved is not None:
            # the default capacity follows the end time, which a resume may change: keep the run's
            config = loads(meta["case_toml"], str(path), path.parent, overrides + [f"domain.capacity={int(saved)}"])
        sim = cls(config, arch=arch, precision=meta["precision"], wall_cache=wall_cache, scheme=scheme)
        try:
            sim.restore_arrays(arrays)
        except CheckpointError as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        if any(item.split(".", 1)[0].strip() not in _STEP_NEUTRAL_SECTIONS for item in overrides):
            sim._refresh_time_step()  # a changed sound speed, viscosity, ... changes the next step
        if run_dir is not None and (edited := _edited_case(run_dir / "case.toml", meta["case_toml"])):
            notes.append(edited)
        if meta.get("package_version") != __version__:
            notes.append(f"{path} was written by taichi-sph {meta.get('package_version')}, this is {__version__}")
        sim.warnings += notes
        sim.checkpoint_path, sim.checkpoint_meta = path, meta
        return sim

    def restore_checkpoint(self, path) -> None:
        """Go back (or on) to the state of a checkpoint of this same case, without
        rebuilding: a file, or a run directory's newest usable checkpoint (see
        :meth:`from_checkpoint`).  CheckpointError naming the first key where the
        checkpoint's case differs from this simulation's."""
        path, arrays, meta, notes = checkpoint.read_file_or_newest(path)
        if meta.get("precision") != backend.precision():
            raise CheckpointError(f"{path}: written in {meta.get('precision')}, this simulation runs in "
                                  f"{backend.precision()}")
        ours = to_toml(absolute_paths(self.config))
        if meta["case_toml"] != ours:
            key = first_difference(loads(meta["case_toml"], str(path), path.parent).raw,
                                    loads(ours, self.config.source, self.config.base_dir).raw)
            raise CheckpointError(f"{path}: a checkpoint of another case ({key} differs); build it with "
                                  f"Simulation.from_checkpoint")
        try:
            self.restore_arrays(arrays)
        except CheckpointError as exc:
            raise CheckpointError(f"{path}: {exc}") from None
        self.warnings += notes
        self.checkpoint_path, self.checkpoint_meta = path, meta

    # build-time constants, by name
    dim = property(lambda self: self.consts.dim)
    element_size = property(lambda self: self.consts.element_size, doc="s0 [m]")
    mass = property(lambda self: self.consts.mass, doc="element mass [kg] (2D: kg per m depth)")
    thermal = property(lambda self: self.consts.thermal, doc="the thermal model is on")
    n_initial = property(lambda self: len(self._initial.x), doc="elements at t = 0")
    wall_geometry = property(lambda self: self.walls.geometry, doc="the prepared walls (walls.build.Wall)")

    def _check_alive(self):
        if backend.generation() != self._generation:
            raise RuntimeError("Taichi was re-initialised (another arch or precision) after this simulation "
                               "was built; build it again")

    # --- state ----------------------------------------------------------------------
    def reset(self) -> None:
        """Back to the seeded state at t = 0 (walls at their t = 0 pose), with the current
        parameters; nothing recompiles, so one build can serve several runs."""
        self._check_alive()
        npr = backend.numpy_real()
        ini, st = self._initial, self.state
        cap = st.capacity
        st.x.from_numpy(_padded(ini.x.astype(npr), cap))
        st.v.from_numpy(_padded(ini.v.astype(npr), cap))
        st.rho.from_numpy(_padded(ini.rho.astype(npr), cap))
        st.a.fill(0.0)
        st.drho.fill(0.0)
        if self.thermal:
            st.T.from_numpy(_padded((ini.temperature - self.consts.t_ref).astype(npr), cap))
        st.n_active[None] = len(ini.x)
        st.id.from_numpy(_padded(np.arange(len(ini.x), dtype=np.int32), st.capacity))
        if self.openings is not None:
            st.zone.from_numpy(_padded(ini.zone, st.capacity))
            ob = self.openings
            ob.next_id[None] = len(ini.x)
            ob.pending[None] = 0
            for f in (ob.count, ob.created, ob.removed):
                f.fill(0)
            ob.take_sums()
            self.balance.reset()
            self._speeds = None
            self._send_speeds(0.0)
        self.stepper.max_speed_seen[None] = 0.0
        self.time = 0.0  # simulated time [s]
        self.steps = 0
        if self.bodies:
            self.bodies.reset()
        self.walls.apply_poses(0.0, force=True)
        self._static_limit = self._static_limits()
        self.evaluate()

    @property
    def bodies(self):
        """The free bodies (:class:`taichi_sph.walls.bodies.BodySet`), or None."""
        return self.walls.bodies

    def _static_limits(self) -> float:
        m = self.config.method
        limit = self.stepper.static_limit(m.time_step_factor, self.config.walls)
        if self.bodies:
            limit = min(limit, self.bodies.static_limit(self.config.fluid.sound_speed))
        return limit

    def evaluate(self) -> float:
        """Rates, pressures and wall loads at the current state (the step's kernel with
        dt = 0: nothing moves, but the elements are re-sorted into cell order and the next
        step starts from these rates, e.g. after the velocities were set by hand, which with
        the Verlet integrator needs this call: its centred step builds v from v(n-1)); return
        the next step [s]."""
        self._check_alive()
        dt = self._kernel_step(0.0)
        if self.bodies:
            self.bodies.update_loads()
        self._dt = self._accept_dt(dt)
        return self._dt

    def _kernel_step(self, dt: float) -> float:
        m = self.config.method
        return self.stepper.step(dt, m.time_step_factor, min(self._static_limit, NO_STATIC_LIMIT))

    def _send_speeds(self, t: float) -> None:
        """The inlets' speeds U(t) [m/s] to the device, when they changed."""
        speeds = [speed(p.config, p.area, t) if p.kind == INLET else 0.0 for p in self.patches]
        if speeds != self._speeds:
            self.openings.set_speeds(speeds)
            self._speeds = speeds

    def _accept_dt(self, dt: float) -> float:
        """The next step from the kernel's answer, or the reason the run cannot go on."""
        if dt == CAPACITY_FULL:
            raise CapacityFull(f"the element capacity ({self.state.capacity}) is full at t = {self.time:.6g} s "
                               f"(step {self.steps}): an inlet could not seed a buffer element; set a larger "
                               f"[domain] capacity")
        if dt == NO_PARTICLES:
            raise SimulationError(f"every element has left the domain at t = {self.time:.6g} s")
        if not dt > 0:
            n_bad = int(self.stepper.n_bad[None])
            raise SimulationError(f"non-finite velocity, acceleration or density in {n_bad} element(s) "
                                  f"at t = {self.time:.6g} s (step {self.steps})")
        return self._limited(dt)

    def _limited(self, dt: float) -> float:
        """The step to take: the fixed one, or dt within the free bodies' rotation limit."""
        m = self.config.method
        if m.fixed_time_step is not None:
            return m.fixed_time_step
        return min(dt, self.bodies.step_limit) if self.bodies else dt

    @property
    def time_step(self) -> float:
        """The step [s] the next call to step() takes (before clipping)."""
        return self._dt

    def step(self, max_dt: float | None = None) -> float:
        """Advance one step (see :mod:`taichi_sph.integrator`); return the step taken [s]."""
        self._check_alive()
        if self.bodies and self.bodies.release_due(self.time):
            self._dt = self._limited(self._dt)  # a body set free now limits this step already
        dt = self._dt if max_dt is None else min(self._dt, max_dt)
        if self.bodies:
            self.bodies.predict(self.time, dt)  # half kick and drift: the pose this step sees
        self.walls.apply_poses(self.time + dt)  # the forces of this step act at its end
        if self.openings is not None:
            self._send_speeds(self.time + dt)  # the speed the buffers take at the step's end
        next_dt = self._kernel_step(dt)
        self.time += dt
        self.steps += 1
        if self.bodies:
            self.bodies.correct(self.time, dt)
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
            raise CaseError(f"{self.config.source}: {key}: cannot change on a built simulation "
                            f"(rebuild it); changeable keys: {_runtime_key_list()}")
        text = toml_value(value)
        raw = apply_overrides(self.config.raw, [f"{key}={text}"], self.config.source)
        new = validate(raw, self.config.source, self.config.base_dir)
        for w in new.walls:
            if max(w.normal_distance_factor, w.tangential_distance_factor) * self.element_size > self._reach:
                raise CaseError(f"{new.source}: {key}: expected a contact range within the {self._reach:g} m the "
                                f"wall grids were built for (rebuild the simulation for more)")
        self.config = new
        self.walls.config = new
        self.params.fill(self.consts, new.fluid, new.method, new.walls)
        self._refresh_time_step()

    def _refresh_time_step(self) -> None:
        """The static limits and the next step [s] from the current parameters and state."""
        m = self.config.method
        self._static_limit = self._static_limits()
        self._dt = self._accept_dt(self.stepper.next_time_step(m.time_step_factor,
                                                               min(self._static_limit, NO_STATIC_LIMIT)))

    # --- checkpoints --------------------------------------------------------------------
    def register_state(self, name: str, provider) -> None:
        """Add a state provider (``save() -> {name: array}``, ``restore(arrays)``) whose arrays
        every checkpoint carries under `name` (see :mod:`taichi_sph.checkpoint`)."""
        if "/" in name or name in self.state_providers:
            raise ValueError(f"state provider {name!r}: expected a new name without '/'")
        self.state_providers[name] = provider

    def checkpoint_arrays(self) -> dict:
        """{"<provider>/<name>": array}: the complete state, every provider's arrays."""
        self._check_alive()
        return {f"{p}/{k}": np.asarray(v) for p, prov in self.state_providers.items() for k, v in prov.save().items()}

    def restore_arrays(self, arrays: dict) -> None:
        """Restore the state of :meth:`checkpoint_arrays`; CheckpointError when a provider is
        missing on either side or an array does not fit this build (its message names it)."""
        self._check_alive()
        parts = checkpoint.split(arrays)
        for name in sorted(set(parts) ^ set(self.state_providers)):
            side = "this build has no state provider" if name in parts else "the checkpoint has no state of"
            raise CheckpointError(f"{side} '{name}' (the build and the checkpoint differ)")
        for name, prov in self.state_providers.items():
            try:
                prov.restore(parts[name])
            except CheckpointError as exc:
                raise CheckpointError(f"state '{name}' {exc}") from None

    def checkpoint_meta_data(self, output: dict | None = None) -> dict:
        """The ``meta`` entry of a checkpoint of the current state (output: the run directory's
        bookkeeping, written by the runner)."""
        meta = {"format": checkpoint.FORMAT, "format_version": checkpoint.FORMAT_VERSION,
                "package_version": __version__, "time_s": float(self.time), "steps": int(self.steps),
                "dimension": self.dim, "precision": backend.precision(), "backend": self.backend,
                "case_toml": to_toml(absolute_paths(self.config)), "providers": list(self.state_providers)}
        if output is not None:
            meta["output"] = output
        return meta

    def save_checkpoint(self, path) -> Path:
        """Write the complete state into one checkpoint file (atomically; see
        :mod:`taichi_sph.checkpoint`); :meth:`from_checkpoint` continues from it."""
        path = Path(path)
        checkpoint.write(path, self.checkpoint_arrays(), self.checkpoint_meta_data())
        return path

    # --- read-out -----------------------------------------------------------------
    @property
    def n_particles(self) -> int:
        """Live elements (fluid and open-boundary buffers)."""
        n = int(self.state.n_active[None])
        return n - int(self.openings.pending[None]) if self.openings is not None else n

    @property
    def n_lost(self) -> int:
        """Elements that left the domain box elsewhere than through an outlet (or an inlet's backflow)."""
        if self.openings is None:
            return self.n_initial - self.n_particles
        ob = self.openings
        return (self.n_initial + int(ob.created.to_numpy().sum()) - int(ob.removed.to_numpy().sum())
                - self.n_particles)

    def zones(self) -> np.ndarray:
        """(N,) int32: -1 for fluid, else the open boundary (inlets first, then outlets, in the
        case's order) whose buffer holds the element; all -1 without open boundaries."""
        if self.openings is None:
            return np.full(self.n_particles, -1, np.int32)
        z = self.state.to_numpy("zone")
        return np.where(z >= 0, z % max(1, len(self.patches)), z).astype(np.int32)

    def fluid_mass(self) -> float:
        """Mass of the fluid elements [kg] (2D: kg per m depth), open-boundary buffers left out."""
        return self.mass * int(np.sum(self.zones() < 0))

    def boundary_totals(self) -> dict:
        """{open boundary name: {"elements", "mass" [kg], "volume" [m^3] (, "enthalpy" [J])}}:
        what has passed it since t = 0, net (inlets: in, outlets: out; 2D: per m depth), see
        :mod:`taichi_sph.openings.balance`."""
        return self.balance.totals() if self.balance is not None else {}

    def boundary_conduction(self) -> dict:
        """{open boundary name: heat conducted from its buffer into the fluid [W] (2D: W per
        m depth)} of the last rate evaluation, as :meth:`wall_heat` is; empty without open
        boundaries or the thermal model (:mod:`taichi_sph.openings.patch_heat`)."""
        if self._patch_heat is None:
            return {}
        return dict(zip((p.name for p in self.patches), self._patch_heat.watts().tolist()))

    def positions(self) -> np.ndarray:
        """(N, D) positions [m] of the live elements (cell order, changes every step)."""
        return self.state.to_numpy("x")

    def velocities(self) -> np.ndarray:
        """(N, D) velocities [m/s]."""
        return self.state.to_numpy("v")

    def densities(self) -> np.ndarray:
        """(N,) densities [kg/m^3]."""
        return self.state.to_numpy("rho")

    def pressures(self) -> np.ndarray:
        """(N,) pressures [Pa]."""
        return self.state.to_numpy("p")

    def ids(self) -> np.ndarray:
        """(N,) int32 element ids: each element's number in the seeded order (0 .. n_initial-1),
        which follows it through the reordering and across restarts."""
        return self.state.to_numpy("id")

    def accelerations(self) -> np.ndarray:
        """(N, D) accelerations of the last force evaluation [m/s^2]."""
        return self.state.to_numpy("a")

    def temperatures(self) -> np.ndarray:
        """(N,) temperatures [K] (thermal model only)."""
        if not self.thermal:
            raise RuntimeError(f"{self.config.source}: temperatures need [thermal] enabled = true")
        return self.state.to_numpy("T").astype(float) + self.consts.t_ref

    def thermal_energy(self) -> float:
        """sum m c_p T over the live elements [J] (2D: J per m depth)."""
        return float(self.mass * self.config.fluid.specific_heat * np.sum(self.temperatures().astype(float)))

    @property
    def no_slip(self) -> bool:
        """Some wall has a no-slip law (y+ and wall shear are computed)."""
        inter = self.walls.interaction
        return inter is not None and inter.no_slip

    def y_plus(self) -> np.ndarray:
        """(N,) y+ of each element's nearest no-slip wall contact of the last step, NaN for
        elements touching none (all NaN when every wall is free slip)."""
        if not self.no_slip:
            return np.full(self.n_particles, np.nan)
        y = self.walls.interaction.y_plus.to_numpy()[: int(self.state.n_active[None])].astype(float)
        if (keep := self.state.live()) is not None:
            y = y[keep]
        y[y < 0] = np.nan
        return y

    def probe_values(self) -> dict:
        """{probes.csv column: value} now: the point probes (Pa, m/s, kg/m3, K) and the wall
        probes [Pa] (their patches' mean push in the last step)."""
        values = self.probes.sample()
        if self.wall_probes is not None:
            values.update(self.wall_probes.sample(self.time, self.stepper.half_step()))
        return values

    def probe_columns(self) -> list[str]:
        """The columns of probes.csv after `time`: point probes, then wall probes."""
        return self.probes.columns() + (self.wall_probes.columns() if self.wall_probes is not None else [])

    def field_values(self, field: str) -> np.ndarray:
        """(N,) float values of an output field of the current state (:mod:`taichi_sph.fields`:
        speed [m/s], pressure [Pa], density [kg/m3], temperature [K], y_plus)."""
        return fields.field_values(self, field)

    # --- walls ----------------------------------------------------------------------
    def wall_poses(self, t: float):
        """Per wall at time t [s]: (rot, trans, lin, spin, ref), see WallHost.poses."""
        return self.walls.poses(t)

    def wall_outlines(self) -> dict:
        """{wall name: (points (P, D) [m], cells (F, 3) triangles | (F, 2) segments in 2D)}: each
        wall's surface (its mesh, or the primitive tessellated; a plane clipped to the domain)
        in the wall's own frame, i.e. where it stands at t = 0 before its motion's pose."""
        return self.walls.outlines()

    def wall_forces(self) -> dict:
        """{wall name: force on the wall [N] (2D: N per m depth)} from the last step."""
        return self.walls.forces()

    def wall_torques(self) -> dict:
        """{wall name: torque on the wall [N m] (2D: N m per m depth, about z)} from the last
        step, about the wall's reference point (its motion's center, else the origin)."""
        return self.walls.torques()

    def wall_contacts(self) -> dict:
        """{wall name: elements within the normal spring's reach h_n} of the last step."""
        return self.walls.contacts()

    def wall_heat(self) -> dict:
        """{wall name: heat rate into the fluid [W] (2D: W per m depth)} of the last step
        (0 without the thermal model or for an adiabatic wall)."""
        return self.walls.heat(self.thermal)

    def wall_shear(self) -> dict:
        """{wall name: {"shear": mean wall shear stress [Pa], "u_tau": mean friction velocity
        [m/s], "y_plus": mean y+, "contacts": elements in shear contact}} of the last step,
        means over the elements within h_t of the wall. A free-slip wall has shear 0 and
        u_tau, y+ NaN; a no-slip wall without contacts NaN for all three."""
        return self.walls.shear()

    def wall_load_maps(self) -> dict:
        """{wall name: surface with the loads of the last step per face}: a dict of
        ``points`` (P, D) [m] and ``cells`` (F, 3 triangles | 2 segments in 2D) in the wall's
        current position, and per face ``pressure`` [Pa] (normal push on the wall over the
        face area; 2D: over the segment length), ``shear`` (F, D) [Pa] (tangential
        traction, zero with free slip), ``force`` (F, D) [N] (2D: N/m) and ``contacts``.
        Each contact goes to the face nearest its contact point."""
        return self.walls.load_maps(self.time, self.stepper.half_step(), self.warnings)

    def wall_stiffness(self, name: str) -> float:
        """K of eq. (2-50) at the reference density [N/m (3D), N/m per m (2D)]."""
        return plan.wall_stiffness(self.config, name)

    # --- summaries ------------------------------------------------------------------
    def max_mach(self) -> float:
        """Largest element speed seen so far over the sound speed (WCSPH wants < 0.1)."""
        return float(self.stepper.max_speed_seen[None]) / self.params.value("c")

    def total_mass(self) -> float:
        """Mass of the live elements [kg] (2D: kg per m depth)."""
        return self.mass * self.n_particles

    def info(self) -> dict:
        """Derived numbers of the case (what `taichi-sph info` prints), see :mod:`.plan`."""
        openings = None
        if self.patches:
            openings = plan.open_boundary_info(self.config, self.patches, self.n_initial)
        return plan.info_numbers(self.config, self.backend, backend.precision(), self.n_initial, None,
                                 self.wall_geometry, self._reach, openings)



def _padded(a: np.ndarray, capacity: int) -> np.ndarray:
    """a (N, ...) padded with zeros to `capacity` rows (a field holds capacity entries)."""
    if len(a) == capacity:
        return a
    out = np.zeros((capacity,) + a.shape[1:], a.dtype)
    out[: len(a)] = a
    return out


def _edited_case(case_file: Path, case_toml: str) -> str | None:
    """A warning when a run directory's case.toml is not the case of its checkpoint (`case_toml`)."""
    try:
        raw = tomllib.loads(case_file.read_text())
    except (OSError, ValueError):  # missing or not TOML: nothing to compare
        return None
    key = first_difference(raw, tomllib.loads(case_toml))
    if key is None:
        return None
    return (f"{case_file}: {key} differs from the case in the checkpoint, which is the one resumed (change what "
            f"Simulation.set allows with --set)")


def _runtime_key_list() -> str:
    return ", ".join(sorted(f"{s}.{k}" for s, k in RUNTIME_KEYS))
