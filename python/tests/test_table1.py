"""The paper's Table 1 through the Python package: one collision step per time step and
mode against the plane y = 4, compared with the committed ``results/table1.json``."""

from __future__ import annotations

import json

import numpy as np
import pytest

import thinwall

MODES = {
    "penetration": "penetration",
    "predictive_paper": "predictive-paper",
    "predictive": "predictive",
}


@pytest.fixture(scope="module")
def table(root):
    return json.loads((root / "results" / "table1.json").read_text())


def body(setup, thickness, shell=False):
    d = setup["domain"]
    return thinwall.Body.from_dict(
        {
            "shape": {"kind": "plane", "point": [0, setup["surface_y"], 0], "normal": [0, 1, 0]},
            "shell": shell,
            "thickness": thickness,
            "cell_size": setup["cell_size"],
            "domain": {"min": d["min"], "max": d["max"]},
            "restitution": setup["restitution"],
            "friction": setup["friction"],
        }
    )


def step(b, setup, dt, mode):
    p, v, hits = thinwall.collide(b, [setup["position"]], [setup["velocity"]], dt, mode=mode)
    assert p.shape == (1, 3) and v.shape == (1, 3) and hits.shape == (1,)
    return p[0]


def test_the_solid_table_matches_the_committed_one(table):
    setup = table["setup"]
    bodies = {
        "penetration": body(setup, setup["baseline_threshold"]),
        "predictive_paper": body(setup, setup["predictive_thickness"]),
        "predictive": body(setup, setup["predictive_thickness"]),
    }
    assert len(table["rows"]) == 6
    for row in table["rows"]:
        for key, mode in MODES.items():
            got = step(bodies[key], setup, row["dt"], mode)
            np.testing.assert_allclose(got, row[key], rtol=1e-12, atol=1e-12, err_msg=f"{key} dt {row['dt']}")
            error = np.linalg.norm(got - np.array(row["exact"]))
            np.testing.assert_allclose(error, row[f"error_{key}"], rtol=1e-6, atol=1e-12)


def test_the_membrane_table_matches_the_committed_one(table):
    setup = table["setup"]
    shell = body(setup, setup["membrane_thickness"], shell=True)
    assert not shell.grid.signed
    for row in table["membrane"]:
        for key, mode in MODES.items():
            got = step(shell, setup, row["dt"], mode)
            np.testing.assert_allclose(got, row[key], rtol=1e-12, atol=1e-12, err_msg=f"{key} dt {row['dt']}")
            assert (got[1] < setup["surface_y"]) == row[f"{key}_tunnelled"]
