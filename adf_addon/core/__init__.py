"""Pure-numpy ADF core: meshes, exact distance, construction, reconstruction, storage.

Imports neither bpy nor any GL module.
"""

from .adf import ADF, KINDS
from .build import build
from .distance import SignedDistance
from .errors import ADFError, BudgetError, MeshError, ParameterError, StorageError
from .mesh import Mesh
from .params import BuildParams
from .sampling import gradient, sample
from .tolerance import tol

__all__ = [
    "ADF",
    "KINDS",
    "build",
    "SignedDistance",
    "ADFError",
    "BudgetError",
    "MeshError",
    "ParameterError",
    "StorageError",
    "Mesh",
    "BuildParams",
    "gradient",
    "sample",
    "tol",
]
