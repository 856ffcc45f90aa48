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

``--accuracy-nodes band`` measures the accuracy alone, for tools too slow to query every
node of a large grid: the point-query tools (pysdf, trimesh, mesh-to-sdf) are called once
each, with the same call and settings, on only the nodes that the accuracy reads: every
band node and a random sample of the nodes beyond the band (``--far-sample``, 20,000 by
default, drawn with the fixed seed ``FAR_SEED``, so every tool gets the same nodes). The
grid generators (thinwall) still compute their whole grid, read at the same nodes. The
band columns are then those of a full run; "wrong sign" counts over the nodes at least
``h`` from the sphere among those queried (the band's and the sample), and the table says
how many those are. The times of such a run are not full-grid times: the table leaves
them out, and only the progress lines on standard error show them, marked as such.

    python bench-harness/python/sdf_bench.py --sizes 128 --accuracy-nodes band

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

# A generator that computes its whole grid: vertices, faces, nodes a side -> ``(n, n, n)``.
Grid = Callable[[np.ndarray, np.ndarray, int], np.ndarray]
# A point-query tool: vertices, faces, points ``(m, 3)`` -> the ``m`` values there.
Query = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

# The seed of the sample of far nodes that `--accuracy-nodes band` queries.
FAR_SEED = 20480


def axis(n: int) -> np.ndarray:
    """Node coordinates along one axis, metres."""
    return -1.5 + (3.0 / (n - 1)) * np.arange(n)


def node_points(n: int) -> np.ndarray:
    """Every node as a ``(n^3, 3)`` array, x fastest (the order of ``Grid.values``)."""
    a = axis(n)
    z, y, x = np.meshgrid(a, a, a, indexing="ij")
    return np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)


def exact_distance(points: np.ndarray) -> np.ndarray:
    """The closed form ``|p| - 1`` of the unit sphere at each point."""
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    return np.sqrt(x * x + y * y + z * z) - 1.0


def accuracy_nodes(n: int, far_sample: int) -> np.ndarray:
    """The indices (into ``node_points(n)``, ascending) of the nodes that the accuracy
    reads: every band node, ``||p| - 1| < 3h``, and ``far_sample`` of the nodes beyond it
    drawn without replacement with the seed ``FAR_SEED``, for the sign check."""
    h = 3.0 / (n - 1)
    distance = np.abs(exact_distance(node_points(n)))
    band = np.flatnonzero(distance < 3.0 * h)
    beyond = np.flatnonzero(distance >= 3.0 * h)
    rng = np.random.default_rng(FAR_SEED)
    picked = rng.choice(beyond, size=min(far_sample, len(beyond)), replace=False)
    return np.sort(np.concatenate([band, picked]))


def thinwall_field(v: np.ndarray, f: np.ndarray, n: int) -> np.ndarray:
    h = 3.0 / (n - 1)
    grid = thinwall.mesh_sdf(v, f, h, domain=((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5)))
    return grid.values


def thinwall_band_field(v: np.ndarray, f: np.ndarray, n: int) -> np.ndarray:
    # Exact distances out to 3 cells and the field clamped there: no sweep beyond the
    # band that the accuracy columns read.
    h = 3.0 / (n - 1)
    grid = thinwall.mesh_sdf(v, f, h, domain=((-1.5, -1.5, -1.5), (1.5, 1.5, 1.5)),
                             max_distance=3.0 * h, band_cells=3.0)
    return grid.values


def pysdf_query(v: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
    from pysdf import SDF

    # `robust=False`: the sign from the nearest triangle's normal, the faster of its two
    # containment tests, correct on a closed, consistently oriented mesh like this one.
    # pysdf is positive inside.
    sdf = SDF(v, f.astype(np.uint32), robust=False)
    return -sdf(points)


def trimesh_query(v: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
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
    return -d


def mesh_to_sdf_query(method: str) -> Query:
    """mesh-to-sdf with `surface_point_method=method` and `sign_method="normal"` (the
    sign from the nearest surface samples' normals, its faster sign test; its defaults
    otherwise). "scan" (the default) renders 100 virtual scans of 400 x 400 pixels through
    pyrender; "sample" draws 10 million points from the triangles instead, documented as
    fit only for closed meshes with consistent normals, as this one is."""

    def query(v: np.ndarray, f: np.ndarray, points: np.ndarray) -> np.ndarray:
        import mesh_to_sdf
        import trimesh

        mesh = trimesh.Trimesh(vertices=v, faces=f, process=False)
        d = mesh_to_sdf.mesh_to_sdf(mesh, points, surface_point_method=method, sign_method="normal")
        return np.asarray(d, dtype=np.float64)

    return query


GRIDS: Dict[str, Grid] = {
    "thinwall": thinwall_field,
    "thinwall-band": thinwall_band_field,
}

QUERIES: Dict[str, Query] = {
    "pysdf": pysdf_query,
    "trimesh": trimesh_query,
    "mesh-to-sdf-scan": mesh_to_sdf_query("scan"),
    "mesh-to-sdf-sample": mesh_to_sdf_query("sample"),
}

# Every generator, in the order of the table.
GENERATORS = [*GRIDS, *QUERIES]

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


def generate(g: str, v: np.ndarray, f: np.ndarray, n: int, points: np.ndarray,
             nodes: Optional[np.ndarray]) -> np.ndarray:
    """Generator ``g``'s values at ``points``, the nodes of index ``nodes`` (every node
    where ``nodes`` is ``None``), x fastest. A grid generator computes its whole grid."""
    if g in GRIDS:
        values = GRIDS[g](v, f, n)
        assert values.shape == (n, n, n), (g, values.shape)
        values = values.ravel()
        return values if nodes is None else values[nodes]
    values = np.asarray(QUERIES[g](v, f, points))
    assert values.shape == (len(points),), (g, values.shape)
    return values


def accuracy(values: np.ndarray, points: np.ndarray, n: int) -> Dict[str, float]:
    """Errors against ``|p| - 1`` at the band nodes among ``points``, and the wrong signs
    among those at least ``h`` from the sphere."""
    h = 3.0 / (n - 1)
    exact = exact_distance(points)
    band = np.abs(exact) < 3.0 * h
    error = np.abs(values[band] - exact[band])
    far = np.abs(exact) >= h
    return {
        "band_nodes": int(band.sum()),
        "band_max": float(error.max()),
        "band_max_over_h": float(error.max() / h),
        "band_mean": float(error.mean()),
        "wrong_sign": int(np.sum(np.sign(values[far]) != np.sign(exact[far]))),
        "sign_nodes": int(far.sum()),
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
    parser.add_argument("--accuracy-nodes", choices=["all", "band"], default="all",
                        help="'all': time every generator over the whole grid (the default); "
                             "'band': one call each, the point-query tools on the band nodes and "
                             "a sample of the far ones only, accuracy alone (see above)")
    parser.add_argument("--far-sample", type=int, default=20000,
                        help="with --accuracy-nodes band, the nodes beyond the band sampled "
                             "for the sign check")
    parser.add_argument("--only", nargs="+", choices=GENERATORS, help="generators to run")
    parser.add_argument("--json", help="also write the results to this file")
    args = parser.parse_args()
    subset = args.accuracy_nodes == "band"

    names = [g for g in GENERATORS if not args.only or g in args.only]
    versions = {g: version(g) for g in names}
    ready = [g for g in names if versions[g] is not None]
    v, f = thinwall.icosphere()
    assert f.shape == (20480, 3)
    print(f"python {platform.python_version()}, numpy {np.__version__}, {os.cpu_count()} cpus; "
          + ", ".join(f"{g} {versions[g] or 'missing'}" for g in names))

    results: List[Dict[str, object]] = []
    for n in args.sizes:
        nodes = accuracy_nodes(n, args.far_sample) if subset else None
        points = node_points(n) if nodes is None else node_points(n)[nodes]
        times: Dict[str, List[float]] = {g: [] for g in ready}
        fields: Dict[str, np.ndarray] = {}
        repeats = {g: args.repeats for g in ready}
        repeats.update({g: args.slow_repeats for g in ready if g.startswith("mesh-to-sdf")})
        repeats.update({g: args.trimesh_repeats for g in ready if g == "trimesh"})
        if subset:
            repeats = {g: 1 for g in ready}
            print(f"  {n}^3: {len(points)} of {n ** 3} nodes queried", file=sys.stderr, flush=True)
        for r in range(max(repeats.values())):
            for g in ready:
                if r >= repeats[g]:
                    continue
                start = time.perf_counter()
                values = generate(g, v, f, n, points, nodes)
                times[g].append(time.perf_counter() - start)
                fields[g] = values
                what = " (these nodes only, not a full-grid time)" if subset and g in QUERIES else ""
                print(f"  {n}^3 repeat {r + 1} {g}: {seconds(times[g][-1])}{what}",
                      file=sys.stderr, flush=True)
        for g in ready:
            row: Dict[str, object] = {"n": n, "generator": g, "version": versions[g]}
            if subset:
                # Not comparable with a full run's times: kept apart, under another key.
                row.update({"accuracy_nodes": "band", "queried_nodes": len(points),
                            "far_sample": args.far_sample, "far_seed": FAR_SEED,
                            "subset_query_s": times[g][0]})
            else:
                row.update({"repeats": len(times[g]), "median_s": statistics.median(times[g]),
                            "times_s": times[g]})
            row.update(accuracy(fields[g], points, n))
            results.append(row)
        # What is measured so far, in case a later size does not finish.
        if subset:
            accuracy_table(results)
        else:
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


def accuracy_table(results: List[Dict[str, object]]) -> None:
    """The results of an ``--accuracy-nodes band`` run as a Markdown table, without times."""
    print()
    print("| nodes | generator | queried nodes | band max (m) | band max / h | band mean (m) "
          "| wrong sign (of nodes checked) |")
    print("|---|---|---|---|---|---|---|")
    for row in results:
        print(f"| {row['n']}³ | {row['generator']} | {row['queried_nodes']:,} "
              f"| {row['band_max']:.2e} | {row['band_max_over_h']:.4f} | {row['band_mean']:.2e} "
              f"| {row['wrong_sign']} of {row['sign_nodes']:,} |", flush=True)


if __name__ == "__main__":
    main()
