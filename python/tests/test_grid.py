"""Distance fields from Python: a mesh's field against the closed form of its sphere in
the band, analytic shapes, queries over arrays, ``values`` and the binary cache."""

from __future__ import annotations

import numpy as np
import pytest

import thinwall


def icosphere(subdivisions):
    """A unit icosphere built here, independently of the package: the icosahedron's 12
    vertices, each triangle split in four at its edge midpoints, pushed onto the sphere."""
    g = (1.0 + 5.0**0.5) / 2.0
    v = [[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
         [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]]
    verts = [np.array(p, dtype=float) / np.linalg.norm(p) for p in v]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
             (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
             (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        middle = {}

        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in middle:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                middle[key] = len(verts) - 1
            return middle[key]

        nxt = []
        for a, b, c in faces:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nxt += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = nxt
    return np.array(verts), np.array(faces, dtype=np.int64)


def meshes():
    yield "built here", icosphere(4)
    try:
        import trimesh
    except ImportError:
        return
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=1.0)
    yield "trimesh", (np.asarray(sphere.vertices), np.asarray(sphere.faces))


@pytest.mark.parametrize("name, mesh", list(meshes()))
def test_an_icospheres_field_matches_the_sphere_in_the_band(name, mesh):
    vertices, faces = mesh
    assert faces.shape == (5120, 3)
    h = 3.0 / 47.0
    grid = thinwall.mesh_sdf(vertices, faces, h, domain=((-1.5,) * 3, (1.5,) * 3))
    assert grid.signed and grid.shape == (48, 48, 48) and grid.cell_size == h
    values = grid.values
    nz, ny, nx = values.shape
    x0, y0, z0 = grid.origin
    z, y, x = np.meshgrid(z0 + h * np.arange(nz), y0 + h * np.arange(ny), x0 + h * np.arange(nx), indexing="ij")
    exact = np.sqrt(x * x + y * y + z * z) - 1.0
    band = np.abs(exact) < 3 * h
    assert band.sum() > 3000
    # The flat triangles lie up to the sag of an edge (about 1.2e-3 m at 4 subdivisions)
    # inside the sphere; the band's error stays within that and a small part of a cell.
    error = np.abs(values[band] - exact[band])
    assert error.max() < 2e-3, f"{name}: {error.max()}"
    assert np.all(np.sign(values[np.abs(exact) > h]) == np.sign(exact[np.abs(exact) > h]))
    # Between the nodes, and the direction of the surface.
    rng = np.random.default_rng(7)
    directions = rng.normal(size=(500, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    radii = rng.uniform(0.9, 1.1, size=500)
    points = directions * radii[:, None]
    d = grid.distance(points)
    assert d.shape == (500,) and np.abs(d - (radii - 1.0)).max() < 3e-3
    normals = grid.gradient(points)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    assert np.min(np.sum(normals * directions, axis=1)) > 0.99


def test_the_reference_icosphere_is_the_benchmarks_mesh():
    vertices, faces = thinwall.icosphere()
    assert vertices.shape == (10242, 3) and faces.shape == (20480, 3)
    np.testing.assert_allclose(np.linalg.norm(vertices, axis=1), 1.0, rtol=1e-12)
    mine, my_faces = icosphere(5)
    assert mine.shape == vertices.shape and my_faces.shape == faces.shape


def test_values_are_read_only_made_once_and_x_fastest():
    grid = thinwall.shape_sdf({"kind": "box", "min": [0, 0, 0], "max": [0.2, 0.4, 0.6]}, 0.05)
    a = grid.values
    assert a is grid.values and not a.flags.writeable and a.dtype == np.float64
    nz, ny, nx = a.shape
    # The box's extent in cells, plus the default margin of 8 cells on each side.
    assert (nx, ny, nz) == (4 + 17, 8 + 17, 12 + 17)
    x0, y0, z0 = grid.origin
    h = grid.cell_size
    k, j, i = 3, 5, 7
    node = np.array([[x0 + i * h, y0 + j * h, z0 + k * h]])
    assert grid.distance(node)[0] == pytest.approx(a[k, j, i], abs=1e-12)
    with pytest.raises(ValueError):
        a[0, 0, 0] = 1.0


def test_analytic_shapes_sample_their_exact_distance():
    sphere = thinwall.shape_sdf({"kind": "sphere", "center": [0.1, 0, 0], "radius": 0.5}, 0.02)
    nodes_x = sphere.origin[0] + sphere.cell_size * 10
    assert sphere.distance([[nodes_x, sphere.origin[1], sphere.origin[2]]])[0] == pytest.approx(
        np.linalg.norm([nodes_x - 0.1, sphere.origin[1], sphere.origin[2]]) - 0.5, abs=1e-12)
    shell = thinwall.shape_sdf({"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, 0.02, shell=True)
    assert not shell.signed and shell.distance([[0, 0, 0]])[0] == pytest.approx(0.5, abs=1e-9)
    cup = thinwall.shape_sdf({"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, 0.02, invert=True)
    assert cup.distance([[0, 0, 0]])[0] == pytest.approx(0.5, abs=1e-9)


def test_the_cache_round_trips(tmp_path):
    v, f = thinwall.icosphere(radius=0.5, subdivisions=2)
    grid = thinwall.mesh_sdf(v, f, 0.05)
    path = tmp_path / "sphere.grid"
    grid.save(path, metadata={"mesh": "icosphere", "subdivisions": 2})
    back = thinwall.Grid.load(path)
    assert back.metadata == {"mesh": "icosphere", "subdivisions": 2}
    assert np.array_equal(back.values, grid.values)
    assert (back.origin, back.cell_size, back.signed) == (grid.origin, grid.cell_size, grid.signed)


def test_a_mesh_file_gives_the_field_of_its_arrays(tmp_path):
    v, f = thinwall.icosphere(radius=0.4, subdivisions=2)
    obj = tmp_path / "ball.obj"
    obj.write_text("".join(f"v {float(x)!r} {float(y)!r} {float(z)!r}\n" for x, y, z in v)
                   + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    lv, lf = thinwall.load_mesh(obj)
    # The reader may number the vertices its own way; the triangles are the same.
    assert lf.shape == f.shape and np.array_equal(lv[lf], v[f])
    from_file = thinwall.mesh_file_sdf(obj, 0.05)
    from_arrays = thinwall.mesh_sdf(v, f, 0.05)
    assert np.array_equal(from_file.values, from_arrays.values)
    open_shell = thinwall.mesh_sdf(v, f[: len(f) // 2], 0.05, shell=True)
    assert not open_shell.signed and open_shell.values.min() >= 0.0
