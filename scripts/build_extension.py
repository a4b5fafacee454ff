#!/usr/bin/env python3
"""Build the Blender extension zips (one per platform) into ``dist/``.

Usage::

    .venv/bin/python scripts/build_extension.py [--offline] [--write-manifest]

Steps:

1. make sure ``wheels/`` holds, for every platform of the manifest, a wheel of
   each bundled dependency at the version pinned in ``requirements.txt``
   (``pip download --only-binary=:all: --platform ... --python-version 3.11
   --no-deps``; wheels already there are reused, so a second run needs no
   network);
2. stage ``build/extension/``: the *contents* of ``adf_addon/`` (so
   ``__init__.py`` sits beside the manifest, as Blender requires),
   ``shaders/`` inside the package (``adf_addon.resources`` finds them there
   once installed), ``wheels/`` and the manifest with its ``wheels`` list set
   to the files actually present;
3. ``blender_ext.py validate`` and ``blender_ext.py build --split-platforms``
   (Blender's own tool, shipped inside the bpy wheel).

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
PYTHON_VERSION = "3.11"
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


def find_wheel(wheels_dir: Path, name: str, version: str, platform: str) -> Path | None:
    dist = name.replace("-", "_")
    for path in sorted(wheels_dir.glob(f"{dist}-{version}-*.whl")):
        served = wheel_platforms(path.name)
        if "*" in served or platform in served:
            return path
    return None


def pip_download(wheels_dir: Path, spec: str, platform: str | None) -> None:
    cmd = [sys.executable, "-m", "pip", "download", "--only-binary=:all:", "--no-deps",
           "--python-version", PYTHON_VERSION, "--dest", str(wheels_dir), "--quiet"]
    for tag in PIP_PLATFORMS.get(platform, []) if platform else []:
        cmd += ["--platform", tag]
    if platform is None:
        cmd.remove("--python-version")
        cmd.remove(PYTHON_VERSION)
    cmd.append(spec)
    print(f"build_extension: downloading {spec} for {platform or 'all platforms'}")
    subprocess.run(cmd, check=True)


def ensure_wheels(wheels_dir: Path, platforms: list[str], offline: bool) -> list[Path]:
    """One wheel per (dependency, platform) in ``wheels_dir``, downloading what is missing."""
    wheels_dir.mkdir(parents=True, exist_ok=True)
    chosen: set[Path] = set()
    for name, version in pinned_versions().items():
        for platform in platforms:
            path = find_wheel(wheels_dir, name, version, platform)
            if path is None:
                if offline:
                    raise SystemExit(f"build_extension: no {name} {version} wheel for {platform} in {wheels_dir}")
                pip_download(wheels_dir, f"{name}=={version}", platform)
                path = find_wheel(wheels_dir, name, version, platform)
                if path is None:  # a pure wheel is fetched without a platform
                    pip_download(wheels_dir, f"{name}=={version}", None)
                    path = find_wheel(wheels_dir, name, version, platform)
            if path is None:
                raise SystemExit(f"build_extension: pip found no {name} {version} wheel for {platform}")
            chosen.add(path)
    return sorted(chosen)


def manifest_with_wheels(text: str, wheel_names: list[str]) -> str:
    """The manifest text with its ``wheels = [...]`` list replaced."""
    body = "".join(f'  "./wheels/{n}",\n' for n in wheel_names)
    new, count = re.subn(r"(?ms)^wheels\s*=\s*\[.*?^\]", f"wheels = [\n{body}]", text)
    if count != 1:
        raise SystemExit("build_extension: blender_manifest.toml must hold one top-level `wheels = [...]` list")
    return new


def stage(stage_dir: Path, wheels: list[Path]) -> None:
    """Lay the extension out in ``stage_dir`` (wiped first)."""
    if stage_dir.exists():
        shutil.rmtree(stage_dir)
    shutil.copytree(PACKAGE, stage_dir, ignore=STAGE_IGNORE)
    if SHADERS.is_dir():
        shutil.copytree(SHADERS, stage_dir / "shaders", ignore=STAGE_IGNORE, dirs_exist_ok=True)
    (stage_dir / "wheels").mkdir()
    for w in wheels:
        shutil.copy2(w, stage_dir / "wheels" / w.name)
    text = manifest_with_wheels(MANIFEST.read_text(), [w.name for w in wheels])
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build-dir", type=Path, default=ROOT / "build" / "extension")
    ap.add_argument("--dist", type=Path, default=ROOT / "dist")
    ap.add_argument("--wheels", type=Path, default=ROOT / "wheels")
    ap.add_argument("--offline", action="store_true", help="never run pip; fail if a wheel is missing")
    ap.add_argument("--no-split", action="store_true", help="one zip with every platform's wheels")
    ap.add_argument("--write-manifest", action="store_true",
                    help="also rewrite the top-level manifest's wheels list if it differs")
    ap.add_argument("--blender-ext", help="path to blender_ext.py (default: from the bpy wheel)")
    args = ap.parse_args(argv)

    manifest = tomllib.loads(MANIFEST.read_text())
    wheels = ensure_wheels(args.wheels, manifest["platforms"], args.offline)
    listed = sorted(Path(w).name for w in manifest.get("wheels", []))
    if listed != [w.name for w in wheels]:
        if args.write_manifest:
            MANIFEST.write_text(manifest_with_wheels(MANIFEST.read_text(), [w.name for w in wheels]))
            print("build_extension: updated the wheels list of blender_manifest.toml")
        else:
            print("build_extension: note: blender_manifest.toml lists other wheels than were found; "
                  "the staged copy uses the found ones (--write-manifest updates the source)")
    stage(args.build_dir, wheels)
    tool = blender_ext_path(args.blender_ext)
    subprocess.run([sys.executable, str(tool), "validate", str(args.build_dir)], check=True)
    args.dist.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, str(tool), "build", "--source-dir", str(args.build_dir), "--output-dir", str(args.dist)]
    if not args.no_split:
        cmd.append("--split-platforms")
    subprocess.run(cmd, check=True)
    prefix = f"{manifest['id']}-{manifest['version']}"
    for z in sorted(args.dist.glob(f"{prefix}*.zip")):
        shown = z.relative_to(ROOT) if z.is_relative_to(ROOT) else z
        print(f"build_extension: {shown} ({z.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
