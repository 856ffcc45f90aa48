"""``thinwall.collide`` against ``thinwall collide``: the same particles through the same
body give bitwise the same positions, velocities and hit counts, for every mode and for
solid, shell and moving bodies."""

from __future__ import annotations

import json

import numpy as np
import pytest

import thinwall
from conftest import run_cli

BODIES = {
    "sphere": {"shape": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.5}, "cell_size": 0.05,
               "thickness": 0.01, "restitution": 0.5, "friction": 0.2},
    "membrane": {"shape": {"kind": "box", "min": [-0.6, 0, -0.6], "max": [0.6, 0, 0.6]}, "shell": True,
                 "thickness": 0.02, "cell_size": 0.02},
    "turning": {"shape": {"kind": "box", "min": [-0.3, -0.3, -0.3], "max": [0.3, 0.3, 0.3]}, "cell_size": 0.05,
                "motion": {"constant": {"linear_velocity": [1, 0, 0], "angular_velocity": [0, 6, 0],
                                        "center": [0, 0, 0]}}},
}


def particles(seed, k=400):
    rng = np.random.default_rng(seed)
    positions = rng.uniform(-0.8, 0.8, size=(k, 3))
    velocities = rng.normal(0.0, 4.0, size=(k, 3))
    return positions, velocities


def write_csv(path, positions, velocities):
    rows = ["x,y,z,vx,vy,vz"]
    # repr() prints the shortest text that parses back to the same float64.
    rows += [",".join(repr(float(c)) for c in (*p, *v)) for p, v in zip(positions, velocities)]
    path.write_text("\n".join(rows) + "\n")


def read_csv(path):
    lines = path.read_text().splitlines()
    assert lines[0] == "x,y,z,vx,vy,vz,hit"
    cells = [line.split(",") for line in lines[1:]]
    data = np.array([[float(c) for c in row[:6]] for row in cells])
    hits = np.array([int(row[6]) for row in cells], dtype=np.uint32)
    return data[:, :3], data[:, 3:], hits


@pytest.mark.parametrize("name", sorted(BODIES))
@pytest.mark.parametrize("mode", ["predictive", "predictive-paper", "penetration"])
def test_collide_is_bitwise_the_command_line_step(tmp_path, cli, name, mode):
    body_file = tmp_path / "BODY.json"
    body_file.write_text(json.dumps(BODIES[name]))
    positions, velocities = particles(seed=len(name) * 31 + len(mode))
    write_csv(tmp_path / "IN.csv", positions, velocities)
    dt = 0.05
    run_cli(cli, "collide", "--body", str(body_file), "--mode", mode, "--dt", repr(dt),
            "--input", str(tmp_path / "IN.csv"), "--output", str(tmp_path / "OUT.csv"))
    want_p, want_v, want_hits = read_csv(tmp_path / "OUT.csv")

    body = thinwall.load_body(body_file)
    p, v, hits = thinwall.collide(body, positions, velocities, dt, mode=mode)
    assert p.dtype == np.float64 and v.dtype == np.float64 and hits.dtype == np.uint32
    assert np.array_equal(p, want_p) and np.array_equal(v, want_v) and np.array_equal(hits, want_hits)
    # The step did something, and the inputs were left alone.
    assert hits.sum() > 0
    assert np.array_equal(positions, particles(seed=len(name) * 31 + len(mode))[0])


def test_collide_accepts_any_array_like_and_returns_new_arrays():
    body = thinwall.Body.from_dict(BODIES["sphere"])
    p, v, hits = thinwall.collide(body, [[0.0, 0.6, 0.0]], [[0.0, -5.0, 0.0]], 0.05)
    assert p[0, 1] > 0.5 and v[0, 1] > 0.0 and hits[0] == 1
    f32 = np.array([[0.0, 0.6, 0.0]], dtype=np.float32)
    p32, _, _ = thinwall.collide(body, f32, [[0.0, -5.0, 0.0]], 0.05)
    assert p32.dtype == np.float64
