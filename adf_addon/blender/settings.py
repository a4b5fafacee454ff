"""Build settings as plain data (no bpy): defaults, conversion to core parameters, hashing.

The operator, the per-mesh settings and the add-on preferences all share the
fields of :class:`BuildSettings` (see :mod:`.props`); whatever holds them is
read with :meth:`BuildSettings.from_rna`. Distances are in the object's local
space, the space the ADF is built in (like modifier distances), and Blender
shows them in scene units.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, fields

import numpy as np

from ..core import BuildParams
from ..core.params import DEFAULT_MAX_MEMORY_MB
from ..core.tolerance import tol

ERROR_MODES = ("auto", "error", "target")
#: GPU pack layouts the preview can store (``adf_addon.gpu.pack``), the default first: ``auto`` stores
#: ``brick`` (shared 16-bit samples: ~16 B per leaf instead of ~69, frames ~0.93x ``grid``'s,
#: docs/benchmarks/gpu-memory.md) unless ``grid`` is smaller (deep sparse ADFs, whose brick index grid
#: outweighs the rest); ``grid`` drew frames 1.42x faster than the seed's ``hash``
#: (docs/benchmarks/render.md) with about one probe per query instead of about three.
GPU_LAYOUTS = ("auto", "brick", "grid", "hash_opt", "hash")
DEFAULT_GPU_LAYOUT = GPU_LAYOUTS[0]
#: Version of what :func:`source_hash` covers; bump when it changes meaning.
HASH_VERSION = b"adf-blender-source-1"


@dataclass(frozen=True)
class BuildSettings:
    """What the Build ADF operator builds for one mesh.

    Attributes:
        kind: ``surface`` | ``global`` | ``boundary``.
        max_level: deepest octree level (the ceiling with ``error_mode='target'``).
        error_mode: ``auto`` (1/1000 of the domain), ``error`` (subdivision
            threshold) or ``target`` (coarsest level meeting a target error).
        error: the distance used by ``error`` and ``target`` modes (local units).
        surface_tolerance: surface ADFs' relative error away from the surface.
        max_memory_mb: build memory budget in MiB.
        normals: also pack a normals texture for the GPU preview.
        crack_free: constrain T-junction samples so the field is continuous
            (``BuildParams.crack_free``).
        sheets: give sheets (zero-thickness and sub-cell-thin parts) a thin
            closed shell so they show up (``BuildParams.thickness``; off: 0).
        thickness: that shell's full thickness in local units; 0: automatic
            (0.05 finest cell, ``tol.sheet_thickness_cells``).
    """

    kind: str = "surface"
    max_level: int = 7
    error_mode: str = "auto"
    error: float = 1e-3
    surface_tolerance: float = tol.surface_tolerance
    max_memory_mb: float = DEFAULT_MAX_MEMORY_MB
    normals: bool = False
    crack_free: bool = False
    sheets: bool = True
    thickness: float = 0.0

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_rna(cls, owner, overrides: dict | None = None) -> BuildSettings:
        """Read the fields from ``owner`` (an operator, property group or preferences).

        Enum values are Blender-style upper case there; ``overrides`` wins per field.
        A field ``owner`` lacks (a settings holder older than the field) takes its default.
        """
        values = {}
        defaults = cls()
        for name in cls.field_names():
            value = (overrides or {}).get(name, getattr(owner, name, getattr(defaults, name)))
            values[name] = value.lower() if isinstance(value, str) else value
        return cls(**values)

    def to_rna(self, owner) -> None:
        """Write the fields to ``owner`` (upper-case enum values)."""
        for name, value in asdict(self).items():
            setattr(owner, name, value.upper() if isinstance(value, str) else value)

    def params(self) -> BuildParams:
        """The core's :class:`BuildParams` (raises ParameterError when out of range)."""
        if self.error_mode not in ERROR_MODES:
            from ..core import ParameterError

            raise ParameterError(f"error mode must be one of {', '.join(ERROR_MODES)}, got {self.error_mode!r}")
        c = self.canonical()  # float32-rounded: equal hashes build equal ADFs
        return BuildParams(
            kind=self.kind,
            max_level=c["max_level"],
            error=c["error"] if self.error_mode == "error" else None,
            target_error=c["error"] if self.error_mode == "target" else None,
            surface_tolerance=_f32(self.surface_tolerance),
            max_memory_mb=c["max_memory_mb"],
            crack_free=bool(self.crack_free),
            thickness=c.get("thickness", None if self.sheets else 0.0),
        )

    def canonical(self) -> dict:
        """JSON-able dict that is equal for equal builds.

        Floats are rounded to float32 because Blender stores float properties
        in single precision: a value typed in a script and the same value read
        back from a property must hash alike. ``error`` only counts in the
        modes that use it.
        """
        d = asdict(self)
        for name in ("error", "surface_tolerance", "max_memory_mb"):
            d[name] = _f32(d[name])
        if self.error_mode == "auto":
            d["error"] = None
        if self.kind != "surface":
            d["surface_tolerance"] = None
        d["max_level"] = int(d["max_level"])
        d["normals"] = bool(d["normals"])
        # Added later: left out when off, so ADFs built before it keep their hash (not "stale").
        if d.pop("crack_free"):
            d["crack_free"] = True
        # Sheets (added later): the default (on, automatic thickness) is left out, so ADFs of closed meshes
        # built before it keep their hash; an ADF of a mesh *with* sheets built before it needs a rebuild.
        sheets, thickness = d.pop("sheets"), d.pop("thickness")
        if not sheets:
            d["thickness"] = 0.0
        elif thickness > 0:
            d["thickness"] = _f32(thickness)
        return d


def _f32(value) -> float:
    """``value`` as Blender stores it in a float property (single precision)."""
    return float(np.float32(value))


def geometry_hash(vertices: np.ndarray, triangles: np.ndarray) -> str:
    """SHA-256 of the evaluated geometry (float32 positions, int32 triangle indices)."""
    v = np.ascontiguousarray(vertices, dtype=np.float32)
    t = np.ascontiguousarray(triangles, dtype=np.int32)
    h = hashlib.sha256()
    h.update(np.array([v.shape[0], t.shape[0]], dtype=np.int64).tobytes())
    h.update(v.tobytes())
    h.update(t.tobytes())
    return h.hexdigest()


def source_hash(geometry: str, settings: BuildSettings, ceiling=None) -> str:
    """Hash of everything that determines a stored ADF: geometry hash plus settings (plus a level ceiling that
    varies with position, :mod:`adf_addon.core.ceiling`, when Build for View plans one)."""
    h = hashlib.sha256(HASH_VERSION)
    h.update(geometry.encode())
    h.update(json.dumps(settings.canonical(), sort_keys=True).encode())
    if ceiling is not None:
        h.update(b"ceiling")
        h.update(ceiling.levels.tobytes())
    return h.hexdigest()
