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
