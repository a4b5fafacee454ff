"""One export (ADF → mesh, ADF → .vdb) as a job in the caller's thread or a worker thread — no bpy.

Like :mod:`.job` for builds: the operator reads the stored ADF on the main
thread, the job runs pure numpy/OpenVDB work (which touches no bpy data), and
the operator creates the Blender data-blocks on the main thread at the end.
Esc sets an event that the export's progress callback checks; the
:class:`ExportCancelled` it raises ends the job with no result, so nothing is
created (an OpenVDB call already running finishes first: they are not
interruptible, which bounds the delay to one phase).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass, field

from ..core.errors import ADFError


class ExportCancelled(Exception):
    """Raised inside an export when the user pressed Esc."""


@dataclass
class ExportJob:
    """``work(progress)`` run by :meth:`run` (synchronously) or :meth:`start` (worker thread).

    Attributes after it ends: ``result`` (what ``work`` returned), ``error`` (an
    :class:`ADFError` message), ``exception`` (anything else: a bug),
    ``cancelled``.
    """

    work: Callable
    result: object = None
    error: str | None = None
    exception: BaseException | None = None
    cancelled: bool = False
    phase: str = "starting"
    fraction: float = 0.0
    _cancel: threading.Event = field(default_factory=threading.Event, repr=False)
    _thread: threading.Thread | None = field(default=None, repr=False)

    def _progress(self, phase: str, fraction: float) -> None:
        if self._cancel.is_set():
            raise ExportCancelled()
        self.phase, self.fraction = phase, float(fraction)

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

    def start(self) -> None:
        self._thread = threading.Thread(target=self._worker, name="adf-export", daemon=True)
        self._thread.start()

    def _worker(self) -> None:
        try:
            self.run()
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread, which reports it
            self.exception, self.result = exc, None

    def cancel(self) -> None:
        self._cancel.set()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel.is_set()

    @property
    def done(self) -> bool:
        return self._thread is None or not self._thread.is_alive()

    def join(self, timeout: float | None = None) -> bool:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.done
