"""A run directory from Python: frames and poses read back, pictures drawn as ``thinwall
render`` draws them (the same files, byte for byte), one frame into an array with the
particles where the camera puts them, and bad input refused by name."""

from __future__ import annotations

import copy
import struct

import numpy as np
import pytest

import thinwall
from conftest import run_cli

# A block of fluid resting on a membrane at y = 0.2 m, asking for a preview.
SCENE = {
    "solver": {"name": "dfsph"},
    "spacing": 0.025,
    "time_step": {"fixed": 0.005},
    "duration": 0.1,
    "domain": {"min": [-0.3, -0.1, -0.3], "max": [0.3, 0.6, 0.3]},
    "fluid": [{"min": [-0.1, 0.22, -0.1], "max": [0.1, 0.35, 0.1]}],
    "bodies": [
        {"name": "membrane", "shape": {"kind": "box", "min": [-0.25, 0.2, -0.25], "max": [0.25, 0.2, 0.25]},
         "shell": True, "thickness": 0.01, "cell_size": 0.01, "restitution": 0.0},
        {"name": "cube", "shape": {"kind": "box", "min": [-0.28, 0.4, -0.05], "max": [-0.18, 0.5, 0.05]},
         "cell_size": 0.02, "motion": {"constant": {"linear_velocity": [1, 0, 0],
                                                    "angular_velocity": [0, 0, 0], "center": [0, 0, 0]}}},
    ],
    "output": {"frame_rate": 20, "formats": ["vtk"], "checkpoint": False,
               "preview": {"size": [200, 150], "frames": True}},
}

FRONT = "azimuth=0:elevation=0:target=0,0.2,0"


def png_size(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path} is not a PNG"
    return struct.unpack(">II", data[16:24])


def gif_size(path):
    data = path.read_bytes()
    assert data[:6] in (b"GIF87a", b"GIF89a"), f"{path} is not a GIF"
    return struct.unpack("<HH", data[6:10])


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("render")
    summary = thinwall.Scene.from_dict(SCENE).run(d / "run")
    assert summary["status"] == "completed"
    return d / "run"


def test_a_run_from_python_writes_the_preview_its_scene_asks_for(run_dir):
    assert gif_size(run_dir / "render" / "preview.gif") == (200, 150)
    assert [png_size(run_dir / "render" / f"frame_{i:04}.png") for i in range(3)] == [(800, 600)] * 3


def test_render_writes_the_tools_files_byte_for_byte(run_dir, cli, tmp_path):
    ours = thinwall.render(run_dir, out=tmp_path / "py", camera=FRONT, size=(240, 160), preview_size=(120, 80))
    run_cli(cli, "render", str(run_dir), "--out", str(tmp_path / "cli"), "--camera", FRONT,
            "--size", "240x160", "--preview-size", "120x80")
    assert ours["frames"] == 3 and len(ours["images"]) == 3 and ours["preview_frames"] == 3
    assert ours["preview_bytes"] == (tmp_path / "py" / "preview.gif").stat().st_size > 0
    for name in ["preview.gif"] + [f"frame_{i:04}.png" for i in range(3)]:
        a, b = (tmp_path / "py" / name).read_bytes(), (tmp_path / "cli" / name).read_bytes()
        assert a == b, f"{name} differs from the tool's"
    # Without frames, only the preview.
    only = thinwall.render(run_dir, out=tmp_path / "only", frames=False)
    assert only["images"] == [] and sorted(p.name for p in (tmp_path / "only").iterdir()) == ["preview.gif"]


def is_particle(image):
    # Particles are saturated colours; the background, bodies and text are greys.
    rgb = image[..., :3].astype(np.int16)
    return rgb.max(axis=-1) - rgb.min(axis=-1) > 40


@pytest.mark.parametrize("width,height", [(400, 300), (320, 320)])
def test_a_frame_drawn_into_an_array_shows_the_fluid_above_the_membrane(run_dir, width, height):
    image = thinwall.render_frame(run_dir, 2, camera=FRONT, size=(width, height))
    assert image.shape == (height, width, 4) and image.dtype == np.uint8
    assert (image[..., 3] == 255).all(), "every pixel is opaque"
    # The eye is in the membrane's plane, so the membrane is the middle row; the legend's
    # bar at the bottom is coloured too and left out.
    mask = is_particle(image[: height - 40])
    rows = np.nonzero(mask)[0] + 0.5
    assert (rows < height / 2).sum() > 200
    assert (rows > height / 2 + 3).sum() == 0, "no particle below the membrane"
    mean_x = np.nonzero(mask)[1].mean() + 0.5
    assert abs(mean_x - width / 2) < 0.1 * width
    # The same camera given as a dict draws the same pixels.
    same = thinwall.render_frame(
        run_dir, 2, camera={"azimuth": 0, "elevation": 0, "target": [0, 0.2, 0]}, size=(width, height)
    )
    assert np.array_equal(image, same)


def test_frames_and_poses_read_back_as_the_run_wrote_them(run_dir):
    files = thinwall.frame_files(run_dir)
    assert [f.rsplit("/", 1)[-1] for f in files] == [f"frame_{i:05}.vtk" for i in range(3)]
    frames = [thinwall.read_frame(f) for f in files]
    assert [f["time"] for f in frames] == pytest.approx([0.0, 0.05, 0.1])
    last = frames[-1]
    n = len(last["ids"])
    assert n > 0 and last["positions"].shape == (n, 3) and last["velocities"].shape == (n, 3)
    assert last["densities"].shape == (n,) and last["ids"].dtype == np.uint32
    assert (last["positions"][:, 1] > 0.2).all(), "the fluid stays on the membrane"
    assert np.all(np.isfinite(last["velocities"]))
    poses = thinwall.read_poses(run_dir)
    assert [(p["frame"], p["body"]) for p in poses] == [(i, "cube") for i in range(3)]
    # The cube slides at 1 m/s along x.
    assert [p["translation"][0] for p in poses] == pytest.approx([0.0, 0.05, 0.1])
    assert all(p["rotation"] == pytest.approx([1, 0, 0, 0]) and "center_of_mass" not in p for p in poses)


def test_bad_input_is_refused_by_name(run_dir, tmp_path):
    with pytest.raises(thinwall.InputError) as e:
        thinwall.render_frame(run_dir, 0, camera="elevation=95")
    assert e.value.field == "camera" and "below 90" in str(e.value)
    with pytest.raises(thinwall.InputError) as e:
        thinwall.render_frame(run_dir, 0, camera={"azimuth": "east"})
    assert e.value.field == "camera" and "azimuth" in str(e.value)
    with pytest.raises(thinwall.InputError) as e:
        thinwall.render(run_dir, out=tmp_path / "x", size=(0, 100))
    assert e.value.field == "size" and "from 16" in str(e.value)
    with pytest.raises(thinwall.InputError) as e:
        thinwall.render(run_dir, out=tmp_path / "x", max_speed=float("nan"))
    assert e.value.field == "max_speed"
    with pytest.raises(thinwall.InputError) as e:
        thinwall.render_frame(run_dir, 3)
    assert "no frame 3" in str(e.value) and e.value.file == str(run_dir)
    with pytest.raises(thinwall.InputError):
        thinwall.render_frame(run_dir, -1)
    missing = tmp_path / "no-run"
    with pytest.raises((thinwall.InputError, thinwall.FileError)) as e:
        thinwall.render(missing)
    assert str(missing) in str(e.value)
    with pytest.raises(thinwall.FileError) as e:
        thinwall.read_frame(tmp_path / "frame_00000.vtk")
    assert e.value.file == str(tmp_path / "frame_00000.vtk")
    # A scene whose preview camera does not parse is refused before its run starts.
    bad = copy.deepcopy(SCENE)
    bad["output"]["preview"] = {"camera": "elevation=95"}
    with pytest.raises(thinwall.InputError) as e:
        thinwall.Scene.from_dict(bad).run(tmp_path / "never")
    assert "output.preview.camera" in str(e.value) and "below 90" in str(e.value)
    assert not (tmp_path / "never").exists()
