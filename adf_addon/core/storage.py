"""Versioned ``.npz`` files of ADFs — never pickled.

A file holds the arrays of :meth:`ADF.stored_arrays` and ``header``, a JSON
document in a 0-d unicode array::

    {"format": "adf-npz", "version": 1, "kind": ..., "max_level": ...,
     "params": {...}, "info": {...}, "sheet_half": 0.0}

plus, for an ADF with sheet leaves, ``sheet_leaf`` (K,) int32 and ``sheet_mask``
(K,) uint8 (optional: files without them load as "no sheet leaves"), for an ADF with rim leaves
``rim_leaf`` (R,) int32, ``rim_value`` (R, 24) float32 and ``rim_code`` (R,) uint8 (:mod:`.rims`; optional
the same way, all three or none), and for an ADF kept for
incremental rebuilds ``source_vertices`` (V, 3) float64, ``source_faces`` (F, 3) int64,
``source_exact`` (S,) float64 and ``source_margin`` (S,) float32 (:mod:`.source`; all four or none),
and for an ADF whose level ceiling varies with position ``level_ceiling`` (n, n, n) uint8 (:mod:`.ceiling`).

Loading checks every name, dtype, shape, the version and the octree's
consistency, and raises :class:`StorageError` with what is wrong. Saving
writes a temporary file and renames it, so a failed save never destroys the
previous file.
"""

from __future__ import annotations

import json
import os
import zipfile

import numpy as np

from .adf import ADF
from .ceiling import LevelCeiling
from .errors import ParameterError, StorageError

FORMAT = "adf-npz"
VERSION = 1
#: name → (dtype, ndim) of each stored array.
SCHEMA = {
    "domain": (np.dtype(np.float64), 1),
    "leaf_level": (np.dtype(np.uint8), 1),
    "sample_value": (np.dtype(np.float32), 1),
}
#: Arrays a file holds only when the ADF has sheet leaves (``core/sheets.py``); a file without them
#: (written before sheet leaves existed, or of a mesh without sheets) loads as "no sheet leaves".
OPTIONAL = {
    "sheet_leaf": (np.dtype(np.int32), 1),
    "sheet_mask": (np.dtype(np.uint8), 1),
    # Rim leaves (core/rims.py): their indices and per-corner plane / outline distances.
    "rim_leaf": (np.dtype(np.int32), 1),
    "rim_value": (np.dtype(np.float32), 2),
    "rim_code": (np.dtype(np.uint8), 1),
    # What the ADF was built from (core/source.py), only when kept for incremental rebuilds.
    "source_vertices": (np.dtype(np.float64), 2),
    "source_faces": (np.dtype(np.int64), 2),
    "source_exact": (np.dtype(np.float64), 1),
    "source_margin": (np.dtype(np.float32), 1),
    # A level ceiling that varies with position (core/ceiling.py: Build ADFs for View).
    "level_ceiling": (np.dtype(np.uint8), 3),
}
RIMS = ("rim_leaf", "rim_value", "rim_code")
SOURCE = ("source_vertices", "source_faces", "source_exact", "source_margin")


def header_of(adf: ADF) -> dict:
    """The JSON-able header describing ``adf``."""
    return {
        "format": FORMAT,
        "version": VERSION,
        "kind": adf.kind,
        "max_level": adf.max_level,
        "params": adf.params,
        "info": adf.info,
        "sheet_half": adf.sheet_half,
    }


def save(adf: ADF, path: str | os.PathLike) -> None:
    """Write ``adf`` to ``path`` (``.npz``) atomically."""
    path = os.fspath(path)
    tmp = f"{path}.tmp-{os.getpid()}"
    arrays = adf.stored_arrays()
    if adf.source is not None:
        arrays.update(adf.source.arrays())
    header = np.array(json.dumps(header_of(adf), sort_keys=True))
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, header=header, **arrays)
        os.replace(tmp, path)
    except OSError as exc:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise StorageError(f"cannot write {path}: {exc.strerror or exc}") from None


def load(path: str | os.PathLike) -> ADF:
    """Read an ADF written by :func:`save`; raises :class:`StorageError` on anything else."""
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise StorageError(f"ADF file not found: {path}")
    try:
        arrays = _read_members(path)
    except StorageError:
        raise
    except Exception as exc:  # a damaged zip/npy can fail in many ways; all mean "unreadable"
        reason = " ".join(str(exc).split())  # one line: numpy's own messages may span several
        raise StorageError(f"{path} is not a readable ADF .npz file ({type(exc).__name__}: {reason})") from None
    return from_arrays(arrays, source=path)


def _read_members(path: str) -> dict[str, np.ndarray]:
    """The arrays of an .npz, refusing any whose header claims more data than the member holds.

    Checking first means a damaged header cannot make numpy allocate an
    absurd array (or wait on it) before failing.
    """
    arrays = {}
    with zipfile.ZipFile(path) as archive:
        for info in archive.infolist():
            name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
            if name not in SCHEMA and name not in OPTIONAL and name != "header":
                continue  # unknown members are ignored, never parsed
            with archive.open(info) as fh:
                version = np.lib.format.read_magic(fh)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
                else:
                    raise StorageError(f"{path}: array {name} uses .npy format {version}, which is not supported")
                if dtype.hasobject:
                    raise StorageError(f"{path}: array {name} holds Python objects (pickled): refused")
                count = int(np.prod(shape, dtype=np.int64)) if shape else 1
                if count < 0 or count * max(dtype.itemsize, 1) > info.file_size:
                    raise StorageError(f"{path}: array {name} claims {shape} {dtype} but the file holds less")
            with archive.open(info) as fh:
                arrays[name] = np.lib.format.read_array(fh, allow_pickle=False)
    return arrays


def from_arrays(arrays: dict, source: str = "data") -> ADF:
    """Rebuild an ADF from ``header`` + stored arrays, checking everything."""
    missing = ({"header"} | set(SCHEMA)) - set(arrays)
    if missing:
        raise StorageError(f"{source} lacks {', '.join(sorted(missing))}: not an ADF file or truncated")
    header = parse_header(arrays["header"], source)
    present = {**SCHEMA, **{k: v for k, v in OPTIONAL.items() if k in arrays}}
    if ("sheet_leaf" in arrays) != ("sheet_mask" in arrays):
        raise StorageError(f"{source}: sheet_leaf and sheet_mask come together; one is missing")
    if len({name in arrays for name in RIMS}) > 1:
        raise StorageError(f"{source}: {', '.join(RIMS)} come together; some are missing")
    if len({name in arrays for name in SOURCE}) > 1:
        raise StorageError(f"{source}: {', '.join(SOURCE)} come together; some are missing")
    for name, (dtype, ndim) in present.items():
        a = np.asarray(arrays[name])
        if a.dtype != dtype or a.ndim != ndim:
            raise StorageError(f"{source}: array {name} is {a.dtype}{list(a.shape)}, expected {dtype} with {ndim} dim")
    domain = np.asarray(arrays["domain"])
    if domain.shape != (4,):
        raise StorageError(f"{source}: domain must hold 4 values (origin xyz, size), got {domain.shape}")
    try:
        adf = ADF(
            origin=domain[:3],
            size=float(domain[3]),
            max_level=header["max_level"],
            kind=header["kind"],
            leaf_level=arrays["leaf_level"],
            sample_value=arrays["sample_value"],
            params=header["params"],
            info=header["info"],
            sheet_leaf=arrays.get("sheet_leaf"),
            sheet_mask=arrays.get("sheet_mask"),
            sheet_half=header.get("sheet_half", 0.0),
            rim_leaf=arrays.get("rim_leaf"),
            rim_value=arrays.get("rim_value"),
            rim_code=arrays.get("rim_code"),
        )
        if "source_exact" in arrays:
            from .source import BuildSource

            adf.source = BuildSource.from_arrays(*(np.asarray(arrays[n]) for n in SOURCE), adf.sample_value)
        if "level_ceiling" in arrays:
            adf.ceiling = _ceiling(np.asarray(arrays["level_ceiling"]), adf.max_level)
    except StorageError as exc:
        raise StorageError(f"{source}: {exc}") from None
    return adf


def _ceiling(levels: np.ndarray, max_level: int) -> LevelCeiling:
    try:
        ceiling = LevelCeiling(levels)
    except ParameterError as exc:
        raise StorageError(f"level_ceiling: {exc}") from None
    if ceiling.max_level != max_level:
        raise StorageError(f"level_ceiling reaches level {ceiling.max_level}, the ADF's max level is {max_level}")
    return ceiling


def parse_header(raw, source: str = "data") -> dict:
    """Decode and check the JSON header (format, version, field types)."""
    a = np.asarray(raw)
    if a.dtype.kind != "U" or a.ndim != 0:
        raise StorageError(f"{source}: header is not a JSON string")
    try:
        header = json.loads(str(a))
    except (json.JSONDecodeError, RecursionError) as exc:
        raise StorageError(f"{source}: header is not valid JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise StorageError(
            f"{source}: not an ADF file (format {header.get('format') if isinstance(header, dict) else None!r})"
        )
    version = header.get("version")
    if version != VERSION:
        raise StorageError(f"{source}: ADF file version {version!r} is not supported (this build reads {VERSION})")
    level = header.get("max_level")
    if isinstance(level, bool) or not isinstance(level, int):
        raise StorageError(f"{source}: max_level must be an integer, got {level!r}")
    if not isinstance(header.get("kind"), str):
        raise StorageError(f"{source}: kind must be a string")
    half = header.get("sheet_half", 0.0)
    if isinstance(half, bool) or not isinstance(half, (int, float)) or not half >= 0 or half == float("inf"):
        raise StorageError(f"{source}: sheet_half must be a finite number >= 0, got {half!r}")
    for name in ("params", "info"):
        if not isinstance(header.get(name), dict):
            raise StorageError(f"{source}: {name} must be a JSON object")
    return header
