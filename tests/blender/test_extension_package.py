"""The built extension zip and the build script's helpers (no bpy)."""

import importlib.util
import re
import tomllib
import zipfile

import pytest
from blender_testing import ROOT, ZIP_PLATFORM, extension_zip_fixture  # noqa: F401 (the extension_zip fixture)

spec = importlib.util.spec_from_file_location("build_extension", ROOT / "scripts" / "build_extension.py")
build_extension = importlib.util.module_from_spec(spec)
spec.loader.exec_module(build_extension)


def test_wheel_platforms():
    wp = build_extension.wheel_platforms
    assert wp("libigl-2.6.3-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl") == {"linux-x64"}
    assert wp("scipy-1.17.1-cp311-cp311-macosx_12_0_arm64.whl") == {"macos-arm64"}
    assert wp("libigl-2.6.3-cp311-cp311-win_amd64.whl") == {"windows-x64"}
    assert wp("trimesh-5.2.4-py3-none-any.whl") == {"*"}


def test_manifest_wheels_rewrite_keeps_the_rest():
    text = (ROOT / "blender_manifest.toml").read_text()
    new = build_extension.manifest_with_wheels(text, ["a-1-py3-none-any.whl"])
    data, old = tomllib.loads(new), tomllib.loads(text)
    assert data["wheels"] == ["./wheels/a-1-py3-none-any.whl"]
    assert {k: v for k, v in data.items() if k != "wheels"} == {k: v for k, v in old.items() if k != "wheels"}


def test_manifest_pins_match_requirements():
    """The committed wheel list names exactly the versions requirements.txt pins, numpy never."""
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    pins = build_extension.pinned_versions()
    names = [w.rsplit("/", 1)[-1] for w in manifest["wheels"]]
    assert not any(n.startswith("numpy") for n in names)
    for name, version in pins.items():
        for platform in manifest["platforms"]:
            assert any(n.startswith(f"{name}-{version}-") and (
                {"*", platform} & build_extension.wheel_platforms(n)) for n in names), (name, platform)


def test_zip_layout(extension_zip):
    names = zipfile.ZipFile(extension_zip).namelist()
    assert "__init__.py" in names and "blender_manifest.toml" in names  # side by side, at the top
    assert "blender/operators.py" in names and "core/build.py" in names
    assert any(n.startswith("shaders/") for n in names), "shaders must be inside the package"
    assert not any(n.startswith(("tests/", "docs/", "benchmarks/", "scripts/")) for n in names)
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    wheels = [n for n in names if n.startswith("wheels/")]
    assert len(wheels) == 2 and not any(w.startswith(("wheels/numpy", "wheels/scipy")) for w in wheels), wheels
    platform = ZIP_PLATFORM.replace("_", "-")
    assert all({"*", platform} & build_extension.wheel_platforms(w) for w in wheels), wheels


def test_libigl_binaries_need_only_csc_matrix_from_scipy():
    """Every platform's libigl wheel names no scipy module but ``scipy.sparse`` (and its ``csc_matrix``).

    That is what ``adf_addon.core.libigl`` stands in for when the extension
    (which ships no scipy) imports igl; a libigl that used more of scipy would
    fail here before it failed in a user's Blender. Reads the wheels cached in
    wheels/ by scripts/build_extension.py.
    """
    pins = build_extension.pinned_versions(("libigl",))
    wheels = sorted((ROOT / "wheels").glob(f"libigl-{pins['libigl']}-*.whl"))
    platforms = set().union(*(build_extension.wheel_platforms(w.name) for w in wheels)) if wheels else set()
    if platforms != {"linux-x64", "macos-arm64", "windows-x64"}:
        pytest.skip(f"wheels/ lacks libigl wheels for some platform (has {sorted(platforms)}); "
                    "python scripts/build_extension.py downloads them")
    for wheel in wheels:
        with zipfile.ZipFile(wheel) as z:
            core = [n for n in z.namelist() if re.match(r"igl/pyigl_core\.(cpython|cp311).*\.(so|pyd)$", n)]
            assert len(core) == 1, (wheel.name, core)
            names = set(re.findall(rb"scipy[A-Za-z0-9_.]*", z.read(core[0])))
            assert names == {b"scipy.sparse", b"scipy.sparse.csc_matrix"}, (wheel.name, names)
            init = z.read("igl/__init__.py").decode()
            assert "scipy" not in init, (wheel.name, init)
