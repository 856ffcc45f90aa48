"""Type stubs of the extension module ``thinwall._thinwall`` (see ``thinwall``'s docs).

Units: metres, seconds, m/s, kg/m^3; points and vectors in the world frame (a moving
body's grid in the body's own frame). Arrays of points are float64 ``(k, 3)``; anything
numpy converts to one is accepted.
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Vec3 = Sequence[float]
_Domain = Tuple[_Vec3, _Vec3]
_Rows = npt.ArrayLike
_F64 = npt.NDArray[np.float64]

__version__: str

class InputError(ValueError):
    """Bad input. ``str(e)`` is the command line's message; the parts are attributes."""

    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    field: Optional[str]

class FileError(OSError):
    """A file or directory that could not be read or written (``e.file``)."""

    message: str
    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    field: Optional[str]

class SimulationError(RuntimeError):
    """A run that blew up or whose pressure solve missed its tolerance."""

    message: str

class Grid:
    """A distance field on a regular grid (metres); signed fields are negative inside."""

    @property
    def values(self) -> _F64:
        """Node values (m), read-only, shape ``(nz, ny, nx)``, made once and then shared."""
    @property
    def shape(self) -> Tuple[int, int, int]:
        """``(nz, ny, nx)``."""
    @property
    def origin(self) -> Tuple[float, float, float]:
        """Node ``(0, 0, 0)``, metres."""
    @property
    def cell_size(self) -> float:
        """Cell size, metres."""
    @property
    def bounds(self) -> Tuple[Tuple[float, float, float], Tuple[float, float, float]]:
        """Lowest and highest corner, metres."""
    @property
    def signed(self) -> bool:
        """Signed (a solid) rather than unsigned (a shell)."""
    @property
    def lipschitz(self) -> float:
        """A Lipschitz constant of the interpolated field (dimensionless)."""
    @property
    def metadata(self) -> Optional[Dict[str, Any]]:
        """Metadata read from a cache file, or ``None``."""
    def distance(self, points: _Rows) -> _F64:
        """Trilinear distances (m) at ``points`` ``(k, 3)`` (m): shape ``(k,)``."""
    def gradient(self, points: _Rows) -> _F64:
        """Central-difference gradients (dimensionless) at ``points``: shape ``(k, 3)``."""
    def save(self, path: _Path, metadata: Optional[Dict[str, Any]] = None) -> None:
        """Writes the binary cache atomically."""
    @staticmethod
    def load(path: _Path) -> Grid:
        """Reads a binary cache written by ``save``."""

class Body:
    """A collision body: a distance field with contact parameters (``BODY.json``)."""

    @staticmethod
    def from_dict(description: Dict[str, Any], base: Optional[_Path] = None) -> Body:
        """A body from the keys of ``BODY.json``; mesh paths relative to ``base``."""
    @property
    def grid(self) -> Grid:
        """The body's distance field (shared, not copied)."""
    @property
    def name(self) -> Optional[str]: ...
    @property
    def thickness(self) -> float:
        """Contact distance from the surface, metres."""
    @property
    def restitution(self) -> float:
        """In [0, 1]; 1 is elastic."""
    @property
    def friction(self) -> float:
        """Coulomb friction coefficient."""
    @property
    def shell(self) -> bool: ...
    @property
    def moving(self) -> bool: ...
    @property
    def description(self) -> Dict[str, Any]:
        """The description with its defaults filled in."""

class Simulation:
    """A scene stepped from Python (``Scene.simulate()``); nothing is written to disk."""

    def step(self) -> Dict[str, Any]:
        """One step; its report (``time``, ``dt`` in s, ``particles``, ``cfl``, ...)."""
    def run_until(self, time: Optional[float] = None) -> int:
        """Steps until ``time`` (s; default the duration); returns the steps taken."""
    @property
    def time(self) -> float:
        """Simulated time, seconds."""
    @property
    def duration(self) -> float:
        """The scene's duration, seconds."""
    @property
    def steps(self) -> int: ...
    @property
    def done(self) -> bool: ...
    @property
    def positions(self) -> _F64:
        """``(n, 3)``, metres (a new array)."""
    @property
    def velocities(self) -> _F64:
        """``(n, 3)``, m/s (a new array)."""
    @property
    def densities(self) -> _F64:
        """``(n,)``, kg/m^3, measured where the particles stand."""
    @property
    def ids(self) -> npt.NDArray[np.uint32]:
        """``(n,)`` stable particle ids."""
    @property
    def leaked(self) -> Dict[str, int]:
        """Particles leaked through each body so far."""
    def __len__(self) -> int: ...

class Scene:
    """A checked scene: fluid, bodies, solver, time stepping and output."""

    @staticmethod
    def load(path: _Path) -> Scene: ...
    @staticmethod
    def from_dict(scene: Dict[str, Any], base: Optional[_Path] = None) -> Scene: ...
    @property
    def title(self) -> str: ...
    @property
    def duration(self) -> float:
        """Seconds."""
    @property
    def text(self) -> str:
        """The scene as JSON text."""
    def run(
        self,
        out: _Path,
        overwrite: bool = False,
        progress: Union[None, bool, Callable[[Dict[str, Any]], Optional[bool]]] = None,
    ) -> Dict[str, Any]:
        """Runs into ``out`` as ``thinwall run`` does; returns ``summary.json``'s dict."""
    def simulate(self) -> Simulation:
        """Starts the scene for stepping from Python, as ``run`` starts it."""

def mesh_sdf(
    vertices: _Rows,
    faces: npt.ArrayLike,
    cell_size: float,
    domain: Optional[_Domain] = None,
    shell: bool = False,
    max_distance: Optional[float] = None,
    band_cells: Optional[float] = None,
) -> Grid:
    """The distance field of a mesh: vertices ``(n, 3)`` (m), faces ``(m, 3)`` indices."""

def load_mesh(path: _Path) -> Tuple[_F64, npt.NDArray[np.int64]]:
    """``(vertices, faces)`` of an OBJ or STL file."""

def load_body(path: _Path) -> Body:
    """Reads a ``BODY.json`` and builds its distance field."""

def collide(
    body: Body,
    positions: _Rows,
    velocities: _Rows,
    dt: float,
    mode: str = "predictive",
) -> Tuple[_F64, _F64, npt.NDArray[np.uint32]]:
    """One step of ``dt`` s against ``body``: new ``(positions, velocities, hits)``."""

def icosphere(
    center: _Vec3 = (0.0, 0.0, 0.0), radius: float = 1.0, subdivisions: int = 5
) -> Tuple[_F64, npt.NDArray[np.int64]]:
    """The reference icosphere (m): ``20 * 4**subdivisions`` triangles on the sphere."""

_Camera = Union[None, str, Dict[str, Union[float, _Vec3]]]

def read_frame(path: _Path) -> Dict[str, Any]:
    """One frame file (VTK or PLY): ``time`` (s), ``positions`` and ``velocities``
    ``(k, 3)`` (m, m/s), ``densities`` ``(k,)`` (kg/m^3), ``ids`` ``(k,)`` uint32."""

def frame_files(run_dir: _Path) -> List[str]:
    """A run directory's frame files, in frame order."""

def read_poses(run_dir: _Path) -> List[Dict[str, Any]]:
    """A run's ``bodies.jsonl``: ``frame``, ``time`` (s), ``body``, ``translation`` (m),
    ``rotation`` ``[w, x, y, z]`` of ``X = R x + T``, and a dynamic body's
    ``center_of_mass`` (m); empty for a run without moving bodies."""

def render(
    run_dir: _Path,
    out: Optional[_Path] = None,
    camera: _Camera = None,
    size: Tuple[int, int] = (800, 600),
    preview_size: Tuple[int, int] = (400, 300),
    frames: bool = True,
    preview: bool = True,
    max_speed: Optional[float] = None,
    scene_dir: Optional[_Path] = None,
) -> Dict[str, Any]:
    """Draws a run as ``thinwall render`` does (PNG frames, ``preview.gif``) into
    ``out`` (default ``run_dir/render``); ``camera`` in the ``--camera`` syntax or a dict
    of its keys; ``max_speed`` in m/s. Returns what was written."""

def render_frame(
    run_dir: _Path,
    index: int,
    camera: _Camera = None,
    size: Tuple[int, int] = (800, 600),
    max_speed: Optional[float] = None,
    scene_dir: Optional[_Path] = None,
) -> npt.NDArray[np.uint8]:
    """Frame ``index`` drawn into a new ``(height, width, 4)`` RGBA array."""
