"""Bad input raises a Python exception with the message the command line prints, and the
file, line and field as attributes; nothing panics across the boundary."""

from __future__ import annotations

import json

import numpy as np
import pytest

import thinwall
from conftest import run_cli

SPHERE = {"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "cell_size": 0.05}


def test_a_bad_body_file_gives_the_command_lines_message(tmp_path, cli):
    bad = tmp_path / "BODY.json"
    bad.write_text('{"shape": {"kind": "sphere", "center": [0, 0, 0],\n  "radius": -1}, "cell_size": 0.05}\n')
    (tmp_path / "IN.csv").write_text("x,y,z,vx,vy,vz\n0,1,0,0,-1,0\n")
    with pytest.raises(thinwall.InputError) as caught:
        thinwall.load_body(bad)
    e = caught.value
    assert isinstance(e, ValueError)
    assert (e.file, e.line, e.field) == (str(bad), 2, "shape.radius")
    assert e.message and e.message in str(e)
    done = run_cli(cli, "collide", "--body", str(bad), "--dt", "0.01", "--input", str(tmp_path / "IN.csv"),
                   "--output", str(tmp_path / "OUT.csv"), check=False)
    assert done.returncode != 0 and str(e) in done.stderr, done.stderr


def test_a_bad_scene_file_gives_the_command_lines_message(tmp_path, cli):
    bad = tmp_path / "scene.json"
    bad.write_text(json.dumps({"spacing": 0.05, "duration": 0.1, "time_step": {"fixed": 0.01},
                               "domain": {"min": [0, 0, 0], "max": [1, 1, 1]},
                               "fluid": [{"min": [0.1, 0.1, 0.1], "max": [0.3, 0.3, 0.3]}],
                               "colision": "predictive"}, indent=2))
    with pytest.raises(thinwall.InputError) as caught:
        thinwall.Scene.load(bad)
    e = caught.value
    assert e.file == str(bad) and e.line is not None and "colision" in str(e)
    done = run_cli(cli, "run", str(bad), "--out", str(tmp_path / "out"), "--quiet", check=False)
    assert done.returncode != 0 and str(e) in done.stderr, done.stderr


def test_a_dict_names_its_field():
    with pytest.raises(thinwall.InputError) as caught:
        thinwall.Body.from_dict({"shape": {"kind": "sphere", "center": [0, 0, 0]}, "cell_size": 0.05})
    assert caught.value.file == "<dict>" and caught.value.field == "shape.radius"
    with pytest.raises(thinwall.InputError, match="restitution"):
        thinwall.Body.from_dict({**SPHERE, "restitution": 2.0})


def test_a_missing_file_is_a_file_error(tmp_path):
    missing = tmp_path / "nowhere.json"
    with pytest.raises(thinwall.FileError) as caught:
        thinwall.load_body(missing)
    assert isinstance(caught.value, OSError) and caught.value.file == str(missing)
    with pytest.raises(thinwall.FileError):
        thinwall.load_mesh(tmp_path / "nowhere.obj")
    with pytest.raises(thinwall.InputError, match="unknown mesh format"):
        (tmp_path / "mesh.ply").write_text("ply\n")
        thinwall.load_mesh(tmp_path / "mesh.ply")
    with pytest.raises(thinwall.FileError):
        thinwall.read_summary(tmp_path)


@pytest.mark.parametrize(
    "positions, velocities, dt, mode, field, words",
    [
        (np.zeros((3, 2)), np.zeros((3, 3)), 0.01, "predictive", "positions", r"shape \(k, 3\)"),
        (np.zeros((3, 3)), np.zeros((2, 3)), 0.01, "predictive", "velocities", "2 rows"),
        ([[0, np.nan, 0]], [[0, 0, 0]], 0.01, "predictive", "positions", "not finite"),
        ([[0, 1, 0]], [[0, np.inf, 0]], 0.01, "predictive", "velocities", "not finite"),
        ([[0, 1, 0]], [[0, 0, 0]], -0.01, "predictive", "dt", "positive"),
        ([[0, 1, 0]], [[0, 0, 0]], float("nan"), "predictive", "dt", "positive"),
        ([[0, 1, 0]], [[0, 0, 0]], 0.01, "exact", "mode", "unknown collision mode"),
        ([[0, 1, 0]], [[1e308, 0, 0]], 1e10, "predictive", None, "not finite"),
    ],
)
def test_bad_arrays_and_arguments_are_refused(positions, velocities, dt, mode, field, words):
    body = thinwall.Body.from_dict(SPHERE)
    with pytest.raises(thinwall.InputError, match=words) as caught:
        thinwall.collide(body, positions, velocities, dt, mode=mode)
    assert caught.value.field == field


def test_bad_meshes_and_grids_are_refused(tmp_path):
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    grid = thinwall.mesh_sdf(v, f, 0.1)
    assert grid.signed
    with pytest.raises(thinwall.InputError, match="vertex index 4"):
        thinwall.mesh_sdf(v, f + 1, 0.1)
    with pytest.raises(thinwall.InputError, match="cell_size"):
        thinwall.mesh_sdf(v, f, 0.0)
    with pytest.raises(thinwall.InputError, match="domain"):
        thinwall.mesh_sdf(v, f, 0.1, domain=((0, 0, 0), (0, 1, 1)))
    with pytest.raises(thinwall.InputError, match="the mesh is open"):
        thinwall.mesh_sdf(v, f[:2], 0.1)  # no inside to be signed
    with pytest.raises(thinwall.InputError, match="points"):
        grid.distance(np.zeros((2, 4)))
    (tmp_path / "junk.bin").write_bytes(b"not a grid")
    with pytest.raises(thinwall.InputError) as caught:
        thinwall.Grid.load(tmp_path / "junk.bin")
    assert caught.value.file == str(tmp_path / "junk.bin")
