"""Build settings, hashes and build jobs of the Blender glue (no bpy)."""

import threading
from types import SimpleNamespace

import numpy as np
import pytest

from adf_addon.blender.job import BuildCancelled, BuildJob, BuildTask, run_task
from adf_addon.blender.settings import BuildSettings, geometry_hash, source_hash
from adf_addon.core.errors import ParameterError


@pytest.fixture(scope="module")
def box():
    import trimesh

    tm = trimesh.creation.box(extents=(1.0, 0.7, 0.5))
    return tm.vertices.astype(np.float32), tm.faces.astype(np.int32)


def _task(box, level=4, name="Box", pack_fn=None):
    v, t = box
    settings = BuildSettings(max_level=level)
    g = geometry_hash(v, t)
    return BuildTask(name, v, t, settings, g, source_hash(g, settings), error_points=500, pack_fn=pack_fn)


def test_params_per_error_mode():
    assert BuildSettings(error_mode="auto", error=0.5).params().error is None
    p = BuildSettings(error_mode="error", error=0.5).params()
    assert p.error == 0.5 and p.target_error is None
    p = BuildSettings(error_mode="target", error=0.25, max_level=9).params()
    assert p.target_error == 0.25 and p.error is None and p.max_level == 9
    with pytest.raises(ParameterError, match="error mode"):
        BuildSettings(error_mode="nope").params()
    with pytest.raises(ParameterError, match="max_level"):
        BuildSettings(max_level=13).params()


def test_canonical_matches_blender_single_precision():
    a = BuildSettings(error_mode="error", error=0.001, surface_tolerance=0.1)
    b = BuildSettings(error_mode="error", error=float(np.float32(0.001)), surface_tolerance=float(np.float32(0.1)))
    assert a.canonical() == b.canonical() and source_hash("g", a) == source_hash("g", b)
    assert a.params() == b.params()  # equal hashes build equal ADFs
    # Values a mode does not use do not count.
    assert BuildSettings(error=1.0).canonical() == BuildSettings(error=2.0).canonical()
    assert BuildSettings(kind="global", surface_tolerance=0.2).canonical() == \
        BuildSettings(kind="global", surface_tolerance=0.3).canonical()
    assert source_hash("g", BuildSettings(max_level=4)) != source_hash("g", BuildSettings(max_level=5))
    assert source_hash("g", BuildSettings()) != source_hash("h", BuildSettings())
    # Crack-free came later: off, it leaves the canonical form (and every stored hash) as before.
    assert "crack_free" not in BuildSettings().canonical()
    assert source_hash("g", BuildSettings(crack_free=True)) != source_hash("g", BuildSettings())
    assert BuildSettings(crack_free=True).params().crack_free


def test_from_and_to_rna_style_owners():
    owner = SimpleNamespace(kind="GLOBAL", max_level=3, error_mode="TARGET", error=0.5, surface_tolerance=0.1,
                            max_memory_mb=100.0, normals=True)
    s = BuildSettings.from_rna(owner, {"max_level": 6})
    assert s.kind == "global" and s.error_mode == "target" and s.max_level == 6 and s.normals
    assert s.crack_free is False  # a holder without the newer field: its default
    out = SimpleNamespace()
    s.to_rna(out)
    assert out.kind == "GLOBAL" and out.error_mode == "TARGET" and out.max_level == 6


def test_geometry_hash(box):
    v, t = box
    assert geometry_hash(v, t) == geometry_hash(v.astype(np.float64), t.astype(np.int64))
    moved = v.copy()
    moved[0, 0] += 1e-3
    assert geometry_hash(moved, t) != geometry_hash(v, t)
    assert geometry_hash(v, t[::-1]) != geometry_hash(v, t)


def test_run_task_builds_measures_and_packs(box):
    packed = []
    result = run_task(_task(box, pack_fn=lambda adf, normals: packed.append(normals) or {"textures": {}}),
                      lambda phase, f: None)
    assert result.error is None and result.adf.leaf_count > 0 and packed == [False]
    assert result.stats["leaves"] == result.adf.leaf_count and result.stats["max_error"] is not None


def test_run_task_reports_adf_errors(box):
    v, t = box
    task = _task(box)
    task.vertices = np.zeros_like(v)  # every face degenerate
    result = run_task(task, lambda phase, f: None)
    assert result.adf is None and "zero area" in result.error


def test_job_runs_all_and_reports_progress(box):
    seen = []
    job = BuildJob([_task(box, name="A"), _task(box, level=3, name="B")])
    results = job.run(progress=lambda phase, f: seen.append((phase, f)))
    assert [r.task.name for r in results] == ["A", "B"] and all(r.adf is not None for r in results)
    fractions = [f for _, f in seen]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and fractions[0] < 0.5
    assert any(p.startswith("A:") for p, _ in seen) and any(p.startswith("B:") for p, _ in seen)


def test_cancel_from_progress(box):
    def cancel(phase, f):
        raise BuildCancelled()

    job = BuildJob([_task(box)])
    assert job.run(progress=cancel) == [] and job.cancelled


def test_cancel_threaded(box):
    started = threading.Event()

    def slow_pack(adf, normals):  # a stand-in for a long phase that still reports progress
        started.set()
        return None

    job = BuildJob([_task(box, level=4, pack_fn=slow_pack), _task(box, level=8, name="Big")])
    job.start()
    assert started.wait(30)
    job.cancel()
    assert job.join(60) and job.cancelled and job.results == [] and job.exception is None


def test_worker_bug_is_handed_over(box):
    def broken(adf, normals):
        raise ValueError("bug")

    job = BuildJob([_task(box, pack_fn=broken)])
    job.start()
    assert job.join(60)
    assert isinstance(job.exception, ValueError) and job.results == []


def test_identical_tasks_are_built_once(box):
    """Tasks with the same geometry and settings (copies of one primitive) share one build; others build."""
    import trimesh

    sphere = trimesh.creation.icosphere(subdivisions=2)
    other = (sphere.vertices.astype(np.float32), sphere.faces.astype(np.int32))
    tasks = [_task(box, name="Box"), _task(box, name="Box.001"), _task(other, name="Sphere"),
             _task(box, name="Box.002"), _task(box, level=3, name="Box coarse")]
    results = BuildJob(tasks).run()
    assert [r.copied_from for r in results] == [None, "Box", None, "Box", None]
    assert results[1].adf is results[0].adf and results[3].stats is results[0].stats
    assert results[2].adf is not results[0].adf and results[4].adf.max_level == 3
    alone = BuildJob(tasks[:2], share_identical=False).run()
    assert [r.copied_from for r in alone] == [None, None]
    assert np.array_equal(alone[1].adf.sample_value, results[1].adf.sample_value)


def test_live_history_is_bounded_by_count_and_bytes(box):
    """The live session remembers recent results for undo: the newest two always, older ones while they fit."""
    from adf_addon.blender.live import session as live

    job = BuildJob([_task(box)])
    (result,) = job.run()
    s = live.LiveSession()
    for i in range(12):
        s.landed("Box", live.Built(result.adf, result.stats, None, f"g{i}", f"h{i}", {}, 0.0))
    assert list(s.entries["Box"].history) == [f"h{i}" for i in range(4, 12)]  # at most HISTORY
    assert s.remembered("Box", "h11").adf is result.adf and s.remembered("Box", "h0") is None
    small = live.HISTORY_BYTES
    try:
        live.HISTORY_BYTES = 1  # nothing fits: the newest two stay
        s.landed("Box", live.Built(result.adf, result.stats, None, "g", "h-new", {}, 0.0))
        assert list(s.entries["Box"].history) == ["h11", "h-new"]
    finally:
        live.HISTORY_BYTES = small
