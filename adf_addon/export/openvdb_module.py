"""Find and import the OpenVDB Python module that Blender bundles — no new dependency.

Where it lives:

* inside Blender 4.4+ (and 5.x) ``import openvdb`` just works: the module is in
  Blender's own ``python/lib/python3.x/site-packages``, which is on ``sys.path``;
* in the ``bpy`` wheel (``pip install bpy``) the same file sits in
  ``bpy/<version>/python/lib/python3.11/site-packages/`` (Windows:
  ``.../python/lib/site-packages/``), which is *not* on ``sys.path``, even
  after ``import bpy``. We load just that extension module from there
  (``importlib`` by file path) rather than adding the folder to ``sys.path``,
  so Blender's other bundled packages (pxr, MaterialX, ...) stay out of the way;
* older builds and other distributions call it ``pyopenvdb``.

``bpy`` itself is never imported here: only its installed location is looked up.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
from pathlib import Path

from ..core.errors import ADFError


class OpenVDBMissing(ADFError):
    """No OpenVDB Python module can be imported."""


_MODULE = None


def _bundled_candidates() -> list[Path]:
    """Extension files named ``openvdb*`` in the bpy wheel's bundled site-packages (newest version first).

    bpy's location: its spec before import (the wheel's ``bpy/__init__.so``), or after import the
    module Blender put in ``sys.modules`` (4.5: ``bpy/4.5/scripts/modules/bpy/__init__.py``), so the
    folders above it are searched too.
    """
    specs = [importlib.util.find_spec("bpy") if "bpy" not in sys.modules else None,
             getattr(sys.modules.get("bpy"), "__spec__", None)]
    patterns = ("*/python/lib/python3*/site-packages/openvdb*", "*/python/lib/site-packages/openvdb*")
    for spec in specs:
        if spec is None or not spec.origin:
            continue
        start = Path(spec.origin).parent
        for root in [start, *list(start.parents)[:4]]:
            found = [p for pattern in patterns for p in root.glob(pattern) if p.suffix in (".so", ".pyd")]
            if found:
                return sorted(found, reverse=True)
    return []


def _load_file(path: Path):
    spec = importlib.util.spec_from_file_location("openvdb", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    sys.modules.setdefault("openvdb", module)
    return module


def load():
    """The OpenVDB module (cached); raises :class:`OpenVDBMissing` with what was tried."""
    global _MODULE
    if _MODULE is not None:
        return _MODULE
    tried = []
    for name in ("openvdb", "pyopenvdb"):
        try:
            _MODULE = importlib.import_module(name)
            return _MODULE
        except ImportError as exc:
            tried.append(f"import {name}: {exc}")
    for path in _bundled_candidates():
        try:
            _MODULE = _load_file(path)
            return _MODULE
        except ImportError as exc:
            tried.append(f"{path}: {exc}")
    raise OpenVDBMissing(
        "the OpenVDB Python module is not available (it ships with Blender 4.4+ and the bpy wheel; "
        "run inside Blender or install bpy). Tried: " + "; ".join(tried or ["nothing found"])
    )


def version() -> str | None:
    """``"12.0.0"``-style version of the module, or None when it is missing."""
    try:
        module = load()
    except OpenVDBMissing:
        return None
    v = getattr(module, "LIBRARY_VERSION", None)
    return ".".join(str(x) for x in v) if v is not None else None


def available() -> bool:
    return version() is not None or _MODULE is not None


def forget() -> None:
    """Drop the cached module, so the next :func:`load` searches again (tests simulate a missing one)."""
    global _MODULE
    _MODULE = None
