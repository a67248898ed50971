"""Where a step goes: each phase of the step kernel run as a kernel of its own, synchronised
after each, on a dam break (compile excluded), then the fused step for comparison.

    python benchmarks/step_profile.py                                  # 2D, 50 086 elements
    python benchmarks/step_profile.py --dim 3 --steps 30 --set method.time_integrator=verlet

The phases' sum is a little above the fused step (a launch and a sync each).  Asserts
nothing: numbers for the README's performance section, not a test.
"""
# no `from __future__ import annotations`: Taichi reads the kernels' annotations

import argparse
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {2: ("cases/dam_break_2d.toml", 0.0063), 3: ("cases/dam_break_3d.toml", 0.011)}


def phases(sim):
    """[(name, kernel)] of one step of `sim` at its current time step."""
    import taichi as ti

    stp, st = sim.stepper, sim.state
    grid, scheme, dt = stp.grid, stp.scheme, sim.time_step

    @ti.kernel
    def update():
        if ti.static(stp.verlet):
            stp.verlet_update_loop(dt)
        else:
            stp.kick_drift_loop(dt)

    @ti.kernel
    def binning():
        grid.bin_loop(st.x, st.n_active)
        grid.scan_loop(st.n_active)
        st.permute_loops(grid.dest, grid.n_kept)

    @ti.kernel
    def density():
        stp.predict_density_loop(dt)
        scheme.density_rate_loop()
        stp.drift_density_loop(dt)

    @ti.kernel
    def forces():
        scheme.acceleration_loops()
        stp.kick_loop(dt)

    @ti.kernel
    def one_loop():
        scheme.rates_loops()

    @ti.kernel
    def time_step() -> float:
        stp.time_step_loop(0.25, 1e30)
        return stp.dt_out[None]

    loops = [("the one loop (with the walls)", one_loop)] if stp.verlet else \
        [("density loop", density), ("force loop (with the walls)", forces)]
    return [("update (kick-drift / Verlet)", update), ("binning, prefix sum, reordering", binning), *loops,
            ("time-step reduction", time_step)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), default=2)
    ap.add_argument("--element-size", type=float, help="override the resolution [m]")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="a case setting, e.g. method.time_integrator=verlet (repeatable)")
    args = ap.parse_args()
    import taichi as ti

    from taichi_sph import Simulation

    case, s0 = CASES[args.dim]
    sim = Simulation.from_file(ROOT / case, arch="cpu", overrides=[
        f"method.element_size={args.element_size or s0}", "output.frames=false", *args.set])
    steps = phases(sim)
    for _, kernel in steps:  # compile
        kernel()
    ti.sync()
    spent = {name: 0.0 for name, _ in steps}
    for _ in range(args.steps):
        for name, kernel in steps:
            t0 = time.perf_counter()
            kernel()
            ti.sync()
            spent[name] += time.perf_counter() - t0
    total = sum(spent.values())
    print(f"{Path(case).stem}, {sim.n_particles} elements, {args.steps} steps, {' '.join(args.set) or 'defaults'}")
    for name, seconds in spent.items():
        print(f"  {name:<34}{1e3 * seconds / args.steps:9.2f} ms/step {100 * seconds / total:6.1f} %")
    sim.step()
    ti.sync()
    t0 = time.perf_counter()
    for _ in range(args.steps):
        sim.step()
    ti.sync()
    wall = (time.perf_counter() - t0) / args.steps
    print(f"  {'the fused step':<34}{1e3 * wall:9.2f} ms/step ({sim.n_particles / wall:.3g} particle-steps/s)")


if __name__ == "__main__":
    main()
