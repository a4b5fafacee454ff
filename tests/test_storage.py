"""Versioned .npz files: bit-exact round trip, and a clear StorageError for everything else."""

import json
import zipfile

import numpy as np
import pytest

from adf_addon.core import BuildParams, StorageError, build, storage


@pytest.fixture(scope="module")
def adf(real_meshes):
    return build(real_meshes["suzanne.obj"], BuildParams(kind="surface", max_level=5))


def _write(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def _valid_arrays(adf):
    return {"header": np.array(json.dumps(storage.header_of(adf))), **adf.stored_arrays()}


def test_round_trip_is_bit_exact(adf, tmp_path):
    path = tmp_path / "a.npz"
    storage.save(adf, path)
    back = storage.load(path)
    assert back.leaf_level.tobytes() == adf.leaf_level.tobytes()
    assert back.sample_value.tobytes() == adf.sample_value.tobytes()
    assert np.array_equal(back.origin, adf.origin) and back.size == adf.size
    assert back.kind == adf.kind and back.max_level == adf.max_level and back.params == adf.params


def test_no_pickle_in_files(adf, tmp_path):
    path = tmp_path / "a.npz"
    storage.save(adf, path)
    with np.load(path, allow_pickle=False) as npz:
        assert all(npz[name].dtype != object for name in npz.files)


MUTATIONS = {
    "missing array": (lambda a: a.pop("sample_value"), "lacks"),
    "missing header": (lambda a: a.pop("header"), "lacks"),
    "wrong dtype": (lambda a: a.update(sample_value=a["sample_value"].astype(np.float64)), "expected float32"),
    "wrong level dtype": (lambda a: a.update(leaf_level=a["leaf_level"].astype(np.int32)), "expected uint8"),
    "truncated leaves": (lambda a: a.update(leaf_level=a["leaf_level"][:-3]), "cover"),
    "truncated samples": (lambda a: a.update(sample_value=a["sample_value"][:-1]), "distinct corners"),
    "nan sample": (lambda a: a["sample_value"].__setitem__(0, np.nan), "NaN"),
    "bad domain": (lambda a: a.update(domain=np.array([0.0, 0, 0, -1])), "size"),
    "short domain": (lambda a: a.update(domain=np.zeros(3)), "4 values"),
    "version": (lambda a: a.update(header=_edit_header(a, version=99)), "version 99"),
    "foreign": (lambda a: a.update(header=_edit_header(a, format="other")), "not an ADF"),
    "kind": (lambda a: a.update(header=_edit_header(a, kind="fancy")), "kind"),
    "level type": (lambda a: a.update(header=_edit_header(a, max_level="8")), "integer"),
    "level range": (lambda a: a.update(header=_edit_header(a, max_level=40)), "0..12"),
    "header json": (lambda a: a.update(header=np.array("{not json")), "JSON"),
    "header type": (lambda a: a.update(header=np.arange(3)), "JSON string"),
}


def _edit_header(arrays, **changes):
    h = json.loads(str(arrays["header"]))
    h.update(changes)
    return np.array(json.dumps(h))


@pytest.mark.parametrize("case", sorted(MUTATIONS))
def test_bad_files_raise_storage_error(adf, tmp_path, case):
    mutate, message = MUTATIONS[case]
    arrays = {k: np.array(v, copy=True) for k, v in _valid_arrays(adf).items()}
    mutate(arrays)
    path = tmp_path / "bad.npz"
    _write(path, **arrays)
    with pytest.raises(StorageError, match=message):
        storage.load(path)


def test_unreadable_files(tmp_path):
    with pytest.raises(StorageError, match="not found"):
        storage.load(tmp_path / "nope.npz")
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"PK\x03\x04 definitely not a zip")
    with pytest.raises(StorageError, match="not a readable"):
        storage.load(junk)
    pickled = tmp_path / "pickled.npz"
    with zipfile.ZipFile(pickled, "w") as z:
        z.writestr("header.npy", b"garbage")
    with pytest.raises(StorageError):
        storage.load(pickled)


def test_failed_save_keeps_previous_file(adf, tmp_path):
    path = tmp_path / "keep.npz"
    storage.save(adf, path)
    before = path.read_bytes()
    with pytest.raises(StorageError):
        storage.save(adf, tmp_path / "missing-dir" / "x.npz")
    assert path.read_bytes() == before
