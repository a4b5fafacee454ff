"""Plan the ADFs a camera needs: a pixel error on screen turned into each mesh's target error.

"Model only what a scene requires." Objects come in as ``(mesh, world
matrix)`` pairs (:class:`SceneObject`), the view as a :class:`ViewCamera`
(view and projection matrices plus the image size); :func:`plan_view` says,
per object, whether the camera sees it and why not, and per ADF (objects
sharing a ``key`` — linked duplicates, collection instances — share one) the
explicit build settings. No bpy, no GL: the Blender operator
(``blender/view_ops.py``) and ``benchmarks/scene`` both call it.

* **Pixels per unit.** A surface displaced by ``e`` world units at a point
  ``p`` moves on screen by at most ``e * f * r / z**2`` pixels for a
  perspective camera (``z`` the depth along the view axis, ``r`` the distance
  to the eye, ``f`` the larger focal length in pixels: ``r / z**2`` is the
  largest singular value of the projection's Jacobian, so off-axis points
  count their obliquity), and ``e * f`` for an orthographic one (constant:
  orthographic cameras are planned like perspective ones, with a
  distance-independent scale). Each object's *demand* is the largest such
  scale over its visible surface samples: for an object on the view axis
  that is its nearest visible point.
* **Local units.** The ADF lives in the object's local space; a local error
  ``e`` becomes at most ``sigma_max * e`` in the world, ``sigma_max`` the
  largest singular value of the world matrix's linear part (non-uniform and
  sheared scales included). So the target error, in local units, is
  ``pixel_error / (demand * sigma_max)``, and an ADF shared by several
  placements gets the most demanding one's.
* **Settings.** Each target goes through :func:`.target.plan` — the trade-off
  model's suggestion (:mod:`.tradeoff_model`), with one probe per distinct
  mesh reused for every re-plan — so a view plan predicts exactly what a
  ``target_error`` build of that mesh would.
* **Budget.** When the predicted GPU bytes of all ADFs exceed the budget, the
  ADFs are coarsened one level at a time (a lower max-level ceiling for the
  same target), in rounds over all of them, the least screen area first, until
  the plan fits or every ADF is at ``min_level``; levels the fit turns out not
  to need are then given back, largest on screen first, never leaving a smaller
  ADF relaxed less than a larger one. Each relaxed ADF
  keeps the pixel error it ends with (``predicted_pixel_error``).
* **Varying** (``vary=True``): each ADF also gets a level ceiling that varies across its cube
  (:mod:`.view_ceiling`): fine near the camera, coarse far away and outside the frustum, each region at
  the level its own demand needs, with the max level above as the deepest. Predicted bytes stay the
  one-level plan's (an upper bound: the model predicts uniform ADFs).
* **Skipped** (no settings, their stored ADFs untouched): objects wholly
  behind the camera, beyond its clip range or outside its field of view (the
  bounding box first, then surface samples), objects whose world matrix is
  singular (a zero scale: nothing to see), and objects the camera is inside
  (|winding number| of the eye > ``INSIDE_WINDING``: the tracer steps from
  outside the surface, and the whole view would be that object's inside).
  Occlusion is not considered: a hidden object in the frustum is planned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.ceiling import LevelCeiling
from ..core.errors import ParameterError
from ..core.mesh import Mesh
from ..core.params import DEFAULT_MAX_MEMORY_MB, BuildParams
from ..core.tolerance import tol
from . import tradeoff_model as tm
from .target import plan
from .view_camera import ViewCamera, look_at
from .view_ceiling import view_ceiling, view_thresholds

#: Surface points sampled per object (area-weighted, besides its vertices and the point nearest the eye).
SAMPLE_POINTS = 2048
#: At most this many of a mesh's vertices are tested (a random subset of larger meshes): the exact
#: nearest point and the area samples cover what a subset could miss.
MAX_VERTEX_SAMPLES = 50_000
#: |winding number| of the eye above which the camera is inside an object. Higher than the core's
#: 0.5: a camera just above a large open sheet (a ground plane) sees a winding number close to 0.5.
INSIDE_WINDING = 0.75
#: A world matrix whose smallest singular value is below this fraction of its largest is singular.
SINGULAR_SCALE = 1e-9
#: The coarsest level the budget relaxation goes down to.
MIN_LEVEL = 2
MIB = 1024 * 1024

SKIP_BEHIND = "behind the camera"
SKIP_NEAR = "closer than the camera's clip start"
SKIP_FAR = "beyond the camera's clip end"
SKIP_OUTSIDE = "outside the camera's field of view"
SKIP_ZERO_SCALE = "zero scale (its world matrix is singular): nothing to see"
SKIP_INSIDE = "the camera is inside it"
SKIP_NO_FACES = "no faces"


# ----------------------------------------------------------------- objects
@dataclass
class SceneObject:
    """One placement of a mesh in the scene.

    Attributes:
        name: for messages and the plan's rows.
        mesh: the mesh in its local coordinates (the space its ADF is built in).
        world: (4, 4) float64 local -> world matrix.
        key: what the ADF belongs to (Blender: the mesh data-block); placements with equal keys
            share one ADF and must have equal meshes. Default: ``name``.
    """

    name: str
    mesh: Mesh
    world: np.ndarray
    key: str | None = None

    def __post_init__(self):
        w = np.asarray(self.world, dtype=np.float64)
        if w.shape != (4, 4):
            raise ParameterError(f"'{self.name}': world matrix must be 4x4, got shape {w.shape}")
        self.world = w
        if self.key is None:
            self.key = self.name


@dataclass
class Placement:
    """How the camera sees one :class:`SceneObject`.

    Attributes:
        visible: whether it needs an ADF for this view; ``reason`` says why not.
        px_per_world: the largest pixels per world unit over its visible surface samples (its demand).
        stretch: world units per local unit at most (largest singular value of the world matrix).
        px_per_local: ``px_per_world * stretch``: pixels per local unit of its ADF's error.
        distance: world distance from the eye to its nearest visible sample.
        screen_area: pixels of the image its visible samples' bounding rectangle covers.
    """

    name: str
    key: str
    visible: bool
    reason: str | None = None
    px_per_world: float = 0.0
    stretch: float = 0.0
    px_per_local: float = 0.0
    distance: float | None = None
    screen_area: float = 0.0


def surface_samples(mesh: Mesh, n: int = SAMPLE_POINTS, seed: int = 0) -> np.ndarray:
    """(V' + n, 3) float64: the vertices used by faces (at most ``MAX_VERTEX_SAMPLES`` of them, drawn at
    random beyond that) and ``n`` area-weighted random points on the triangles."""
    rng = np.random.default_rng(seed)
    used = mesh.vertices[np.unique(mesh.faces)]
    if len(used) > MAX_VERTEX_SAMPLES:
        used = used[np.sort(rng.choice(len(used), MAX_VERTEX_SAMPLES, replace=False))]
    area = mesh.face_areas
    if n <= 0 or not area.sum() > 0:
        return used
    tri = mesh.faces[rng.choice(len(mesh.faces), size=n, p=area / area.sum())]
    a, b, c = (mesh.vertices[tri[:, k]] for k in range(3))
    r1, r2 = rng.random(n), rng.random(n)
    s = np.sqrt(r1)
    pts = (1 - s)[:, None] * a + (s * (1 - r2))[:, None] * b + (s * r2)[:, None] * c
    return np.vstack([used, pts])


def _to_world(world: np.ndarray, points: np.ndarray) -> np.ndarray:
    return points @ world[:3, :3].T + world[:3, 3]


def _box_reason(camera: ViewCamera, mesh: Mesh, world: np.ndarray) -> str | None:
    """Why the object's bounding box is wholly out of view, or None when it may be seen."""
    lo, hi = mesh.bounds
    corners = np.array([[(hi if i & 1 << k else lo)[k] for k in range(3)] for i in range(8)])
    w_corners = _to_world(world, corners)
    z = -camera.eye_space(w_corners)[:, 2]
    if camera.is_perspective and np.all(z <= 0):
        return SKIP_BEHIND
    c = camera.clip(w_corners)
    if np.any(c[:, 3] <= 0):
        return None  # straddles the eye plane: the planes below are not valid for every corner
    w = c[:, 3]
    if np.all(c[:, 2] < -w):
        return SKIP_BEHIND if np.all(z <= 0) else SKIP_NEAR
    if np.all(c[:, 2] > w):
        return SKIP_FAR
    for axis in (0, 1):
        if np.all(c[:, axis] < -w) or np.all(c[:, axis] > w):
            return SKIP_OUTSIDE
    return None


class MeshQueries:
    """What the camera tests ask of one mesh, kept across its placements (instances) and re-plans.

    Attributes:
        samples: (M, 3) float64 local surface samples (:func:`surface_samples`, vertices capped at
            ``MAX_VERTEX_SAMPLES``).
    """

    def __init__(self, mesh: Mesh, samples: int = SAMPLE_POINTS, seed: int = 0):
        self.mesh = mesh
        self.samples = surface_samples(mesh, samples, seed)
        self._faces = np.ascontiguousarray(mesh.faces, dtype=np.int64)
        self._vertices = np.ascontiguousarray(mesh.vertices, dtype=np.float64)
        self._tree = None

    def winding_number(self, local_point: np.ndarray) -> float:
        """Exact generalized winding number of one local point (libigl; O(F), one point)."""
        from ..core.libigl import igl_module

        igl = igl_module()  # no scipy in the extension (see core/libigl.py)

        return float(igl.winding_number(self._vertices, self._faces, np.ascontiguousarray(local_point[None]))[0])

    def nearest_local(self, local_point: np.ndarray) -> np.ndarray:
        """(3,) the surface point nearest ``local_point`` in the local metric (a cached libigl AABB tree)."""
        from ..core.libigl import igl_module

        igl = igl_module()  # no scipy in the extension (see core/libigl.py)

        if self._tree is None:
            self._tree = igl.AABB()
            self._tree.init(self._vertices, self._faces)
        _, _, c = self._tree.squared_distance(self._vertices, self._faces, np.ascontiguousarray(local_point[None]))
        return c.reshape(3)

    def nearest_world(self, eye: np.ndarray, world: np.ndarray, similarity: bool) -> np.ndarray:
        """(3,) the placed mesh's surface point nearest the world point ``eye`` (world metric, exact).

        A similarity (rotation, uniform scale, translation) keeps nearest points, so the cached local
        tree answers; any other matrix changes the metric, and a tree over the placed vertices does.
        """
        if similarity:
            return _to_world(world, self.nearest_local(_to_local(world, eye))[None])[0]
        from ..core.libigl import igl_module

        igl = igl_module()  # no scipy in the extension (see core/libigl.py)

        v = np.ascontiguousarray(_to_world(world, self._vertices))
        _, _, c = igl.point_mesh_squared_distance(np.ascontiguousarray(eye[None]), v, self._faces)
        return c.reshape(3)


def _to_local(world: np.ndarray, point: np.ndarray) -> np.ndarray:
    return np.linalg.solve(world[:3, :3], np.asarray(point, dtype=np.float64) - world[:3, 3])


def see(obj: SceneObject, camera: ViewCamera, samples: int = SAMPLE_POINTS, seed: int = 0,
        queries: MeshQueries | None = None) -> Placement:
    """How ``camera`` sees ``obj`` (see the module docstring for the rules).

    ``queries``: the :class:`MeshQueries` of ``obj.mesh`` when several placements share it.
    """
    out = Placement(obj.name, obj.key, visible=False)
    if len(obj.mesh.faces) == 0:
        out.reason = SKIP_NO_FACES
        return out
    a = obj.world[:3, :3]
    sv = np.linalg.svd(a, compute_uv=False) if np.all(np.isfinite(obj.world)) else np.array([0.0])
    if not (sv.max() > 0 and sv.min() > SINGULAR_SCALE * sv.max()):
        out.reason = SKIP_ZERO_SCALE
        return out
    out.stretch = float(sv.max())
    reason = _box_reason(camera, obj.mesh, obj.world)
    if reason is not None:
        out.reason = reason
        return out
    queries = queries or MeshQueries(obj.mesh, samples, seed)
    eye = camera.position
    # |w| is invariant under the placement (an affine map negates it when it mirrors).
    if camera.is_perspective and abs(queries.winding_number(_to_local(obj.world, eye))) > INSIDE_WINDING:
        out.reason = SKIP_INSIDE
        return out
    pts = _to_world(obj.world, queries.samples)
    if camera.is_perspective:
        similarity = bool(sv.max() - sv.min() <= 1e-9 * sv.max())
        pts = np.vstack([pts, queries.nearest_world(eye, obj.world, similarity)[None]])
    pts = pts[camera.in_view(pts)]
    if len(pts) == 0:
        out.reason = f"{SKIP_OUTSIDE} (no surface sample in view)"
        return out
    out.visible = True
    out.px_per_world = float(camera.pixels_per_unit(pts).max())
    out.px_per_local = out.px_per_world * out.stretch
    out.distance = float(np.linalg.norm(pts - eye, axis=1).min()) if camera.is_perspective else None
    px = np.clip(camera.pixels(pts), 0.0, [camera.width, camera.height])
    out.screen_area = float(np.prod(px.max(axis=0) - px.min(axis=0)))
    return out


# -------------------------------------------------------------------- plan
@dataclass
class PlannedADF:
    """The ADF one key gets: explicit settings from the trade-off model and what they predict.

    ``pixel_error`` is the one asked for; ``predicted_pixel_error`` the one the
    plan ends with (above ``pixel_error`` when relaxed or out of reach).
    """

    key: str
    names: list
    mesh: Mesh
    px_per_local: float
    screen_area: float
    pixel_error: float
    target_error: float
    params: BuildParams
    info: dict
    relaxed: bool = False
    #: With ``plan_view(vary=True)``: the level ceiling across the ADF's cube (its deepest level is
    #: ``params.max_level``) and its facts; None: ``max_level`` everywhere.
    ceiling: LevelCeiling | None = None
    ceiling_facts: dict | None = None
    #: ``(world (4, 4), stretch)`` of each placement sharing it (what its ceiling is computed from).
    placements: list = field(default_factory=list)
    #: With a ceiling: thresholds in ``(low, high]`` serve this view as well as ``params.error`` does.
    threshold_range: tuple | None = None

    def accepts_threshold(self, threshold: float) -> bool:
        """Would an ADF built with ``threshold`` (and this plan's ceiling) serve this view? Refining keeps it then."""
        if self.threshold_range is None:
            return float(threshold) == float(self.params.error)
        low, high = self.threshold_range
        return low < float(threshold) <= high

    @property
    def level(self) -> int:
        return int(self.params.max_level)

    @property
    def threshold(self) -> float:
        return float(self.params.error)

    @property
    def predicted_gpu_bytes(self) -> int:
        return int(self.info["predicted_gpu_bytes"])

    @property
    def predicted_error(self) -> float:
        """Predicted band max error, local units."""
        return float(self.info["predicted_error"])

    @property
    def predicted_pixel_error(self) -> float:
        return self.predicted_error * self.px_per_local

    def pixel_error_of(self, local_error: float) -> float:
        """Pixels on screen of a near-surface error measured in local units (e.g. the stored band max)."""
        return float(local_error) * self.px_per_local


@dataclass
class ViewPlan:
    """The result of :func:`plan_view`."""

    pixel_error: float
    gpu_budget_bytes: int | None
    placements: list
    adfs: dict = field(default_factory=dict)
    unconstrained_gpu_bytes: int = 0
    probe_seconds: float = 0.0

    @property
    def skipped(self) -> list:
        return [p for p in self.placements if not p.visible]

    @property
    def predicted_gpu_bytes(self) -> int:
        return sum(a.predicted_gpu_bytes for a in self.adfs.values())

    @property
    def fits(self) -> bool:
        return self.gpu_budget_bytes is None or self.predicted_gpu_bytes <= self.gpu_budget_bytes

    @property
    def relaxed(self) -> list:
        return [a for a in self.adfs.values() if a.relaxed]

    def rows(self) -> list:
        """One JSON-able dict per placement: what the panel and the report show."""
        out = []
        for p in self.placements:
            row = {"name": p.name, "key": p.key, "built": p.visible, "skipped": None if p.visible else p.reason,
                   "distance": p.distance, "px_per_local": p.px_per_local, "screen_area": p.screen_area}
            a = self.adfs.get(p.key) if p.visible else None
            if a is not None:
                row.update(
                    shared_with=[n for n in a.names if n != p.name], level=a.level, threshold=a.threshold,
                    target_error=a.target_error, pixel_error=a.pixel_error,
                    predicted_pixel_error=a.predicted_pixel_error,
                    predicted_gpu_bytes=a.predicted_gpu_bytes, relaxed=a.relaxed,
                    meets_target=bool(a.info.get("meets_target")),
                    ceiling=a.ceiling_facts,
                )
            out.append(row)
        return out

    def summary(self) -> dict:
        return {
            "pixel_error": self.pixel_error,
            "gpu_budget_bytes": self.gpu_budget_bytes,
            "predicted_gpu_bytes": self.predicted_gpu_bytes,
            "unconstrained_gpu_bytes": self.unconstrained_gpu_bytes,
            "fits": self.fits,
            "relaxed": {a.key: a.predicted_pixel_error for a in self.relaxed},
            "probe_seconds": self.probe_seconds,
            "rows": self.rows(),
        }


def _check_positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ParameterError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def plan_view(objects, camera: ViewCamera, pixel_error: float = 1.0, *, kind: str = "boundary",
              max_level: int | None = None, gpu_budget_mb: float | None = None,
              max_memory_mb: float = DEFAULT_MAX_MEMORY_MB, min_level: int = MIN_LEVEL,
              samples: int = SAMPLE_POINTS, probes: dict | None = None, seed: int = 0,
              progress=None, vary: bool = False) -> ViewPlan:
    """Per-object build settings for what ``camera`` sees (see the module docstring).

    Args:
        objects: :class:`SceneObject` placements.
        camera: the view.
        pixel_error: the near-surface error wanted on screen, in pixels (> 0).
        kind: ``boundary`` or ``surface`` (the kinds the trade-off model predicts).
        max_level: the deepest level any ADF may get (default ``tol.max_level_ceiling``).
        gpu_budget_mb: scene GPU budget (predicted pack bytes of all ADFs), None for no limit.
        max_memory_mb: each build's memory budget (as ``BuildParams.max_memory_mb``).
        min_level: the coarsest level the budget relaxes an ADF to.
        samples: random surface points per object besides its vertices.
        probes: a cache ``{mesh.content_hash: tradeoff_model.Probe}`` read and filled here,
            so re-planning (a moved camera) probes nothing again.
        progress: ``progress(phase, fraction)`` before each object and each probe; it may raise to
            cancel (the exception propagates, nothing is returned).
        vary: give each ADF a level ceiling that varies across its cube (:mod:`.view_ceiling`).

    Raises:
        ParameterError: a non-positive pixel error or budget, an unmodelled kind, a bad level.
    """
    pixel_error = _check_positive("pixel error", pixel_error)
    if gpu_budget_mb is not None:
        gpu_budget_mb = _check_positive("GPU budget (MiB)", gpu_budget_mb)
    if kind not in tm.KINDS:
        raise ParameterError(f"view planning predicts {' and '.join(tm.KINDS)} ADFs (the trade-off model's "
                             f"kinds), got {kind!r}")
    ceiling = tol.max_level_ceiling if max_level is None else int(max_level)
    if not 0 <= min_level <= ceiling <= tol.max_level_ceiling:
        raise ParameterError(f"levels must satisfy 0 <= min level <= max level <= {tol.max_level_ceiling}, "
                             f"got {min_level}, {max_level}")
    probes = {} if probes is None else probes
    objects = list(objects)
    placements, queries = [], {}
    for i, o in enumerate(objects):
        if progress is not None:
            progress(f"view: {o.name}", 0.2 * i / max(len(objects), 1))
        q = queries.get(id(o.mesh))
        if q is None:
            q = queries[id(o.mesh)] = MeshQueries(o.mesh, samples, seed)
        placements.append(see(o, camera, samples, seed, queries=q))
    result = ViewPlan(pixel_error, None if gpu_budget_mb is None else int(gpu_budget_mb * MIB), placements)

    groups: dict = {}
    for obj, p in zip(objects, placements, strict=True):
        if p.visible:
            groups.setdefault(p.key, []).append((obj, p))
    for i, (key, members) in enumerate(groups.items()):
        if progress is not None:
            progress(f"plan: {key}", 0.2 + 0.8 * i / len(groups))
        mesh = members[0][0].mesh
        demand = max(p.px_per_local for _, p in members)
        digest = mesh.content_hash
        if digest not in probes:
            probes[digest] = tm.probe(mesh)  # with the surface probe, as plan() itself probes: serves both kinds
            result.probe_seconds += probes[digest].seconds
        target = pixel_error / demand
        params, info = _plan_one(mesh, kind, target, ceiling, max_memory_mb, probes[digest])
        result.adfs[key] = PlannedADF(
            key=key, names=[o.name for o, _ in members], mesh=mesh, px_per_local=demand,
            screen_area=sum(p.screen_area for _, p in members), pixel_error=pixel_error,
            target_error=target, params=params, info=info,
        )
        if vary:
            _vary(result.adfs[key], [(o.world, p.stretch) for o, p in members], camera, probes[digest], min_level)
    result.unconstrained_gpu_bytes = result.predicted_gpu_bytes
    if result.gpu_budget_bytes is not None:
        _fit_budget(result, kind, max_memory_mb, min_level, probes, camera if vary else None)
    return result


def _vary(a: PlannedADF, placements, camera: ViewCamera, probe, min_level: int) -> None:
    """Give ``a`` the level ceiling its view needs up to its planned level, and that level's view threshold; a
    ceiling that is the max level everywhere (a small object: every region needs the same) is no ceiling."""
    a.placements = placements  # for a budget re-plan
    ceiling, facts = view_ceiling(a.mesh, placements, camera, a.pixel_error, probe, a.level, min_level,
                                  a.params.padding, a.px_per_local)
    if facts["min_level"] == facts["max_level"]:
        a.ceiling = a.ceiling_facts = a.threshold_range = None
        return
    a.ceiling, a.ceiling_facts = ceiling, facts
    threshold, low, high = view_thresholds(probe, a.level, float(a.params.error))
    a.params = replace(a.params, error=threshold)
    a.threshold_range = (low, high)


def _plan_one(mesh, kind, target, ceiling, max_memory_mb, probe_result):
    params = BuildParams(kind=kind, max_level=ceiling, target_error=target, max_memory_mb=max_memory_mb)
    return plan(mesh, params, probe_result=probe_result)


def _fit_budget(result: ViewPlan, kind: str, max_memory_mb: float, min_level: int, probes: dict,
                camera: ViewCamera | None = None) -> None:
    """Coarsen ADFs a level at a time until the plan fits: in rounds over the ADFs, least screen area first.

    Rounds rather than one object at a time: relaxing one far object to
    ``min_level`` saves little, so each round takes one level from every
    ADF that still has one, smallest on screen first, and stops as soon as
    the plan fits. Then levels the fit did not need are given back, largest
    on screen first (a small object relaxed early may have saved almost
    nothing), but never past the drop of a larger ADF that stays relaxed: every
    ADF left relaxed would break the budget one level finer, or would then be
    relaxed less than a larger one on screen.
    """
    order = sorted(result.adfs.values(), key=lambda a: (a.screen_area, a.key))
    wanted = {a.key: (a.params, a.info) for a in order}

    def replan(a, level):
        if level >= wanted[a.key][0].max_level:
            a.params, a.info = wanted[a.key]
            a.relaxed = False
        else:
            a.params, a.info = _plan_one(a.mesh, kind, a.target_error, level, max_memory_mb,
                                         probes[a.mesh.content_hash])
            a.relaxed = True
        if camera is not None:  # a varying plan: its ceiling follows the level
            _vary(a, a.placements, camera, probes[a.mesh.content_hash], min_level)

    while not result.fits:
        movable = [a for a in order if a.level > min_level]
        if not movable:
            return
        for a in movable:
            replan(a, a.level - 1)
            if result.fits:
                break
    def drop(a):
        return wanted[a.key][0].max_level - a.level

    # Largest on screen first, and never to a smaller drop than a larger one
    # kept: the least screen area stays relaxed at least as much as any other.
    floor = 0
    for a in reversed(order):
        while a.relaxed and drop(a) > floor:
            before = (a.params, a.info, a.ceiling, a.ceiling_facts, a.threshold_range)
            replan(a, a.level + 1)
            if not result.fits:
                a.params, a.info, a.ceiling, a.ceiling_facts, a.threshold_range = before
                a.relaxed = True
                break
        floor = max(floor, drop(a))


__all__ = ["ViewCamera", "look_at", "SceneObject", "Placement", "PlannedADF", "ViewPlan", "MeshQueries", "see",
           "plan_view", "surface_samples"]
