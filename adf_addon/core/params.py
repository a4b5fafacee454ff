"""Build parameters of an ADF, validated in one place.

Every check raises :class:`ParameterError` with a message that names the
parameter, the value given and the range accepted, so the CLI and the Blender
operator can show it as is.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from .adf import KINDS
from .errors import ParameterError
from .tolerance import tol

#: Resident bytes per leaf and per sample of a queryable ADF plus the build's
#: sample cache (see docs/architecture.md, "Memory"): used by the budget.
BYTES_PER_CELL = 73
BYTES_PER_CACHED_SAMPLE = 28
#: libigl's AABB and fast-winding-number trees plus the mesh arrays, per
#: triangle. Measured on a 1,310,720-triangle sphere inside bpy 4.5.18, 5.2.6
#: and 5.3.1 alike (resident memory after malloc_trim): AABB 240 MiB, fast
#: winding number 285-289 MiB, float64/int64 mesh arrays 45 MiB, 456-459 B/face.
#: (The 351 B/face measured earlier was RSS growth inside a process whose
#: allocator had freed pages to reuse, not what the trees hold.)
BYTES_PER_FACE = 460
#: Default memory budget: generous on a desktop, finite so an unreachable
#: target error cannot exhaust the machine.
DEFAULT_MAX_MEMORY_MB = 2048.0
#: Default error threshold as a fraction of the domain size when neither
#: ``error`` nor ``target_error`` is given.
DEFAULT_RELATIVE_ERROR = 1e-3
DEFAULT_MAX_LEVEL = 8


@dataclass(frozen=True)
class BuildParams:
    """What to build.

    Attributes:
        kind: ``global`` | ``boundary`` | ``surface``.
        max_level: deepest octree level, 0..12 (with ``target_error`` it is
            the ceiling of the level the model picks; default 12).
        error: subdivision threshold in mesh units (None: 1e-3 of the domain;
            0: refine every candidate cell to ``max_level``). Thresholds below
            the float32 resolution of the samples cannot be met and act as 0
            (the build records a warning).
        target_error: desired band max error (within two finest cells of the
            surface) in mesh units; :func:`.plan.plan` turns it into the
            shallowest max level and the threshold the trade-off model
            predicts to meet it (exclusive with ``error``).
        surface_tolerance: surface ADFs: fraction of |d| tolerated as error
            outside surface cells, in [0, 1].
        max_memory_mb: memory budget in MiB for the build: the distance
            trees of the mesh, the sample cache and the ADF. A mesh whose trees
            alone exceed it is refused before they are built; refinement stops
            where the next level would exceed it.
        padding: domain padding as a fraction of the mesh's largest extent.
        crack_free: after the build, replace every T-junction sample (a corner
            of finer leaves on a coarser leaf's face or edge) by the coarser
            leaf's interpolant there (:func:`.crack_free.constrain_t_junctions`):
            the field becomes continuous, so no tracer sees cracks between
            levels; no bytes added, band RMS error +14-21% in the cracks study.
        thickness: full thickness, in mesh units, of the closed shell given to
            sheets — zero-thickness parts and parts thinner than it (or than one
            finest cell), see :mod:`.sheets`. None (default):
            ``tol.sheet_thickness_cells`` (0.05) finest cell, held between
            lattice planes by the sheet leaves; 0: off (sheets vanish as
            before). Closed parts away from sheets are not offset.
    """

    kind: str = "surface"
    max_level: int | None = None
    error: float | None = None
    target_error: float | None = None
    surface_tolerance: float = tol.surface_tolerance
    max_memory_mb: float = DEFAULT_MAX_MEMORY_MB
    padding: float = tol.domain_padding
    crack_free: bool = False
    thickness: float | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ParameterError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        if self.max_level is not None:
            if (
                isinstance(self.max_level, bool)
                or not isinstance(self.max_level, (int,))
                and not (isinstance(self.max_level, float) and self.max_level.is_integer())
            ):
                raise ParameterError(f"max_level must be an integer, got {self.max_level!r}")
            if not 0 <= int(self.max_level) <= tol.max_level_ceiling:
                raise ParameterError(
                    f"max_level must be in 0..{tol.max_level_ceiling}, got {self.max_level} "
                    f"(deeper levels overflow the 64-bit cell keys)"
                )
            object.__setattr__(self, "max_level", int(self.max_level))
        if self.error is not None and self.target_error is not None:
            raise ParameterError("give either error or target_error, not both")
        if self.error is not None:
            # 0 is allowed: "no tolerance", refine every candidate cell to max_level.
            _positive_finite("error", self.error, allow_zero=True)
        if self.target_error is not None:
            _positive_finite("target_error", self.target_error)
        if not (isinstance(self.surface_tolerance, (int, float)) and 0.0 <= self.surface_tolerance <= 1.0):
            raise ParameterError(f"surface_tolerance must be in [0, 1], got {self.surface_tolerance!r}")
        _positive_finite("max_memory_mb", self.max_memory_mb)
        if not (isinstance(self.padding, (int, float)) and 0.0 <= self.padding <= 1.0):
            raise ParameterError(f"padding must be in [0, 1], got {self.padding!r}")
        if not isinstance(self.crack_free, bool):
            raise ParameterError(f"crack_free must be True or False, got {self.crack_free!r}")
        if self.thickness is not None:
            _positive_finite("thickness", self.thickness, allow_zero=True)

    @property
    def level_ceiling(self) -> int:
        """The deepest level the build may reach."""
        if self.max_level is not None:
            return self.max_level
        return tol.max_level_ceiling if self.target_error is not None else DEFAULT_MAX_LEVEL

    def threshold(self, domain_size: float) -> float:
        """Subdivision error threshold in mesh units for a domain of ``domain_size``."""
        if self.target_error is not None:
            return float(self.target_error)
        if self.error is not None:
            return float(self.error)
        return DEFAULT_RELATIVE_ERROR * domain_size

    @property
    def max_memory_bytes(self) -> int:
        return int(self.max_memory_mb * 1024 * 1024)

    def to_dict(self) -> dict:
        return asdict(self)


def _positive_finite(name: str, value, allow_zero: bool = False) -> None:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if not ok or value < 0 or (value == 0 and not allow_zero):
        what = "a finite number >= 0" if allow_zero else "a positive finite number"
        raise ParameterError(f"{name} must be {what}, got {value!r}")
