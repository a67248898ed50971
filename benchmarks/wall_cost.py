"""Cost of the wall contact per step, against the fluid step, for cases with mesh walls.

    python benchmarks/wall_cost.py                  # the shipped mesh cases and a 3D tank with 3 mesh obstacles
    python benchmarks/wall_cost.py --steps 400

For each case: build (wall voxelisation and cache reading timed), warm up (kernel compile),
then time a number of steps, and the same number of launches of a kernel that does only
the wall part of a step (every element against every wall surface, WallInteraction.force_on),
alternately four times each, keeping the fastest of each.  The wall share is
t_walls / t_step (an upper bound: the wall kernel pays its own launch).  Prints numbers;
asserts nothing.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPEATS = 4


def obstacles_case():
    """The 3D dam break with three mesh obstacles (boundaries/obstacle.stl, turned and placed)."""
    from taichi_sph.config import load

    raw = copy.deepcopy(load(ROOT / "cases/dam_break_3d.toml").raw)
    for k, (x, angle) in enumerate(((0.6, 45.0), (0.9, 20.0), (1.2, 0.0))):
        raw["walls"].append({"name": f"obstacle{k}", "shape": "mesh", "file": str(ROOT / "boundaries/obstacle.stl"),
                             "scale": 1.5, "rotate": [0.0, 0.0, angle], "translate": [x, 0.3, 0.075]})
    return raw


def measure(name, build, steps):
    import taichi as ti

    t0 = time.perf_counter()
    sim = build()
    t_build = time.perf_counter() - t0
    walls, state = sim.walls.interaction, sim.state
    sink = ti.Vector.field(sim.dim, ti.f32, state.capacity)

    @ti.kernel
    def walls_only():
        # the wall part of a step: every element against every wall surface, as in the step
        for i in range(state.n_active[None]):
            sink[i] = walls.force_on(i).force

    for _ in range(20):  # compile and settle
        sim.step()
        walls_only()
    ti.sync()
    t_step, t_walls = [], []
    for _ in range(REPEATS):  # alternate, keep the fastest of each: the machine is shared
        t0 = time.perf_counter()
        for _ in range(steps):
            sim.step()
        ti.sync()
        t_step.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        for _ in range(steps):
            walls_only()
        ti.sync()
        t_walls.append(time.perf_counter() - t0)
    n = sim.n_particles
    share = min(t_walls) / min(t_step)
    print(f"{name:28s} {n:8d} {t_build:8.2f} {n * steps / min(t_step):12.3e} {1e6 * min(t_walls) / steps:12.1f} "
          f"{100 * share:8.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--arch", default="cpu")
    args = ap.parse_args()
    from taichi_sph import Simulation

    cases = {
        "rotating_paddle_2d": lambda: Simulation.from_file(ROOT / "cases/rotating_paddle_2d.toml", arch=args.arch),
        "funnel_3d": lambda: Simulation.from_file(ROOT / "cases/funnel_3d.toml", arch=args.arch),
        "dam_break_3d + 3 obstacles": lambda: Simulation.from_dict(obstacles_case(), base_dir=ROOT / "cases",
                                                                   arch=args.arch),
    }
    print(f"{'case':28s} {'elements':>8s} {'build_s':>8s} {'p-steps/s':>12s} {'walls us/step':>12s} {'wall %':>8s}")
    for name, build in cases.items():
        measure(name, build, args.steps)


if __name__ == "__main__":
    main()
