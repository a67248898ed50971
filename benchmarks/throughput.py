"""Throughput of the shipped dam breaks: particle-steps per second, compile excluded.

    python benchmarks/throughput.py                 # 2D and 3D, two resolutions each
    python benchmarks/throughput.py --dim 2 --steps 200 --profile
    python benchmarks/throughput.py --set method.time_integrator=verlet   # one neighbour loop per step

Prints particle count, steps, particle-steps/s, bytes per particle and the process's
peak memory.  Asserts nothing: numbers for the closing notes, not a test.
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# (case file, element sizes [m]); the dam breaks' columns: 2D 1 m x 2 m, 3D see the case
RESOLUTIONS = {
    2: ("cases/dam_break_2d.toml", (0.01, 0.0063)),
    3: ("cases/dam_break_3d.toml", (0.02, 0.011)),
}


def measure(case: Path, s0: float, steps: int, arch: str, profile: bool, sets=()) -> dict:
    import taichi as ti

    from taichi_sph import Simulation

    sim = Simulation.from_file(case, overrides=[f"method.element_size={s0}", "output.frames=false", *sets],
                               arch=arch)
    sim.step()  # compiles every kernel of a step
    ti.sync()
    if profile:
        ti.profiler.clear_kernel_profiler_info()
    t0 = time.perf_counter()
    n_steps = 0
    particle_steps = 0
    while n_steps < steps:
        sim.step()
        n_steps += 1
        particle_steps += sim.n_particles
    ti.sync()
    wall = time.perf_counter() - t0
    if profile:
        ti.profiler.print_kernel_profiler_info("count")
    info = sim.info()
    return {
        "particles": sim.n_particles,
        "steps": n_steps,
        "wall_s": wall,
        "particle_steps_per_s": particle_steps / wall,
        "bytes_per_particle": info["memory_bytes"]["per_particle"],
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), action="append")
    ap.add_argument("--element-size", type=float, action="append", help="override the resolutions [m]")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--profile", action="store_true", help="Taichi kernel profiler (slows the run)")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="a case setting for every run, e.g. method.time_integrator=verlet (repeatable)")
    args = ap.parse_args()
    if args.profile:
        from taichi_sph import backend

        backend.init(args.arch, kernel_profiler=True)  # the simulations reuse this initialisation
    print(f"{'case':<22}{'s0 [m]':>9}{'particles':>11}{'steps':>7}{'p-steps/s':>12}{'B/particle':>11}{'peak MiB':>10}")
    for dim in args.dim or (2, 3):
        case, sizes = RESOLUTIONS[dim]
        for s0 in args.element_size or sizes:
            r = measure(ROOT / case, s0, args.steps, args.arch, args.profile, args.set)
            print(f"{Path(case).stem:<22}{s0:>9.4g}{r['particles']:>11d}{r['steps']:>7d}"
                  f"{r['particle_steps_per_s']:>12.3g}{r['bytes_per_particle']:>11d}{r['peak_rss_mib']:>10.0f}",
                  flush=True)


if __name__ == "__main__":
    main()
