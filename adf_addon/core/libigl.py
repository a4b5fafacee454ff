"""libigl's Python module, importable where scipy is not installed (the Blender extension ships no scipy).

libigl 2.6.3's compiled module ``igl.pyigl_core`` imports ``scipy.sparse``
while it initialises for one reason only: eight of its functions have an
empty sparse matrix as a default argument, and nanobind builds each default
at import time with ``scipy.sparse.csc_matrix((data, indices, indptr), shape)``
(measured: exactly 8 such calls and no other use of scipy; without
``scipy.sparse`` the import fails with ``ImportError: std::bad_cast``). The
Linux, macOS arm64 and Windows x64 wheels reference the same two names,
``scipy.sparse`` and ``scipy.sparse.csc_matrix``, and no other scipy module
(``tests/blender/test_extension_package.py`` checks the binaries).

This project calls only ``igl.AABB`` and ``igl.FastWindingNumberBVH``, which
take and return dense numpy arrays. So when scipy cannot be imported,
:func:`igl_module` puts a placeholder ``scipy.sparse`` into ``sys.modules``
for the duration of ``import igl`` and takes it out again: nothing else ever
sees it (another add-on that bundles scipy imports the real one), and calling
one of libigl's sparse functions without scipy fails with nanobind's
``TypeError`` naming ``scipy.sparse``. Where scipy is installed (the
development environment), ``igl`` is imported as usual.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
import types


class _NoScipyCscMatrix:
    """Stands in for ``scipy.sparse.csc_matrix`` while ``igl`` initialises: holds its arguments, does nothing."""

    def __init__(self, arg1=None, shape=None, *args, **kwargs):
        self.arg1, self.shape = arg1, shape

    def __repr__(self) -> str:
        return f"<placeholder csc_matrix shape={self.shape}: scipy is not installed>"


def scipy_available() -> bool:
    """Whether ``import scipy`` would find a package (an import hook refusing it counts as no)."""
    if "scipy" in sys.modules:
        return True
    try:
        return importlib.util.find_spec("scipy") is not None
    except (ImportError, ValueError):
        return False


def igl_module():
    """The ``igl`` module (imported once), with the placeholder of the module docstring if scipy is missing."""
    if "igl" in sys.modules or scipy_available():
        return importlib.import_module("igl")
    scipy = types.ModuleType("scipy", "placeholder while igl initialises (adf_addon.core.libigl)")
    sparse = types.ModuleType("scipy.sparse", scipy.__doc__)
    sparse.csc_matrix = _NoScipyCscMatrix
    scipy.sparse = sparse
    saved = {name: sys.modules.get(name) for name in ("scipy", "scipy.sparse")}
    sys.modules.update({"scipy": scipy, "scipy.sparse": sparse})
    try:
        return importlib.import_module("igl")
    finally:
        for name, previous in saved.items():
            if previous is None:
                sys.modules.pop(name, None)
            else:
                sys.modules[name] = previous
