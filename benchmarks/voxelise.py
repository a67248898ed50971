"""Time and memory of the mesh distance grid (taichi_sph/walls/mesh_sdf.py) on icospheres.

    python benchmarks/voxelise.py                              # subdivisions 3 6 8, grids 128^3 and 256^3
    python benchmarks/voxelise.py --sizes 128 --subdivisions 3 6

Each case runs in a fresh process, which loads the mesh from a file (so that its peak RSS
is Taichi's, the mesh's and the call's, not trimesh's): an icosphere of radius 0.4 m
centred in a 1 m grid (it spans 80 % of it), band 8 voxels, signed, on the CPU.  Prints
triangles, grid, the first call (kernel compilation or offline-cache load included) and
a second, warm call in seconds, the process's peak RSS (getrusage) and its peak before
the first call, and the nodes within the band; then the whole wall pipeline
(sdf.voxelise_mesh: field, band bricks, cache written), reading that cache back, and the
stored field's size (float32).  Asserts nothing.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BAND_VOXELS = 8
RADIUS = 0.4  # [m] in a grid spanning 1 m


def one(mesh_file: str, n: int) -> dict:
    import numpy as np

    from taichi_sph import backend
    from taichi_sph.walls.mesh_sdf import mesh_distance_grid

    backend.init("cpu", "f32")
    with np.load(mesh_file) as data:
        vertices, faces = data["vertices"], data["faces"]
    voxel = 1.0 / (n - 1)
    vertices = vertices + 0.5 + 0.123 * voxel  # centred, off the lattice
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    times = []
    for _ in range(2):
        phi = offset = None  # free the previous result first
        t0 = time.perf_counter()
        phi, offset = mesh_distance_grid(vertices, faces, np.zeros(3), voxel, (n, n, n), BAND_VOXELS * voxel, True)
        times.append(time.perf_counter() - t0)
    band_nodes = int(np.isfinite(phi).sum())
    phi = offset = None
    # the whole wall pipeline: voxelise, keep the band's bricks, write the cache; then read it
    from taichi_sph.walls.geometry import TriangleMesh
    from taichi_sph.walls.sdf import voxelise_mesh

    mesh = TriangleMesh(vertices, faces, True)
    hi = np.full(3, voxel * (n - 1))
    with tempfile.TemporaryDirectory(prefix="sdf_cache_") as cache:
        t0 = time.perf_counter()
        grid, _ = voxelise_mesh(mesh, np.zeros(3), hi, voxel, BAND_VOXELS * voxel, cache_dir=cache)
        t_field = time.perf_counter() - t0
        t0 = time.perf_counter()
        grid, cached = voxelise_mesh(mesh, np.zeros(3), hi, voxel, BAND_VOXELS * voxel, cache_dir=cache)
        t_cached = time.perf_counter() - t0
        assert cached
    return dict(triangles=len(faces), n=n, first=times[0], warm=times[1], band_nodes=band_nodes,
                rss_before=rss0, rss_peak=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                field=t_field, cached=t_cached, stored_mb=grid.bytes(4) / 1e6)


def write_meshes(folder: Path, subdivisions) -> None:
    import numpy as np
    import trimesh

    for sub in subdivisions:
        mesh = trimesh.creation.icosphere(subdivisions=sub, radius=RADIUS)
        np.savez(folder / f"ico{sub}.npz", vertices=np.asarray(mesh.vertices), faces=np.asarray(mesh.faces))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[128, 256], help="nodes per axis")
    ap.add_argument("--subdivisions", type=int, nargs="+", default=[3, 6, 8], help="icosphere subdivisions")
    ap.add_argument("--one", nargs=2, metavar=("MESH_FILE", "N"), help=argparse.SUPPRESS)
    ap.add_argument("--write-meshes", metavar="DIR", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.one:
        print(json.dumps(one(args.one[0], int(args.one[1]))))
        return
    if args.write_meshes:
        write_meshes(Path(args.write_meshes), args.subdivisions)
        return
    print(f"{'triangles':>10} {'grid':>6} {'first [s]':>10} {'warm [s]':>9} {'peak RSS [MB]':>14} "
          f"{'peak before [MB]':>16} {'band nodes':>11} {'field+cache [s]':>15} {'cached [s]':>10} "
          f"{'stored [MB]':>11}")
    with tempfile.TemporaryDirectory(prefix="voxelise_") as tmp:
        # (in a child too: a child's getrusage peak starts at its parent's size)
        subprocess.run([sys.executable, __file__, "--write-meshes", tmp, "--subdivisions",
                        *map(str, args.subdivisions)], check=True)
        for n in args.sizes:
            for sub in args.subdivisions:
                out = subprocess.run([sys.executable, __file__, "--one", str(Path(tmp) / f"ico{sub}.npz"), str(n)],
                                     check=True, capture_output=True, text=True).stdout
                r = json.loads(out.strip().splitlines()[-1])
                print(f"{r['triangles']:>10} {str(n) + '^3':>6} {r['first']:>10.2f} {r['warm']:>9.2f} "
                      f"{r['rss_peak']:>14.0f} {r['rss_before']:>16.0f} {r['band_nodes']:>11} "
                      f"{r['field']:>15.2f} {r['cached']:>10.3f} {r['stored_mb']:>11.1f}", flush=True)

if __name__ == "__main__":
    main()
