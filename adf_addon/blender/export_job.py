"""One export (ADF → mesh, ADF → .vdb) as a job in the caller's thread or a worker thread — no bpy.

Like :mod:`.job` for builds (the thread, progress and cancel handover is
:class:`.thread_job.ThreadJob`'s): the operator reads the stored ADF on the main
thread, the job runs pure numpy/OpenVDB work (which touches no bpy data), and
the operator creates the Blender data-blocks on the main thread at the end.
Esc sets an event that the export's progress callback checks; the
:class:`ExportCancelled` it raises ends the job with no result, so nothing is
created (an OpenVDB call already running finishes first: they are not
interruptible, which bounds the delay to one phase).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..core.errors import ADFError
from .thread_job import ThreadJob


class ExportCancelled(Exception):
    """Raised inside an export when the user pressed Esc."""


@dataclass
class ExportJob(ThreadJob):
    """``work(progress)`` run by :meth:`run` (synchronously) or :meth:`start` (worker thread).

    Attributes after it ends: ``result`` (what ``work`` returned), ``error`` (an
    :class:`ADFError` message), ``exception`` (anything else: a bug),
    ``cancelled``.
    """

    cancelled_error = ExportCancelled
    thread_name = "adf-export"

    work: Callable
    result: object = None
    error: str | None = None

    def run(self, progress: Callable[[str, float], None] | None = None):
        """Run ``work`` here; returns its result (None after an error or a cancel)."""
        def report(phase, fraction):
            self._progress(phase, fraction)
            if progress is not None:
                progress(phase, fraction)

        try:
            self.result = self.work(report)
        except ExportCancelled:
            self.cancelled, self.result = True, None
        except ADFError as exc:
            self.error, self.result = str(exc), None
        return self.result

    def _drop_result(self) -> None:
        self.result = None
