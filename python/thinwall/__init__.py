"""Thinwall: SPH fluids against signed-distance-field bodies and thin shells.

Everything is SI and in the world frame: positions and distances in metres, times in
seconds, velocities in m/s, densities in kg/m^3. Arrays of points are float64 ``(k, 3)``.

- Distance fields: :func:`mesh_sdf` (a mesh as arrays, see :func:`load_mesh` for OBJ and
  STL files), :func:`mesh_file_sdf`, :func:`shape_sdf` (an analytic shape), and
  :class:`Grid` with its queries and binary cache.
- Bodies and one collision step: :func:`load_body`, :meth:`Body.from_dict`,
  :func:`collide` (the step of ``thinwall collide``, bitwise).
- Scenes: :meth:`Scene.load`, :meth:`Scene.from_dict`, :meth:`Scene.run` (the run of
  ``thinwall run``), :meth:`Scene.simulate` to step one from Python, and
  :func:`read_summary` for a run directory's ``summary.json``.
- Run directories: :func:`frame_files` and :func:`read_frame` read the particles of its
  frames back as arrays, :func:`read_poses` the moving bodies' poses, :func:`render`
  draws it as ``thinwall render`` does (PNG frames and an animated GIF) and
  :func:`render_frame` one frame into an RGBA array.

Bad input raises :class:`InputError` (a ``ValueError``) with the message, file, line and
field the command line reports; files that cannot be read or written raise
:class:`FileError` (an ``OSError``); a run that blows up raises :class:`SimulationError`.
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

from ._thinwall import (
    Body,
    FileError,
    Grid,
    InputError,
    Scene,
    SimulationError,
    Simulation,
    __version__,
    collide,
    frame_files,
    icosphere,
    load_body,
    load_mesh,
    mesh_sdf,
    read_frame,
    read_poses,
    render,
    render_frame,
)

__all__ = [
    "Body",
    "FileError",
    "Grid",
    "InputError",
    "Scene",
    "Simulation",
    "SimulationError",
    "__version__",
    "collide",
    "frame_files",
    "icosphere",
    "load_body",
    "load_mesh",
    "mesh_file_sdf",
    "mesh_sdf",
    "read_frame",
    "read_poses",
    "read_summary",
    "render",
    "render_frame",
    "shape_sdf",
]

Vec3 = Sequence[float]
Domain = Tuple[Vec3, Vec3]
PathLike = Union[str, "os.PathLike[str]"]


def _body_keys(
    cell_size: float,
    domain: Optional[Domain],
    shell: bool,
    max_distance: Optional[float],
) -> Dict[str, Any]:
    keys: Dict[str, Any] = {"cell_size": cell_size, "shell": shell}
    if domain is not None:
        lo, hi = domain
        keys["domain"] = {"min": list(lo), "max": list(hi)}
    if max_distance is not None:
        keys["max_distance"] = max_distance
    return keys


def shape_sdf(
    shape: Mapping[str, Any],
    cell_size: float,
    domain: Optional[Domain] = None,
    shell: bool = False,
    invert: bool = False,
    max_distance: Optional[float] = None,
) -> Grid:
    """The distance field of an analytic shape, sampled exactly at every node.

    ``shape`` is a body description's shape, e.g. ``{"kind": "sphere", "center": [0, 0, 0],
    "radius": 0.5}`` (kinds: plane, sphere, box, capsule, cylinder, torus; metres).
    ``cell_size`` is in metres; ``domain`` ``((x, y, z), (x, y, z))`` the lowest and
    highest corner (default: the shape's bounds plus 8 cells; a plane needs one).
    ``shell=True`` gives the unsigned distance; ``invert=True`` the complement (a
    container); ``max_distance`` (metres) clamps the field beyond it.
    """
    desc = {"shape": dict(shape), "invert": invert}
    desc.update(_body_keys(cell_size, domain, shell, max_distance))
    return Body.from_dict(desc).grid


def mesh_file_sdf(
    path: PathLike,
    cell_size: float,
    domain: Optional[Domain] = None,
    shell: bool = False,
    max_distance: Optional[float] = None,
) -> Grid:
    """The distance field of the mesh in an OBJ or STL file (metres), as a body
    description naming that file builds it; arguments as :func:`shape_sdf`."""
    desc = {"shape": {"kind": "mesh", "path": os.fspath(os.path.abspath(path))}}
    desc.update(_body_keys(cell_size, domain, shell, max_distance))
    return Body.from_dict(desc).grid


def read_summary(run_dir: PathLike) -> Dict[str, Any]:
    """The ``summary.json`` of a run directory, as a dict (see the README's Scenes
    section for its fields; times in seconds)."""
    path = os.path.join(os.fspath(run_dir), "summary.json")
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except FileNotFoundError as e:
        raise FileError(f"{path}: no summary (not a run directory, or a run still going)") from e
    except json.JSONDecodeError as e:
        raise InputError(f"{path}:{e.lineno}:{e.colno}: {e.msg}") from e
