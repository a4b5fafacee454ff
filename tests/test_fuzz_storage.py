"""Fuzz the ADF loaders (seeded): thousands of mutated inputs give a valid ADF or a StorageError — nothing else."""

import io
import json
import time

import numpy as np
import pytest

from adf_addon.core import ADF, BuildParams, StorageError, build, storage

N_ARRAY_MUTATIONS = 3000
N_BYTE_MUTATIONS = 2000


@pytest.fixture(scope="module")
def small_adf(real_meshes):
    return build(real_meshes["suzanne.obj"], BuildParams(kind="surface", max_level=4))


def _arrays(adf):
    return {"header": np.array(json.dumps(storage.header_of(adf))), **adf.stored_arrays()}


def _mutate_arrays(arrays, rng):
    out = {k: np.array(v, copy=True) for k, v in arrays.items()}
    name = rng.choice(sorted(out))
    a = out[name]
    op = rng.integers(8)
    if name == "header":
        text = str(a)
        i = int(rng.integers(len(text)))
        choices = ['"', "}", "9", "-1", "null", "[", "", "1e400", "true"]
        out[name] = np.array(text[:i] + str(rng.choice(choices)) + text[i + int(rng.integers(0, 4)) :])
    elif op == 0 and a.size:
        out[name] = a[: int(rng.integers(a.size))]
    elif op == 1:
        out[name] = np.concatenate([a, a[: int(rng.integers(1, 10))]]) if a.size else a
    elif op == 2 and a.size:
        flat = a.reshape(-1)
        flat[int(rng.integers(flat.size))] = (
            rng.choice([np.nan, np.inf, -1, 255, 1e30, 0]) if a.dtype.kind == "f" else rng.integers(0, 256)
        )
    elif op == 3:
        out[name] = a.astype(rng.choice([np.float64, np.int32, np.uint8, np.float16]))
    elif op == 4:
        out[name] = a.reshape(1, -1) if a.size else a
    elif op == 5:
        del out[name]
    elif op == 6 and a.size:
        flat = a.reshape(-1)
        flat[:] = flat[rng.permutation(flat.size)]
    else:
        out[name] = np.zeros(0, a.dtype)
    return out


def _check(call):
    try:
        adf = call()
    except StorageError as exc:
        assert str(exc) and "\n" not in str(exc)
        return "error"
    assert isinstance(adf, ADF)
    return "ok"


def test_array_level_mutations(small_adf):
    rng = np.random.default_rng(20261213)
    base = _arrays(small_adf)
    outcomes = {"ok": 0, "error": 0}
    start = time.perf_counter()
    for _ in range(N_ARRAY_MUTATIONS):
        mutated = _mutate_arrays(base, rng)
        outcomes[_check(lambda m=mutated: storage.from_arrays(m))] += 1
    assert outcomes["error"] > N_ARRAY_MUTATIONS // 2
    assert time.perf_counter() - start < 120, "the loader must not hang on bad input"


def test_byte_level_mutations_of_files(small_adf, tmp_path):
    buf = io.BytesIO()
    np.savez(buf, **_arrays(small_adf))
    original = np.frombuffer(buf.getvalue(), dtype=np.uint8)
    rng = np.random.default_rng(7)
    path = tmp_path / "fuzz.npz"
    outcomes = {"ok": 0, "error": 0}
    for _ in range(N_BYTE_MUTATIONS):
        data = original.copy()
        op = rng.integers(3)
        if op == 0:
            idx = rng.integers(0, data.size, size=int(rng.integers(1, 8)))
            data[idx] = rng.integers(0, 256, size=idx.size)
        elif op == 1:
            data = data[: int(rng.integers(data.size))]
        else:
            i = int(rng.integers(data.size))
            data = np.concatenate(
                [data[:i], rng.integers(0, 256, size=int(rng.integers(1, 64))).astype(np.uint8), data[i:]]
            )
        path.write_bytes(data.tobytes())
        outcomes[_check(lambda: storage.load(path))] += 1
    assert outcomes["error"] > 0
