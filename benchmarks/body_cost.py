"""The cost of a free body: a case with its free bodies, against the same case with them
fixed where they start (no motion), particle-steps per second, compile excluded.

    python benchmarks/body_cost.py                          # cases/box_drop_3d.toml, 300 steps
    python benchmarks/body_cost.py cases/floating_box_2d.toml --steps 1000

Both builds step the same number of steps from t = 0 in one process, one after the other
(then the first again, so that a drift of the machine's speed shows); the host's share of
a step (the bodies' predict and correct: contact sampling, loads read back, kicks) is timed
on its own.  Asserts nothing: numbers for the closing notes, not a test.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _build(case: Path, free: bool, arch: str):
    from taichi_sph import Simulation
    from taichi_sph.config import load

    cfg = load(case, ["output.frames=false"])
    raw = copy.deepcopy(cfg.raw)
    if not free:
        for w in raw.get("walls", []):
            if isinstance(w.get("motion"), dict) and w["motion"].get("type") == "free":
                del w["motion"]
    return Simulation.from_dict(raw, base_dir=case.parent, arch=arch)


def measure(sim, steps: int) -> dict:
    import taichi as ti

    sim.reset()
    sim.step()  # compiles every kernel of a step
    ti.sync()
    host = [0.0]
    bodies = sim.bodies
    if bodies:  # time the host's part of the step on its own
        predict, correct = bodies.predict, bodies.correct

        def timed(fn):
            def wrapper(*args):
                t = time.perf_counter()
                fn(*args)
                host[0] += time.perf_counter() - t
            return wrapper
        bodies.predict, bodies.correct = timed(predict), timed(correct)
    t0 = time.perf_counter()
    particle_steps = 0
    for _ in range(steps):
        sim.step()
        particle_steps += sim.n_particles
    ti.sync()
    wall = time.perf_counter() - t0
    if bodies:
        bodies.predict, bodies.correct = predict, correct
    return {"particles": sim.n_particles, "steps": steps, "wall_s": wall,
            "particle_steps_per_s": particle_steps / wall, "host_share": host[0] / wall}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", nargs="?", default=str(ROOT / "cases" / "box_drop_3d.toml"))
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--arch", default="cpu")
    args = ap.parse_args()
    case = Path(args.case).resolve()
    free, fixed = _build(case, True, args.arch), _build(case, False, args.arch)
    rows = [("free", measure(free, args.steps)), ("fixed", measure(fixed, args.steps)),
            ("free again", measure(free, args.steps))]
    print(f"{case.name}: {rows[0][1]['particles']} elements, {args.steps} steps each, {args.arch}")
    for name, r in rows:
        print(f"  {name:11s} {r['particle_steps_per_s']:.3g} particle-steps/s ({r['wall_s']:.2f} s), "
              f"host share of the bodies {100 * r['host_share']:.1f} %")
    free_rate = 0.5 * (rows[0][1]["particle_steps_per_s"] + rows[2][1]["particle_steps_per_s"])
    print(f"  free body: {100 * (rows[1][1]['particle_steps_per_s'] / free_rate - 1):+.1f} % time per step "
          f"against the body fixed")


if __name__ == "__main__":
    main()
