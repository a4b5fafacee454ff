"""ADFs (and their GPU packs) in ID custom properties of a mesh data-block — no bpy import.

Everything lives under one custom property, ``mesh["adf"]``, a group::

    adf/header        JSON string (below)
    adf/domain        float64 (4,)   origin xyz, size
    adf/leaf_level    uint8 (N,)     stored as bytes packed into int32 (see encodings)
    adf/sample_value  float32 (S,)
    adf/sheet_leaf    int32 (K,)     only for an ADF with sheet leaves (core/sheets.py) ...
    adf/sheet_mask    uint8 (K,)     ... bytes packed into int32; absent: no sheet leaves
    adf/rim_leaf      int32 (R,)     only for an ADF with rim leaves (core/rims.py) ...
    adf/rim_value     float32 (R, 24)  ... x, e1, e2 at the 8 corners ...
    adf/rim_code      uint8 (R,)     ... bytes packed into int32; absent: no rim leaves
    adf/pack/header   JSON string: the GPU pack's texture shapes and uniforms
    adf/pack/<name>   one array per packed texture

Pack versions. 5 (this add-on): 4, and ``adf_sheet_masks`` also holds the rim leaves' codes and
records (``core/rims.py``, ``gpu/sheet_masks.py``), located by the uniform ``adf_rim_base``; an older
add-on, which would read a rim code as a side mask, sees an unknown version and packs at draw time;
a version-4 pack is read with ``adf_rim_base`` 0 (its ADF has no rim leaves).
4: 3, but a ``brick`` pack leaves out the textures that hold
nothing but the ADF's samples (``gpu.pack.SAMPLE_TEXTURES``: the 16-bit cubes and coarse-leaf
corners, 2-3 copies of every sample). The pack header lists them under ``from_samples`` with
their dtype and shape, and :func:`load_pack` makes them again from the stored ADF with the
packer's own code (``gpu.pack.sample_textures``: bit-identical; with the ADF's checks about 1 us per leaf), after
checking that the index textures it makes with them equal the stored ones. A sample is thus
stored once, exactly, in the ADF. Older add-ons see an unknown version and pack at draw time.
3: 2 plus the sheet leaves' side-mask sampler
``adf_sheet_masks`` and its uniforms ``adf_sheet_split``, ``adf_sheet_table``, ``adf_sheet_half``.
A version-2 pack is still read as it is: its ADF predates sheet leaves, so
:func:`load_pack` adds the 1-texel mask and "no sheet leaves" uniforms
(:data:`SHEETLESS`) — no repacking, no rebuild note. 2: any layout, by default ``brick`` — the
quantised sample bricks are uint16 arrays, stored as ``bytes-in-int32`` (2 bytes
per sample, exact). 1 (before the brick layout): a ``hash``/``grid`` pack
without the brick samplers. :func:`load_pack` returns None for any other
version, so the overlay packs such an ADF at draw time (it still draws) and
:func:`pack_is_outdated` lets the panel say that a rebuild stores the compact
pack again.

Header::

    {"format": "adf-blender", "version": 1,
     "adf": <adf_addon.core.storage.header_of(adf)>,   # the .npz header
     "arrays": {name: {"dtype", "shape", "encoding"}},
     "geometry_hash", "settings", "source_hash", "stats"}

Loading goes through :func:`adf_addon.core.storage.from_arrays`, the same
checks as ``.npz`` files. Being on the *mesh* data-block, linked duplicates
share one ADF and save, append and link carry it.

Encodings. ID properties take float32, float64 and int32 numpy arrays by
memcpy and expose them through the buffer protocol, so reading is
``np.frombuffer`` (zero copy). Other dtypes (uint8 among them) are not
accepted as arrays: bpy 5.0.1 raises from inside the assignment and leaves a
stray exception set. So ``raw`` stores float32/float64/int32 as they are and
``bytes-in-int32`` stores the bytes of any other dtype, zero-padded to a
multiple of 4 and viewed as int32 — exact, no widening. Arrays are stored
flat; the header has their shapes.

Two bpy hazards shape the writes: assigning a numpy array onto an *existing*
array property of the same type copies into the old storage without resizing
it (a longer array overflows the heap), and a zero-copy view dangles once
the property is freed (undo, reload, rewrite). Hence every write replaces a
whole group (which bpy converts completely before swapping it in, so a
failed write leaves the old ADF intact), :func:`load_adf` copies by default,
and :func:`load_pack` views are only valid until the data-block next changes.

The functions take any mapping with ``in``, ``[]``, ``del`` and ``keys()``:
a bpy ID or a plain dict (which is how the tests without bpy use them).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass

import numpy as np

from ..core import storage as core_storage
from ..core.adf import ADF
from ..core.errors import StorageError
from ..gpu.pack import INDEX_TEXTURES, NO_COARSE_ENDS, SAMPLE_TEXTURES, sample_textures
from ..gpu.texture_layout import TextureLimitError

KEY = "adf"
PACK_KEY = "pack"
HEADER_KEY = "header"
FORMAT = "adf-blender"
VERSION = 1
PACK_FORMAT = "adf-blender-pack"
PACK_VERSION = 5
#: Pack versions :func:`load_pack` reads (2: before sheet leaves, completed with :data:`SHEETLESS`;
#: 3: every texture stored; 4: before rim leaves, completed with ``adf_rim_base`` 0).
READABLE_PACK_VERSIONS = (2, 3, 4, 5)
#: What a version-2 pack lacks: the sampler and uniforms of an ADF without sheet leaves.
SHEETLESS = {"textures": {"adf_sheet_masks": ((1, 1, 1), np.float32)},
             "uniforms": {"adf_sheet_split": -1, "adf_sheet_table": 0, "adf_sheet_half": 0.0}}
RAW_DTYPES = (np.dtype(np.float32), np.dtype(np.float64), np.dtype(np.int32))
#: Buffer formats an ID property array (or a numpy array) reports per storage dtype.
_BUFFER_FORMATS = {"float32": {"f"}, "float64": {"d"}, "int32": {"i", "l"}}
#: ID property names are limited to 63 bytes.
MAX_NAME = 63
#: Header fields besides the format's own, with the type their readers rely on.
_HEADER_FIELDS = {"geometry_hash": str, "source_hash": str, "settings": dict, "stats": dict}


@dataclass
class StoredPack:
    """A GPU pack read back from a mesh.

    Attributes:
        textures: name -> array with its original dtype and shape.
        uniforms: the pack's uniforms as JSON values (numpy arrays became lists).
        extra: the pack's other JSON-able attributes (for a GPUPack: ``bytes``,
            ``layout``, ``logical_bytes``, ``stats``, ``trace_bounds``).
        header: the whole pack header.
    """

    textures: dict
    uniforms: dict
    extra: dict
    header: dict


#: The settings key of an ADF baked from an operation stack (its value: the stack's description). Such an ADF
#: does not come from its mesh, so the status calls it baked and Build ADF does not replace it.
BAKED_KEY = "baked_from_stack"


def is_baked(header: dict | None) -> bool:
    """Whether a stored ADF's header (:func:`read_header`) is of a stack's bake, not of a build of its mesh."""
    return isinstance(header, dict) and isinstance(header.get("settings"), dict) and BAKED_KEY in header["settings"]


def holds_bake(idp) -> bool:
    """Whether ``idp`` holds a stack's bake; damaged data is none (a build replaces it). Cheap where it is not
    one: the header text is parsed and checked only when it names the key at all (live mode asks on every
    depsgraph update, and a header with its stats is tens of kilobytes of JSON)."""
    try:
        raw = idp[KEY][HEADER_KEY] if has_adf(idp) else None
    except (KeyError, TypeError):
        return False
    if not isinstance(raw, str) or f'"{BAKED_KEY}"' not in raw:
        return False
    try:
        return is_baked(read_header(idp))
    except StorageError:
        return False


# ------------------------------------------------------------------ encodings
def encode(array) -> tuple[np.ndarray, dict]:
    """``(flat array to store, metadata)`` for any numeric numpy array."""
    a = np.asarray(array)
    if a.dtype.kind not in "biuf":
        raise StorageError(f"cannot store arrays of dtype {a.dtype} (numeric dtypes only)")
    if a.dtype.byteorder == ">":
        a = a.astype(a.dtype.newbyteorder("<"))
    a = np.ascontiguousarray(a)
    meta = {"dtype": a.dtype.name, "shape": [int(n) for n in a.shape]}
    if a.dtype in RAW_DTYPES:
        meta["encoding"] = "raw"
        return a.reshape(-1), meta
    raw = a.reshape(-1).view(np.uint8)
    padded = np.zeros(-(-raw.size // 4) * 4, dtype=np.uint8)
    padded[: raw.size] = raw
    meta["encoding"] = "bytes-in-int32"
    return padded.view(np.int32), meta


def decode(stored, meta, name: str, source: str, copy: bool = True) -> np.ndarray:
    """The array ``encode`` turned into ``stored``; StorageError if they do not match."""
    where = f"{source}: ADF array {name}"
    try:
        dtype = np.dtype(meta["dtype"])
        shape = tuple(int(n) for n in meta["shape"])
        encoding = meta["encoding"]
    except (TypeError, KeyError, ValueError, OverflowError, SyntaxError) as exc:  # np.dtype("[") raises SyntaxError
        raise StorageError(f"{where} has unreadable metadata ({exc})") from None
    if any(n < 0 for n in shape) or dtype.kind not in "biuf":
        raise StorageError(f"{where} has an invalid shape {list(shape)} or dtype {dtype}")
    if encoding == "raw":
        storage_dtype = dtype
        if storage_dtype not in RAW_DTYPES:
            raise StorageError(f"{where}: dtype {dtype} cannot be stored raw")
    elif encoding == "bytes-in-int32":
        storage_dtype = np.dtype(np.int32)
    else:
        raise StorageError(f"{where} has unknown encoding {encoding!r}")
    try:
        view = memoryview(stored)
    except TypeError:
        raise StorageError(f"{where} is a {type(stored).__name__}, not an array") from None
    if not view.c_contiguous:  # only plain-dict callers can pass these; ID property arrays are contiguous
        raise StorageError(f"{where} is not a contiguous array")
    if view.itemsize != storage_dtype.itemsize or view.format.lstrip("<=@") not in _BUFFER_FORMATS[storage_dtype.name]:
        raise StorageError(f"{where} is stored as {view.format!r} items, expected {storage_dtype.name}")
    flat = np.frombuffer(view, dtype=storage_dtype) if view.nbytes else np.zeros(0, dtype=storage_dtype)
    count = math.prod(shape)
    if encoding == "raw":
        if flat.size != count:
            raise StorageError(f"{where} holds {flat.size} values, the header says {count}")
        out = flat.reshape(shape)
    else:
        nbytes = count * dtype.itemsize
        if flat.size != -(-nbytes // 4):
            raise StorageError(f"{where} holds {flat.size * 4} bytes, the header says {nbytes}")
        out = flat.view(np.uint8)[:nbytes].view(dtype).reshape(shape)
    return out.copy() if copy else out


def _json(value) -> str:
    return json.dumps(value, sort_keys=True, default=_json_default)


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def _source(idp) -> str:
    name = getattr(idp, "name", None)
    return f"mesh '{name}'" if isinstance(name, str) else "mesh"


# ---------------------------------------------------------------- ADF arrays
def has_adf(idp) -> bool:
    """Whether ``idp`` holds something under the ADF key (valid or not)."""
    return KEY in idp.keys()


def write_adf(idp, adf: ADF, *, geometry_hash: str, settings: dict, source_hash: str,
              stats: dict | None = None, pack=None, keep_samples: bool = False) -> None:
    """Store ``adf`` (and optionally its GPU ``pack``) on ``idp``, replacing what was there.

    ``keep_samples`` stores a ``brick`` pack's sample textures too (as pack version 3 did):
    a larger file, nothing to make again on load (preference *Store Quantised Samples*).
    """
    header = {
        "format": FORMAT,
        "version": VERSION,
        "adf": core_storage.header_of(adf),
        "arrays": {},
        "geometry_hash": geometry_hash,
        "settings": settings,
        "source_hash": source_hash,
        "stats": stats or {},
    }
    group = {}
    for name, array in adf.stored_arrays().items():
        group[name], header["arrays"][name] = encode(array)
    if pack is not None:
        group[PACK_KEY] = _pack_group(pack, source_hash, keep_samples)
    group[HEADER_KEY] = _json(header)
    idp[KEY] = group  # one whole-group swap: see the module docstring


def read_header(idp) -> dict | None:
    """The stored header, checked cheaply (no octree validation); None when there is no ADF.

    Checks the group's structure, format, version, the ``.npz`` header part and
    that every array is present with the stored type and size the header says.
    Raises StorageError with a one-line message otherwise.
    """
    if not has_adf(idp):
        return None
    source = _source(idp)
    group = idp[KEY]
    if not hasattr(group, "keys"):
        raise StorageError(f"{source}: custom property '{KEY}' is a {type(group).__name__}, not ADF data")
    raw = group.get(HEADER_KEY) if hasattr(group, "get") else None
    if not isinstance(raw, str):
        raise StorageError(f"{source}: custom property '{KEY}' has no ADF header (foreign or damaged data)")
    try:
        header = json.loads(raw)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise StorageError(f"{source}: ADF header is not valid JSON ({exc})") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise StorageError(f"{source}: custom property '{KEY}' is not ADF data (foreign format)")
    if header.get("version") != VERSION:
        raise StorageError(
            f"{source}: ADF data version {header.get('version')!r} is not supported "
            f"(this add-on reads {VERSION}); rebuild the ADF"
        )
    core_storage.parse_header(np.array(_json(header.get("adf"))), source)
    arrays = header.get("arrays")
    schema = {**core_storage.SCHEMA, **core_storage.OPTIONAL}  # the sheet table only where there are sheet leaves
    if (not isinstance(arrays, dict) or not set(core_storage.SCHEMA) <= set(arrays) <= set(schema)
            or ("sheet_leaf" in arrays) != ("sheet_mask" in arrays)
            or len({name in arrays for name in core_storage.RIMS}) > 1):
        listed = sorted(arrays) if isinstance(arrays, dict) else repr(arrays)[:60]
        raise StorageError(f"{source}: ADF header lists arrays {listed}, expected {sorted(core_storage.SCHEMA)}"
                           " (and optionally sheet_leaf with sheet_mask, rim_leaf with rim_value and rim_code)")
    # What the operator, the status and the panel read without further checks.
    for name, kind in _HEADER_FIELDS.items():
        if not isinstance(header.get(name), kind):
            raise StorageError(f"{source}: ADF header field {name!r} is missing or damaged; rebuild the ADF")
    for name, meta in arrays.items():
        if name not in group.keys():
            raise StorageError(f"{source}: ADF array {name} is missing")
        if not isinstance(meta, dict) or meta.get("dtype") != schema[name][0].name:
            raise StorageError(f"{source}: ADF array {name} has dtype {meta}, expected {schema[name][0]}")
        decode(group[name], meta, name, source, copy=False)  # size/type check only
    return header


def load_adf(idp, copy: bool = True) -> ADF | None:
    """The stored ADF, fully validated; None when there is none; StorageError when damaged.

    ``copy=False`` makes the ADF's arrays views of the ID property memory —
    only for immediate use, before anything can change or free the data-block.
    """
    header = read_header(idp)
    if header is None:
        return None
    group = idp[KEY]
    source = _source(idp)
    arrays = {name: decode(group[name], meta, name, source, copy) for name, meta in header["arrays"].items()}
    arrays["header"] = np.array(_json(header["adf"]))
    return core_storage.from_arrays(arrays, source=source)


def delete(idp) -> bool:
    """Remove the stored ADF (and pack); whether there was one."""
    if not has_adf(idp):
        return False
    del idp[KEY]
    return True


# ------------------------------------------------------------------ GPU pack
def _pack_parts(pack) -> tuple[dict, dict, dict]:
    """``(textures, uniforms, extra)`` of a GPUPack-like object or a mapping with those keys."""
    items = dict(pack) if isinstance(pack, dict) else dict(vars(pack))
    textures = dict(items.pop("textures", None) or {})
    uniforms = dict(items.pop("uniforms", None) or {})
    extra = {k: v for k, v in items.items() if not k.startswith("_")}
    try:
        _json(extra)
    except (TypeError, ValueError):
        raise StorageError(f"GPU pack attributes {sorted(extra)} are not all JSON-able") from None
    return textures, uniforms, extra


def _pack_group(pack, source_hash: str, keep_samples: bool = False) -> dict:
    textures, uniforms, extra = _pack_parts(pack)
    header = {"format": PACK_FORMAT, "version": PACK_VERSION, "source_hash": source_hash,
              "textures": {}, "uniforms": uniforms, "extra": extra, "from_samples": {}}
    from_samples = () if keep_samples or extra.get("layout") != "brick" else SAMPLE_TEXTURES
    group = {}
    for name, array in textures.items():
        if not isinstance(name, str) or not name or name == HEADER_KEY or len(name.encode()) > MAX_NAME:
            raise StorageError(f"GPU pack texture name {name!r} is not usable (1..{MAX_NAME} bytes, not 'header')")
        if name in from_samples:
            a = np.asarray(array)
            header["from_samples"][name] = {"dtype": a.dtype.name, "shape": [int(n) for n in a.shape]}
            continue
        group[name], header["textures"][name] = encode(array)
    group[HEADER_KEY] = _json(header)
    return group


def store_pack(idp, pack, keep_samples: bool = False) -> None:
    """Attach a GPU pack to the ADF stored on ``idp`` (replacing any previous pack).

    ``pack`` is an ``adf_addon.gpu.pack.GPUPack`` (``.textures``: name ->
    ndarray, ``.uniforms``: JSON-able dict, other attributes JSON-able) or a
    dict with those keys.
    """
    header = read_header(idp)
    if header is None:
        raise StorageError(f"{_source(idp)} has no ADF to attach a GPU pack to")
    idp[KEY][PACK_KEY] = _pack_group(pack, header["source_hash"], keep_samples)


def load_pack(idp, copy: bool = False, samples: bool = True) -> StoredPack | None:
    """The GPU pack stored with the ADF, or None (no ADF, no pack, or a pack of another ADF).

    With ``copy=False`` (default) the stored textures are zero-copy views of the ID
    property memory: upload them right away and do not keep them. The textures a
    version-4 pack left out (``from_samples``) are made again from the stored ADF;
    ``samples=False`` skips that (the result then lacks them: for checks only).
    """
    header = read_header(idp)
    if header is None or PACK_KEY not in idp[KEY].keys():
        return None
    source = _source(idp)
    group = idp[KEY][PACK_KEY]
    raw = group.get(HEADER_KEY) if hasattr(group, "get") else None
    try:
        pack_header = json.loads(raw) if isinstance(raw, str) else None
    except (json.JSONDecodeError, RecursionError):
        pack_header = None
    if not isinstance(pack_header, dict) or pack_header.get("format") != PACK_FORMAT:
        raise StorageError(f"{source}: the stored GPU pack is damaged; rebuild the ADF")
    version = pack_header.get("version")
    if version not in READABLE_PACK_VERSIONS or pack_header.get("source_hash") != header["source_hash"]:
        return None
    metas = pack_header.get("textures")
    if not isinstance(metas, dict):
        raise StorageError(f"{source}: the stored GPU pack has no texture list; rebuild the ADF")
    if not all(isinstance(pack_header.get(k, {}), dict) for k in ("uniforms", "extra")):
        raise StorageError(f"{source}: the stored GPU pack's uniforms are damaged; rebuild the ADF")
    textures = {}
    for name, meta in metas.items():
        if name not in group.keys():
            raise StorageError(f"{source}: GPU pack texture {name} is missing; rebuild the ADF")
        textures[name] = decode(group[name], meta, f"pack/{name}", source, copy)
    uniforms = pack_header.get("uniforms") or {}
    if version == 2:  # before sheet leaves: its ADF has none
        for name, (shape, dtype) in SHEETLESS["textures"].items():
            textures.setdefault(name, np.zeros(shape, dtype=dtype))
        uniforms = {**SHEETLESS["uniforms"], **uniforms}
    if version <= 3:  # before the 16-bit brick grid: a 32-bit one, whose shader path reads no coarse ends
        uniforms = {**NO_COARSE_ENDS, **uniforms}
    if version <= 4:  # before rim leaves: its ADF has none, so no code in its masks points past them
        uniforms = {"adf_rim_base": 0, **uniforms}
    from_samples = pack_header.get("from_samples") or {}
    if not isinstance(from_samples, dict):
        raise StorageError(f"{source}: the stored GPU pack's sample list is damaged; rebuild the ADF")
    if from_samples and samples:
        textures.update(_samples_again(idp, from_samples, textures, pack_header.get("extra") or {}, source))
    return StoredPack(textures, uniforms, pack_header.get("extra") or {}, pack_header)


def _samples_again(idp, metas: dict, stored: dict, extra: dict, source: str) -> dict:
    """The sample textures a version-4 pack left out, made from the ADF stored beside it."""
    if extra.get("layout") != "brick" or not set(metas) <= set(SAMPLE_TEXTURES):
        raise StorageError(f"{source}: the stored GPU pack names sample textures {sorted(metas)} "
                           "it cannot make again; rebuild the ADF")
    stats = extra.get("stats") or {}
    if not isinstance(stats, dict):
        raise StorageError(f"{source}: the stored GPU pack's stats are damaged; rebuild the ADF")
    try:
        made = sample_textures(load_adf(idp, copy=False), stats.get("brick_values", "u16"),
                               stats.get("brick_grid_bits"))
    except (ValueError, TypeError, KeyError, TextureLimitError) as exc:  # damaged options: as damaged data
        raise StorageError(f"{source}: the stored GPU pack's samples cannot be made again ({exc}); "
                           "rebuild the ADF") from None
    # The stored index textures place the samples: they must be what the packer makes of this ADF now.
    for name in INDEX_TEXTURES:
        if name not in stored or not np.array_equal(np.asarray(stored[name]), made[name]):
            raise StorageError(f"{source}: the stored GPU pack's {name} does not match its ADF; rebuild the ADF")
    out = {}
    for name, meta in metas.items():
        a = made[name]
        if not isinstance(meta, dict) or meta.get("dtype") != a.dtype.name or meta.get("shape") != list(a.shape):
            raise StorageError(f"{source}: GPU pack texture {name} made from the samples is {a.dtype.name} "
                               f"{list(a.shape)}, the header says {meta}; rebuild the ADF")
        out[name] = a
    return out


def pack_is_outdated(idp) -> bool:
    """Whether ``idp`` holds a GPU pack of another format version (e.g. a .blend saved before version 2)."""
    info = pack_info(idp)
    return info is not None and info.get("format") == PACK_FORMAT and info.get("version") not in READABLE_PACK_VERSIONS


def pack_info(idp) -> dict | None:
    """The stored GPU pack's header (texture shapes, uniforms), or None; never raises."""
    try:
        group = idp[KEY][PACK_KEY]
        header = json.loads(group[HEADER_KEY])
    except Exception:  # noqa: BLE001 - informative only (panel); load_pack does the checking
        return None
    return header if isinstance(header, dict) else None
