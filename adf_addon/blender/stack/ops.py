"""The stack's operators: add, remove and move a step; *Apply* bakes the stack into the object's ADF.

Each is one undo step (``UNDO``). *Apply* resolves the steps strictly (:func:`.resolve.resolve`): any step that
cannot be used is an error and nothing changes. It bakes in a worker thread with a progress bar, Esc cancelling
(nothing changes then either), like Build ADF; from a script or in background mode it bakes synchronously. The
baked ADF replaces the object's own on its mesh, marked as baked (:data:`..store.BAKED_KEY` in its settings), and the
steps are removed, as applying a modifier does. A baked ADF no longer matches the mesh: the status says so and
Build ADF refuses to replace it (:func:`..store.holds_bake`) until it is deleted.
"""

from __future__ import annotations

import hashlib
import json
import traceback

import bpy
from bpy.props import EnumProperty

from ...core.errors import ADFError
from ...core.stats import summary
from ...fields import bake
from ..job import CallJob
from ..modal import ModalJobMixin
from ..operators import _in_object_mode, gpu_pack_function, sync_progress, write_result
from ..prefs import get_prefs
from ..store import BAKED_KEY
from .props import OPERATIONS
from .resolve import resolve


def _stack_of(context):
    obj = context.active_object
    return None if obj is None or obj.type != "MESH" else obj.adf_stack


class OBJECT_OT_adf_stack_add(bpy.types.Operator):
    """Add a step to the active object's ADF operation stack"""

    bl_idname = "object.adf_stack_add"
    bl_label = "Add Stack Step"
    bl_options = {"REGISTER", "UNDO"}
    operation: EnumProperty(name="Operation", items=OPERATIONS, default="UNION")

    @classmethod
    def poll(cls, context):
        return _stack_of(context) is not None

    def execute(self, context):
        stack = _stack_of(context)
        step = stack.steps.add()
        step.operation = self.operation
        stack.active = len(stack.steps) - 1
        return {"FINISHED"}


class _ActiveStep:
    """An operator on the active step: available while the active object's stack has one."""

    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        stack = _stack_of(context)
        return stack is not None and 0 <= stack.active < len(stack.steps)


class OBJECT_OT_adf_stack_remove(_ActiveStep, bpy.types.Operator):
    """Remove the active step of the ADF operation stack"""

    bl_idname = "object.adf_stack_remove"
    bl_label = "Remove Stack Step"

    def execute(self, context):
        stack = _stack_of(context)
        stack.steps.remove(stack.active)
        stack.active = min(stack.active, len(stack.steps) - 1)
        return {"FINISHED"}


class OBJECT_OT_adf_stack_move(_ActiveStep, bpy.types.Operator):
    """Move the active step up or down the ADF operation stack (the steps apply from the top)"""

    bl_idname = "object.adf_stack_move"
    bl_label = "Move Stack Step"
    direction: EnumProperty(name="Direction", items=(("UP", "Up", ""), ("DOWN", "Down", "")))

    def execute(self, context):
        stack = _stack_of(context)
        target = stack.active + (-1 if self.direction == "UP" else 1)
        if not 0 <= target < len(stack.steps):
            return {"CANCELLED"}
        stack.steps.move(stack.active, target)
        stack.active = target
        return {"FINISHED"}


class OBJECT_OT_adf_stack_apply(ModalJobMixin, bpy.types.Operator):
    """Bake the active object's ADF operation stack into its ADF (Esc cancels; one undo step)"""

    bl_idname = "object.adf_stack_apply"
    bl_label = "Apply Stack"
    bl_options = {"REGISTER", "UNDO"}

    @classmethod
    def poll(cls, context):
        stack = _stack_of(context)
        if stack is None or not len(stack.steps):
            cls.poll_message_set("The active object has no ADF operation stack")
            return False
        return _in_object_mode(cls, context, "apply the stack")

    def _prepare(self, context):
        obj = context.active_object
        if obj.data.library is not None:
            self.report({"ERROR"}, f"mesh '{obj.data.name}' is linked from a library; its ADF cannot be replaced")
            return None
        if obj.data.users > 1:
            # The ADF lives on the mesh: baking one object's stack would change every linked duplicate (Blender
            # refuses to apply a modifier to multi-user data for the same reason).
            self.report({"ERROR"}, f"Apply Stack: '{obj.name}' shares its mesh with {obj.data.users - 1} other "
                                   "object(s); make it single-user first (Object › Relations › Make Single User)")
            return None
        try:
            resolved = resolve(obj, strict=True)
        except ADFError as exc:
            self.report({"ERROR"}, f"Apply Stack: {exc}")
            return None
        if resolved.stack is None:
            self.report({"ERROR"}, "Apply Stack: no enabled step")
            return None
        base = resolved.stack.operands[0].adf
        field = resolved.stack.field()
        options = {"max_level": base.max_level, "error": (base.info or {}).get("threshold"), "kind": base.kind}
        self._target = (obj.name, obj.data.name, field.description(), options)
        return field, options

    def _work(self, field, options):
        return lambda progress: bake(field, progress=progress, **options)

    def execute(self, context):
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        progress, end = sync_progress(context)
        try:
            adf = self._work(*prepared)(progress)
        except ADFError as exc:
            self.report({"ERROR"}, f"Apply Stack: {exc}")
            return {"CANCELLED"}
        finally:
            end()
        return self._write(context, adf)

    def invoke(self, context, event):
        if bpy.app.background or context.window is None:
            return self.execute(context)
        prepared = self._prepare(context)
        if prepared is None:
            return {"CANCELLED"}
        self._job = CallJob(fn=self._work(*prepared))
        self._job.start()
        self._begin_modal(context)
        self._status(context, "Baking the ADF stack… (Esc to cancel)")
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        return self._poll_job(context, event, self._job, "Cancelling the stack's bake…",
                              lambda job: f"ADF stack bake {job.phase}: {job.fraction:.0%} (Esc to cancel)",
                              lambda job: self._baked(context, job))

    def _baked(self, context, job) -> set:
        self._end_modal(context)
        if job.exception is not None:
            if isinstance(job.exception, ADFError):
                self.report({"ERROR"}, f"Apply Stack: {job.exception}")
            else:
                traceback.print_exception(job.exception)
                self.report({"ERROR"}, f"Apply Stack failed: {job.exception!r} (details in the console)")
            return {"CANCELLED"}
        if job.cancel_requested or job.cancelled or job.result is None:
            self.report({"INFO"}, "Apply Stack cancelled; nothing changed")
            return {"CANCELLED"}
        return self._write(context, job.result)

    def cancel(self, context):
        self._stop_job(getattr(self, "_job", None))
        self._end_modal(context)

    def _write(self, context, adf) -> set:
        obj_name, mesh_name, description, options = self._target
        obj, mesh = bpy.data.objects.get(obj_name), bpy.data.meshes.get(mesh_name)
        if obj is None or mesh is None:
            self.report({"WARNING"}, f"'{obj_name}' disappeared during the bake; result discarded")
            return {"CANCELLED"}
        prefs = get_prefs(context)
        record = {BAKED_KEY: description, **{k: v for k, v in options.items() if v is not None}}
        digest = hashlib.sha256(json.dumps(record, sort_keys=True, default=str).encode()).hexdigest()
        pack_fn = gpu_pack_function(prefs)
        pack = pack_fn(adf) if pack_fn is not None else None
        write_result(mesh, adf, summary(adf), pack, geometry_hash=f"baked:{digest}", settings=record,
                     source_hash=f"baked:{digest}", prefs=prefs)
        obj.adf_stack.steps.clear()
        obj.adf_stack.active = 0
        error = (adf.info or {}).get("error_vs_field") or {}
        measured = f", max error against the stack's field {error['max']:.3g}" if error.get("max") else ""
        self.report({"INFO"}, f"Baked the stack of '{obj_name}': {adf.leaf_count:,} leaves{measured}")
        return {"FINISHED"}
