"""bpy's own exit, without the add-on (bpy_teardown_repro.py), and how the harness names each way a case ends.

The repro is the proof that bpy 4.5's module teardown — not the add-on —
crashes or hangs when something registered from Python is left at exit,
and that unregistering from ``atexit`` (what the add-on does in module mode)
avoids it. The table these tests hold is in bpy_teardown_repro.py.
"""

import os
import signal

import pytest
from blender_testing import BLENDERS, EXIT_GRACE_S, HERE, CaseRun, outcome, require_blender, selected_series, watch

pytestmark = pytest.mark.blender
REPRO = HERE / "bpy_teardown_repro.py"
#: Each Blender once: the repro draws nothing, so a release's second GPU backend adds nothing here.
SERIES = [s for s in selected_series() if not BLENDERS[s].draws_only]


def _repro(series: str, mode: str) -> CaseRun:
    blender = require_blender(series)
    # A clean exit takes about a second after END; 10 s tells a hang without waiting the cases' full grace.
    return watch([str(blender.python), str(REPRO), mode], "END ", dict(os.environ), 120.0, mode, series, grace=10.0)


@pytest.mark.parametrize("series", SERIES)
@pytest.mark.parametrize("mode", ["none", "draw_handler_atexit", "operator_atexit"])
def test_bpy_exits_cleanly_when_nothing_is_left(series, mode):
    run = _repro(series, mode)
    assert run.passed_checks and run.returncode == 0, (outcome(run), run.stdout[-2000:], run.stderr[-2000:])


@pytest.mark.parametrize("series", SERIES)
@pytest.mark.parametrize("mode", ["draw_handler", "operator"])
def test_bpy_teardown_with_something_left(series, mode):
    """bpy 4.5 alone: a draw handler left at exit is a SIGSEGV, an operator class a hang; 5.x exits 0."""
    run = _repro(series, mode)
    assert run.passed_checks, run.stdout[-2000:]
    if series == "4.5":
        if mode == "draw_handler":
            assert run.returncode == -signal.SIGSEGV, (outcome(run), run.stderr[-2000:])
            assert outcome(run).startswith("TEARDOWN CRASH after a passed case")
        else:
            assert run.hung, (outcome(run), run.stderr[-2000:])
            assert outcome(run).startswith("TEARDOWN HANG after a passed case")
    else:
        assert run.returncode == 0, (outcome(run), run.stderr[-2000:])


def test_outcome_names_every_ending():
    def run(rc, ok, **kw):
        return CaseRun("case_x", "4.5", rc, "", "", ok, **kw)

    assert outcome(run(0, True)) is None
    assert outcome(run(-11, True)).startswith("TEARDOWN CRASH after a passed case") and "SIGSEGV" in outcome(
        run(-11, True))
    assert outcome(run(None, True, hung=True)) == (
        f"TEARDOWN HANG after a passed case: every check passed (CASE OK), then the process did not exit "
        f"within {EXIT_GRACE_S:.0f} s")
    assert outcome(run(1, True)).startswith("TEARDOWN CRASH")  # CASE OK printed, exit code not 0: still a failure
    assert outcome(run(1, False)).startswith("FAILED (exit 1)")
    assert outcome(run(-6, False)).startswith("CRASHED during the case (signal SIGABRT")
    assert outcome(run(None, False, timed_out=True)).startswith("TIMED OUT")


def test_every_blender_has_its_requirements():
    for series, blender in BLENDERS.items():
        assert blender.bpy_version.startswith(blender.release + "."), (series, blender.bpy_version)
