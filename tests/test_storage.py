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


@pytest.fixture(scope="module")
def sheet_adf():
    from benchmarks.sheets import scenes

    return build(scenes.tilted_disc(), BuildParams(max_level=5))


def _rewrite(src, dst, change):
    with np.load(src) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(dst, **arrays)


def test_sheet_leaves_round_trip_and_old_files_load_without_them(sheet_adf, tmp_path):
    adf = sheet_adf
    assert adf.sheet_count > 0
    path = tmp_path / "disc.npz"
    storage.save(adf, path)
    again = storage.load(path)
    np.testing.assert_array_equal(again.sheet_leaf, adf.sheet_leaf)
    np.testing.assert_array_equal(again.sheet_mask, adf.sheet_mask)
    assert again.sheet_half == adf.sheet_half > 0

    def old(arrays):  # a file written before sheet leaves: no table, no sheet_half in the header
        del arrays["sheet_leaf"], arrays["sheet_mask"]
        header = json.loads(str(arrays["header"]))
        del header["sheet_half"]
        arrays["header"] = np.array(json.dumps(header))

    _rewrite(path, tmp_path / "old.npz", old)
    plain = storage.load(tmp_path / "old.npz")
    assert plain.sheet_count == 0 and plain.sheet_half == 0.0
    np.testing.assert_array_equal(plain.sample_value, adf.sample_value)


@pytest.mark.parametrize("case", ["one_half", "mask_0", "mask_255", "out_of_range", "unsorted", "bad_half",
                                  "wrong_dtype", "count"])
def test_damaged_sheet_tables_raise_storage_error(sheet_adf, tmp_path, case):
    path = tmp_path / "disc.npz"
    storage.save(sheet_adf, path)

    def damage(a):
        if case == "one_half":
            del a["sheet_mask"]
        elif case == "mask_0":
            a["sheet_mask"][0] = 0
        elif case == "mask_255":
            a["sheet_mask"][-1] = 255
        elif case == "out_of_range":
            a["sheet_leaf"][-1] = len(a["leaf_level"])
        elif case == "unsorted":
            a["sheet_leaf"][[0, 1]] = a["sheet_leaf"][[1, 0]]
        elif case == "bad_half":
            header = json.loads(str(a["header"]))
            header["sheet_half"] = -1.0
            a["header"] = np.array(json.dumps(header))
        elif case == "wrong_dtype":
            a["sheet_mask"] = a["sheet_mask"].astype(np.float32)
        else:
            a["sheet_mask"] = a["sheet_mask"][:-1]

    _rewrite(path, tmp_path / "bad.npz", damage)
    with pytest.raises(StorageError, match="sheet"):
        storage.load(tmp_path / "bad.npz")
