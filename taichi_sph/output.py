"""The files a run writes into its output directory (no printing here).

    DIR/case.toml                   the effective case (after --set overrides)
    DIR/frames/frame_NNNNNN.vtp     particles every output interval (VTK XML PolyData)
    DIR/particles.pvd               VTK collection of the frames with their times
    DIR/probes.csv                  time, probe columns          every history interval
    DIR/walls.csv                   time, per wall force [N], torque [N m], contact count, heat
                                    into the fluid [W], mean shear [Pa], u_tau [m/s], y+; per
                                    free body its centre of mass [m], velocity [m/s], angular
                                    velocity [rad/s], rotation (2D angle [deg], 3D quaternion)
                                    and, when constrained, the reactions [N, N m]
    DIR/walls/<wall>_NNNNNN.vtp     with [output] wall_loads: per-face loads every frame
    DIR/walls.pvd                   VTK collection of those
    DIR/geometry/<wall>.vtp         each wall's surface in its own frame (pose at t = 0 not applied)
    DIR/geometry/walls.json         the walls: name, file, fluid side, closed container or not, moving
    DIR/wall_poses.csv              per frame: frame, time, per wall rotation (3x3) and translation
    DIR/boundaries.csv              with inlets or outlets: time, per open boundary mass flow
                                    [kg/s], volume flow [m3/s], elements through it, enthalpy
                                    flow and conduction across it [W] (thermal model)
                                    every history interval
    DIR/geometry/open_<name>.vtp    each inlet's and outlet's edge; geometry/open_boundaries.json
    DIR/summary.json                how the run went: "running" while it runs (a killed run
                                    leaves it so), then why it stopped (also on failure)
    DIR/checkpoints/                the run's checkpoints (taichi_sph.checkpoint; the runner's)

Units are SI throughout; in 2D forces are per metre of depth [N/m] and masses [kg/m].

Every file is complete or absent after a kill at any instant: the ``.vtp``, ``.pvd`` and
``.json`` files are written to a temporary name and renamed, the CSV rows are whole lines
written unbuffered (:mod:`taichi_sph.csvlog`; a torn last line, which only a failed write or
a crash of the machine leaves, is dropped on resume).  A file that cannot be written (disk full,
no permission) raises :class:`taichi_sph.errors.OutputError` naming it, with what was
written before intact.
This module imports neither Taichi nor VTK, so it is cheap to import; the ``.vtp``
files come from the small writer :func:`write_vtp`.
"""

from __future__ import annotations

import base64
import json
import os
from pathlib import Path

import numpy as np

from .colours import pad3
from .config import absolute_paths, to_toml
from .csvlog import CsvLog
from .errors import OutputError
from .fields import frame_arrays

FRAME_PATTERN = "frame_{:06d}.vtp"
_TEMPORARIES = ["*.tmp", "frames/*.tmp", "walls/*.tmp", "geometry/*.tmp"]  # left by a write a kill interrupted
WALL_LAW_COLUMNS = ("heat", "shear", "u_tau", "y_plus")  # walls.csv, per wall, after the contacts
_VTK_TYPES = {np.dtype("<f4"): "Float32", np.dtype("<f8"): "Float64",
              np.dtype("<i4"): "Int32", np.dtype("<i8"): "Int64"}


def fmt(x) -> str:
    """A number for the CSV files: 9 significant digits, NaN as ``nan``."""
    return "%.9g" % x


def atomic_write(path: Path, data: bytes) -> None:
    """Write `data` to a temporary file beside `path`, then rename it over `path` (a kill
    leaves the old file or the new one, never part of one).  OutputError naming `path` when
    it cannot be written; no temporary file is left then."""
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None


def _data_array(name: str, a: np.ndarray) -> str:
    """One inline binary DataArray: base64 of a UInt32 byte count followed by the data."""
    a = np.ascontiguousarray(a, a.dtype.newbyteorder("<"))
    raw = a.tobytes()
    if len(raw) >= 2 ** 32:
        raise ValueError(f"array '{name}' is {len(raw)} bytes, over the 4 GiB a UInt32 header can describe")
    comps = 1 if a.ndim == 1 else a.shape[1]
    payload = base64.b64encode(np.uint32(len(raw)).tobytes() + raw).decode("ascii")
    return (f'<DataArray type="{_VTK_TYPES[a.dtype]}" Name="{name}" NumberOfComponents="{comps}" '
            f'format="binary">{payload}</DataArray>')


def _write_polydata(path, points: np.ndarray, counts: dict, cells: str, data: str) -> None:
    """One-piece VTK XML PolyData: padded points, the cell blocks (`cells`, already XML),
    their counts {"Verts"|"Lines"|"Polys": n} and the data block; written atomically."""
    n = {k: counts.get(k, 0) for k in ("Verts", "Lines", "Polys")}
    xml = (
        '<?xml version="1.0"?>\n'
        '<VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt32">\n'
        '<PolyData>\n'
        f'<Piece NumberOfPoints="{len(points)}" NumberOfVerts="{n["Verts"]}" NumberOfLines="{n["Lines"]}" '
        f'NumberOfStrips="0" NumberOfPolys="{n["Polys"]}">\n'
        f'<Points>{_data_array("Points", points)}</Points>\n{cells}\n{data}\n'
        '</Piece>\n</PolyData>\n</VTKFile>\n'
    )
    atomic_write(Path(path), xml.encode("ascii"))


def _cell_block(tag: str, connectivity: np.ndarray, offsets: np.ndarray, n_points: int) -> str:
    index = np.int32 if n_points * 3 < 2 ** 31 else np.int64
    return (f"<{tag}>{_data_array('connectivity', connectivity.astype(index))}"
            f"{_data_array('offsets', offsets.astype(index))}</{tag}>")


def write_vtp(path, points: np.ndarray, point_data: dict) -> None:
    """Write points with one vertex cell each as VTK XML PolyData (base64 binary).

    points: (N, 2) or (N, 3) [m], float32 or float64; 2D points get z = 0.
    point_data: {name: (N,) or (N, 2|3) array}; 2-component vectors get a zero z.
    Each array keeps its float precision. Written atomically (tmp file, then rename).
    """
    points = pad3(points)
    n = len(points)
    arrays = "".join(_data_array(name, pad3(a)) for name, a in point_data.items())
    verts = _cell_block("Verts", np.arange(n), np.arange(1, n + 1), n)
    _write_polydata(path, points, {"Verts": n}, verts, f"<PointData>{arrays}</PointData>")


def frame_bytes(n: int, real_bytes: int, extra_float64: int = 0, extra_int32: int = 1) -> int:
    """Size of a frame of :func:`write_vtp` [bytes] for n elements (host only, for the
    estimate of ``taichi-sph info``): points, velocity, pressure, density in the real type,
    `extra_float64` more float64 scalars (temperature, y_plus), `extra_int32` int32 arrays
    (id, and zone with open boundaries), vertex cells; base64."""

    def array(raw: int) -> int:
        return 4 * ((4 + raw + 2) // 3) + 80  # base64 of the UInt32 count and the data, the tag
    reals = [3 * real_bytes, 3 * real_bytes, real_bytes, real_bytes]
    return (sum(array(n * b) for b in reals) + extra_float64 * array(8 * n) + (2 + extra_int32) * array(4 * n)
            + 300)  # the XML around them


def write_surface_vtp(path, points: np.ndarray, cells: np.ndarray, cell_data: dict) -> None:
    """Write a surface as VTK XML PolyData: triangles (cells (F, 3)) or line segments
    (cells (F, 2), a 2D outline), with per-cell arrays {name: (F,) or (F, 2|3)}."""
    points = pad3(points, float)
    cells = np.asarray(cells)
    m, k = cells.shape
    tag = "Polys" if k == 3 else "Lines"
    block = _cell_block(tag, cells.ravel(), k * np.arange(1, m + 1), len(points))
    arrays = "".join(_data_array(name, pad3(a)) for name, a in cell_data.items())
    _write_polydata(path, points, {tag: m}, block, f"<CellData>{arrays}</CellData>")


def write_pvd(path, entries: list) -> None:
    """Write a VTK collection of (time [s], file relative to the pvd[, part]) entries, atomically."""
    rows = "".join(f'    <DataSet timestep="{e[0]!r}" group="" part="{e[2] if len(e) > 2 else 0}" file="{e[1]}"/>\n'
                   for e in entries)
    xml = ('<?xml version="1.0"?>\n'
           '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
           f'  <Collection>\n{rows}  </Collection>\n</VTKFile>\n')
    atomic_write(Path(path), xml.encode("ascii"))


BOUNDARY_QUANTITIES = ("mass_flow", "volume_flow", "elements")  # per open boundary in boundaries.csv


def _mass_balance(sim) -> dict:
    """summary.json's open-boundary keys [kg] (2D: per m depth): the mass in and out since
    t = 0, the fluid's mass change, the mass lost elsewhere, and the balance error
    (change - (in - out - lost)) over the mass that passed."""
    m_in, m_out = sim.balance.mass_in_out()
    change = sim.fluid_mass() - sim.mass * int(np.sum(sim._initial.zone < 0))
    lost = sim.mass * sim.n_lost
    passed = m_in + m_out
    return {"mass_in_kg": m_in, "mass_out_kg": m_out, "fluid_mass_change_kg": change, "mass_lost_kg": lost,
            "mass_balance_error": (change - (m_in - m_out - lost)) / passed if passed > 0 else 0.0}


class RunRecorder:
    """Writes one run's files into `out_dir` for the simulation `sim`.

    Creating it makes the directory, writes ``case.toml`` and the CSV headers, and removes
    the frames and ``particles.pvd`` of an earlier run in the same directory.  With
    `resume`, the bookkeeping of a checkpoint (:meth:`state`), it continues the files of
    that run instead: frames and wall-load files after the checkpoint are removed, each CSV
    keeps the rows the checkpoint counted, the ``.pvd`` files list what is left; the notes
    on the way (rows lost to a machine crash) are in :attr:`warnings`.  Use as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, out_dir, sim, resume: dict | None = None):
        self.out_dir = Path(out_dir)
        self.warnings: list[str] = []
        try:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{self.out_dir}: cannot create the output directory: {exc.strerror or exc}") from None
        self.frames_on = bool(sim.config.output.frames)
        self.loads_on = bool(sim.config.output.wall_loads) and len(sim.config.walls) > 0
        self.frames: list[tuple[float, str]] = []  # (time [s], path relative to out_dir)
        self.load_frames: list[tuple[float, str, int]] = []
        if resume is None:
            self._remove(["frames/frame_*.vtp", "particles.pvd", "walls/*.vtp", "walls.pvd", "geometry/*.vtp",
                          "geometry/walls.json", "geometry/open_boundaries.json", "wall_poses.csv",
                          "boundaries.csv", *_TEMPORARIES])
        else:
            self.frames = [(float(t), str(rel)) for t, rel in resume["frames"]]
            self.load_frames = [(float(t), str(rel), int(part)) for t, rel, part in resume["load_frames"]]
            self._remove_after_checkpoint()
        rows = (resume or {}).get("rows", {})
        for folder, on in (("frames", self.frames_on), ("walls", self.loads_on)):
            if on:
                try:
                    (self.out_dir / folder).mkdir(exist_ok=True)
                except OSError as exc:
                    raise OutputError(f"{self.out_dir / folder}: cannot create: {exc.strerror or exc}") from None
        atomic_write(self.out_dir / "case.toml", to_toml(absolute_paths(sim.config)).encode())
        self._poses = None
        if sim.config.walls:
            self.write_geometry(sim, rows.get("wall_poses.csv") if resume is not None else None)
        else:
            self.write_open_boundaries(sim)

        self.probe_columns = sim.probe_columns()
        self.walls = [w.name for w in sim.config.walls]
        axes = "xyz"[: sim.dim]
        self._bodies = sim.bodies
        wall_columns = [c for w in self.walls
                        for c in [f"{w}.f{a}" for a in axes] + [f"{w}.t{a}" for a in "xyz"] + [f"{w}.contacts"]
                        + [f"{w}.{q}" for q in WALL_LAW_COLUMNS]
                        + [f"{w}.{q}" for q in (self._bodies.columns(w) if self._bodies else [])]]
        self._probes = self._log("probes.csv", ["time"] + self.probe_columns, rows, resume is not None)
        self._walls = self._log("walls.csv", ["time"] + wall_columns, rows, resume is not None)
        self._boundaries = None
        if sim.patches:
            quantities = BOUNDARY_QUANTITIES + (("enthalpy_flow", "conduction") if sim.thermal else ())
            columns = ["time"] + [f"{p.name}.{q}" for p in sim.patches for q in quantities]
            self._boundaries = self._log("boundaries.csv", columns, rows, resume is not None)
            self._last_totals = (resume or {}).get("boundary_totals")  # [time, {name: totals}] of the last row
        if resume is not None:
            if self.frames_on:
                write_pvd(self.out_dir / "particles.pvd", self.frames)
            if self.loads_on:
                write_pvd(self.out_dir / "walls.pvd", self.load_frames)

    def _log(self, name: str, columns: list[str], rows: dict, resume: bool) -> CsvLog:
        if not resume:
            return CsvLog.create(self.out_dir / name, columns)
        log, notes = CsvLog.resume(self.out_dir / name, columns, int(rows.get(name, 0)))
        self.warnings += notes
        return log

    def _remove(self, patterns: list[str]) -> None:
        for pattern in patterns:
            for old in self.out_dir.glob(pattern):
                old.unlink()

    def _remove_after_checkpoint(self) -> None:
        """The files of the lost future: frames and wall-load files the checkpoint does not
        list, and the temporaries of writes a kill interrupted."""
        kept = {rel for _, rel in self.frames} | {rel for _, rel, _ in self.load_frames}
        for pattern in ("frames/frame_*.vtp", "walls/*.vtp"):
            for f in self.out_dir.glob(pattern):
                if f.relative_to(self.out_dir).as_posix() not in kept:
                    f.unlink()
        self._remove(_TEMPORARIES)

    def state(self) -> dict:
        """The bookkeeping a checkpoint keeps to resume these files: the frames and wall-load
        files (time [s], path[, part]) and the rows of each CSV file."""
        rows = {"probes.csv": self._probes.rows, "walls.csv": self._walls.rows}
        if self._poses is not None:
            rows["wall_poses.csv"] = self._poses.rows
        out = {"frames": [list(e) for e in self.frames], "load_frames": [list(e) for e in self.load_frames],
               "rows": rows}
        if self._boundaries is not None:
            rows["boundaries.csv"] = self._boundaries.rows
            out["boundary_totals"] = self._last_totals
        return out

    def sync(self) -> None:
        """Force the CSV rows to the disk (before a checkpoint counts them)."""
        for log in (self._probes, self._walls, self._poses, self._boundaries):
            if log is not None:
                log.sync()

    def write_geometry(self, sim, pose_rows: int | None = None) -> None:
        """``geometry/<wall>.vtp`` and ``geometry/walls.json`` (for renderers), and the header of
        ``wall_poses.csv``, whose rows say where each wall is in each frame (pose_rows: resume
        that file after its first `pose_rows` rows)."""
        geo = self.out_dir / "geometry"
        try:
            geo.mkdir(exist_ok=True)
        except OSError as exc:
            raise OutputError(f"{geo}: cannot create: {exc.strerror or exc}") from None
        entries = []
        for w, wg, (points, cells) in zip(sim.config.walls, sim.wall_geometry, sim.wall_outlines().values()):
            rel = f"geometry/{w.name}.vtp"
            write_surface_vtp(self.out_dir / rel, points, cells, {})
            entries.append({"name": w.name, "file": rel, "shape": w.shape, "fluid_side": wg.side,
                            "closed_container": wg.side == "inside", "moving": w.motion is not None})
        atomic_write(geo / "walls.json", (json.dumps({"dimension": sim.dim, "walls": entries}, indent=2) + "\n").encode())
        self.write_open_boundaries(sim)
        cols = ["frame", "time"] + [f"{w.name}.{c}" for w in sim.config.walls
                                    for c in [f"r{i}{j}" for i in range(3) for j in range(3)] + ["x", "y", "z"]]
        if pose_rows is None:
            self._poses = CsvLog.create(self.out_dir / "wall_poses.csv", cols)
        else:
            self._poses, notes = CsvLog.resume(self.out_dir / "wall_poses.csv", cols, pose_rows)
            self.warnings += notes

    def write_open_boundaries(self, sim) -> None:
        """``geometry/open_<name>.vtp`` (each patch's edge, line segments) and
        ``geometry/open_boundaries.json`` ({"boundaries": [{"name", "kind", "file"}]}) for renderers."""
        if not sim.patches:
            return
        from .openings.patches import INLET, outline

        geo = self.out_dir / "geometry"
        geo.mkdir(exist_ok=True)
        entries = []
        for p in sim.patches:
            rel = f"geometry/open_{p.name}.vtp"
            pts, segs = outline(p)
            write_surface_vtp(self.out_dir / rel, pts, segs, {})
            entries.append({"name": p.name, "kind": "inlet" if p.kind == INLET else "outlet", "file": rel})
        atomic_write(geo / "open_boundaries.json", (json.dumps({"boundaries": entries}, indent=2) + "\n").encode())

    def _write_pose_row(self, sim, frame: int) -> None:
        rot, trans, _, _, _ = sim.wall_poses(sim.time)
        row = [str(frame), fmt(sim.time)]
        for k in range(len(sim.config.walls)):
            r3 = np.eye(3)
            r3[: sim.dim, : sim.dim] = rot[k]
            t3 = np.zeros(3)
            t3[: sim.dim] = trans[k]
            row += [fmt(x) for x in r3.ravel()] + [fmt(x) for x in t3]
        self._poses.write_row(row)

    def write_frame(self, sim, extra: dict | None = None) -> None:
        """Write the particles of `sim` now, and rewrite ``particles.pvd``.

        extra: more point arrays {name: (N,) or (N, D) array}, e.g. temperature.
        Does nothing when the case has ``[output] frames = false``.
        """
        if self.loads_on:
            self.write_wall_loads(sim)
        if not self.frames_on:
            return
        rel = f"frames/{FRAME_PATTERN.format(len(self.frames))}"
        data = frame_arrays(sim)  # velocity, pressure, density (+ temperature, y_plus): taichi_sph.fields
        data["id"] = sim.ids()  # follows an element through the reordering (ParaView: select by id)
        if sim.patches:
            data["zone"] = sim.zones()  # -1 fluid, else the open boundary whose buffer holds it
        data.update(extra or {})
        write_vtp(self.out_dir / rel, sim.positions(), data)
        if self._poses is not None:
            self._write_pose_row(sim, len(self.frames))
        self.frames.append((float(sim.time), rel))
        write_pvd(self.out_dir / "particles.pvd", self.frames)

    def write_wall_loads(self, sim) -> None:
        """Each wall's surface with the loads of the last step per face, and ``walls.pvd``."""
        index = len({t for t, _, _ in self.load_frames})
        for part, (name, surf) in enumerate(sim.wall_load_maps().items()):
            rel = f"walls/{name}_{index:06d}.vtp"
            write_surface_vtp(self.out_dir / rel, surf["points"], surf["cells"],
                              {k: v for k, v in surf.items() if k not in ("points", "cells")})
            self.load_frames.append((float(sim.time), rel, part))
        write_pvd(self.out_dir / "walls.pvd", self.load_frames)

    def write_history(self, sim) -> None:
        """Append one row to ``probes.csv`` and ``walls.csv`` at the current time."""
        t = fmt(sim.time)
        values = sim.probe_values()
        self._probes.write_row([t] + [fmt(values[c]) for c in self.probe_columns])
        forces, torques, contacts = sim.wall_forces(), sim.wall_torques(), sim.wall_contacts()
        heat, shear = sim.wall_heat(), sim.wall_shear()
        row = [t]
        for w in self.walls:
            row += [fmt(f) for f in forces[w]] + [fmt(x) for x in torques[w]] + [str(contacts[w])]
            row += [fmt(heat[w]), fmt(shear[w]["shear"]), fmt(shear[w]["u_tau"]), fmt(shear[w]["y_plus"])]
            if self._bodies and w in self._bodies.by_name:
                row += [fmt(x) for x in self._bodies.values(w)]
        self._walls.write_row(row)
        if self._boundaries is not None:
            self._write_boundaries(sim, t)

    def _write_boundaries(self, sim, t: str) -> None:
        """One row of ``boundaries.csv``: per open boundary the flows since the last row (the
        first row: zero) and the elements through it since t = 0."""
        totals = sim.boundary_totals()
        conduction = sim.boundary_conduction()
        last = self._last_totals
        dt = sim.time - last[0] if last is not None else 0.0
        row = [t]
        for p in sim.patches:
            now = totals[p.name]
            before = last[1][p.name] if last is not None else now
            rate = (lambda q: (now[q] - before[q]) / dt) if dt > 0 else (lambda q: 0.0)
            row += [fmt(rate("mass")), fmt(rate("volume")), str(now["elements"])]
            if sim.thermal:
                row += [fmt(rate("enthalpy")), fmt(conduction[p.name])]
        self._boundaries.write_row(row)
        self._last_totals = [float(sim.time), totals]

    def write_summary(self, sim, stopped: str, message: str, wall_clock_s: float,
                      particle_steps_per_second: float | None, extra: dict | None = None) -> dict:
        """Write ``summary.json`` (atomically) and return its contents.

        stopped: "running" (while it runs: a run killed outright leaves it so), "end_time",
        "interrupted" (SIGINT, Ctrl-C), "terminated" (SIGTERM), "nan", "all_particles_lost", "body_left_domain"
        or "error"; extra: more keys (the last checkpoint).
        wall_clock_s: run time [s] including the first step (kernel compilation);
        particle_steps_per_second: measured after the first step (None if undefined).
        """
        from . import backend

        initial_mass = sim.mass * sim.n_initial
        summary = {
            "case": sim.config.case.name,
            "dimension": sim.dim,
            "particles": sim.n_initial,
            "particles_final": sim.n_particles,
            "steps": sim.steps,
            "simulated_time_s": float(sim.time),
            "wall_clock_s": wall_clock_s,
            "particle_steps_per_second": particle_steps_per_second,
            "particles_lost": sim.n_lost,
            "mass_change": (sim.total_mass() - initial_mass) / initial_mass,
            "max_mach": sim.max_mach(),
            "stopped": stopped,
            "message": message,
            "frames": len(self.frames),
            **(_mass_balance(sim) if sim.patches else {}),
            "backend": sim.backend,
            "precision": backend.precision(),
            **(extra or {}),
        }
        atomic_write(self.out_dir / "summary.json", (json.dumps(summary, indent=2) + "\n").encode())
        return summary

    def close(self) -> None:
        for log in (getattr(self, "_probes", None), getattr(self, "_walls", None), self._poses,
                    getattr(self, "_boundaries", None)):
            if log is not None:
                log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
