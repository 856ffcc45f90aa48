"""Scenes from Python against ``thinwall run``: a scene stepped from Python holds, at every
frame, bitwise the particles the tool wrote, and ``Scene.run`` writes the tool's frames."""

from __future__ import annotations

import json

import numpy as np
import pytest

import thinwall
from conftest import run_cli

# A block of fluid beside a cube that slides along x and turns about y, over a floor.
SCENE = {
    "solver": {"name": "dfsph"},
    "spacing": 0.05,
    "time_step": {"fixed": 0.005},
    "duration": 0.05,
    "domain": {"min": [-0.6, -0.6, -0.6], "max": [0.6, 0.6, 0.6]},
    "fluid": [{"min": [-0.1, -0.1, -0.1], "max": [0.1, 0.1, 0.1]}],
    "bodies": [
        {"name": "slider", "shape": {"kind": "box", "min": [-0.45, -0.1, -0.1], "max": [-0.25, 0.1, 0.1]},
         "cell_size": 0.05,
         "motion": {"constant": {"linear_velocity": [1, 0, 0], "angular_velocity": [0, 4, 0],
                                 "center": [-0.35, 0, 0]}}},
        {"name": "floor", "shape": {"kind": "box", "min": [-0.5, -0.5, -0.5], "max": [0.5, -0.4, 0.5]},
         "cell_size": 0.05},
    ],
    "output": {"frame_rate": 100, "formats": ["ply", "vtk"]},
}

# Everything in a summary but the clock.
CLOCK = {"wall_time", "speed", "particle_steps_per_second", "timings"}


def read_ply(path):
    data = path.read_bytes()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode()
    count = next(int(line.split()[2]) for line in header.splitlines() if line.startswith("element vertex"))
    fields = [(name, "<f4") for name in ("x", "y", "z", "vx", "vy", "vz", "density")] + [("id", "<u4")]
    rows = np.frombuffer(data[end:], dtype=np.dtype(fields), count=count)
    return {
        "positions": np.stack([rows["x"], rows["y"], rows["z"]], axis=1),
        "velocities": np.stack([rows["vx"], rows["vy"], rows["vz"]], axis=1),
        "densities": rows["density"],
        "ids": rows["id"],
    }


def same_as_frame(sim, frame):
    # Frames store single precision: the state rounded to it must be the frame, bit for bit.
    assert np.array_equal(sim.ids, frame["ids"])
    assert np.array_equal(sim.positions.astype(np.float32), frame["positions"])
    assert np.array_equal(sim.velocities.astype(np.float32), frame["velocities"])
    assert np.array_equal(sim.densities.astype(np.float32), frame["densities"])


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory, cli):
    d = tmp_path_factory.mktemp("scene")
    (d / "scene.json").write_text(json.dumps(SCENE, indent=2))
    run_cli(cli, "run", str(d / "scene.json"), "--out", str(d / "cli"), "--quiet")
    return d


def test_a_scene_stepped_from_python_is_bitwise_the_tools_run(cli_run):
    summary = thinwall.read_summary(cli_run / "cli")
    assert summary["status"] == "completed" and summary["frames"] == 6
    sim = thinwall.Scene.load(cli_run / "scene.json").simulate()
    rate = SCENE["output"]["frame_rate"]
    same_as_frame(sim, read_ply(cli_run / "cli" / "frame_00000.ply"))
    frame = 1
    moved = False
    while not sim.done:
        report = sim.step()
        assert report["dt"] == pytest.approx(0.005) and report["time"] == sim.time
        # The run driver's rule for when a frame is due.
        if sim.time >= frame / rate * (1 - 1e-9) or sim.done:
            same_as_frame(sim, read_ply(cli_run / "cli" / f"frame_{frame:05}.ply"))
            frame += 1
        moved = moved or not np.allclose(sim.positions, read_ply(cli_run / "cli" / "frame_00000.ply")["positions"])
    assert moved and frame == summary["frames"]
    assert sim.steps == summary["steps"] and len(sim) == summary["particles"]
    assert sim.time == summary["simulated_time"]
    assert sim.leaked == {b["body"]: b["particles"] for b in summary["leaked"]}
    with pytest.raises(thinwall.InputError, match="ended"):
        sim.step()


def test_scene_run_writes_the_tools_frames(cli_run):
    scene = thinwall.Scene.from_dict(SCENE)
    seen = []
    summary = scene.run(cli_run / "py", progress=lambda p: seen.append(p["steps"]))
    want = thinwall.read_summary(cli_run / "cli")
    assert {k: v for k, v in summary.items() if k not in CLOCK | {"scene"}} == {
        k: v for k, v in want.items() if k not in CLOCK | {"scene"}}
    assert summary == thinwall.read_summary(cli_run / "py")
    assert seen == list(range(1, want["steps"] + 1))
    for f in range(want["frames"]):
        for ext in ("ply", "vtk"):
            name = f"frame_{f:05}.{ext}"
            assert (cli_run / "py" / name).read_bytes() == (cli_run / "cli" / name).read_bytes(), name
    with pytest.raises(thinwall.InputError, match="earlier run"):
        scene.run(cli_run / "py", progress=False)


def test_a_progress_callback_can_stop_a_run(tmp_path):
    scene = thinwall.Scene.from_dict(SCENE)
    summary = scene.run(tmp_path / "run", progress=lambda p: p["steps"] < 3)
    assert summary["status"] == "interrupted" and summary["steps"] == 3
    sim = scene.simulate()
    assert sim.run_until(0.02) == 4 and sim.time == pytest.approx(0.02)
    assert sim.run_until() == 6 and sim.done
