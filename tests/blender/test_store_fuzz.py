"""Fuzz the ID-property loader (no bpy): seeded mutations of a stored ADF give clear errors, never a crash.

The store's functions take any mapping (see ``adf_addon/blender/store.py``),
so the mutations are applied to a plain dict shaped exactly like ``mesh["adf"]``:
the header JSON (structurally: keys deleted, values of every type swapped in
at random paths; and textually: truncation, splices, deep nesting), the ADF
arrays and the GPU pack (truncated, extended, other dtypes, byte order,
non-contiguous, NaN/inf, random bytes, replaced by non-arrays, deleted), and
the group itself. For each input every reader must either succeed with a
well-formed result or raise the store's :class:`StorageError` with a one-line
message; ``pack_info`` must never raise. A hang fails through ``SIGALRM``.

``mutate`` is shared with the bpy case ``case_fuzz_real_id_properties``
(``cases_extremes.py``), which applies a subset to real ID properties.
"""

from __future__ import annotations

import copy
import json
import math
import signal
import time

import numpy as np
import pytest

from adf_addon.blender import store
from adf_addon.core import ADF, BuildParams, Mesh, build, sample
from adf_addon.core.errors import StorageError

SEED = 20260517
N_MUTATIONS = 8000
#: Wall-clock ceiling of the whole loop: a hang (or a pathological slowdown) fails here.
TIME_LIMIT_S = 60

_NAN, _INF = float("nan"), float("inf")
#: Values of every JSON type (and some that only Python dicts can hold), swapped in anywhere.
WEIRD = [
    None, True, False, 0, -1, 1, 2, 3, 12, 13, 255, 2**31, 2**63, 2**80, -(2**80), 0.5, -0.0, 1e-320, 1e308,
    -1e308, _NAN, _INF, -_INF, "", "x", "float32", "float64", "int32", "uint8", ">f4", "O", "V8", "U3", "f4,i4",
    "(2,2)f4", "raw", "bytes-in-int32", "zip", "adf-blender", "adf-npz", "adf-blender-pack", "surface", "\u00e9\u4e2d",
    "x" * 5000, [], [1], [-1], [0, 0], [_INF], [_NAN], [2**62, 2**62], [1.5], ["a"], [[1]], [None], {}, {"a": 1},
    {"dtype": "float32", "shape": [1], "encoding": "raw"}, {"names": ["a"], "formats": ["f4"]},
]
#: What a bpy ID property can hold as an array (the plain-dict fuzz also uses the others).
BPY_ARRAY_DTYPES = (np.float32, np.float64, np.int32)
OTHER_DTYPES = (np.int64, np.uint8, np.int8, np.int16, np.uint16, np.float16, np.bool_, np.complex64, np.uint32)


# ------------------------------------------------------------------ the base
def base_group(adf, pack=None) -> dict:
    """``mesh["adf"]`` as written by the store, as a plain dict of numpy arrays and strings.

    Build timings are zeroed first so the header text, and with it every
    seeded mutation, is the same on every run.
    """
    adf.info = _without_timings(adf.info)
    idp = {}
    store.write_adf(idp, adf, geometry_hash="g" * 64, settings={"max_level": adf.max_level}, source_hash="s" * 64,
                    stats={"leaves": adf.leaf_count, "samples": int(adf.sample_value.size)}, pack=pack)
    return idp[store.KEY]


def _without_timings(value):
    if isinstance(value, dict):
        return {k: (0.0 if k == "seconds" or k.endswith("_seconds") else _without_timings(v)) for k, v in value.items()}
    return value


def synthetic_pack(rng=None) -> dict:
    rng = rng or np.random.default_rng(2)
    return {
        "textures": {
            "adf_hash": rng.random((3, 8, 4)).astype(np.float32),
            "adf_leaves": rng.random((5, 4)).astype(np.float32),
            "bytes8": rng.integers(0, 255, (5, 3), dtype=np.uint8),
        },
        "uniforms": {"adf_max_level": 3, "scale": 0.5, "vec": [0, 1, 2]},
        "layout": "hash",
        "bytes": {"total": 1},
    }


# ------------------------------------------------------------- the mutations
def _nodes(value, path=()):
    """Every (path, value) in a JSON tree, the root included."""
    yield path, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _nodes(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value[:8]):
            yield from _nodes(v, path + (i,))


def _pick(rng, seq):
    return seq[int(rng.integers(len(seq)))]


def _weird(rng):
    return copy.deepcopy(_pick(rng, WEIRD))


def _perturb(rng, value):
    """A near miss of ``value``: numbers nudged, strings edited, containers trimmed."""
    if isinstance(value, bool):
        return not value
    if isinstance(value, int):
        return _pick(rng, [value + 1, value - 1, -value, value * 2, value * 10**9, float(value), str(value)])
    if isinstance(value, float):
        return _pick(rng, [value * 2, -value, value + 1e-7, _NAN, _INF, int(value) if math.isfinite(value) else 0])
    if isinstance(value, str):
        return _pick(rng, [value[:-1], value + "x", value.upper(), "", value * 2])
    if isinstance(value, list):
        return _pick(rng, [value[:-1], value + value[:1], value[::-1], [value]])
    if isinstance(value, dict):
        return {k: v for i, (k, v) in enumerate(value.items()) if i % 2}
    return value


def _mutate_json(rng, text: str) -> str:
    """A structural or textual mutation of the JSON ``text``."""
    op = int(rng.integers(10))
    if op >= 7:  # textual
        i = int(rng.integers(len(text) + 1))
        kind = int(rng.integers(5))
        if kind == 0:
            return text[:i]
        if kind == 1:
            return "[" * int(rng.integers(1, 200_000)) + text
        if kind == 2:
            splice = ['"', "}", "{", "]", ",", ":", "9", "-", "null", "NaN", "1e999", "\\"]
            return text[:i] + _pick(rng, splice) + text[i:]
        if kind == 3:
            return text[:i] + text[i + int(rng.integers(1, 30)):]
        return "".join(chr(int(c)) for c in rng.integers(1, 0x2FF, int(rng.integers(0, 60))))
    try:
        tree = json.loads(text)
    except (ValueError, RecursionError):
        return text + "}"
    nodes = list(_nodes(tree))
    path, value = _pick(rng, nodes)
    if not path:
        return json.dumps(_weird(rng) if op == 0 else _perturb(rng, value))
    parent = tree
    for key in path[:-1]:
        parent = parent[key]
    last = path[-1]
    if op == 0:  # delete
        del parent[last]
    elif op in (1, 2):  # any value of any type
        parent[last] = _weird(rng)
    elif op == 3:  # a near miss
        parent[last] = _perturb(rng, value)
    elif op == 4:  # type confusion: another node of the same tree
        parent[last] = copy.deepcopy(_pick(rng, nodes)[1])
    elif op == 5 and isinstance(parent, dict):  # an extra key
        parent[_pick(rng, ["extra", "", "arrays", "dtype", "x" * 70])] = _weird(rng)
    else:
        parent[last] = _perturb(rng, _perturb(rng, value))
    return json.dumps(tree)  # NaN/Infinity are written as such (allow_nan), as Python's json reads them


def _mutate_array(rng, a, bpy_safe: bool):
    """A damaged copy of array ``a`` (or something that is not an array at all)."""
    a = np.asarray(a)
    if a.dtype.kind not in "biufc" or a.ndim != 1:  # already damaged beyond arrays of numbers
        return _weird(rng)
    op = int(rng.integers(11))
    if op == 0:
        return a[: int(rng.integers(a.size + 1))].copy()
    if op == 1:
        extra = rng.integers(1, 9)
        return np.concatenate([a, np.resize(a, extra) if a.size else np.zeros(extra, a.dtype)])
    if op == 2:
        dtypes = BPY_ARRAY_DTYPES if bpy_safe else BPY_ARRAY_DTYPES + OTHER_DTYPES
        with np.errstate(all="ignore"):
            return a.astype(_pick(rng, dtypes))
    if op == 3 and a.size:  # bad values in place
        b = a.copy()
        flat = b.reshape(-1)
        if b.dtype.kind == "f":
            values = [_NAN, _INF, -_INF, -1.0, 0.0, 1e30, -1e30, 5e-324]
            flat[rng.integers(flat.size, size=int(rng.integers(1, 4)))] = _pick(rng, values)
        else:  # the packed bytes of leaf_level and friends
            flat.view(np.uint8)[rng.integers(flat.nbytes, size=int(rng.integers(1, 4)))] = rng.integers(0, 256)
        return b
    if op == 4 and a.size:
        return a[rng.permutation(a.size)]
    if op == 5:
        return np.zeros(0, a.dtype)
    if op == 6 and a.size:
        b = a.copy()
        b.view(np.uint8)[:] = rng.integers(0, 256, b.nbytes, dtype=np.uint8)
        return b
    if op == 7 and not bpy_safe:
        return _pick(rng, [a.astype(a.dtype.newbyteorder(">")), a[::2], a.reshape(1, -1), a.reshape(-1, 1)[::1],
                           np.array(a.tolist() + ["x"], dtype=object), a.tobytes(), bytearray(a.tobytes()),
                           memoryview(a), np.array(a.size)])
    if op == 8:
        return a.tolist() if a.size < 64 else a[:64].tolist()
    return _weird(rng)


def mutate(group: dict, rng, bpy_safe: bool = False) -> dict:
    """A copy of ``group`` (``mesh["adf"]`` as a dict) with 1-3 random kinds of damage.

    ``bpy_safe``: only values an ID property can hold (no other-dtype numpy arrays: bpy 5.0.1
    refuses them in a way that leaves a stray exception set, see the store's docstring).
    """
    g = _copy_group(group)
    for _ in range(int(rng.integers(1, 4))):
        if not isinstance(g, dict):
            break
        target = g
        if store.PACK_KEY in g and isinstance(g[store.PACK_KEY], dict) and rng.random() < 0.3:
            target = g[store.PACK_KEY]
        op = int(rng.integers(10))
        keys = sorted(target)
        if op <= 3 and isinstance(target.get(store.HEADER_KEY), str):
            target[store.HEADER_KEY] = _mutate_json(rng, target[store.HEADER_KEY])
        elif op <= 7:
            arrays = [k for k in keys if isinstance(target[k], np.ndarray)]
            if arrays:
                name = _pick(rng, arrays)
                target[name] = _mutate_array(rng, target[name], bpy_safe)
        elif op == 8 and keys:
            del target[_pick(rng, keys)]
        else:
            choice = int(rng.integers(4))
            if choice == 0:
                return _weird(rng)  # the whole group replaced
            if choice == 1 and keys:
                target[_pick(rng, keys)] = _weird(rng)
            elif choice == 2:
                target[_pick(rng, ["extra", store.PACK_KEY, "x" * 60])] = _weird(rng)
            else:
                target[store.HEADER_KEY] = _weird(rng)
    return g


def _copy_group(value):
    if isinstance(value, dict):
        return {k: _copy_group(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.copy()
    return copy.deepcopy(value)


# ---------------------------------------------------------------- the checks
def _one_line(exc: StorageError) -> str:
    message = str(exc)
    assert message and "\n" not in message, repr(message)
    return message


def check_readers(idp, probe_points=None) -> str:
    """Run every reader on ``idp``; ``"ok"``, ``"none"`` or ``"error"``. Anything else fails the test."""
    outcome = "ok"
    try:
        header = store.read_header(idp)
    except StorageError as exc:
        _one_line(exc)
        header, outcome = None, "error"
    else:
        if header is None:
            outcome = "none"
        else:
            assert isinstance(header, dict) and isinstance(header.get("arrays"), dict)
    for copy_ in (True, False):
        try:
            adf = store.load_adf(idp, copy=copy_)
        except StorageError as exc:
            _one_line(exc)
            outcome = "error"
        else:
            assert adf is None or isinstance(adf, ADF)
            if adf is not None and probe_points is not None and copy_:
                # A loaded ADF is usable: finite distances inside its own cube (the core
                # refuses domains whose finest cell underflows, which would sample NaN).
                p = adf.origin + probe_points * adf.size
                assert adf.finest_cell >= np.finfo(np.float64).tiny, adf.size
                if np.all(np.isfinite(p)):
                    assert np.all(np.isfinite(sample(adf, p))), adf.size
        try:
            pack = store.load_pack(idp, copy=copy_)
        except StorageError as exc:
            _one_line(exc)
            outcome = "error" if outcome == "ok" else outcome
        else:
            if pack is not None:
                assert isinstance(pack, store.StoredPack)
                assert all(isinstance(k, str) and isinstance(v, np.ndarray) for k, v in pack.textures.items())
                assert isinstance(pack.uniforms, dict) and isinstance(pack.extra, dict), (pack.uniforms, pack.extra)
    info = store.pack_info(idp)  # informative: never raises
    assert info is None or isinstance(info, dict), info
    return outcome


class FakeMesh(dict):
    name = "Fuzz"


@pytest.fixture(scope="module")
def small_adf():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    return build(Mesh.from_arrays(box.vertices, box.faces), BuildParams(max_level=3))


def _alarm(seconds):
    def handler(signum, frame):
        raise TimeoutError(f"the store's readers hung (over {seconds} s for the fuzz loop)")

    previous = signal.signal(signal.SIGALRM, handler)
    signal.alarm(seconds)
    return previous


def test_base_group_loads(small_adf):
    idp = FakeMesh({store.KEY: base_group(small_adf, synthetic_pack())})
    assert check_readers(idp) == "ok"
    assert store.load_adf(idp).leaf_count == small_adf.leaf_count and store.load_pack(idp) is not None


def test_fuzz_id_property_loader(small_adf):
    rng = np.random.default_rng(SEED)
    probe = np.random.default_rng(1).random((16, 3))
    groups = [base_group(small_adf), base_group(small_adf, synthetic_pack())]
    try:
        from adf_addon.gpu.pack import pack as gpu_pack

        groups.append(base_group(small_adf, gpu_pack(small_adf, normals=True)))
    except ImportError:
        pass
    outcomes = {"ok": 0, "none": 0, "error": 0}
    slowest = 0.0
    previous = _alarm(TIME_LIMIT_S)
    try:
        for i in range(N_MUTATIONS):
            mutated = mutate(groups[i % len(groups)], rng)
            idp = FakeMesh({store.KEY: mutated})
            t0 = time.perf_counter()
            try:
                outcomes[check_readers(idp, probe)] += 1
            except AssertionError:
                raise
            except Exception as exc:  # noqa: BLE001 - the point of the test
                raise AssertionError(f"mutation {i}: {type(exc).__name__}: {exc}") from exc
            slowest = max(slowest, time.perf_counter() - t0)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    # Most mutations must be caught; some are harmless (an extra key, a permuted pack texture).
    assert outcomes["error"] > N_MUTATIONS // 2, outcomes
    assert outcomes["ok"] > 0, outcomes
    assert slowest < 2.0, f"one input took {slowest:.2f} s"


def _edit_header(group, fn, key=None):
    target = group if key is None else group[key]
    h = json.loads(target[store.HEADER_KEY])
    fn(h)
    target[store.HEADER_KEY] = json.dumps(h)


#: What the fuzz found (each fixed in store.py), as fixed cases: damage -> fragment of the error.
FINDINGS = {
    "shape infinite (was OverflowError)": (
        lambda g: _edit_header(g, lambda h: h["arrays"]["domain"].update(shape=[float("inf")])),
        "unreadable metadata"),
    "non-contiguous array (was BufferError)": (
        lambda g: g.update(sample_value=np.repeat(g["sample_value"], 2)[::2]), "not a contiguous array"),
    "array list not an object (was TypeError)": (
        lambda g: _edit_header(g, lambda h: h.update(arrays=5)), "lists arrays 5"),
    "source_hash missing (was KeyError in load_pack)": (
        lambda g: _edit_header(g, lambda h: h.pop("source_hash")), "'source_hash'"),
    "stats not an object (broke the panel)": (
        lambda g: _edit_header(g, lambda h: h.update(stats=[1])), "'stats'"),
    "pack uniforms not an object": (
        lambda g: _edit_header(g, lambda h: h.update(uniforms=[1]), key=store.PACK_KEY), "uniforms are damaged"),
    "pack header not an object (pack_info returned it)": (
        lambda g: g[store.PACK_KEY].update(header="7"), "GPU pack is damaged"),
}


@pytest.mark.parametrize("label", sorted(FINDINGS))
def test_fuzz_findings_give_clear_errors(small_adf, label):
    damage, fragment = FINDINGS[label]
    group = base_group(small_adf, synthetic_pack())
    damage(group)
    idp = FakeMesh({store.KEY: group})
    with pytest.raises(StorageError) as info:
        store.load_adf(idp)
        store.load_pack(idp)
    message = _one_line(info.value)
    assert fragment in message and message.startswith("mesh 'Fuzz'"), message
    assert store.pack_info(idp) is None or isinstance(store.pack_info(idp), dict)
    assert check_readers(idp) == "error"


@pytest.mark.parametrize("stats", ["x", [1], {"brick_values": 7}, {"brick_grid_bits": "many"}])
def test_damaged_brick_pack_stats_give_a_clear_error(small_adf, stats):
    """Found by the bpy fuzz (mutation 1451): a brick pack whose samples are made again on load read its
    stats without checking them (AttributeError on a string)."""
    from adf_addon.gpu import pack

    group = base_group(small_adf, pack(small_adf, layout="brick"))
    _edit_header(group, lambda h: h["extra"].update(stats=stats), key=store.PACK_KEY)
    idp = FakeMesh({store.KEY: group})
    assert store.load_adf(idp) is not None
    with pytest.raises(StorageError) as info:
        store.load_pack(idp)
    message = _one_line(info.value)
    assert message.startswith("mesh 'Fuzz'") and "rebuild the ADF" in message, message
    assert check_readers(idp) == "error"
