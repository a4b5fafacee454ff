"""Run one background-mode bpy test case in this process.

    python tests/blender/run_case.py CASE [TMPDIR]
    blender -b --python tests/blender/run_case.py -- CASE [TMPDIR]

``CASE`` is the name of a ``case_*`` function in one of the ``cases_*.py``
modules beside this file (with or without the ``case_`` prefix; a new
``cases_*.py`` needs no registration anywhere); ``list`` prints them all.
Prints ``bpy <version>``, ``gpu backend <name>`` (what it drew on, see
:func:`gpu_backend`) and ``CASE OK <name>`` and exits 0 on success; a
failure prints the traceback and ``CASE FAILED <name>`` and exits 1. pytest runs every case in its own
subprocess, once per tested Blender (test_blender_cases.py), so a crash in
bpy cannot take the suite down, and a process that dies *after* ``CASE OK``
is reported as a teardown crash (blender_testing.py).

Against one Blender by hand: ``.venv-blender-4.5/bin/python tests/blender/run_case.py CASE``.

Run as a plain script, ``BLENDER_USER_RESOURCES`` defaults to ``TMPDIR/res``
so nothing touches your Blender configuration (bpy reads it on import, which
is why the cases import bpy lazily).
"""

import importlib
import os
import sys
import tempfile
import traceback
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]


def case_modules() -> list[str]:
    """Every ``cases_*.py`` beside this file (cases_view, cases_export, ... need no listing here)."""
    return sorted(p.stem for p in HERE.glob("cases_*.py"))


def all_cases() -> dict:
    cases = {}
    for module_name in case_modules():
        module = importlib.import_module(module_name)
        for name, fn in vars(module).items():
            if name.startswith("case_") and callable(fn):
                cases[name] = fn
    return cases


def gpu_backend() -> str:
    """The GPU backend the case drew on (``VULKAN``, ``OPENGL``), ``none`` when it drew nothing, ``unknown`` before 5.2.

    Blender 5.2+ has ``gpu.init`` and refuses ``gpu.platform`` queries until the GPU is initialised,
    so asking draws nothing; older Blenders cannot be asked without drawing.
    """
    import gpu

    if not hasattr(gpu, "init"):
        return "unknown"
    try:
        return gpu.platform.backend_type_get()
    except SystemError:  # "GPU functions for drawing requires the gpu module to be initialized"
        return "none"


def main(argv) -> int:
    args = argv[argv.index("--") + 1:] if "--" in argv else argv[1:]
    if not args:
        print(__doc__)
        return 2
    tmp = Path(args[1]) if len(args) > 1 else Path(tempfile.mkdtemp(prefix="adf-case-"))
    tmp.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("BLENDER_USER_RESOURCES", str(tmp / "res"))
    # A deprecated Blender API (bpy, gpu, mathutils) called from the add-on's code, from the source tree or
    # installed, is an error in every case on every Blender: the next release may remove it.
    warnings.filterwarnings("error", category=DeprecationWarning, module=r"(adf_addon|bl_ext)(\.|$)")
    for p in (str(ROOT), str(HERE)):
        if p not in sys.path:
            sys.path.insert(0, p)
    cases = all_cases()
    if args[0] == "list":
        print("\n".join(sorted(cases)))
        return 0
    name = args[0] if args[0].startswith("case_") else f"case_{args[0]}"
    if name not in cases:
        print(f"unknown case {args[0]!r}; known: {', '.join(sorted(cases))}")
        return 2
    try:
        cases[name](tmp)
    except BaseException:  # noqa: BLE001 - report any failure as a failed case
        traceback.print_exc()
        sys.stderr.flush()
        print(f"CASE FAILED {name}")  # the harness's cue that the process should now exit
        sys.stdout.flush()
        return 1
    bpy = sys.modules.get("bpy") or importlib.import_module("bpy")
    print(f"bpy {'.'.join(map(str, bpy.app.version))}")
    print(f"gpu backend {gpu_backend()}")
    print(f"CASE OK {name}")
    sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
