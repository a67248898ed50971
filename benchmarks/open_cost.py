"""The cost of the open boundaries: particle-steps per second of a case with inlets and
outlets, the share of a step that their end-of-step pass takes, and the same case closed
(inlets and outlets removed), compile excluded.

    python benchmarks/open_cost.py                                  # the three cases of DEFAULTS
    python benchmarks/open_cost.py cases/jet_cooling_3d.toml --warm 0.3 --steps 1000

Per case: the open build runs to `--warm` seconds (so that a jet has reached its plate and
its drain), then steps `--steps` steps (particle-steps counted with the buffers, which are
in every neighbour sum), and again after the closed build (the mean of the two is compared);
the host's share is the time outside the step kernel. The pass itself (crossings, seeding, removal, the buffers' driving
and extrapolation: OpenBoundaries.update_loops) is then timed on its own, in a kernel of
its own on the same state, `--steps` times. The closed build (the same case without
[[inlets]] and [[outlets]]) steps `--steps` steps from t = 0: comparable where its fluid
fills the same space (a channel), not for a jet, whose fluid comes through the inlet (then
only the pass's share is the figure). Asserts nothing: numbers for the closing notes.
"""

from __future__ import annotations

import argparse
import copy
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULTS = [("cases/jet_cooling_3d.toml", 0.3), ("cases/channel_cylinder_2d.toml", 2.0),
            ("cases/thermal_entry_2d.toml", 2.0)]


def _build(case: Path, is_open: bool, arch: str, overrides=()):
    from taichi_sph import Simulation
    from taichi_sph.config import load

    raw = copy.deepcopy(load(case, ["output.frames=false", *overrides]).raw)
    if not is_open:
        raw.pop("inlets", None)
        raw.pop("outlets", None)
        raw.get("domain", {}).pop("capacity", None)
    return Simulation.from_dict(raw, base_dir=case.parent, arch=arch)


def _steps(sim, steps: int) -> dict:
    import taichi as ti

    sim.step()  # compiles (or warms) every kernel of a step
    ti.sync()
    kernel_step, kernel = sim._kernel_step, [0.0]

    def timed(dt):  # the step kernel and its answer; the rest of sim.step is the host's
        t = time.perf_counter()
        out = kernel_step(dt)
        kernel[0] += time.perf_counter() - t
        return out
    sim._kernel_step = timed
    t0 = time.perf_counter()
    particle_steps = 0
    for _ in range(steps):
        sim.step()
        particle_steps += sim.n_particles
    ti.sync()
    wall = time.perf_counter() - t0
    sim._kernel_step = kernel_step
    return {"particles": sim.n_particles, "wall_s": wall, "per_step_s": wall / steps,
            "particle_steps_per_s": particle_steps / wall, "host_share": 1.0 - kernel[0] / wall}


def _pass_alone(sim, steps: int) -> float:
    """Seconds per call of the open boundaries' pass on the current state (run last: a repeated
    pass counts removed elements again)."""
    import taichi as ti

    openings = sim.openings

    @ti.kernel
    def one_pass():
        openings.update_loops()

    one_pass()
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(steps):
        one_pass()
    ti.sync()
    return (time.perf_counter() - t0) / steps


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", nargs="?", help="a case with inlets or outlets (default: the three of DEFAULTS)")
    ap.add_argument("--warm", type=float, default=None, help="simulated seconds before the timing [s]")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--arch", default="cpu")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a case value in both builds (repeatable)")
    args = ap.parse_args()
    cases = [(args.case, args.warm if args.warm is not None else 0.0)] if args.case else DEFAULTS
    for name, warm in cases:
        case = (ROOT / name).resolve() if not Path(name).is_absolute() else Path(name)
        sim = _build(case, True, args.arch, args.set)
        sim.run(until=warm)
        buffers = int((sim.zones() >= 0).sum())
        opened = _steps(sim, args.steps)
        closed = _steps(_build(case, False, args.arch, args.set), args.steps)
        again = _steps(sim, args.steps)  # the open build again: the machine's drift shows
        alone = _pass_alone(sim, args.steps)
        print(f"{case.name} ({args.arch}), {args.steps} steps each:")
        for label, r in (("open", opened), ("open again", again)):
            print(f"  {label}, after {warm:g} s: {r['particles']} elements of which {buffers} in buffers, "
                  f"{r['particle_steps_per_s']:.3g} particle-steps/s, {1e3 * r['per_step_s']:.3f} ms per step, "
                  f"host {100 * r['host_share']:.1f} %")
        rate = 0.5 * (opened["particle_steps_per_s"] + again["particle_steps_per_s"])
        per_step = 0.5 * (opened["per_step_s"] + again["per_step_s"])
        print(f"  the pass alone: {1e3 * alone:.3f} ms per step = {100 * alone / per_step:.1f} % of a step; "
              f"the buffers are {100 * buffers / opened['particles']:.1f} % of the elements")
        print(f"  closed, from t = 0: {closed['particles']} elements, {closed['particle_steps_per_s']:.3g} "
              f"particle-steps/s, {1e3 * closed['per_step_s']:.3f} ms per step, host {100 * closed['host_share']:.1f} %; "
              f"open (the mean of both) against closed: {100 * (closed['particle_steps_per_s'] / rate - 1):+.1f} % "
              f"time per particle-step")


if __name__ == "__main__":
    main()
