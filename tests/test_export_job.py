"""The bpy-free export job behind the Blender operators: synchronous, threaded, Esc, errors; module lookup."""

import sys
import threading
import types

import pytest

from adf_addon.blender.export_job import ExportJob
from adf_addon.core import ADFError
from adf_addon.export import openvdb_module


def test_run_returns_the_result_and_reports_progress():
    seen = []

    def work(progress):
        progress("band", 0.0)
        progress("mesh", 1.0)
        return 42

    job = ExportJob(work)
    assert job.run(progress=lambda p, f: seen.append((p, f))) == 42
    assert seen == [("band", 0.0), ("mesh", 1.0)] and job.done and job.error is None


def test_cancel_from_another_thread_stops_at_the_next_progress():
    started, release = threading.Event(), threading.Event()
    calls = []

    def work(progress):
        progress("band", 0.0)
        started.set()
        release.wait(5)
        calls.append("after wait")
        progress("mesh", 0.5)  # raises: cancelled
        calls.append("never")
        return "result"

    job = ExportJob(work)
    job.start()
    assert started.wait(5)
    job.cancel()
    release.set()
    assert job.join(5)
    assert job.cancelled and job.result is None and calls == ["after wait"] and job.exception is None


def test_adf_errors_and_bugs_are_kept_apart():
    def user_error(progress):
        raise ADFError("iso 5 is outside the field's range")

    job = ExportJob(user_error)
    job.start()
    job.join(5)
    assert job.error == "iso 5 is outside the field's range" and job.exception is None and job.result is None

    def bug(progress):
        raise ZeroDivisionError()

    job = ExportJob(bug)
    job.start()
    job.join(5)
    assert isinstance(job.exception, ZeroDivisionError) and job.error is None


def test_pyopenvdb_name_is_accepted(monkeypatch):
    fake = types.ModuleType("pyopenvdb")
    fake.LIBRARY_VERSION = (9, 1, 0)
    monkeypatch.setattr(openvdb_module, "_MODULE", None)
    monkeypatch.setitem(sys.modules, "openvdb", None)
    monkeypatch.setitem(sys.modules, "pyopenvdb", fake)
    assert openvdb_module.load() is fake and openvdb_module.version() == "9.1.0"
    openvdb_module.forget()


def test_missing_module_message_names_what_was_tried(monkeypatch):
    monkeypatch.setattr(openvdb_module, "_MODULE", None)
    monkeypatch.setitem(sys.modules, "openvdb", None)
    monkeypatch.setitem(sys.modules, "pyopenvdb", None)
    monkeypatch.setattr(openvdb_module, "_bundled_candidates", lambda: [])
    with pytest.raises(openvdb_module.OpenVDBMissing, match="import openvdb.*import pyopenvdb"):
        openvdb_module.load()
    assert openvdb_module.version() is None and not openvdb_module.available()
    openvdb_module.forget()
