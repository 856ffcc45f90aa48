"""SDF generation from Python: ``thinwall.mesh_sdf`` against mesh-to-sdf, pysdf and
trimesh's ``proximity.signed_distance`` on the benchmarks' mesh and grids.

The mesh is the 20,480-triangle icosphere of radius 1 m (``thinwall.icosphere()``, the
Rust benchmark's ``TriMesh::icosphere(origin, 1.0, 5)``); the grids have ``n`` nodes a
side spanning [-1.5, 1.5]^3 m (``h = 3 / (n - 1)`` m). Each generator starts from the
same numpy arrays (vertices float64 ``(10242, 3)``, faces int64 ``(20480, 3)``) and ends
with the node values as a numpy array, negative inside; the timed part is everything in
between (building any acceleration structure included). Point-query tools get the nodes
as one ``(n^3, 3)`` float64 array, made outside the timed part. The generators take turns
within each repeat, so that load from other work on the machine falls on all of them.

Accuracy is against the closed form ``|p| - 1`` at the nodes, in the band
``||p| - 1| < 3h``; "wrong sign" counts nodes at least ``h`` from the sphere whose value
has the wrong sign.

    python bench-harness/python/sdf_bench.py --sizes 64 128 --repeats 5 --slow-repeats 3 --trimesh-repeats 1

Not run by CI: the peers are installed by hand into their own environment (see
docs/benchmarks.md). A peer that cannot be imported is reported as such.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from typing import Callable, Dict, List, Optional

import numpy as np

import thinwall

# mesh-to-sdf's scans render offscreen through pyrender; without a display, EGL.
os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

Field = Callable[[np.ndarray, np.ndarray, int, np.ndarray], np.ndarray]


def axis(n: int) -> np.ndarray:
    """Node coordinates along one axis, metres."""
    return -1.5 + (3.0 / (n - 1)) * np.arange(n)


def node_points(n: int) -> np.ndarray:
    """Every node as a ``(n^3, 3)`` array, x fastest (the order of ``Grid.values``)."""
    a = axis(n)
    z, y, x = np.meshgrid(a, a, a, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)


def thinwall_field(v: np.ndarray, f: np.ndarray, n: int, _points: np.ndarray) -> np.ndarray:
    h = 3.0 / (n - 1)
    grid = thinwall.mesh_sdf(v, f, h, domain=((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5)))
    return grid.values


def thinwall_band_field(v: np.ndarray, f: np.ndarray, n: int, _points: np.ndarray) -> np.ndarray:
    # Exact distances out to 3 cells and the field clamped there: no sweep beyond the
    # band that the accuracy columns read.
    h = 3.0 / (n - 1)
    grid = thinwall.mesh_sdf(v, f, h, domain=((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5)),
                             max_distance=3.0 * h, band_cells=3.0)
    return grid.values


def pysdf_field(v: np.ndarray, f: np.ndarray, n: int, points: np.ndarray) -> np.ndarray:
    from pysdf import SDF

    # `robust=False`: the sign from the nearest triangle's normal, the faster of its two
    # containment tests, correct on a closed, consistently oriented mesh like this one.
    # pysdf is positive inside.
    sdf = SDF(v, f.astype(np.uint32), robust=False)
    return -sdf(points).reshape(n, n, n)


def trimesh_field(v: np.ndarray, f: np.ndarray, n: int, points: np.ndarray) -> np.ndarray:
    import trimesh

    # With `embreex` installed trimesh casts its containment rays with Embree; `rtree`
    # indexes the triangles for the closest points. trimesh is positive inside. In one
    # call the 64^3 nodes would hold about 55 million candidate triangles, past the
    # 16 GiB that trimesh allows itself (it raises `MemoryError`), so the nodes go in
    # batches of 8,192 (below 2 GB each, also where the nodes are far from the surface
    # and each has many candidates).
    mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
    batch = 8192
    d = np.concatenate([trimesh.proximity.signed_distance(mesh, points[i:i + batch])
                        for i in range(0, len(points), batch)])
    return -d.reshape(n, n, n)


def mesh_to_sdf_field(method: str) -> Field:
    """mesh-to-sdf with `surface_point_method=method` and `sign_method="normal"` (the
    sign from the nearest surface samples' normals, its faster sign test; its defaults
    otherwise). "scan" (the default) renders 100 virtual scans of 400 x 400 pixels through
    pyrender; "sample" draws 10 million points from the triangles instead, documented as
    fit only for closed meshes with consistent normals, as this one is."""

    def field(v: np.ndarray, f: np.ndarray, n: int, points: np.ndarray) -> np.ndarray:
        import mesh_to_sdf
        import trimesh

        mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
        d = mesh_to_sdf.mesh_to_sdf(mesh, points, surface_point_method=method, sign_method="normal")
        return np.asarray(d, dtype=np.float64).reshape(n, n, n)

    return field


GENERATORS: Dict[str, Field] = {
    "thinwall": thinwall_field,
    "thinwall-band": thinwall_band_field,
    "pysdf": pysdf_field,
    "trimesh": trimesh_field,
    "mesh-to-sdf-scan": mesh_to_sdf_field("scan"),
    "mesh-to-sdf-sample": mesh_to_sdf_field("sample"),
}

# The module each generator imports, and the distribution that gives its version.
IMPORTS = {
    "thinwall": ("thinwall", "thinwall"),
    "thinwall-band": ("thinwall", "thinwall"),
    "pysdf": ("pysdf", "pysdf"),
    "trimesh": ("trimesh", "trimesh"),
    "mesh-to-sdf-scan": ("mesh_to_sdf", "mesh-to-sdf"),
    "mesh-to-sdf-sample": ("mesh_to_sdf", "mesh-to-sdf"),
}


def version(name: str) -> Optional[str]:
    """The installed version of a generator's package, or ``None`` with the reason printed."""
    module_name, dist = IMPORTS[name]
    try:
        module = __import__(module_name)
    except Exception as e:  # an import that fails for any reason: the row says why
        print(f"{name}: cannot be imported: {type(e).__name__}: {e}", file=sys.stderr)
        return None
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as dist_version

    try:
        return dist_version(dist)
    except PackageNotFoundError:
        return getattr(module, "__version__", "?")


def accuracy(values: np.ndarray, n: int) -> Dict[str, float]:
    h = 3.0 / (n - 1)
    a = axis(n)
    z, y, x = np.meshgrid(a, a, a, indexing="ij")
    exact = np.sqrt(x * x + y * y + z * z) - 1.0
    band = np.abs(exact) < 3.0 * h
    error = np.abs(values[band] - exact[band])
    far = np.abs(exact) >= h
    return {
        "band_nodes": int(band.sum()),
        "band_max": float(error.max()),
        "band_max_over_h": float(error.max() / h),
        "band_mean": float(error.mean()),
        "wrong_sign": int(np.sum(np.sign(values[far]) != np.sign(exact[far]))),
    }


def seconds(t: float) -> str:
    return f"{t * 1e3:.1f} ms" if t < 1.0 else f"{t:.2f} s"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128], help="nodes a side")
    parser.add_argument("--repeats", type=int, default=5, help="timed runs of thinwall and pysdf")
    parser.add_argument("--slow-repeats", type=int, default=3,
                        help="timed runs of mesh-to-sdf (about a minute each)")
    parser.add_argument("--trimesh-repeats", type=int, default=1,
                        help="timed runs of trimesh (minutes each at 64^3, most of an hour at 128^3)")
    parser.add_argument("--only", nargs="+", choices=sorted(GENERATORS), help="generators to run")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()

    names = [g for g in GENERATORS if not args.only or g in args.only]
    versions = {g: version(g) for g in names}
    ready = [g for g in names if versions[g] is not None]
    v, f = thinwall.icosphere()
    assert f.shape == (20480, 3)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cpus; "
          + ", ".join(f"{g} {versions[g] or 'missing'}" for g in names))

    results: List[Dict[str, object]] = []
    for n in args.sizes:
        points = node_points(n)
        times: Dict[str, List[float]] = {g: [] for g in ready}
        fields: Dict[str, np.ndarray] = {}
        repeats = {g: args.repeats for g in ready}
        repeats.update({g: args.slow_repeats for g in ready if g.startswith("mesh-to-sdf")})
        repeats.update({g: args.trimesh_repeats for g in ready if g == "trimesh"})
        for r in range(max(repeats.values())):
            for g in ready:
                if r >= repeats[g]:
                    continue
                start = time.perf_counter()
                values = GENERATORS[g](v, f, n, points)
                times[g].append(time.perf_counter() - start)
                assert values.shape == (n, n, n), (g, values.shape)
                fields[g] = values
                print(f"  {n}^3 repeat {r + 1} {g}: {seconds(times[g][-1])}", file=sys.stderr, flush=True)
        for g in ready:
            row = {"n": n, "generator": g, "version": versions[g], "repeats": len(times[g]),
                   "median_s": statistics.median(times[g]), "times_s": times[g]}
            row.update(accuracy(fields[g], n))
            results.append(row)
        # What is measured so far, in case a later size does not finish.
        table(results)
        if args.json:
            with open(args.json, "w", encoding="utf-8") as out:
                json.dump(results, out, indent=2)


def table(results: List[Dict[str, object]]) -> None:
    """The results as a Markdown table, on standard output."""
    print()
    print("| nodes | generator | median | vs thinwall | band max (m) | band max / h | band mean (m) | wrong sign |")
    print("|---|---|---|---|---|---|---|---|")
    for row in results:
        ours = next((r for r in results if r["n"] == row["n"] and r["generator"] == "thinwall"), None)
        ratio = f"{row['median_s'] / ours['median_s']:.1f}x" if ours else ""
        print(f"| {row['n']}³ | {row['generator']} | {seconds(row['median_s'])} | {ratio} "
              f"| {row['band_max']:.2e} | {row['band_max_over_h']:.4f} | {row['band_mean']:.2e} "
              f"| {row['wrong_sign']} |", flush=True)


if __name__ == "__main__":
    main()
