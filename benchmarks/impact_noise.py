"""Pressure noise at impact on the SPHERIC Test 2 gauge P1 (cases/spheric2_3d.toml), read
through running means of several widths.

    python benchmarks/impact_noise.py run --out /tmp/noise      # the plain model, delta_sph 0, 0.1, 0.3; the case as shipped
    python benchmarks/impact_noise.py run --out /tmp/noise --variant fine method.element_size=0.02
    python benchmarks/impact_noise.py analyse /tmp/noise/delta0 /tmp/noise/delta0.1 ...

`run` runs the case with the CLI into OUT/NAME, one variant after the other (each variant's
``section.key=value`` as for ``--set``).  Keep OUT outside the repository.

`analyse` reads each run's probes.csv: the wall probe `wall_p1` (the patch of a kernel radius
on the box's front face) and the element probe `p1` (s0/2 in front of it).  Per probe and
running-mean width w (a centred mean of the 1 ms samples; 1 ms: the raw samples) it prints,
in units of rho g H:

- peak: the highest value at impact (1.5 < t* < 2.5);
- noise: the rms of the signal minus its 50 ms running mean over the plateau 3 < t* < 4.5
  (what a filter of width w leaves of the fluctuations);
- plateau: the mean over the plateau (which no centred mean changes, up to its ends);
- impact: the first t* where the signal exceeds 0.25 rho g H.

Asserts nothing; docs/validation.md quotes its output.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "cases" / "spheric2_3d.toml"
PLAIN = ["method.particle_shifting=0", "method.wall_pressure_correction=false"]  # the source model's walls
VARIANTS = {"delta0": PLAIN + ["method.delta_sph=0"], "delta0.1": PLAIN, "delta0.3": PLAIN + ["method.delta_sph=0.3"],
            "shipped": []}
WIDTHS = (0.001, 0.002, 0.005, 0.010, 0.020)  # s
SMOOTH = 0.050  # s: the "slow" part of the plateau signal the noise is measured against
IMPACT_WINDOW = (1.5, 2.5)  # t*: where the peak is looked for


def analyse(run_dir: Path) -> list[str]:
    from taichi_sph import validation as V
    from taichi_sph.config import load

    case = load(run_dir / "case.toml")
    g = float(np.linalg.norm(case.fluid.gravity))
    depth = case.fluid_blocks[0].max[2] - case.fluid_blocks[0].min[2]
    ref = V.load_spheric2(ROOT / "cases" / "data" / "spheric2_kleefsman_2005.csv")
    rows = V.read_rows(run_dir / "probes.csv")
    t = np.array([float(r["time"]) for r in rows])
    ts = t * np.sqrt(g / depth)
    impact = (ts > IMPACT_WINDOW[0]) & (ts < IMPACT_WINDOW[1])
    plateau = (ts > ref["plateau_start"]) & (ts < ref["plateau_end"])
    lines = []
    for col in ("wall_p1", "p1"):
        if col not in rows[0]:
            continue
        raw = np.nan_to_num(np.array([float(r[col]) for r in rows])) / (case.fluid.density * g * depth)
        slow = V.running_mean(t, raw, SMOOTH)
        for w in WIDTHS:
            s = V.running_mean(t, raw, w)
            above = np.nonzero(s > V.IMPACT_LEVEL)[0]
            noise = float(np.sqrt(np.mean((s - slow)[plateau] ** 2)))
            lines.append(f"| {run_dir.name} | {col} | {1e3 * w:g} | {s[impact].max():.2f} | {noise:.3f} | "
                         f"{s[plateau].mean():.3f} | {ts[above[0]] if len(above) else float('nan'):.3f} |")
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("--out", required=True, type=Path)
    r.add_argument("--variant", nargs="+", action="append", metavar=("NAME", "KEY=VALUE"))
    a = sub.add_parser("analyse")
    a.add_argument("runs", nargs="+", type=Path)
    args = ap.parse_args(argv)
    if args.command == "run":
        variants = {v[0]: v[1:] for v in args.variant} if args.variant else VARIANTS
        runs = []
        for name, sets in variants.items():
            out = args.out / name
            cmd = [sys.executable, "-m", "taichi_sph", "run", str(CASE), "--quiet", "--out", str(out)]
            for s in sets:
                cmd += ["--set", s]
            print(" ".join(cmd), flush=True)
            subprocess.run(cmd, check=True)
            runs.append(out)
    else:
        runs = args.runs
    print("| run | probe | mean width [ms] | peak at impact | plateau noise (rms) | plateau | impact t* |")
    print("|---|---|---|---|---|---|---|")
    for run in runs:
        print("\n".join(analyse(run)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
