"""ADF and GPU-pack storage in ID properties, exercised with plain dicts (no bpy).

The bpy-specific behaviour (memcpy, buffer protocol, save/reload) is covered
by the background-mode cases; this checks the format and every error path.
"""

import importlib
import json

import numpy as np
import pytest

from adf_addon.blender import store
from adf_addon.core import BuildParams, Mesh, build
from adf_addon.core.errors import StorageError


class FakeID(dict):
    """A dict with a ``name``, like a mesh data-block."""

    name = "Cube"


@pytest.fixture(scope="module")
def adf():
    import trimesh

    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    return build(Mesh.from_arrays(box.vertices, box.faces), BuildParams(max_level=4))


def _write(idp, adf, pack=None, keep_samples=False):
    store.write_adf(idp, adf, geometry_hash="g", settings={"max_level": 4}, source_hash="s",
                    stats={"leaves": adf.leaf_count}, pack=pack, keep_samples=keep_samples)


@pytest.mark.parametrize("dtype", ["float32", "float64", "int32", "uint8", "int8", "bool", "uint16", "int64",
                                   "float16", "uint32"])
@pytest.mark.parametrize("shape", [(0,), (1,), (7,), (3, 5), (2, 3, 4, 2)])
def test_encode_decode_roundtrip(dtype, shape):
    rng = np.random.default_rng(1)
    a = (rng.random(shape) * 100).astype(dtype)
    stored, meta = store.encode(a)
    assert stored.dtype in store.RAW_DTYPES and stored.ndim == 1
    assert meta["encoding"] == ("raw" if np.dtype(dtype) in store.RAW_DTYPES else "bytes-in-int32")
    back = store.decode(stored, json.loads(json.dumps(meta)), "x", "test")
    assert back.dtype == a.dtype and back.shape == a.shape and back.tobytes() == a.tobytes()


def test_encode_packs_bytes_without_widening():
    stored, meta = store.encode(np.arange(10, dtype=np.uint8))
    assert stored.dtype == np.int32 and stored.size == 3  # 10 bytes -> 3 int32 words, not 10
    stored, _ = store.encode(np.arange(12, dtype=np.int32).reshape(3, 4)[:, ::2])  # non-contiguous
    assert stored.flags.c_contiguous
    big = np.arange(5, dtype=">f4")
    stored, meta = store.encode(big)
    assert meta["dtype"] == "float32" and np.array_equal(store.decode(stored, meta, "x", "t"), big)


def test_encode_rejects_non_numeric():
    with pytest.raises(StorageError, match="numeric"):
        store.encode(np.array(["a"]))


def test_adf_roundtrip_bit_for_bit(adf):
    idp = FakeID()
    _write(idp, adf)
    header = store.read_header(idp)
    assert header["format"] == store.FORMAT and header["source_hash"] == "s"
    assert idp["adf"]["leaf_level"].dtype == np.int32  # uint8 stored as packed bytes
    back = store.load_adf(idp)
    for name, a in adf.stored_arrays().items():
        b = back.stored_arrays()[name]
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes(), name
    assert back.params == adf.params and back.kind == adf.kind and back.max_level == adf.max_level
    assert store.has_adf(idp) and store.delete(idp) and not store.has_adf(idp) and not store.delete(idp)
    assert store.read_header(idp) is None and store.load_adf(idp) is None and store.load_pack(idp) is None


def test_load_copies_unless_asked(adf):
    idp = FakeID()
    _write(idp, adf)
    assert not np.shares_memory(store.load_adf(idp).sample_value, idp["adf"]["sample_value"])
    assert np.shares_memory(store.load_adf(idp, copy=False).sample_value, idp["adf"]["sample_value"])


def _damage(idp, how):
    g = idp["adf"]
    h = json.loads(g["header"])
    if how == "not a group":
        idp["adf"] = 3
    elif how == "no header":
        del g["header"]
    elif how == "bad json":
        g["header"] = "{"
    elif how == "foreign":
        h["format"] = "x"
    elif how == "version":
        h["version"] = 2
    elif how == "array list":
        del h["arrays"]["domain"]
    elif how == "array dtype":
        h["arrays"]["sample_value"]["dtype"] = "float64"
    elif how == "missing":
        del g["sample_value"]
    elif how == "wrong type":
        g["sample_value"] = g["sample_value"].astype(np.float64)
    elif how == "short":
        g["sample_value"] = g["sample_value"][:-1]
    elif how == "not array":
        g["sample_value"] = "text"
    elif how == "encoding":
        h["arrays"]["leaf_level"]["encoding"] = "zip"
    elif how == "octree":
        g["leaf_level"] = g["leaf_level"].copy()
        g["leaf_level"].view(np.uint8)[0] = 9
    if how in ("foreign", "version", "array list", "array dtype", "encoding"):
        g["header"] = json.dumps(h)


DAMAGE = {
    "not a group": "not ADF data", "no header": "no ADF header", "bad json": "not valid JSON",
    "foreign": "foreign format", "version": "version 2", "array list": "expected", "array dtype": "dtype",
    "missing": "missing", "wrong type": "float32", "short": "holds", "not array": "not an array",
    "encoding": "unknown encoding", "octree": "deeper than max_level",
}


@pytest.mark.parametrize("how", sorted(DAMAGE))
def test_damaged_data_raises_one_clear_line(adf, how):
    idp = FakeID()
    _write(idp, adf)
    _damage(idp, how)
    with pytest.raises(StorageError) as info:
        store.load_adf(idp)
    message = str(info.value)
    assert DAMAGE[how] in message and message.startswith("mesh 'Cube'") and "\n" not in message, message


def _synthetic_pack():
    rng = np.random.default_rng(2)
    return {
        "textures": {
            "adf_hash": rng.random((3, 8, 4)).astype(np.float32),
            "adf_grid": rng.random((2, 2, 2, 2)).astype(np.float32),
            "bytes8": rng.integers(0, 255, (5, 3), dtype=np.uint8),
        },
        "uniforms": {"adf_max_level": np.int64(4), "scale": np.float32(0.5), "vec": np.arange(3)},
        "layout": "hash",
        "bytes": {"total": 1},
    }


def test_pack_roundtrip(adf):
    idp = FakeID()
    _write(idp, adf)
    assert store.load_pack(idp) is None  # built without one
    pack = _synthetic_pack()
    store.store_pack(idp, pack)
    back = store.load_pack(idp)
    assert set(back.textures) == set(pack["textures"])
    for name, tex in pack["textures"].items():
        assert back.textures[name].dtype == tex.dtype and back.textures[name].tobytes() == tex.tobytes()
    assert back.uniforms == {"adf_max_level": 4, "scale": 0.5, "vec": [0, 1, 2]}
    assert back.extra == {"layout": "hash", "bytes": {"total": 1}}
    # Default reads are zero-copy views (for an immediate upload); copy=True detaches them.
    assert np.shares_memory(back.textures["adf_hash"], idp["adf"]["pack"]["adf_hash"])
    assert not np.shares_memory(store.load_pack(idp, copy=True).textures["adf_hash"], idp["adf"]["pack"]["adf_hash"])
    assert store.pack_info(idp)["textures"]["adf_grid"]["shape"] == [2, 2, 2, 2]


def test_pack_written_with_the_adf_and_dropped_by_a_rebuild(adf):
    idp = FakeID()
    _write(idp, adf, pack=_synthetic_pack())
    assert store.load_pack(idp) is not None
    _write(idp, adf)
    assert store.load_pack(idp) is None


def test_pack_of_another_adf_is_ignored(adf):
    idp = FakeID()
    _write(idp, adf, pack=_synthetic_pack())
    h = json.loads(idp["adf"]["header"])
    h["source_hash"] = "other"
    idp["adf"]["header"] = json.dumps(h)
    assert store.load_pack(idp) is None


def test_pack_errors(adf):
    idp = FakeID()
    with pytest.raises(StorageError, match="no ADF"):
        store.store_pack(idp, _synthetic_pack())
    _write(idp, adf)
    with pytest.raises(StorageError, match="not usable"):
        store.store_pack(idp, {"textures": {"x" * 64: np.zeros(2, np.float32)}})
    with pytest.raises(StorageError, match="not usable"):
        store.store_pack(idp, {"textures": {"header": np.zeros(2, np.float32)}})
    store.store_pack(idp, _synthetic_pack())
    idp["adf"]["pack"]["header"] = "{"
    with pytest.raises(StorageError, match="damaged"):
        store.load_pack(idp)
    assert store.pack_info(idp) is None


def test_real_gpu_pack_roundtrip(adf):
    gpu_pack = pytest.importorskip("adf_addon.gpu.pack")
    pack = gpu_pack.pack(adf, normals=True)
    idp = FakeID()
    _write(idp, adf, pack=pack)
    back = store.load_pack(idp)
    for name, tex in pack.textures.items():
        assert back.textures[name].shape == tex.shape and back.textures[name].tobytes() == tex.tobytes()
    assert back.uniforms == json.loads(json.dumps(pack.uniforms))
    assert back.extra["layout"] == pack.layout


@pytest.fixture(scope="module")
def deep_adf():
    """An ADF deep enough for bricks (max level 5: a level-3 index grid, 2 levels in the bricks)."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    return build(Mesh.from_arrays(sphere.vertices, sphere.faces), BuildParams(max_level=5))


def _stored_names(idp) -> set:
    return {k for k in idp["adf"]["pack"].keys() if k != "header"}


@pytest.mark.parametrize("values", ["u16", "float32"])
def test_brick_pack_stores_each_sample_once(deep_adf, values):
    gpu_pack = importlib.import_module("adf_addon.gpu.pack")

    pack = gpu_pack.pack(deep_adf, layout="brick", values=values)
    assert pack.stats["bricks"] > 0 and pack.stats["coarse_leaves"] > 0
    idp = FakeID()
    _write(idp, deep_adf, pack=pack)
    # The cubes and coarse corners are left out: they are the ADF's samples again.
    assert _stored_names(idp) == set(pack.textures) - set(gpu_pack.SAMPLE_TEXTURES)
    info = store.pack_info(idp)
    assert info["version"] == store.PACK_VERSION == 5 and set(info["from_samples"]) == set(gpu_pack.SAMPLE_TEXTURES)
    back = store.load_pack(idp)
    assert set(back.textures) == set(pack.textures)
    for name, tex in pack.textures.items():  # made again bit for bit
        assert back.textures[name].dtype == tex.dtype and back.textures[name].shape == tex.shape
        assert back.textures[name].tobytes() == tex.tobytes(), name
    checks_only = store.load_pack(idp, samples=False)
    assert set(checks_only.textures) == set(pack.textures) - set(gpu_pack.SAMPLE_TEXTURES)


def test_brick_pack_kept_whole_on_request(deep_adf):
    gpu_pack = importlib.import_module("adf_addon.gpu.pack")

    pack = gpu_pack.pack(deep_adf, layout="brick")
    small, whole = FakeID(), FakeID()
    _write(small, deep_adf, pack=pack)
    _write(whole, deep_adf, pack=pack, keep_samples=True)
    assert _stored_names(whole) == set(pack.textures) and not store.pack_info(whole)["from_samples"]
    nbytes = {id(i): sum(np.asarray(i["adf"]["pack"][k]).nbytes for k in _stored_names(i)) for i in (small, whole)}
    saved = sum(pack.textures[k].nbytes for k in gpu_pack.SAMPLE_TEXTURES)
    assert nbytes[id(whole)] - nbytes[id(small)] >= saved  # (bytes-in-int32 pads to 4)
    for idp in (small, whole):
        back = store.load_pack(idp)
        assert all(back.textures[k].tobytes() == t.tobytes() for k, t in pack.textures.items())


def test_hash_pack_is_stored_whole(deep_adf):
    gpu_pack = importlib.import_module("adf_addon.gpu.pack")

    pack = gpu_pack.pack(deep_adf, layout="grid")
    idp = FakeID()
    _write(idp, deep_adf, pack=pack)
    assert _stored_names(idp) == set(pack.textures) and not store.pack_info(idp)["from_samples"]


def test_version_3_pack_reads_as_stored(deep_adf):
    """A .blend saved by the previous add-on (every texture stored, no sample list) draws as it was."""
    gpu_pack = importlib.import_module("adf_addon.gpu.pack")

    pack = gpu_pack.pack(deep_adf, layout="brick")
    idp = FakeID()
    _write(idp, deep_adf, pack=pack, keep_samples=True)
    h = json.loads(idp["adf"]["pack"]["header"])
    h["version"] = 3
    del h["from_samples"]
    idp["adf"]["pack"]["header"] = json.dumps(h)
    back = store.load_pack(idp)
    assert all(back.textures[k].tobytes() == t.tobytes() for k, t in pack.textures.items())


@pytest.mark.parametrize("how, message", [
    ("index grid", "adf_grid does not match its ADF"),
    ("unknown name", "cannot make again"),
    ("shape", "made from the samples is"),
    ("list", "sample list is damaged"),
    ("index missing", "adf_brick_info does not match"),
])
def test_sample_textures_that_cannot_be_made_again(deep_adf, how, message):
    gpu_pack = importlib.import_module("adf_addon.gpu.pack")

    idp = FakeID()
    _write(idp, deep_adf, pack=gpu_pack.pack(deep_adf, layout="brick"))
    group = idp["adf"]["pack"]
    h = json.loads(group["header"])
    if how == "index grid":
        grid = np.asarray(group["adf_grid"]).copy()
        grid[0] += 1.0
        group["adf_grid"] = grid
    elif how == "unknown name":
        h["from_samples"]["adf_hash"] = {"dtype": "float32", "shape": [1, 1, 4]}
    elif how == "shape":
        h["from_samples"]["adf_bricks"]["shape"][0] += 1
    elif how == "list":
        h["from_samples"] = [1, 2]
    elif how == "index missing":
        del group["adf_brick_info"]
        del h["textures"]["adf_brick_info"]
    group["header"] = json.dumps(h)
    with pytest.raises(StorageError, match=message):
        store.load_pack(idp)
    assert store.load_adf(idp).leaf_count == deep_adf.leaf_count  # the ADF itself is untouched


def test_a_stacks_bake_is_told_apart_cheaply(adf):
    """``holds_bake``: the settings key of a stack's bake; a build's ADF, no ADF and damaged data are none."""
    built, baked, empty = {}, {}, {}
    _write(built, adf)
    store.write_adf(baked, adf, geometry_hash="baked:x", settings={store.BAKED_KEY: {"operation": "union"}},
                    source_hash="baked:x", stats={})
    assert not store.holds_bake(built) and store.holds_bake(baked) and not store.holds_bake(empty)
    assert store.is_baked(store.read_header(baked)) and not store.is_baked(store.read_header(built))
    # A build's header naming the key elsewhere (an object called so) is parsed and found no bake.
    named = {}
    store.write_adf(named, adf, geometry_hash="g", settings={"max_level": 4}, source_hash="s",
                    stats={"note": f'"{store.BAKED_KEY}"'})
    assert not store.holds_bake(named)
    baked[store.KEY][store.HEADER_KEY] = baked[store.KEY][store.HEADER_KEY][:-20]  # damaged: no bake, rebuilt
    assert not store.holds_bake(baked)
