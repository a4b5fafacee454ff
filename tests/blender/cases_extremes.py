"""Blender extremes (the stability issue): transforms, a million triangles, damaged ID properties,
files with and without the add-on, bad input through the operator.

Each case states its expectation; docs/limits.md ("Blender") lists them with what was measured.
"""

import contextlib
import math
import os
import tempfile
import time

from case_marks import heavy

#: The transforms of case_transforms_do_not_touch_the_adf: (label, scale) on the object itself.
SCALES = (
    ("non-uniform", (3.0, 1.0, 0.2)),
    ("mirrored x", (-1.0, 1.0, 1.0)),
    ("mirrored xyz, non-uniform", (-2.0, -3.0, -1.0)),
    ("near-zero y (1e-8)", (1.0, 1e-8, 1.0)),
    ("zero x (degenerate)", (0.0, 1.0, 1.0)),
    ("zero (degenerate)", (0.0, 0.0, 0.0)),
)
#: Operator reports (and C-level prints) go to file descriptors, not to sys.stdout.
_FDS = (1, 2)


@contextlib.contextmanager
def captured_output():
    """Everything written to stdout/stderr (C level included) inside the block; ``.text`` after it."""
    import sys

    class Out:
        text = ""

    out = Out()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(fd) for fd in _FDS]
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        for fd in _FDS:
            os.dup2(tmp.fileno(), fd)
        try:
            yield out
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            for fd, copy in zip(_FDS, saved, strict=True):
                os.dup2(copy, fd)
                os.close(copy)
            tmp.seek(0)
            out.text = tmp.read().decode("utf-8", "replace")
    sys.stdout.write(out.text)  # keep it in the case's log too


def _without_timings(stats: dict) -> dict:
    return {k: v for k, v in stats.items() if k not in ("build_seconds", "seconds")}


def _arrays(snap: dict) -> dict:
    return {k: v for k, v in snap.items() if not k.endswith("header")}


def _check_sphere(obj, adf, radius=1.0):
    """Object space: |d| within a finest cell at the vertices, about -radius at the centre."""
    import numpy as np

    from adf_addon.core import sample

    v = np.empty(len(obj.data.vertices) * 3, dtype=np.float32)
    obj.data.vertices.foreach_get("co", v)
    v = v.reshape(-1, 3).astype(np.float64)
    pick = np.random.default_rng(0).choice(len(v), size=min(len(v), 2000), replace=False)
    cell = adf.size / (1 << adf.max_level)
    assert np.abs(sample(adf, v[pick])).max() <= cell, (np.abs(sample(adf, v[pick])).max(), cell)
    centre = float(sample(adf, np.zeros((1, 3)))[0])
    assert abs(centre + radius) <= cell, (centre, cell)


# ------------------------------------------------------------------ transforms
def case_transforms_do_not_touch_the_adf(tmp):
    """Scale (non-uniform, mirrored, 1e-8, zero) and parent shear: same ADF bit for bit, still up to date.

    The ADF is built from the evaluated mesh in object space, so no transform
    may change it or mark it stale, and nothing of ours may use the world
    matrix (a zero scale makes it singular). A transform that does change the
    evaluated geometry (a Mirror modifier about another object) must mark it stale.
    """
    import bpy
    import numpy as np
    from bpy_helpers import build, draw_panels, fresh_scene, select_only, snapshot, state_of

    from adf_addon.blender import status, store

    fresh_scene()
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=4, radius=1.0)
    obj = bpy.context.active_object
    select_only(obj)
    assert build(max_level=4) == {"FINISHED"}
    reference = snapshot(obj.data)
    ref_header = store.read_header(obj.data)
    _check_sphere(obj, store.load_adf(obj.data))

    bpy.ops.object.empty_add()
    parent = bpy.context.active_object
    transforms = [(label, dict(scale=scale)) for label, scale in SCALES]
    transforms.append(("shear: child of a rotated non-uniformly scaled parent",
                       dict(scale=(1.0, 1.0, 1.0), parent=parent)))
    for label, t in transforms:
        obj.scale = t["scale"]
        obj.rotation_euler = (0.5, 0.2, 0.9)
        obj.location = (1e3, -2.0, 3.0)
        if "parent" in t:
            parent.scale, parent.rotation_euler = (3.0, 1.0, 0.5), (0.3, 0.7, 1.1)
            obj.parent = t["parent"]
        bpy.context.view_layer.update()
        world = np.array(obj.matrix_world)[:3, :3]
        if "degenerate" in label:
            assert abs(np.linalg.det(world)) == 0.0, label
            with contextlib.suppress(ValueError):  # what the overlay must expect: mathutils refuses to invert
                obj.matrix_world.inverted()
                raise AssertionError("a zero-scale world matrix was inverted")
        if "shear" in label:
            gram = world.T @ world  # a rotation times a scale has orthogonal columns; a shear does not
            assert np.abs(gram - np.diag(np.diag(gram))).max() > 0.5, gram
        select_only(obj)
        st = state_of(obj)
        assert st.state == status.OK, (label, st.message)  # the stale marker ignores transforms
        assert ("label", "Up to date") in draw_panels(), label
        current = snapshot(obj.data)
        assert build(max_level=4) == {"FINISHED"} and snapshot(obj.data) == current, label  # "up to date"
        # A fresh build under this transform: the same arrays and stats as the untransformed one.
        store.delete(obj.data)
        assert build(max_level=4) == {"FINISHED"}, label
        assert _arrays(snapshot(obj.data)) == _arrays(reference), label
        header = store.read_header(obj.data)
        assert _without_timings(header["stats"]) == _without_timings(ref_header["stats"]), label
        assert header["geometry_hash"] == ref_header["geometry_hash"], label
        assert state_of(obj).state == status.OK, label
        print(f"transform {label}: det {np.linalg.det(world):.3g}, ADF identical, up to date")

    # A transform that changes the evaluated (object-space) mesh does mark it stale.
    obj.parent = None
    obj.scale = (1.0, 1.0, 1.0)
    mirror = obj.modifiers.new("Mirror", "MIRROR")
    mirror.mirror_object = parent
    bpy.context.view_layer.update()
    select_only(obj)
    assert build(max_level=4) == {"FINISHED"} and state_of(obj).state == status.OK
    parent.location.x += 0.5
    bpy.context.view_layer.update()
    st = state_of(obj)
    assert st.state == status.STALE and "mesh changed" in st.message, st


# ------------------------------------------------------------------ large mesh
def _add_big_sphere(subdivisions=8):
    """A 20·4^s-triangle unit icosphere (s=8: 1,310,720), written with foreach_set (fast)."""
    import bpy
    import numpy as np
    import trimesh
    from bpy_helpers import select_only

    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    v = np.ascontiguousarray(tm.vertices, dtype=np.float32)
    f = np.ascontiguousarray(tm.faces, dtype=np.int32)
    name = "Big" if subdivisions == 8 else f"Sphere{subdivisions}"
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(v))
    mesh.vertices.foreach_set("co", v.ravel())
    mesh.loops.add(f.size)
    mesh.loops.foreach_set("vertex_index", f.ravel())
    mesh.polygons.add(len(f))
    mesh.polygons.foreach_set("loop_start", np.arange(0, f.size, 3, dtype=np.int32))
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    select_only(obj)
    return obj


class _PeakRSS:
    """Peak resident memory above the starting point while the block runs (Linux /proc; 0 elsewhere)."""

    def __enter__(self):
        import threading

        self.peak = self.base = self._rss()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._poll, daemon=True)
        self._thread.start()
        return self

    def _poll(self):
        while not self._stop.wait(0.005):
            self.peak = max(self.peak, self._rss())

    @staticmethod
    def _rss() -> int:
        try:
            with open("/proc/self/statm") as fh:
                return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
        except OSError:
            return 0

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()
        self.increase = self.peak - self.base


def _progress_lines(text: str, name: str) -> list:
    """``(phase, fraction)`` of the operator's background-mode progress lines for mesh ``name``."""
    out = []
    prefix = f"ADF build: {name}: "
    for line in text.splitlines():
        if line.startswith(prefix) and line.endswith("%"):
            phase, _, percent = line[len(prefix):].rpartition(" ")
            out.append((phase, float(percent[:-1]) / 100))
    return out


#: The big case's budget: the trees (BYTES_PER_FACE x 1,310,720 = 575 MiB) and level 5 fit.
BIG_BUDGET_MB = 700


@heavy
def case_million_triangles_progress_and_budget(tmp):
    """1,310,720 triangles at level 5: progress reported, budget respected, refusals clear and harmless.

    * 700 MiB budget (trees ~575 MiB): builds; the background-mode progress
      lines rise monotonically from 0% to 100%; at every progress report the
      process holds less than the budget above where it started (at each
      report of the tree and refinement phases: trees, cache, ADF and the mesh
      arrays); the field is right (|d| within a finest cell at
      the vertices, -1 at the centre). The transient peak is measured too: the
      core's per-face temporaries outside the budget (face areas in assemble,
      band points in the error measurement) are bounded at 256 B per triangle.
    * 256 MiB: refused with the triangle count and MiB needed, before any
      distance tree is built; the previous ADF and the mesh settings unchanged.
    * 327,680 triangles, 144.25 MiB (holds the trees, not level 5): builds,
      stops early with a warning and ``budget_limited`` in the stats and panel.
    """
    import bpy
    from bpy_helpers import build, data_counts, draw_panels, expect_error, fresh_scene, snapshot, state_of

    from adf_addon.blender import job, operators, status, store
    from adf_addon.blender.prefs import get_prefs

    fresh_scene()
    get_prefs().error_points = 2000  # the error measurement is not what is tested here (20,000 cost ~7 s)
    t0 = time.perf_counter()
    obj = _add_big_sphere()
    faces = len(obj.data.polygons)
    assert faces == 1_310_720
    bpy.context.view_layer.update()  # Blender's own evaluated copy exists before the build is measured
    print(f"mesh created in {time.perf_counter() - t0:.1f} s")

    held = []  # RSS above the start at each progress report
    sync_progress = operators.sync_progress

    def measuring(context, *args, **kwargs):
        progress, end = sync_progress(context, *args, **kwargs)

        def report(phase, fraction):
            if phase.endswith(("distance tree", "build")):  # what the budget covers; later phases add temporaries
                held.append((phase, _PeakRSS._rss() - rss.base))
            progress(phase, fraction)
        return report, end

    operators.sync_progress = measuring
    try:
        t0 = time.perf_counter()
        with captured_output() as out, _PeakRSS() as rss:
            assert build(max_level=5, max_memory_mb=BIG_BUDGET_MB) == {"FINISHED"}
        seconds = time.perf_counter() - t0
    finally:
        operators.sync_progress = sync_progress
    lines = _progress_lines(out.text, "Big")
    fractions = [f for _, f in lines]
    assert len(lines) >= 8 and fractions == sorted(fractions), lines
    assert fractions[0] <= 0.1 and fractions[-1] == 1.0, lines
    assert {"distance tree", "build", "assemble", "done"} <= {p for p, _ in lines}, lines
    budget = BIG_BUDGET_MB * 2**20
    if rss.base:
        worst = max(held, key=lambda h: h[1])
        assert worst[1] < budget, f"held {worst[1] / 2**20:.0f} MiB at {worst[0]!r}, over {BIG_BUDGET_MB} MiB"
        assert rss.increase < budget + 256 * faces, f"peak RSS grew by {rss.increase / 2**20:.0f} MiB"
    header = store.read_header(obj.data)
    stats = header["stats"]
    assert header["adf"]["info"]["mesh"]["faces"] == faces and not stats["budget_limited"], stats
    assert stats["level_reached"] == 5 and state_of(obj).state == status.OK
    _check_sphere(obj, store.load_adf(obj.data))
    print(f"1.3M triangles, level 5, {BIG_BUDGET_MB} MiB: {seconds:.1f} s, {len(lines)} progress lines, held at most "
          f"{max(h for _, h in held) / 2**20:.0f} MiB, peak +{rss.increase / 2**20:.0f} MiB, "
          f"{stats['leaves']:,} leaves")

    # Refusal: nothing built, nothing changed.
    before, counts = snapshot(obj.data), data_counts()
    trees = []
    original_init = job.ResponsiveDistance.__init__

    def counting_init(self, *args, **kwargs):
        trees.append(1)
        original_init(self, *args, **kwargs)

    job.ResponsiveDistance.__init__ = counting_init
    try:
        t0 = time.perf_counter()
        message = expect_error(lambda: build(max_level=5, max_memory_mb=256), "Big", "1,310,720 triangles",
                               "575 MiB", "256 MiB memory budget")
        refused = time.perf_counter() - t0
    finally:
        job.ResponsiveDistance.__init__ = original_init
    assert trees == [], "the distance trees were built before the refusal"
    assert snapshot(obj.data) == before and data_counts() == counts
    assert obj.data.adf_build.max_memory_mb == BIG_BUDGET_MB and state_of(obj).state == status.OK
    print(f"256 MiB: refused in {refused:.1f} s: {message.strip()}")

    # Trees fit (460 B x 327,680 = 143.75 MiB), level 5 does not: a coarser ADF, flagged.
    small = _add_big_sphere(subdivisions=7)
    assert len(small.data.polygons) == 327_680
    with captured_output() as out:
        assert build(max_level=5, max_memory_mb=144.25) == {"FINISHED"}
    stats = store.read_header(small.data)["stats"]
    assert stats["budget_limited"] and 0 < stats["level_reached"] < 5, stats
    assert "stopped at level" in out.text and "144.25 MiB memory budget" in out.text, out.text[-2000:]
    assert ("label", "Stopped by the memory budget") in draw_panels()
    print(f"327,680 triangles, 144.25 MiB: budget-limited at level {stats['level_reached']}, "
          f"{stats['leaves']:,} leaves")


# ------------------------------------------------------------ stored data (bpy)
def _stored_damage(np):
    """label -> (damage of mesh['adf'] through real ID properties, fragment of the expected message)."""
    import json

    def stored(mesh, key):
        a = mesh["adf"][key]
        return np.frombuffer(a, dtype={"f": np.float32, "d": np.float64, "i": np.int32}[a.typecode]).copy()

    def item(key, value):
        def f(mesh):
            new = value(mesh) if callable(value) else value
            # Deleted first: bpy copies an array assigned onto an existing array property of the
            # same type into the old storage without resizing it (see the store's docstring).
            del mesh["adf"][key]
            mesh["adf"][key] = new
        return f

    def header(fn, group=()):
        def f(mesh):
            target = mesh["adf"]
            for key in group:
                target = target[key]
            h = json.loads(target["header"])
            fn(h)
            target["header"] = json.dumps(h)
        return f

    def meta(name, **kw):
        return header(lambda h: h["arrays"][name].update(kw))

    def pack_item(key, value):
        def f(mesh):
            del mesh["adf"]["pack"][key]
            mesh["adf"]["pack"][key] = value
        return f

    return {
        "sample_value as float64": (item("sample_value", lambda m: stored(m, "sample_value").astype(np.float64)),
                                    "expected float32"),
        "sample_value as int32": (item("sample_value", lambda m: stored(m, "sample_value").astype(np.int32)),
                                  "expected float32"),
        "sample_value as bools": (item("sample_value", [True] * 10), "expected float32"),
        "sample_value as a group": (item("sample_value", {"a": 1}), "not an array"),
        "leaf_level as float32": (item("leaf_level", lambda m: stored(m, "leaf_level").astype(np.float32)),
                                  "expected int32"),
        "domain as int32": (item("domain", np.zeros(4, np.int32)), "expected float64"),
        "domain with 3 values": (item("domain", lambda m: stored(m, "domain")[:3]), "holds 3 values"),
        "domain size 0": (item("domain", np.zeros(4)), "size > 0"),
        "domain NaN": (item("domain", np.array([np.nan, 0.0, 0.0, 1.0])), "finite"),
        "sample_value truncated by 1": (item("sample_value", lambda m: stored(m, "sample_value")[:-1]), "holds"),
        "sample_value extended by 5": (item("sample_value", lambda m: np.concatenate(
            [stored(m, "sample_value"), np.zeros(5, np.float32)])), "holds"),
        "leaf_level bytes truncated": (item("leaf_level", lambda m: stored(m, "leaf_level")[:-1]), "bytes"),
        "header shape larger": (meta("sample_value", shape=[10**6]), "the header says 1000000"),
        "header shape negative": (meta("sample_value", shape=[-1]), "invalid shape"),
        "header shape infinite": (meta("domain", shape=[float("inf")]), "unreadable metadata"),
        "header dtype": (meta("leaf_level", dtype="int8"), "dtype"),
        "header encoding": (meta("leaf_level", encoding="raw"), "cannot be stored raw"),
        "version 0": (header(lambda h: h.update(version=0)), "version 0"),
        "version '1' (string)": (header(lambda h: h.update(version="1")), "version '1'"),
        "version 2": (header(lambda h: h.update(version=2)), "version 2"),
        "core version 2": (header(lambda h: h["adf"].update(version=2)), "version 2"),
        "source hash missing": (header(lambda h: h.pop("source_hash")), "'source_hash'"),
        "stats not an object": (header(lambda h: h.update(stats=[1, 2])), "'stats'"),
        "pack texture truncated": (pack_item("adf_hash", np.zeros(3, np.float32)), "pack/adf_hash"),
        "pack header damaged": (pack_item("header", "{"), "GPU pack is damaged"),
        "pack uniforms damaged": (header(lambda h: h.update(uniforms=[1]), group=("pack",)),
                                  "uniforms are damaged"),
    }


def case_stored_data_damage_real_id_properties(tmp):
    """Damaged ID properties (dtypes, sizes, shapes, versions, pack): a one-line StorageError, then a rebuild.

    Written through real ID properties (what bpy converts them to matters);
    extends case_corrupt_data_is_reported and the plain-dict tests.
    """
    import bpy
    import numpy as np
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, state_of

    from adf_addon.blender import status, store
    from adf_addon.blender.operators import OBJECT_OT_adf_build
    from adf_addon.blender.prefs import get_prefs
    from adf_addon.core.errors import StorageError

    fresh_scene()
    get_prefs().error_points = 500  # fast rebuilds
    obj = add_monkey()
    assert build(max_level=3) == {"FINISHED"}
    assert store.load_pack(obj.data) is not None, "these cases need the stored GPU pack"
    for label, (damage, fragment) in _stored_damage(np).items():
        digest = store.read_header(obj.data)["source_hash"]
        damage(obj.data)
        try:
            store.load_adf(obj.data)
            store.load_pack(obj.data)
        except StorageError as exc:
            message = str(exc)
        else:
            raise AssertionError(f"{label}: damaged data loaded")
        assert fragment in message and "Suzanne" in message and "\n" not in message, (label, message)
        assert state_of(obj).state in (status.CORRUPT, status.OK), label  # OK: damage only in the pack
        assert OBJECT_OT_adf_build._up_to_date(obj.data, digest) is False, label  # so Build repairs it
        draw_panels()
        assert bpy.ops.object.adf_build() == {"FINISHED"}, label  # same settings: a rebuild replaces it
        assert store.read_header(obj.data)["source_hash"] == digest, label
        assert store.load_adf(obj.data).leaf_count > 0 and state_of(obj).state == status.OK, label
        assert store.load_pack(obj.data) is not None, label


@heavy
def case_fuzz_real_id_properties(tmp):
    """1,500+ seeded mutations written to a real mesh["adf"]: only StorageErrors, never a crash.

    The readers (header, ADF, pack, pack info), the panel status, the
    operator's up-to-date check and the panels' draw code run on each.
    Mutations bpy itself refuses to store (ints beyond 32 bits, mixed lists)
    are counted and skipped. A rebuild afterwards replaces the damage.
    """
    import bpy
    import numpy as np
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, state_of
    from test_store_fuzz import base_group, check_readers, mutate

    from adf_addon.blender import status, store
    from adf_addon.blender.operators import OBJECT_OT_adf_build

    fresh_scene()
    obj = add_monkey()
    assert build(max_level=3) == {"FINISHED"}
    adf = store.load_adf(obj.data)
    pack = store.load_pack(obj.data, copy=True)
    groups = [base_group(adf), base_group(adf, {"textures": pack.textures, "uniforms": pack.uniforms,
                                                **pack.extra})]
    rng = np.random.default_rng(20260518)
    outcomes = {"ok": 0, "none": 0, "error": 0, "underflow": 0, "refused by bpy": 0}
    states, drawn = set(), set()
    t0 = time.perf_counter()
    # 1,500 mutations, and on until both stats panel paths were drawn (the groups' arrays, which the seeded
    # mutations pick from, depend on the build: a level-3 Suzanne has sheet leaves, hence a sheet table).
    for i in range(8000):
        if i >= 1500 and drawn == {"Leaves", "Statistics unreadable"}:
            break
        mutated = mutate(groups[i % 2], rng, bpy_safe=True)
        try:
            obj.data["adf"] = mutated
        except (TypeError, ValueError, OverflowError):
            outcomes["refused by bpy"] += 1
            continue
        try:
            outcomes[check_readers(obj.data)] += 1
            states.add(state_of(obj).state)  # never raises
            assert OBJECT_OT_adf_build._up_to_date(obj.data, "s" * 64) in (True, False)
            labels = {c[1].partition(":")[0] for c in draw_panels() if isinstance(c, tuple) and c[0] == "label"}
            drawn.update(labels & {"Leaves", "Statistics unreadable"})
        except Exception as exc:  # noqa: BLE001 - the point of the case
            raise AssertionError(f"mutation {i}: {type(exc).__name__}: {exc}") from exc
    seconds = time.perf_counter() - t0
    assert outcomes["error"] > 500 and outcomes["ok"] > 0, outcomes
    assert status.CORRUPT in states, states
    assert drawn == {"Leaves", "Statistics unreadable"}, drawn  # both stats panel paths were drawn
    print(f"fuzz on real ID properties: {outcomes} in {seconds:.1f} s")
    assert bpy.ops.object.adf_build(max_level=3) == {"FINISHED"}
    assert store.load_adf(obj.data).leaf_count > 0 and state_of(obj).state == status.OK


# ------------------------------------------------------- with and without add-on
def case_blend_without_the_addon(tmp):
    """A .blend saved with the add-on, opened (and saved again) without it, then with it again.

    Without the add-on the ADF is plain custom-property data, unchanged bit
    for bit, and survives a save; with the add-on back it is found again
    (loads, up to date, the per-mesh settings kept).
    """
    import bpy
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, snapshot, state_of

    import adf_addon
    from adf_addon.blender import status, store

    fresh_scene()
    obj = add_monkey()
    assert build(max_level=4) == {"FINISHED"}
    snap = snapshot(obj.data)
    with_addon = tmp / "with_addon.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(with_addon))

    adf_addon.unregister()
    assert not hasattr(bpy.types.Mesh, "adf_build") and "adf_build" not in dir(bpy.ops.object)
    with captured_output() as out:
        bpy.ops.wm.open_mainfile(filepath=str(with_addon))
    assert "Traceback" not in out.text and "ADF:" not in out.text, out.text
    mesh = bpy.data.objects["Suzanne"].data
    # Blender 4.5 keeps bpy.props values (the mesh's adf_build settings) among the ID properties;
    # 5.0 stores them apart, so only the ADF itself is a custom property there.
    from adf_addon.blender.versions import props_are_id_properties

    expected_keys = ["adf", "adf_build"] if props_are_id_properties() else ["adf"]
    assert sorted(mesh.keys()) == expected_keys and snapshot(mesh) == snap, list(mesh.keys())  # bit for bit
    assert store.load_adf(mesh).leaf_count > 0  # readable without the registered add-on
    resaved = tmp / "resaved_without_addon.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(resaved))

    adf_addon.register()  # enabled again in the same session: the open file's ADF is found
    obj = bpy.data.objects["Suzanne"]
    assert state_of(obj).state == status.OK and ("label", "Up to date") in draw_panels()
    for path in (with_addon, resaved):
        bpy.ops.wm.open_mainfile(filepath=str(path))
        obj = bpy.data.objects["Suzanne"]
        assert snapshot(obj.data) == snap, path.name
        assert obj.data.adf_build.use_mesh_settings and obj.data.adf_build.max_level == 4, path.name
        assert state_of(obj).state == status.OK, (path.name, state_of(obj).message)


def case_blend_saved_without_the_addon(tmp):
    """A .blend saved without the add-on, opened with it: no errors, no ADF, the panel says "No ADF"."""
    import bpy
    from bpy_helpers import add_monkey, build, draw_panels, fresh_scene, select_only, state_of

    import adf_addon
    from adf_addon.blender import status, store

    fresh_scene(register=False)
    assert not hasattr(bpy.types.Mesh, "adf_build")
    add_monkey()
    path = tmp / "without_addon.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    adf_addon.register()
    with captured_output() as out:
        bpy.ops.wm.open_mainfile(filepath=str(path))
    assert "Traceback" not in out.text and "ADF:" not in out.text, out.text
    obj = bpy.data.objects["Suzanne"]
    bpy.context.view_layer.objects.active = obj
    assert store.read_header(obj.data) is None and store.load_adf(obj.data) is None
    assert store.load_pack(obj.data) is None and store.pack_info(obj.data) is None
    assert state_of(obj).state == status.NONE
    calls = draw_panels()
    assert ("label", "No ADF") in calls and ("label", "No statistics (no valid ADF)") in calls, calls
    assert not obj.data.adf_build.use_mesh_settings
    select_only(obj)
    assert build(max_level=4) == {"FINISHED"} and state_of(obj).state == status.OK


# ------------------------------------------------------------------- bad input
def _bad_inputs(np):
    """label -> (edit of the (built) monkey's mesh, fragments of the expected error)."""
    def coords(mesh):
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
        return co

    def with_value(value):
        def f(mesh):
            co = coords(mesh)
            co[3 * 7 + 1] = value  # one vertex used by faces
            mesh.vertices.foreach_set("co", co)
            mesh.update()
        return f

    def collinear(mesh):
        co = coords(mesh).reshape(-1, 3)
        co[:, 1:] = 0.0  # every vertex on the x axis: every face has zero area
        mesh.vertices.foreach_set("co", co.ravel())
        mesh.update()

    def loose_only(mesh):
        mesh.clear_geometry()
        mesh.vertices.add(4)
        mesh.vertices.foreach_set("co", np.arange(12, dtype=np.float32))
        mesh.update()

    def empty(mesh):
        mesh.clear_geometry()
        mesh.update()

    return {
        "NaN coordinate (foreach_set)": (with_value(np.nan), ["NaN or infinite"]),
        "inf coordinate (foreach_set)": (with_value(np.inf), ["NaN or infinite"]),
        "zero-area faces only": (collinear, ["zero area"]),
        "loose vertices only": (loose_only, ["no faces"]),
        "empty mesh": (empty, ["no faces"]),
    }


def case_bad_input_through_the_operator(tmp):
    """NaN/inf vertices, zero-area faces only, loose vertices only, an empty mesh.

    Each: an ERROR report naming the object and the problem; the previous
    ADF, the mesh (as the user left it), the scene and the per-mesh settings
    unchanged; the status says stale, not corrupt; a saved .blend still holds
    the previous ADF. With a good object selected too, that one is built and
    the bad one only warned about. A NaN on a vertex no face uses is ignored.
    """
    import bpy
    import numpy as np
    from bpy_helpers import (
        add_mesh_object,
        add_monkey,
        build,
        data_counts,
        draw_panels,
        expect_error,
        fresh_scene,
        select_only,
        snapshot,
        state_of,
    )

    from adf_addon.blender import status, store

    def geometry(mesh):
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
        return co.tobytes(), len(mesh.polygons), len(mesh.edges)

    for label, (damage, fragments) in _bad_inputs(np).items():
        fresh_scene()
        obj = add_monkey()
        assert build(max_level=4) == {"FINISHED"}
        before, settings = snapshot(obj.data), obj.data.adf_build.max_level
        damage(obj.data)
        after_edit, counts = geometry(obj.data), data_counts()
        names = sorted(o.name for o in bpy.data.objects)
        message = expect_error(lambda: build(max_level=3), "Suzanne", *fragments)
        assert "Traceback" not in message, message
        assert snapshot(obj.data) == before, label
        assert geometry(obj.data) == after_edit and data_counts() == counts, label
        assert sorted(o.name for o in bpy.data.objects) == names and obj.data.adf_build.max_level == settings
        st = state_of(obj)
        assert st.state == status.STALE, (label, st)
        assert ("label", st.message) in draw_panels(), label
        assert store.load_adf(obj.data).leaf_count > 0, label
        print(f"{label}: {message.strip()}")

        # With a good mesh selected too: it is built, the bad one warned about (no exception).
        good = add_mesh_object("Good", [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)],
                               [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)])
        select_only(good, obj)
        assert build(max_level=3) == {"FINISHED"} and store.read_header(good.data) is not None, label
        assert snapshot(obj.data) == before, label

        path = tmp / "after_bad_input.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(path))
        bpy.ops.wm.open_mainfile(filepath=str(path))
        assert snapshot(bpy.data.objects["Suzanne"].data) == before, label

    # NaN on a vertex that no face uses: ignored, the build succeeds and the field is finite.
    fresh_scene()
    obj = add_monkey()
    mesh = obj.data
    mesh.vertices.add(1)
    mesh.vertices[-1].co = (math.nan, 0.0, 0.0)
    mesh.update()
    assert build(max_level=4) == {"FINISHED"}
    adf = store.load_adf(mesh)
    assert np.all(np.isfinite(adf.sample_value)) and state_of(obj).state == status.OK
