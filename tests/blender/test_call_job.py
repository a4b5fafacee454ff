"""``job.CallJob``: the planning thread of an interactive Build for View (no bpy)."""

import threading

import pytest

from adf_addon.blender.job import CallJob


def test_result_progress_and_thread():
    seen = []

    def fn(progress):
        progress("half", 0.5)
        seen.append(threading.current_thread().name)
        return 42

    job = CallJob(fn)
    job.start()
    assert job.join(10) and job.done
    assert job.result == 42 and job.exception is None and not job.cancelled
    assert (job.phase, job.fraction) == ("half", 0.5) and seen == ["adf-plan"]


def test_cancel_stops_at_the_next_progress_report():
    started, release = threading.Event(), threading.Event()
    after = []

    def fn(progress):
        started.set()
        release.wait(10)
        progress("next", 0.1)
        after.append(True)
        return "unreachable"

    job = CallJob(fn)
    job.start()
    assert started.wait(10)
    job.cancel()
    release.set()
    assert job.join(10)
    assert job.cancelled and job.cancel_requested and job.result is None and not after


def test_exceptions_are_handed_over_and_run_is_synchronous():
    def boom(progress):
        raise ValueError("bad")

    job = CallJob(boom)
    job.start()
    job.join(10)
    assert isinstance(job.exception, ValueError)
    with pytest.raises(ValueError):
        CallJob(boom).run()
    assert CallJob(lambda progress: "sync").run() == "sync"


def test_a_stacks_bake_cancels_with_nothing_returned():
    """Apply Stack's worker (``blender/stack/ops.py``): the bake stops at its next progress report after Esc."""
    import numpy as np
    import trimesh

    from adf_addon.core import BuildParams, Mesh, build
    from adf_addon.fields import Operand, bake
    from adf_addon.fields.stack import Stack, Step

    def adf(tm):
        return build(Mesh.from_arrays(tm.vertices, tm.faces), BuildParams(max_level=5))

    moved = np.eye(4)
    moved[:3, 3] = (0.7, 0.0, 0.0)
    field = Stack((Operand(adf(trimesh.creation.icosphere(3))), Operand(adf(trimesh.creation.box()), moved)),
                  (Step("union", 1, blend=0.1),)).field()
    reports = []

    def fn(progress):
        def report(phase, fraction):
            reports.append(phase)
            if len(reports) == 3:
                job.cancel()  # Esc, while the bake runs
            progress(phase, fraction)

        return bake(field, max_level=5, progress=report)

    job = CallJob(fn)
    job.start()
    assert job.join(60)
    assert job.cancelled and job.result is None and job.exception is None and len(reports) == 3
