"""Turn a target error into concrete build settings, with the trade-off report's model.

``BuildParams(target_error=E)`` asks for "the cheapest ADF of my kind whose
error near the surface is at most E". :func:`plan` answers it before the
build with :func:`.tradeoff_model.suggest` — the model whose predictions
``docs/benchmarks/tradeoff.md`` checks against measured builds — and returns
ordinary parameters (``max_level`` and ``error`` threshold) plus what the
model predicted, so the CLI's ``--json``, the saved ADF and the Blender panel
can show prediction and measurement side by side.

* The kind stays the user's: boundary and surface ADFs are both modelled,
  and the plan names the other kind when it would meet the target with less
  memory (the report found boundary ADFs cheaper at equal band error;
  surface ADFs are the ones that bound the error away from the surface).
* ``max_level``, when given, is a ceiling: the model never goes deeper, and
  says ``meets_target: False`` if the ceiling is too shallow.
* Global ADFs are not modelled (their error is bounded everywhere by the
  threshold itself): the threshold is the target over the factor by which the
  measured maximum exceeds a binding threshold (``KAPPA``) and the margin the
  model uses, and refinement stops where every cell meets it.
"""

from __future__ import annotations

from dataclasses import replace

from ..core.distance import SignedDistance
from ..core.mesh import Mesh
from ..core.params import BuildParams
from ..core.tolerance import tol
from . import tradeoff_model as tm


def plan(mesh: Mesh, params: BuildParams, distance: SignedDistance | None = None,
         probe_result: tm.Probe | None = None) -> tuple[BuildParams, dict | None]:
    """Concrete parameters for ``params``; ``(params, None)`` when it has no ``target_error``.

    ``probe_result``: a previous :func:`.tradeoff_model.probe` of ``mesh`` (with
    the surface probe), so callers planning one mesh many times (the view
    planner's budget loop) probe it once.

    Returns:
        ``(resolved, info)``: ``resolved`` has ``target_error=None`` and an
        explicit ``max_level`` and ``error``; ``info`` (JSON-able) records the
        target, the model used, the chosen settings, the predicted band max
        error and bytes, ``meets_target``, the probe seconds and, for
        modelled kinds, every kind's alternative and ``cheaper_kind``.
    """
    target = params.target_error
    if target is None:
        return params, None
    ceiling = params.max_level if params.max_level is not None else tol.max_level_ceiling
    if params.kind not in tm.KINDS:
        threshold = tm.threshold_for(target)
        resolved = replace(params, target_error=None, error=threshold, max_level=ceiling)
        return resolved, {
            "target_error": float(target),
            "measured_as": "box max error (global ADFs bound the error everywhere)",
            "model": "threshold",
            "kind": params.kind,
            "max_level": ceiling,
            "error": float(threshold),
            "meets_target": None,
        }
    s = tm.suggest(mesh, target, params.max_memory_mb, kinds=tm.KINDS, distance=distance, max_level=ceiling,
                   probe_result=probe_result)
    options = {o["kind"]: o for o in s["alternatives"]}
    mine = options[params.kind]
    others = [o for o in s["alternatives"] if o["kind"] != params.kind and o["meets_target"]]
    cheaper = min(others, key=lambda o: o["predicted_bytes"], default=None)
    resolved = replace(params, target_error=None, error=mine["error"], max_level=mine["max_level"])
    return resolved, {
        "target_error": float(target),
        "measured_as": "band max error (within two finest cells of the surface)",
        "model": "tradeoff_model",
        **{k: v for k, v in mine.items() if k != "probe_seconds"},
        "probe_seconds": float(s["probe_seconds"]),
        "cheaper_kind": (
            cheaper["kind"] if cheaper is not None and cheaper["predicted_bytes"] < mine["predicted_bytes"] else None
        ),
        "alternatives": s["alternatives"],
    }
