"""GPU textures of the stored ADFs, one set per mesh data-block, within the memory budget.

Key: ``(mesh.session_uid, header["source_hash"])``. The session uid is
unique per data-block for the whole Blender session (pointers get reused,
names change), so linked duplicates — objects sharing one mesh — share one
entry, and a rebuild (a new source hash) makes a new entry while the old one
of that mesh is dropped at once. Entries are made lazily, by the first draw
that needs them, from :func:`..store.load_pack`'s arrays uploaded as they are;
only a mesh saved without a pack (preference *Store GPU Pack* off) is packed
at draw time, once.

Freed: entries no visible-ADF object uses any more by :meth:`TextureCache.sweep`
(the depsgraph, undo and redo handlers call it), everything by
:meth:`TextureCache.clear` (file load, unregister). ``GPUTexture`` has no
``free()``: its GPU memory goes with the last Python reference, which the
entry holds, so dropping an entry frees its textures; :meth:`live_entries`
counts entries still alive anywhere (after a garbage collection), which is
how the tests check that nothing keeps textures past a clear.

Budget: an entry whose textures would take the cache over the preferences'
*GPU Memory Budget* is not made; the mesh gets a message instead
(:meth:`TextureCache.report`), which the Display panel shows.
"""

from __future__ import annotations

import gc
import weakref
from dataclasses import dataclass, field

import numpy as np

from ...core.errors import ADFError
from .. import store
from .upload import gpu_texture

#: Counters the tests read: ``uploads`` (entries made), ``packs`` (ADFs packed at draw time,
#: i.e. meshes without a stored pack).
COUNTERS = {"uploads": 0, "packs": 0}


def _layout() -> str:
    """The preferences' GPU layout for packing at draw time (the default outside a Blender context)."""
    from ..prefs import get_prefs, gpu_layout

    try:
        return gpu_layout(get_prefs())
    except Exception:  # noqa: BLE001 - no context (e.g. a draw during teardown): the default layout
        from ..settings import DEFAULT_GPU_LAYOUT

        return DEFAULT_GPU_LAYOUT


def _uniform_value(value):
    """A pack uniform as the shader takes it: ints stay ints, floats floats (``adf_sheet_half``), vectors lists."""
    if np.ndim(value):
        return [_uniform_value(v) for v in np.asarray(value).tolist()]
    if isinstance(value, (bool, int, np.integer)):
        return int(value)
    return float(value)


@dataclass
class Refusal:
    """Why a mesh is not drawn: ``needed`` bytes over the budget, or an error (``needed`` None)."""

    key: tuple | None
    needed: int | None
    message: str


@dataclass(eq=False)
class Entry:
    """One mesh's ADF on the GPU, and what drawing it needs besides the textures.

    ``origin``, ``size``, ``kind`` and :attr:`finest_cell` make it stand in for
    the ADF in :func:`adf_addon.shading.trace_settings.trace_block`.
    """

    key: tuple
    mesh_name: str
    textures: dict
    uniforms: dict
    origin: np.ndarray
    size: float
    kind: str
    max_level: int
    bytes: int
    source: str  # "stored pack" or "packed at draw time"
    #: The pack's ``trace_bounds`` rows (adf_addon/gpu/trace_bounds.py); None for a pack stored before them.
    trace_bounds: list | None = None
    #: ``(iso, batch, bytes)`` of the Octree view's lines, made by its first draw (see wire_draw).
    wire: tuple | None = None
    notes: list = field(default_factory=list)

    @property
    def finest_cell(self) -> float:
        return self.size / (1 << self.max_level)

    @property
    def has_normals(self) -> bool:
        return int(self.uniforms.get("adf_normal_mode", 0)) != 0

    @property
    def centre(self) -> np.ndarray:
        return self.origin + 0.5 * self.size


def mesh_key(mesh) -> tuple | None:
    """The cache key of ``mesh``'s stored ADF, None when it has none; StorageError when damaged."""
    header = store.read_header(mesh)
    return None if header is None else (mesh.session_uid, header["source_hash"])


def _mib(n: float) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n / 1024:.0f} KiB"


class TextureCache:
    """Entries by key, plus one message per mesh for the panel."""

    def __init__(self):
        self._entries: dict[tuple, Entry] = {}
        #: session uid -> why that mesh is not drawn (its key, the bytes it needs, the message).
        self._refused: dict[int, Refusal] = {}
        #: session uid -> the level a progressive build landed last, drawn instead of the stored ADF
        #: until the build ends (:meth:`end_previews`): written, cancelled or failed.
        self._previews: dict[int, Entry] = {}
        self._alive = weakref.WeakSet()

    # -------------------------------------------------------------- queries
    def __len__(self) -> int:
        return len(self._entries) + len(self._previews)

    def keys(self) -> list:
        return list(self._entries)

    def has_refusals(self) -> bool:
        return bool(self._refused)

    def total_bytes(self) -> int:
        return sum(e.bytes for e in self._entries.values()) + sum(e.bytes for e in self._previews.values())

    def previews(self) -> dict:
        """session uid -> the preview entry drawn for that mesh (a progressive build's latest level)."""
        return dict(self._previews)

    def live_entries(self) -> int:
        """Entries still referenced anywhere (cached or leaked), after a garbage collection."""
        gc.collect()
        return len(self._alive)

    def report(self, mesh) -> tuple[str, str] | None:
        """``(icon, text)`` about ``mesh``'s textures for the panel, or None before its first draw."""
        uid = mesh.session_uid
        if uid in self._previews:
            return "TIME", f"Building: level {self._previews[uid].max_level} drawn ({self._previews[uid].source})"
        if uid in self._refused:
            return "ERROR", self._refused[uid].message
        for entry in self._entries.values():
            if entry.key[0] == uid:
                notes = "; ".join(entry.notes)
                return "CHECKMARK", f"GPU: {_mib(entry.bytes)}, {entry.source}" + (f" ({notes})" if notes else "")
        return None

    # ------------------------------------------------------------- lookups
    def entry_for(self, mesh, budget_bytes: float) -> Entry | None:
        """The mesh's entry, made (uploaded) if needed; None when it has no ADF or is refused.

        While a progressive build of the mesh runs, its latest landed level (:meth:`show_preview`).
        """
        uid = mesh.session_uid
        preview = self._previews.get(uid)
        if preview is not None:
            return preview
        try:
            key = mesh_key(mesh)
        except ADFError as exc:
            self._refused[uid] = Refusal(None, None, str(exc))
            return None
        if key is None:
            self._drop_mesh(uid)
            self._refused.pop(uid, None)
            return None
        entry = self._entries.get(key)
        if entry is not None:
            self._refused.pop(uid, None)  # a draw that fails again re-reports (refuse_message)
            return entry
        refused = self._refused.get(uid)
        if refused is not None and refused.key == key:
            # The same data: the same answer without reloading it, unless it fits now.
            if refused.needed is None:
                return None
            if not self.fits(refused.needed, budget_bytes):
                refused.message = self._over_budget(refused.needed, budget_bytes)
                return None
        self._drop_mesh(uid)  # a rebuilt ADF replaces the old textures before the new ones load
        try:
            entry = self._load(mesh, key, budget_bytes)
        except ADFError as exc:
            self._refused[uid] = Refusal(key, None, f"Not drawn: {exc}")
            return None
        if entry is not None:
            self._refused.pop(uid, None)
            self._entries[key] = entry
            self._alive.add(entry)
        return entry

    def fits(self, extra_bytes: int, budget_bytes: float) -> bool:
        return self.total_bytes() + extra_bytes <= budget_bytes

    def _load(self, mesh, key, budget_bytes) -> Entry | None:
        header = store.read_header(mesh)
        stored = store.load_pack(mesh)  # zero-copy views: uploaded right here, not kept
        if stored is not None:
            arrays, uniforms, source = stored.textures, stored.uniforms, "stored pack"
            bounds = stored.extra.get("trace_bounds") or None
        else:
            from ...gpu.pack import pack  # imported at call time: the tests count calls by patching it

            adf = store.load_adf(mesh)
            packed = pack(adf, normals=bool((header.get("settings") or {}).get("normals")), layout=_layout())
            COUNTERS["packs"] += 1
            arrays, uniforms, source = packed.textures, dict(packed.uniforms), "packed at draw time"
            bounds = packed.trace_bounds
            if store.pack_is_outdated(mesh):
                # A .blend saved before the current pack format: drawn from a fresh pack; a build stores it.
                source += "; stored pack is an older format, Build ADF again to store the compact one"
        nbytes = int(sum(np.asarray(a).nbytes for a in arrays.values()))
        if not self.fits(nbytes, budget_bytes):
            self._refused[mesh.session_uid] = Refusal(key, nbytes, self._over_budget(nbytes, budget_bytes))
            return None
        meta = header["arrays"]["domain"]
        domain = store.decode(mesh[store.KEY]["domain"], meta, "domain", f"mesh '{mesh.name}'")
        textures = {name: gpu_texture(a) for name, a in arrays.items()}
        COUNTERS["uploads"] += 1
        return Entry(
            key=key, mesh_name=mesh.name, textures=textures,
            uniforms={k: _uniform_value(v) for k, v in uniforms.items()},
            origin=np.array(domain[:3], dtype=np.float64), size=float(domain[3]),
            kind=str(header["adf"]["kind"]), max_level=int(header["adf"]["max_level"]),
            bytes=nbytes, source=source, trace_bounds=bounds,
        )

    # ------------------------------------------------------------ previews
    def show_preview(self, mesh, adf, pack, budget_bytes: float, label: str) -> Entry | None:
        """Upload ``pack`` (of ``adf``) and draw it for ``mesh`` until :meth:`end_previews`; None over budget.

        The stored ADF is not touched: a cancelled build draws it again, a finished one draws its result.
        """
        uid = mesh.session_uid
        old = self._previews.pop(uid, None)
        nbytes = int(sum(np.asarray(a).nbytes for a in pack.textures.values()))
        if not self.fits(nbytes, budget_bytes):
            if old is not None:
                self._previews[uid] = old  # keep the coarser level rather than nothing
            return None
        entry = Entry(
            key=(uid, f"preview:{adf.max_level}"), mesh_name=mesh.name,
            textures={name: gpu_texture(a) for name, a in pack.textures.items()},
            uniforms={k: _uniform_value(v) for k, v in pack.uniforms.items()},
            origin=np.asarray(adf.origin, dtype=np.float64), size=float(adf.size), kind=str(adf.kind),
            max_level=int(adf.max_level), bytes=nbytes, source=label, trace_bounds=pack.trace_bounds,
        )
        COUNTERS["uploads"] += 1
        self._previews[uid] = entry
        self._alive.add(entry)
        return entry

    def end_previews(self) -> None:
        """Drop every preview: the stored ADFs (new or previous) are drawn again."""
        self._previews.clear()

    def _over_budget(self, needed: int, budget_bytes: float) -> str:
        return (f"Not drawn: needs {_mib(needed)} of GPU memory; budget {_mib(budget_bytes)}, "
                f"{_mib(self.total_bytes())} in use (Preferences › Add-ons › ADF Preview)")

    def refuse_message(self, mesh, message: str) -> None:
        """Record why drawing ``mesh`` failed after its entry was found (shown until a draw succeeds)."""
        self._refused[mesh.session_uid] = Refusal(None, None, message)

    def note(self, entry: Entry, text: str) -> None:
        """Attach a remark the panel shows with the entry (e.g. a view that could not be drawn)."""
        if text not in entry.notes:
            entry.notes.append(text)

    # ------------------------------------------------------------- freeing
    def _drop_mesh(self, uid) -> None:
        for key in [k for k in self._entries if k[0] == uid]:
            del self._entries[key]

    def sweep(self, live_keys) -> int:
        """Drop entries whose key is not in ``live_keys``; how many were dropped."""
        live = set(live_keys)
        dead = [k for k in self._entries if k not in live]
        for key in dead:
            del self._entries[key]
        live_uids = {k[0] for k in live}
        for uid in [u for u in self._refused if u not in live_uids]:
            del self._refused[uid]
        return len(dead)

    def clear(self) -> None:
        """Drop everything (file load, unregister)."""
        self._entries.clear()
        self._refused.clear()
        self._previews.clear()


def live_keys(objects) -> set:
    """Keys of the meshes of mesh ``objects`` that show their ADF (damaged ADFs skipped)."""
    keys = set()
    for obj in objects:
        if obj.type != "MESH" or obj.data is None or not obj.adf_display.show:
            continue
        try:
            key = mesh_key(obj.data)
        except ADFError:
            continue
        if key is not None:
            keys.add(key)
    return keys


#: The add-on's one cache.
CACHE = TextureCache()
