"""Cost of a checkpoint: seconds to write and to read back, and megabytes, per million elements.

    python benchmarks/checkpoint_cost.py              # 2D and 3D dam breaks, ~50k and ~79k elements
    python benchmarks/checkpoint_cost.py --dim 3 --repeat 5

Writes into a temporary folder (fsync included, as a run writes them); "write" is
Simulation.save_checkpoint (device read-back, checksum, npz, fsync, rename), "read" is
checkpoint.read plus Simulation.restore_arrays (checksum checked).  Asserts nothing:
numbers for the closing notes, not a test.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CASES = {2: ("cases/dam_break_2d.toml", 0.0063), 3: ("cases/dam_break_3d.toml", 0.011)}


def measure(case: Path, s0: float, repeat: int, arch: str) -> dict:
    from taichi_sph import Simulation, checkpoint

    sim = Simulation.from_file(case, overrides=[f"method.element_size={s0}", "output.frames=false"], arch=arch)
    for _ in range(5):
        sim.step()
    writes, reads = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeat):
            path = Path(tmp) / f"c{k}.npz"
            t0 = time.perf_counter()
            sim.save_checkpoint(path)
            writes.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            arrays, _ = checkpoint.read(path)
            sim.restore_arrays(arrays)
            reads.append(time.perf_counter() - t0)
        size = path.stat().st_size
    n = sim.n_particles
    return {"particles": n, "bytes": size, "write_s": min(writes), "read_s": min(reads),
            "mb_per_million": size / 1e6 / (n / 1e6), "write_s_per_million": min(writes) / (n / 1e6),
            "read_s_per_million": min(reads) / (n / 1e6)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dim", type=int, choices=(2, 3), action="append")
    ap.add_argument("--element-size", type=float, help="override the element size [m]")
    ap.add_argument("--repeat", type=int, default=3, help="checkpoints per case (the fastest is shown)")
    ap.add_argument("--arch", default="cpu")
    args = ap.parse_args()
    print(f"{'case':<16}{'particles':>10}{'MB':>8}{'write s':>9}{'read s':>8}{'MB/M':>8}{'write s/M':>11}"
          f"{'read s/M':>10}")
    for dim in args.dim or (2, 3):
        case, s0 = CASES[dim]
        r = measure(ROOT / case, args.element_size or s0, args.repeat, args.arch)
        print(f"{Path(case).stem:<16}{r['particles']:>10d}{r['bytes'] / 1e6:>8.2f}{r['write_s']:>9.3f}"
              f"{r['read_s']:>8.3f}{r['mb_per_million']:>8.1f}{r['write_s_per_million']:>11.2f}"
              f"{r['read_s_per_million']:>10.2f}", flush=True)


if __name__ == "__main__":
    main()
