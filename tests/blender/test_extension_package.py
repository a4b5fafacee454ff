"""The built extension zip and the build script's helpers (no bpy)."""

import importlib.util
import re
import sys
import tomllib
import zipfile

import pytest
from blender_testing import BLENDERS, ROOT, ZIP_PLATFORM, extension_zips_fixture  # noqa: F401 (the fixture)

spec = importlib.util.spec_from_file_location("build_extension", ROOT / "scripts" / "build_extension.py")
build_extension = importlib.util.module_from_spec(spec)
sys.modules["build_extension"] = build_extension  # its dataclasses look their module up there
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


def test_serves_python():
    sp = build_extension.serves_python
    assert sp("libigl-2.6.3-cp311-cp311-win_amd64.whl", "3.11") and not sp("libigl-2.6.3-cp311-cp311-win_amd64.whl",
                                                                              "3.13")
    abi3 = "libigl-2.6.3-cp312-abi3-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl"
    assert sp(abi3, "3.13") and sp(abi3, "3.12") and not sp(abi3, "3.11")
    assert sp("trimesh-5.2.4-py3-none-any.whl", "3.11") and sp("trimesh-5.2.4-py3-none-any.whl", "3.13")


def test_variants_cover_every_tested_blender_once():
    """Each tested Blender falls in exactly one variant's range, and that variant is its Python's."""
    def key(v):
        return tuple(int(x) for x in v.split("."))

    variants = build_extension.VARIANTS
    for a, b in zip(variants, variants[1:], strict=False):
        assert a.blender_max == b.blender_min, (a, b)  # no gap, no overlap
    assert variants[-1].blender_max is None
    for blender in BLENDERS.values():
        version = key(blender.bpy_version)
        hits = [v for v in variants if key(v.blender_min) <= version < key(v.blender_max or "99")]
        assert len(hits) == 1, (blender.series, hits)
        assert hits[0].python.replace(".", "") == blender.python_tag[2:], (blender.series, hits[0])
    for release, python in (("5.1.0", "3.13"), ("5.0.1", "3.11"), ("4.5.0", "3.11")):  # 5.1: untested, still served
        hits = [v for v in variants if key(v.blender_min) <= key(release) < key(v.blender_max or "99")]
        assert [v.python for v in hits] == [python], release


def test_variant_manifest_range():
    text = (ROOT / "blender_manifest.toml").read_text()
    for variant in build_extension.VARIANTS:
        data = tomllib.loads(build_extension.manifest_for_variant(text, variant, ["a-1-py3-none-any.whl"]))
        assert data["blender_version_min"] == variant.blender_min
        assert data.get("blender_version_max") == variant.blender_max
        assert data["wheels"] == ["./wheels/a-1-py3-none-any.whl"]


def test_manifest_pins_match_requirements():
    """The committed wheel list names exactly the versions requirements.txt pins, for both Pythons; numpy never."""
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    pins = build_extension.pinned_versions()
    names = [w.rsplit("/", 1)[-1] for w in manifest["wheels"]]
    assert not any(n.startswith("numpy") for n in names)
    for variant in build_extension.VARIANTS:
        for name, version in pins.items():
            for platform in manifest["platforms"]:
                assert any(n.startswith(f"{name}-{version}-") and build_extension.serves_python(n, variant.python)
                           and ({"*", platform} & build_extension.wheel_platforms(n)) for n in names), (
                    name, platform, variant.label)


@pytest.mark.parametrize("tag", ["cp311", "cp313"])
def test_zip_layout(extension_zips, tag):
    """One zip per Python: only that Python's wheels (never cp311 beside abi3), its Blender range, validated."""
    zip_path = extension_zips[tag]
    names = zipfile.ZipFile(zip_path).namelist()
    assert "__init__.py" in names and "blender_manifest.toml" in names  # side by side, at the top
    assert "blender/operators.py" in names and "core/build.py" in names
    assert any(n.startswith("shaders/") for n in names), "shaders must be inside the package"
    assert not any(n.startswith(("tests/", "docs/", "benchmarks/", "scripts/")) for n in names)
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in names)
    wheels = [n for n in names if n.startswith("wheels/")]
    assert len(wheels) == 2 and not any(w.startswith(("wheels/numpy", "wheels/scipy")) for w in wheels), wheels
    platform = ZIP_PLATFORM.replace("_", "-")
    assert all({"*", platform} & build_extension.wheel_platforms(w) for w in wheels), wheels
    python = {"cp311": "3.11", "cp313": "3.13"}[tag]
    assert all(build_extension.serves_python(w.split("/")[-1], python) for w in wheels), wheels
    others = {"cp311": "3.13", "cp313": "3.11"}[tag]
    assert not any(build_extension.serves_python(w.split("/")[-1], others) and "-none-any" not in w
                   for w in wheels), wheels
    manifest = tomllib.loads(zipfile.ZipFile(zip_path).read("blender_manifest.toml").decode())
    variant = next(v for v in build_extension.VARIANTS if v.python == python)
    assert manifest["blender_version_min"] == variant.blender_min
    assert manifest.get("blender_version_max") == variant.blender_max


@pytest.mark.parametrize("series", ["4.5", "5.2", "5.3"])
def test_blender_validator_accepts_its_zip(extension_zips, series):
    """Blender's own ``blender_ext.py validate`` of that Blender (its bpy wheel) passes on the zip for it."""
    import subprocess

    blender = BLENDERS[series]
    if blender.missing():
        pytest.skip(blender.missing())
    tools = sorted(blender.venv.glob("lib/python3*/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert tools, f"no blender_ext.py in {blender.venv}"
    proc = subprocess.run([str(blender.python), str(tools[-1]), "validate", str(extension_zips[blender.python_tag])],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_libigl_binaries_need_only_csc_matrix_from_scipy(extension_zips):  # the fixture fills wheels/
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
            core = [n for n in z.namelist() if re.match(r"igl/pyigl_core(\.(cpython|cp311|abi3).*)?\.(so|pyd)$", n)]
            assert len(core) == 1, (wheel.name, core)
            names = set(re.findall(rb"scipy[A-Za-z0-9_.]*", z.read(core[0])))
            assert names == {b"scipy.sparse", b"scipy.sparse.csc_matrix"}, (wheel.name, names)
            init = z.read("igl/__init__.py").decode()
            assert "scipy" not in init, (wheel.name, init)
