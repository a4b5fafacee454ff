#!/usr/bin/env python3
"""Build the Blender extension zips (one per platform and Blender Python) into ``dist/``.

Usage::

    .venv/bin/python scripts/build_extension.py [--offline] [--write-manifest] [--variant blender5.1]

Blender judges an extension's Python from its wheel list *as a whole*: a zip
that lists a ``cp311`` wheel is refused by Python 3.13 even beside an
``abi3`` one. So each platform gets one zip per Blender Python, with
non-overlapping Blender ranges (:data:`VARIANTS`):

=================================  ============  ==================  ==========================
zip                                Blender       Python (wheels)     libigl wheel
=================================  ============  ==================  ==========================
``adf_preview-V-blender4.5-P.zip`` 4.5 LTS, 5.0  3.11 (``cp311``)    ``cp311-cp311``
``adf_preview-V-blender5.1-P.zip`` 5.1 and on    3.13 (``cp312-abi3``) ``cp312-abi3`` (any 3.12+)
=================================  ============  ==================  ==========================

Steps, per variant:

1. make sure ``wheels/`` holds, for every platform of the manifest, a wheel of
   each bundled dependency at the version pinned in ``requirements.txt``
   (``pip download --only-binary=:all: --platform ... --python-version X.Y
   --no-deps``; wheels already there are reused, so a second run needs no
   network);
2. stage ``build/extension/<variant>/``: the *contents* of ``adf_addon/`` (so
   ``__init__.py`` sits beside the manifest, as Blender requires),
   ``shaders/`` inside the package (``adf_addon.resources`` finds them there
   once installed), ``wheels/`` and the manifest with its ``wheels`` list set
   to that variant's files and its ``blender_version_min`` / ``_max`` to its range;
3. ``blender_ext.py validate`` and ``blender_ext.py build --split-platforms``
   (Blender's own tool, shipped inside the bpy wheel), then each zip renamed
   with the variant before the platform, and validated again as a zip.

Tests, docs, benchmarks and scripts are never staged.
"""

from __future__ import annotations

import argparse
import importlib.util
import re
import shutil
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MANIFEST = ROOT / "blender_manifest.toml"
PACKAGE = ROOT / "adf_addon"
SHADERS = ROOT / "shaders"
#: Dependencies Blender does not bundle; versions come from requirements.txt.
#: numpy is bundled by Blender and must not be shipped. scipy is not shipped
#: either: libigl's import only needs ``scipy.sparse.csc_matrix`` to build
#: default arguments, which ``adf_addon.core.libigl`` stands in for (about
#: 28-37 MB less per platform; sizes in the README).
BUNDLED = ("libigl", "trimesh")


@dataclass(frozen=True)
class Variant:
    """One zip per platform: the Blenders ``[blender_min, blender_max)`` whose Python is ``python``."""

    label: str  # in the zip's name: adf_preview-0.1.0-<label>-linux_x64.zip
    python: str  # "3.11": pip's --python-version, so the wheels are this Python's
    blender_min: str
    blender_max: str | None  # exclusive, as Blender reads it; None: no upper bound
    blenders: str  # for people: "4.5 LTS and 5.0"


#: Blender 4.2-5.0 embed Python 3.11, 5.1 and later 3.13 (the bpy wheels on PyPI are cp311 / cp313).
VARIANTS = (
    Variant("blender4.5", "3.11", "4.5.0", "5.1.0", "4.5 LTS and 5.0"),
    Variant("blender5.1", "3.13", "5.1.0", None, "5.1, 5.2 LTS, 5.3 and later"),
)
#: pip ``--platform`` tags per Blender platform, most compatible first (pip
#: takes the first that has a wheel, so the lowest OS requirement wins).
PIP_PLATFORMS = {
    "linux-x64": ["manylinux_2_28_x86_64"],
    "macos-arm64": ["macosx_11_0_arm64", "macosx_12_0_arm64", "macosx_13_0_arm64", "macosx_14_0_arm64"],
    "windows-x64": ["win_amd64"],
}
STAGE_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", ".*")


def pinned_versions(names=BUNDLED) -> dict[str, str]:
    """``name -> version`` of ``names`` from the exact pins of requirements.txt."""
    pins = {}
    for line in (ROOT / "requirements.txt").read_text().splitlines():
        m = re.match(r"^\s*([A-Za-z0-9_.-]+)\s*==\s*([^\s;#]+)", line)
        if m:
            pins[m.group(1).lower().replace("_", "-")] = m.group(2)
    missing = [n for n in names if n not in pins]
    if missing:
        raise SystemExit(f"build_extension: requirements.txt pins no version of {', '.join(missing)}")
    return {n: pins[n] for n in names}


def wheel_platforms(filename: str) -> set[str]:
    """Blender platforms a wheel file serves ({'*'} for pure wheels)."""
    tag = filename[:-4].split("-")[-1]
    found = set()
    for part in tag.split("."):
        if part == "any":
            return {"*"}
        if "linux" in part and part.endswith("x86_64"):
            found.add("linux-x64")
        elif part.startswith("macosx") and part.endswith(("arm64", "universal2")):
            found.add("macos-arm64")
        elif part == "win_amd64":
            found.add("windows-x64")
    return found


def wheel_pythons(filename: str) -> tuple[str, str]:
    """``(python tag, abi tag)`` of a wheel file name: ``("cp312", "abi3")``, ``("py3", "none")``."""
    parts = filename[:-4].split("-")
    return parts[-3], parts[-2]


def serves_python(filename: str, python: str) -> bool:
    """Whether the wheel ``filename`` installs on CPython ``python`` ("3.13") *and* Blender reads it so.

    Pure (``py3``) wheels serve every Python; ``cpXY-cpXY`` only X.Y; ``cpXY-abi3`` every X.Z with
    Z >= Y (Blender takes an abi3 wheel as "any 3.x", which is why a cp311 wheel must never share a
    zip with it).
    """
    tag, abi = wheel_pythons(filename)
    major, minor = (int(x) for x in python.split("."))
    if tag.startswith("py"):
        return tag[2:] in ("", str(major))
    if not tag.startswith("cp"):
        return False
    wheel_major, wheel_minor = int(tag[2]), int(tag[3:])
    if abi == "abi3":
        return wheel_major == major and wheel_minor <= minor
    return (wheel_major, wheel_minor) == (major, minor)


def find_wheel(wheels_dir: Path, name: str, version: str, platform: str, python: str) -> Path | None:
    """The cached wheel of ``name==version`` for ``platform`` and CPython ``python`` (abi3 / pure last)."""
    dist = name.replace("-", "_")
    hits = [path for path in sorted(wheels_dir.glob(f"{dist}-{version}-*.whl"))
            if ({"*", platform} & wheel_platforms(path.name)) and serves_python(path.name, python)]
    # The exact-Python wheel first (what pip would pick), then the stable-ABI one, then a pure one.
    hits.sort(key=lambda path: (wheel_pythons(path.name)[1] == "abi3", wheel_platforms(path.name) == {"*"}))
    return hits[0] if hits else None


def pip_download(wheels_dir: Path, spec: str, platform: str | None, python: str) -> None:
    cmd = [sys.executable, "-m", "pip", "download", "--only-binary=:all:", "--no-deps",
           "--python-version", python, "--dest", str(wheels_dir), "--quiet"]
    for tag in PIP_PLATFORMS.get(platform, []) if platform else []:
        cmd += ["--platform", tag]
    if platform is None:
        cmd.remove("--python-version")
        cmd.remove(python)
    cmd.append(spec)
    print(f"build_extension: downloading {spec} for {platform or 'all platforms'}, Python {python}")
    subprocess.run(cmd, check=True)


def ensure_wheels(wheels_dir: Path, platforms: list[str], offline: bool, python: str) -> list[Path]:
    """One wheel per (dependency, platform) for CPython ``python`` in ``wheels_dir``, downloading what is missing."""
    wheels_dir.mkdir(parents=True, exist_ok=True)
    chosen: set[Path] = set()
    for name, version in pinned_versions().items():
        for platform in platforms:
            path = find_wheel(wheels_dir, name, version, platform, python)
            if path is None:
                if offline:
                    raise SystemExit(f"build_extension: no {name} {version} wheel for {platform}, Python {python} "
                                     f"in {wheels_dir}")
                pip_download(wheels_dir, f"{name}=={version}", platform, python)
                path = find_wheel(wheels_dir, name, version, platform, python)
                if path is None:  # a pure wheel is fetched without a platform
                    pip_download(wheels_dir, f"{name}=={version}", None, python)
                    path = find_wheel(wheels_dir, name, version, platform, python)
            if path is None:
                raise SystemExit(f"build_extension: pip found no {name} {version} wheel for {platform}, "
                                 f"Python {python}")
            chosen.add(path)
    return sorted(chosen)


def manifest_with_wheels(text: str, wheel_names: list[str]) -> str:
    """The manifest text with its ``wheels = [...]`` list replaced."""
    body = "".join(f'  "./wheels/{n}",\n' for n in wheel_names)
    new, count = re.subn(r"(?ms)^wheels\s*=\s*\[.*?^\]", f"wheels = [\n{body}]", text)
    if count != 1:
        raise SystemExit("build_extension: blender_manifest.toml must hold one top-level `wheels = [...]` list")
    return new


def manifest_for_variant(text: str, variant: Variant, wheel_names: list[str]) -> str:
    """The manifest text for one variant: its wheels and its Blender range (``blender_version_max`` exclusive)."""
    text = re.sub(r'(?m)^blender_version_max\s*=.*\n', "", manifest_with_wheels(text, wheel_names))
    versions = f'blender_version_min = "{variant.blender_min}"'
    if variant.blender_max:
        versions += f'\nblender_version_max = "{variant.blender_max}"'
    text, count = re.subn(r'(?m)^blender_version_min\s*=.*$', lambda _: versions, text)
    if count != 1:
        raise SystemExit("build_extension: blender_manifest.toml must hold one blender_version_min")
    return text


def stage(stage_dir: Path, wheels: list[Path], variant: Variant) -> None:
    """Lay ``variant`` of the extension out in ``stage_dir`` (wiped first)."""
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    shutil.copytree(PACKAGE, stage_dir, ignore=STAGE_IGNORE)
    if SHADERS.is_dir():
        shutil.copytree(SHADERS, stage_dir / "shaders", ignore=STAGE_IGNORE, dirs_exist_ok=True)
    (stage_dir / "wheels").mkdir()
    for w in wheels:
        shutil.copy2(w, stage_dir / "wheels" / w.name)
    text = manifest_for_variant(MANIFEST.read_text(), variant, [w.name for w in wheels])
    (stage_dir / "blender_manifest.toml").write_text(text)


def blender_ext_path(explicit: str | None) -> Path:
    """Blender's extension tool: given, or the copy inside the installed bpy wheel."""
    if explicit:
        return Path(explicit)
    spec = importlib.util.find_spec("bpy")  # finds the package without importing it
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("build_extension: bpy is not installed; pass --blender-ext PATH/TO/blender_ext.py")
    for base in spec.submodule_search_locations:
        hits = sorted(Path(base).glob("*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
        if hits:
            return hits[-1]
    raise SystemExit("build_extension: blender_ext.py not found inside the bpy package")


def build_variant(variant: Variant, wheels: list[Path], args, manifest: dict, tool: Path) -> list[Path]:
    """Stage ``variant`` with its ``wheels``, validate and build its zips into ``args.dist``; returns them."""
    stage_dir = args.build_dir / variant.label
    stage(stage_dir, wheels, variant)
    subprocess.run([sys.executable, str(tool), "validate", str(stage_dir)], check=True)
    out = args.build_dir / f"{variant.label}-zips"
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    cmd = [sys.executable, str(tool), "build", "--source-dir", str(stage_dir), "--output-dir", str(out)]
    if not args.no_split:
        cmd.append("--split-platforms")
    subprocess.run(cmd, check=True)
    prefix = f"{manifest['id']}-{manifest['version']}"
    built = []
    for z in sorted(out.glob(f"{prefix}*.zip")):
        # adf_preview-0.1.0-linux_x64.zip -> adf_preview-0.1.0-blender5.1-linux_x64.zip
        rest = z.name[len(prefix):]
        target = args.dist / f"{prefix}-{variant.label}{rest}"
        shutil.move(z, target)
        subprocess.run([sys.executable, str(tool), "validate", str(target)], check=True, capture_output=True)
        built.append(target)
    if not built:
        raise SystemExit(f"build_extension: blender_ext.py built no zip for {variant.label}")
    return built


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", type=Path, default=ROOT / "build" / "extension")
    ap.add_argument("--dist", type=Path, default=ROOT / "dist")
    ap.add_argument("--wheels", type=Path, default=ROOT / "wheels")
    ap.add_argument("--offline", action="store_true", help="never run pip; fail if a wheel is missing")
    ap.add_argument("--no-split", action="store_true", help="one zip per variant with every platform's wheels")
    ap.add_argument("--variant", action="append", choices=[v.label for v in VARIANTS],
                    help="build only this variant (repeatable; default: all)")
    ap.add_argument("--write-manifest", action="store_true",
                    help="also rewrite the top-level manifest's wheels list if it differs")
    ap.add_argument("--blender-ext", help="path to blender_ext.py (default: from the bpy wheel)")
    args = ap.parse_args(argv)

    manifest = tomllib.loads(MANIFEST.read_text())
    tool = blender_ext_path(args.blender_ext)
    args.dist.mkdir(parents=True, exist_ok=True)
    wheels = {v.label: ensure_wheels(args.wheels, manifest["platforms"], args.offline, v.python) for v in VARIANTS}
    every = sorted({w for found in wheels.values() for w in found})
    listed = sorted(Path(w).name for w in manifest.get("wheels", []))
    if listed != [w.name for w in every]:
        if args.write_manifest:
            MANIFEST.write_text(manifest_with_wheels(MANIFEST.read_text(), [w.name for w in every]))
            print("build_extension: updated the wheels list of blender_manifest.toml")
        else:
            print("build_extension: note: blender_manifest.toml lists other wheels than were found; "
                  "each staged copy uses its variant's found ones (--write-manifest updates the source)")
    for variant in VARIANTS:
        if args.variant and variant.label not in args.variant:
            continue
        for z in build_variant(variant, wheels[variant.label], args, manifest, tool):
            shown = z.relative_to(ROOT) if z.is_relative_to(ROOT) else z
            print(f"build_extension: {shown} ({z.stat().st_size / 1e6:.1f} MB; Blender {variant.blenders})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
