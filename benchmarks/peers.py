"""Peer benchmark: taichi-sph against PySPH 1.0b2 on SPHERIC Test 2, compile time excluded.

    python benchmarks/peers.py --install                          # PySPH in a temporary venv
    python benchmarks/peers.py --install --pysph-venv ~/pysph     # kept there, reused next time
    python benchmarks/peers.py --pysph-venv ~/pysph --override method.particle_shifting=0 \\
        --override method.wall_pressure_correction=false          # taichi-sph's plain model

Both codes start the Kleefsman et al. (2005) column (3D dam break onto a box) from rest and
run --end-time simulated seconds at element size --element-size on --threads CPU threads:

- taichi-sph: cases/spheric2_3d.toml as shipped (c = 33 m/s) but for the element size, no
  frames, and the --override KEY=VALUE options; in this process, f32.  One step compiles
  every kernel, reset() goes back to t = 0 (recompiling nothing), then run(end_time) is timed.
- PySPH: its example pysph.examples.dam_break_3d (WCSPH; the example fixes c0 =
  10 sqrt(2 g 0.55) = 32.85 m/s, h = 1.3 dx, Wendland quintic, EPEC, adaptive step with 50
  damped steps, one layer of boundary particles) with --dx, --tf, --openmp, --disable-output,
  in a subprocess of the venv's python with OMP_NUM_THREADS; f64.  setup() parses, builds the
  particles and compiles (Cython, cached in ~/.pysph), then solve() is timed.

Prints, for each, fluid particles, steps, simulated and wall time, fluid particle-steps per
second, simulated seconds per wall second and CPU time per wall time of the timed part
(about --threads on an idle machine), and the two ratios taichi-sph/PySPH.  The
install pins versions that build and run PySPH 1.0b2 on Python 3.11.  Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases/spheric2_3d.toml"
PYSPH = "pysph==1.0b2"
# what PySPH 1.0b2 builds against and runs with on Python 3.11 (its build runs without isolation)
PINS = ["numpy==2.4.6", "Cython==3.3.2", "compyle==0.9.1", "cyarray==1.2", "mako==1.4.3", "MarkupSafe==3.0.4",
        "Beaker==1.14.1", "pytools==2026.1.1", "platformdirs==4.15.1", "siphash24==1.9",
        "typing-extensions==4.16.0", "setuptools==84.2.1", "wheel==0.48.0"]
MARK = "PEERS-RESULT "

# run by the venv's python: argv[1:] are the example's options
DRIVER = """
import json, sys, time
from compyle.config import get_config
from pysph.examples.dam_break_3d import DamBreak3D
app = DamBreak3D(fname="dam_break_3d")
app.setup(sys.argv[1:])
solver = app.solver
t0, cpu0 = time.perf_counter(), time.process_time()
solver.solve(show_progress=False)
wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
counts = {pa.name: pa.get_number_of_particles() for pa in app.particles}
print(%r + json.dumps({"fluid": counts["fluid"], "others": sum(counts.values()) - counts["fluid"],
    "steps": solver.count, "time": solver.t, "wall_s": wall, "cpu_s": cpu, "c0": float(app.scheme.c0),
    "hdx": app.hdx, "kernel": type(solver.kernel).__name__, "integrator": type(solver.integrator).__name__,
    "openmp": get_config().use_openmp}))
""" % MARK


def pysph_python(venv: Path, install: bool, base_python: str) -> Path:
    """The venv's python with PySPH importable; installed there when asked."""
    py = venv / "bin" / "python"
    if py.exists() and subprocess.run([py, "-c", "import pysph"], capture_output=True).returncode == 0:
        return py
    if not install:
        sys.exit(f"no PySPH in {venv}: add --install to create a venv there and install {PYSPH} "
                 f"(a few minutes: PySPH builds from source)")
    t0 = time.perf_counter()
    subprocess.run([base_python, "-m", "venv", venv], check=True)
    pip = [py, "-m", "pip", "install", "-q"]
    subprocess.run([*pip, *PINS], check=True)
    subprocess.run([*pip, "--no-build-isolation", PYSPH], check=True)
    print(f"installed {PYSPH} in {venv} in {time.perf_counter() - t0:.0f} s", flush=True)
    return py


def run_pysph(py: Path, s0: float, end: float, threads: int, extra: list[str], work: Path) -> dict:
    args = ["--dx", str(s0), "--tf", str(end), "--openmp", "--disable-output", "-q", "-d", str(work / "out"),
            *extra]
    print("PySPH: dam_break_3d " + " ".join(args) + f"  (OMP_NUM_THREADS={threads})", flush=True)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    t0 = time.perf_counter()
    done = subprocess.run([py, "-c", DRIVER, *args], cwd=work, env=env, capture_output=True, text=True)
    lines = [ln for ln in done.stdout.splitlines() if ln.startswith(MARK)]
    if done.returncode or not lines:
        sys.exit(f"PySPH failed (exit {done.returncode}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
    r = json.loads(lines[-1][len(MARK):])
    print(f"  {r['fluid']} fluid + {r['others']} boundary/obstacle particles, c0 = {r['c0']:.4g} m/s, "
          f"h/dx = {r['hdx']}, {r['kernel']}, {r['integrator']}, OpenMP {r['openmp']}; "
          f"process {time.perf_counter() - t0:.0f} s", flush=True)
    r["particle_steps"] = r["fluid"] * r["steps"]  # the fluid array keeps its size
    return r


def run_taichi(s0: float, end: float, threads: int, overrides: list[str]) -> dict:
    os.environ["TAICHI_SPH_CPU_THREADS"] = str(threads)
    import taichi as ti

    from taichi_sph import Simulation

    sets = [f"method.element_size={s0}", "output.frames=false", f"case.end_time={end}", *overrides]
    t0 = time.perf_counter()
    sim = Simulation.from_file(CASE, overrides=sets, arch="cpu")
    sim.step()  # compiles every kernel of a step
    ti.sync()
    sim.reset()
    m, f = sim.config.method, sim.config.fluid
    print(f"taichi-sph: {CASE.relative_to(ROOT)} " + " ".join(f"--set {s}" for s in sets)
          + f"  ({threads} threads)", flush=True)
    print(f"  {sim.n_particles} fluid elements, c = {f.sound_speed} m/s, kernel {m.kernel} "
          f"R = {m.kernel_distance_factor} s0, C_t = {m.time_step_factor}, delta = {m.delta_sph}, "
          f"alpha = {m.artificial_viscosity}, wall_pressure_correction = {m.wall_pressure_correction}, "
          f"particle_shifting = {m.particle_shifting}; build and compile {time.perf_counter() - t0:.0f} s",
          flush=True)
    particle_steps = 0

    def count(s):
        nonlocal particle_steps
        particle_steps += s.n_particles

    t0, c0 = time.perf_counter(), time.process_time()
    sim.run(end, callback=count)
    ti.sync()
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return {"fluid": sim.n_initial, "steps": sim.steps, "time": sim.time, "wall_s": wall, "cpu_s": cpu,
            "particle_steps": particle_steps}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--install", action="store_true", help=f"create the venv and install {PYSPH} if needed")
    ap.add_argument("--pysph-venv", type=Path, help="venv with PySPH (default: a temporary one, with --install)")
    ap.add_argument("--base-python", default="python3", help="the python the venv is made from")
    ap.add_argument("--element-size", type=float, default=0.02, help="s0 = PySPH's dx [m]")
    ap.add_argument("--end-time", type=float, default=0.03, help="simulated time [s]")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--override", action="append", default=[], metavar="KEY=VALUE",
                    help="a taichi-sph case setting, e.g. method.particle_shifting=0 (repeatable)")
    ap.add_argument("--pysph-arg", action="append", default=[], metavar="ARG",
                    help="an extra option for PySPH's example, e.g. --pysph-arg=--cfl=0.25 (repeatable)")
    args = ap.parse_args()
    if args.pysph_venv is None and not args.install:
        sys.exit("PySPH is needed: run with --install (a temporary venv) or --pysph-venv DIR [--install]")
    with tempfile.TemporaryDirectory(prefix="peers-") as tmp:
        work = Path(tmp)
        py = pysph_python(args.pysph_venv or work / "venv", args.install, args.base_python)
        rows = {"PySPH 1.0b2": run_pysph(py, args.element_size, args.end_time, args.threads, args.pysph_arg, work)}
    rows["taichi-sph"] = run_taichi(args.element_size, args.end_time, args.threads, args.override)
    print(f"\n{'code':<13}{'fluid':>8}{'steps':>7}{'sim s':>8}{'wall s':>9}{'p-steps/s':>11}{'sim s/wall s':>14}"
          f"{'CPU/wall':>10}")
    for name, r in rows.items():
        r["rate"], r["speed"] = r["particle_steps"] / r["wall_s"], r["time"] / r["wall_s"]
        print(f"{name:<13}{r['fluid']:>8d}{r['steps']:>7d}{r['time']:>8.4g}{r['wall_s']:>9.1f}"
              f"{r['rate']:>11.3g}{r['speed']:>14.3g}{r['cpu_s'] / r['wall_s']:>10.2f}")
    ours, peer = rows["taichi-sph"], rows["PySPH 1.0b2"]
    print(f"taichi-sph/PySPH: particle-steps/s x {ours['rate'] / peer['rate']:.2f}, "
          f"simulated s per wall s x {ours['speed'] / peer['speed']:.2f}")


if __name__ == "__main__":
    main()
