"""What every worker-thread job of the add-on shares — no bpy.

A build (:class:`.job.BuildJob`), the view planning (:class:`.job.CallJob`)
and an export (:class:`.export_job.ExportJob`) all run pure numpy work either
synchronously (``run``: scripts, background mode) or in a daemon thread
(:meth:`ThreadJob.start`) polled by a modal operator on the main thread. The
handover is the same for all of them, so it lives here once:

* progress: the work reports ``(phase, fraction)`` through :meth:`ThreadJob._progress`,
  which stores them for the operator's timer to read;
* cancel: :meth:`ThreadJob.cancel` sets an event; the next progress report raises the
  subclass's :attr:`ThreadJob.cancelled_error` inside the work, so it stops there;
* failure: an unexpected exception of the worker (a bug) lands in
  :attr:`ThreadJob.exception` for the main thread to report, and
  :meth:`ThreadJob._drop_result` clears whatever partial result a subclass keeps.

A subclass is a dataclass with its own work field(s), a ``run`` and its
:attr:`cancelled_error` and :attr:`thread_name`.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import ClassVar


@dataclass(kw_only=True)
class ThreadJob:
    """Progress, cancel and result/error handover of a job run by ``run`` or in a worker thread."""

    #: Raised inside the work at its next progress report once :meth:`cancel` was called.
    cancelled_error: ClassVar[type[Exception]] = Exception
    #: Name of the worker thread (shows in tracebacks and thread listings).
    thread_name: ClassVar[str] = "adf-job"

    #: An unexpected exception of the worker (a bug), reported by the main thread.
    exception: BaseException | None = None
    cancelled: bool = False
    phase: str = "starting"
    fraction: float = 0.0
    _cancel: threading.Event = field(default_factory=threading.Event, init=False, repr=False, compare=False)
    _thread: threading.Thread | None = field(default=None, init=False, repr=False, compare=False)

    def run(self, progress=None):  # pragma: no cover - every subclass defines it
        raise NotImplementedError

    def _progress(self, phase: str, fraction: float) -> None:
        """Store a progress report, or raise :attr:`cancelled_error` once a cancel was asked for."""
        if self._cancel.is_set():
            raise self.cancelled_error()
        self.phase, self.fraction = phase, float(fraction)

    def _drop_result(self) -> None:
        """Forget a partial result after the worker failed (a subclass with a result overrides it)."""

    # ------------------------------------------------------------- control
    def start(self) -> None:
        """Run :meth:`run` in a daemon worker thread."""
        self._thread = threading.Thread(target=self._worker, name=self.thread_name, daemon=True)
        self._thread.start()

    def _worker(self) -> None:
        try:
            self.run()
        except BaseException as exc:  # noqa: BLE001 - handed to the main thread, which reports it
            self.exception = exc
            self._drop_result()

    def cancel(self) -> None:
        """Ask the work to stop at its next progress report."""
        self._cancel.set()

    @property
    def cancel_requested(self) -> bool:
        return self._cancel.is_set()

    @property
    def done(self) -> bool:
        """Whether the worker has finished (always True for a job that was only ``run``)."""
        return self._thread is None or not self._thread.is_alive()

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the worker; whether it has finished."""
        if self._thread is not None:
            self._thread.join(timeout)
        return self.done
