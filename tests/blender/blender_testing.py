"""Running a bpy case in a subprocess, on each tested Blender, and the extension zip fixture (imports no bpy).

The pytest process itself never imports bpy: every bpy case runs in its own
``python tests/blender/run_case.py CASE TMP`` subprocess with
``BLENDER_USER_RESOURCES`` pointing into the test's tmp dir, once per Blender
version of :data:`BLENDERS` (each its own virtual environment, made by
``scripts/bootstrap.sh``).

Choosing versions: ``ADF_BLENDER=4.5`` (or ``5.2``, ``5.3``, ``5.3-opengl``,
``4.5,5.3``; unset: 4.5, 5.0, 5.2 and 5.3 on both backends, see :data:`BLENDERS`)
runs the cases on those only; pytest's ``-k 4.5`` does the same per test.
A version whose environment is missing is skipped with the command that
makes it, unless ``ADF_REQUIRE_BLENDERS=1`` (``scripts/test.sh`` sets it),
which makes that a failure.

How a case ends, and what the test says (:func:`outcome`): a case passes
only when it printed ``CASE OK`` *and* its process exited 0. A process that
printed ``CASE OK`` and then died (a signal) or did not exit within
:data:`EXIT_GRACE_S` is reported as a **teardown crash** or **teardown hang
after a passed case** — still a failure, but told apart from a failed check or
a crash during the case, so the cause is looked for in the right place.

Parallel: the cases of one pytest session are started ahead, up to
``ADF_BLENDER_JOBS`` at a time (default: the number of CPUs, at most 2), each
test waiting for its own; every case still runs alone in its own process and
tmp dir, so the results do not depend on the order.
"""

from __future__ import annotations

import functools
import os
import platform
import re
import signal
import subprocess
import sys
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUNNER = HERE / "run_case.py"
#: Blender platform suffix of the zips built for this machine.
ZIP_PLATFORM = {
    ("Linux", "x86_64"): "linux_x64",
    ("Darwin", "arm64"): "macos_arm64",
    ("Windows", "AMD64"): "windows_x64",
}.get((platform.system(), platform.machine()))


@dataclass(frozen=True)
class Blender:
    """One tested Blender run: the bpy wheel of ``requirements`` installed in ``venv``, on one GPU backend.

    ``series`` names the run in test ids and ``ADF_BLENDER`` (``"5.3-opengl"``); ``release`` is the
    Blender it is (``"5.3"``). ``backend`` is the GPU backend every case that draws must report
    (None: not checked, Blenders before 5.2 have no ``gpu.init`` to ask without drawing); ``env``
    is added to the case's environment; a ``draws_only`` run takes only the cases marked
    ``@draws`` (:mod:`case_marks`); a ``skips_heavy`` run leaves out the cases marked ``@heavy``.
    """

    series: str  # "4.5", "5.3-opengl"
    release: str  # "5.3"
    venv: Path
    requirements: Path
    backend: str | None = None
    env: tuple = ()
    draws_only: bool = False
    skips_heavy: bool = False

    @property
    def python(self) -> Path:
        return self.venv / ("Scripts/python.exe" if os.name == "nt" else "bin/python")

    @property
    def bpy_version(self) -> str:
        """The exact bpy pin of :attr:`requirements`."""
        m = re.search(r"^bpy==(\S+)", self.requirements.read_text(), re.M)
        assert m, f"{self.requirements} pins no bpy version"
        return m.group(1)

    @property
    def python_tag(self) -> str:
        """``"cp311"`` / ``"cp313"``: the Python of the bpy wheel, which picks the extension zip."""
        return "cp311" if self.release in ("4.5", "5.0") else "cp313"

    def missing(self) -> str | None:
        """Why this Blender cannot run here (None when it can)."""
        if not self.python.is_file():
            return (f"Blender {self.series}: no virtual environment {self.venv.relative_to(ROOT)} "
                    f"(make it with: bash scripts/bootstrap.sh)")
        return None


#: Environment that hides every Vulkan driver, so Blender 5.3 starts on OpenGL (its fallback).
NO_VULKAN = (("VK_ICD_FILENAMES", "/none"), ("VK_DRIVER_FILES", "/none"))

#: Every Blender run the suite knows, oldest first: the newest 4.5 LTS, 5.2 LTS and 5.3 on PyPI, 5.3 once
#: on Vulkan (what it starts on; Mesa's lavapipe here) and once more on OpenGL for the cases that draw.
#: ``.venv`` is the project's own environment (bpy 5.3.1, what everything else uses). 5.0 (Python 3.11 and
#: the zip of 4.5, the 5.x API of 5.2) runs every case but the ``@heavy`` ones: those spend their time in the
#: core, which is the same on every Blender, and run on 4.5, 5.2 and 5.3 (about 2.3 min of the suite's 25).
BLENDERS = {
    "4.5": Blender("4.5", "4.5", ROOT / ".venv-blender-4.5", ROOT / "requirements-blender-4.5.txt"),
    "5.0": Blender("5.0", "5.0", ROOT / ".venv-blender-5.0", ROOT / "requirements-blender-5.0.txt",
                   skips_heavy=True),
    "5.2": Blender("5.2", "5.2", ROOT / ".venv-blender-5.2", ROOT / "requirements-blender-5.2.txt",
                   backend="OPENGL"),
    "5.3": Blender("5.3", "5.3", ROOT / ".venv", ROOT / "requirements.txt", backend="VULKAN"),
    "5.3-opengl": Blender("5.3-opengl", "5.3", ROOT / ".venv", ROOT / "requirements.txt", backend="OPENGL",
                          env=NO_VULKAN, draws_only=True),
}
#: What runs when ``ADF_BLENDER`` is unset.
DEFAULT_SERIES = ("4.5", "5.0", "5.2", "5.3", "5.3-opengl")
#: Seconds a process may take to exit after it printed ``CASE OK`` (a clean exit takes well under 2 s).
EXIT_GRACE_S = 30.0


def selected_series() -> list[str]:
    """The runs to make (``ADF_BLENDER``, default :data:`DEFAULT_SERIES`), in :data:`BLENDERS` order.

    A release names all its runs (``5.3``: Vulkan and OpenGL); ``5.3-opengl`` names one.
    """
    raw = os.environ.get("ADF_BLENDER")
    wanted = [s.strip() for s in raw.split(",") if s.strip()] if raw else list(DEFAULT_SERIES)
    unknown = [s for s in wanted if s not in BLENDERS]
    if unknown:
        raise pytest.UsageError(f"ADF_BLENDER: unknown Blender {unknown}; known: {', '.join(BLENDERS)}")
    chosen = set(wanted) | {s for s, b in BLENDERS.items() if b.release in wanted and raw}
    return [s for s in BLENDERS if s in chosen]


def require_blender(series: str) -> Blender:
    """The Blender of ``series``; skip (or fail under ``ADF_REQUIRE_BLENDERS=1``) when it is not installed."""
    blender = BLENDERS[series]
    why = blender.missing()
    if why:
        if os.environ.get("ADF_REQUIRE_BLENDERS") == "1":
            pytest.fail(why, pytrace=False)
        pytest.skip(why)
    return blender


# ----------------------------------------------------------------- which cases
@functools.cache
def _case_marks() -> dict[str, frozenset]:
    """``case_*`` function name -> the names of its decorators (``draws``, ``heavy``), found without importing
    (the cases need bpy). Read once per session."""
    import ast

    marks = {}
    for path in sorted(HERE.glob("cases_*.py")):
        for n in ast.parse(path.read_text()).body:
            if isinstance(n, ast.FunctionDef) and n.name.startswith("case_"):
                assert n.name not in marks, f"two cases modules define {n.name}"
                marks[n.name] = frozenset(d.id for d in n.decorator_list if isinstance(d, ast.Name))
    return marks


@functools.cache
def case_functions() -> dict[str, bool]:
    """``case_*`` function name -> whether it is marked ``@draws`` (do not modify the returned dict)."""
    return {name: "draws" in marks for name, marks in _case_marks().items()}


def heavy_cases() -> frozenset:
    """The ``case_*`` functions marked ``@heavy`` (:mod:`case_marks`)."""
    return frozenset(name for name, marks in _case_marks().items() if "heavy" in marks)


def runs_case(series: str, case: str) -> bool:
    """Whether the run ``series`` takes ``case`` (a draws-only run takes the ``@draws`` cases; a run that skips
    heavy cases leaves out the ``@heavy`` ones)."""
    blender = BLENDERS[series]
    if blender.skips_heavy and case in heavy_cases():
        return False
    return case_functions()[case] or not blender.draws_only


# ----------------------------------------------------------------- one case
@dataclass
class CaseRun:
    """What one case's process did."""

    case: str
    series: str
    returncode: int | None  # None: killed by us (hang or time-out)
    stdout: str
    stderr: str
    passed_checks: bool  # printed CASE OK
    hung: bool = False  # killed because it did not exit after CASE OK
    timed_out: bool = False  # killed before CASE OK
    seconds: float = 0.0


def outcome(run: CaseRun) -> str | None:
    """None when the case passed, else one line saying how it failed (see the module docstring)."""
    rc = run.returncode
    died = f"signal {signal.Signals(-rc).name}" if rc is not None and rc < 0 else f"exit {rc}"
    if run.passed_checks:
        if rc == 0:
            return None
        if run.hung:
            return (f"TEARDOWN HANG after a passed case: every check passed (CASE OK), then the process "
                    f"did not exit within {EXIT_GRACE_S:.0f} s")
        return (f"TEARDOWN CRASH after a passed case: every check passed (CASE OK), then the process "
                f"ended with {died} while exiting")
    if run.timed_out:
        return "TIMED OUT during the case (no CASE OK)"
    if run.hung:
        return f"FAILED, and then the process did not exit within {EXIT_GRACE_S:.0f} s: traceback below"
    if rc is not None and rc < 0:
        return f"CRASHED during the case ({died}, no CASE OK)"
    return f"FAILED ({died}): a check or an error, traceback below"


def _read_lines(stream, sink: list, on_line=None) -> None:
    for line in stream:
        sink.append(line)
        if on_line is not None:
            on_line(line)
    stream.close()


def watch(cmd: list[str], marker: str, env: dict, timeout: float, name: str = "", series: str = "",
          grace: float = EXIT_GRACE_S, failed_marker: str | None = None) -> CaseRun:
    """Run ``cmd``; ``passed_checks`` when a stdout line starts with ``marker``; never raises for what it does.

    Killed (``returncode`` None) when it does not exit ``grace`` seconds after
    the marker or ``failed_marker`` (``hung``), or prints neither within
    ``timeout`` (``timed_out``).
    """
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, errors="replace")
    with _LIVE_LOCK:
        _LIVE.add(proc)
    try:
        return _follow(proc, marker, failed_marker, timeout, grace, t0, name, series)
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(proc)


#: Case processes running now (so an interrupted session can end them, see CasePool.shutdown).
_LIVE: set = set()
_LIVE_LOCK = threading.Lock()


def _follow(proc, marker, failed_marker, timeout, grace, t0, name, series) -> CaseRun:
    out, err, marked_at = [], [], []

    def on_line(line):
        if line.startswith(marker) or (failed_marker and line.startswith(failed_marker)):
            marked_at.append(time.monotonic())

    readers = [threading.Thread(target=_read_lines, args=(proc.stdout, out, on_line), daemon=True),
               threading.Thread(target=_read_lines, args=(proc.stderr, err), daemon=True)]
    for r in readers:
        r.start()
    hung = timed_out = False
    while proc.poll() is None:
        now = time.monotonic()
        hung = bool(marked_at) and now - marked_at[0] > grace
        timed_out = not marked_at and now - t0 > timeout
        if hung or timed_out:
            proc.kill()
            proc.wait()
            break
        time.sleep(0.05)
    for r in readers:
        r.join(timeout=10)
    return CaseRun(name, series, None if (hung or timed_out) else proc.returncode, "".join(out), "".join(err),
                   any(line.startswith(marker) for line in out), hung=hung, timed_out=timed_out,
                   seconds=time.monotonic() - t0)


def execute(case: str, series: str, tmp_path: Path, env: dict | None = None, timeout: float = 300.0) -> CaseRun:
    """Run ``case`` with Blender ``series``'s Python in its own process (see :func:`watch`)."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    blender = BLENDERS[series]
    full_env = dict(os.environ, BLENDER_USER_RESOURCES=str(tmp_path / "res"), **dict(blender.env), **(env or {}))
    cmd = [str(blender.python), str(RUNNER), case, str(tmp_path)]
    return watch(cmd, f"CASE OK {case}", full_env, timeout, case, series, failed_marker=f"CASE FAILED {case}")


#: A line Blender or Python prints when something deprecated was used (a case passes only without one).
DEPRECATION = re.compile(r"^.*\bdeprecated?\b.*$", re.M | re.I)
#: run_case.py's line saying which GPU backend the case drew on ("gpu backend VULKAN"; "gpu backend none").
BACKEND_LINE = re.compile(r"^gpu backend (\S+)$", re.M)


def backend_problem(run: CaseRun) -> str | None:
    """Why a passed case's GPU backend is wrong for its run (None when it is right or not checked).

    A run with a :attr:`Blender.backend` must draw there, never silently on the fallback; a case that
    drew on a Blender whose release has an OpenGL-only run must be marked ``@draws`` (else OpenGL
    would never see it); a draws-only run's case must draw.
    """
    blender = BLENDERS[run.series]
    if blender.backend is None:
        return None
    found = BACKEND_LINE.findall(run.stdout)
    if not found:
        return "run_case.py printed no 'gpu backend' line"
    drew = found[-1] != "none"
    if drew and found[-1] != blender.backend:
        return (f"drew on {found[-1]}, not {blender.backend}"
                + (" (is Mesa's lavapipe installed? scripts/bootstrap.sh installs mesa-vulkan-drivers)"
                   if blender.backend == "VULKAN" else ""))
    marked = case_functions().get(run.case, True)
    split = any(b.draws_only and b.release == blender.release for b in BLENDERS.values())
    if drew and split and not marked:
        return "the case draws but is not marked @draws (case_marks.py), so its OpenGL run would be missed"
    if blender.draws_only and not drew:
        return "the case is marked @draws but did not draw"
    return None


def check(run: CaseRun) -> str:
    """``run``'s stdout; a pytest failure naming how it failed otherwise, with both streams' tails."""
    why = outcome(run)
    if why is None:
        expected = BLENDERS[run.series].bpy_version
        assert f"bpy {expected}" in run.stdout, f"{run.case} did not run on bpy {expected}:\n{run.stdout[-2000:]}"
        why = backend_problem(run)
        if why is None:
            deprecated = DEPRECATION.findall(run.stdout + run.stderr)
            if not deprecated:
                return run.stdout
            why = f"DEPRECATED API used: {deprecated[:3]}"
        else:
            why = f"GPU BACKEND: {why}"
    pytest.fail(f"{run.case} on Blender {run.series}: {why}\n--- stdout\n{run.stdout[-8000:]}\n"
                f"--- stderr\n{run.stderr[-8000:]}", pytrace=False)


def run_case(case: str, tmp_path: Path, env: dict | None = None, timeout: float = 300.0,
             series: str = "5.3") -> str:
    """Run one case on Blender ``series`` now; fail unless it passed (see :func:`outcome`)."""
    require_blender(series)
    return check(execute(case, series, tmp_path, env, timeout))


# ------------------------------------------------------ started ahead, in parallel
def parallel_jobs() -> int:
    return max(1, int(os.environ.get("ADF_BLENDER_JOBS", min(2, os.cpu_count() or 1))))


class CasePool:
    """Cases started ahead of their tests, :func:`parallel_jobs` at a time (one session-wide pool)."""

    def __init__(self, tmp_factory):
        self._tmp = tmp_factory
        self._pool = ThreadPoolExecutor(max_workers=parallel_jobs(), thread_name_prefix="bpy-case")
        self._futures: dict[tuple, Future] = {}
        self._lock = threading.Lock()

    def submit(self, case: str, series: str, env: dict | None = None) -> Future:
        key = (case, series)
        with self._lock:
            if key not in self._futures:
                if BLENDERS[series].missing():
                    return None
                tmp = self._tmp.mktemp(f"{series}-{case}"[:60], numbered=True)
                self._futures[key] = self._pool.submit(execute, case, series, tmp, env)
            return self._futures[key]

    def result(self, case: str, series: str, env: dict | None = None) -> CaseRun:
        require_blender(series)
        return self.submit(case, series, env).result()

    def shutdown(self) -> None:
        """Cancel what has not started and end what is running (an interrupted session does not wait)."""
        self._pool.shutdown(wait=False, cancel_futures=True)
        with _LIVE_LOCK:
            for proc in list(_LIVE):
                proc.kill()
        self._pool.shutdown(wait=True)


_BUILT: dict = {}


@pytest.fixture(scope="session", name="extension_zips")
def extension_zips_fixture(tmp_path_factory) -> dict[str, Path]:
    """This platform's extension zips by Python tag (``"cp311"``, ``"cp313"``), built by
    scripts/build_extension.py into a tmp dir.

    Wheels are cached in the repository's wheels/ (ignored by git); only the
    first run on a machine downloads them from PyPI. Test modules import this
    fixture (there is deliberately no conftest.py here: other test modules do
    ``from conftest import ...`` and a second conftest would shadow theirs);
    ``_BUILT`` makes the imports share one build.
    """
    if "zips" in _BUILT:
        return _BUILT["zips"]
    if ZIP_PLATFORM is None:
        pytest.skip(f"no extension platform for {platform.system()} {platform.machine()}")
    out = tmp_path_factory.mktemp("extension")
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "build_extension.py"),
         "--build-dir", str(out / "build"), "--dist", str(out / "dist")],
        cwd=ROOT, capture_output=True, text=True, timeout=900,
    )
    if proc.returncode != 0:
        pytest.fail(f"scripts/build_extension.py failed\n{proc.stdout[-6000:]}\n{proc.stderr[-6000:]}", pytrace=False)
    zips = {}
    for tag, label in (("cp311", "blender4.5"), ("cp313", "blender5.1")):
        found = sorted((out / "dist").glob(f"adf_preview-*-{label}-{ZIP_PLATFORM}.zip"))
        assert len(found) == 1, (tag, sorted(p.name for p in (out / "dist").iterdir()))
        zips[tag] = found[0]
    _BUILT["zips"] = zips
    return zips
