"""Modal-operator scaffolding around a worker-thread job (:class:`.thread_job.ThreadJob`).

Build ADF, Build ADFs for View (its planning and its build) and the two
export operators run their work in a thread and poll it from a modal
operator: a progress bar and a 0.1 s timer while it runs, the status bar
text, Esc to cancel, view navigation passed through, and on the last timer
event the operator's own finishing. :class:`ModalJobMixin` is that loop once.
"""

#: Events passed on to Blender while a modal job runs: view navigation only, so
#: the scene cannot change under the job.
NAVIGATION_EVENTS = {
    "MOUSEMOVE", "INBETWEEN_MOUSEMOVE", "MIDDLEMOUSE", "WHEELUPMOUSE", "WHEELDOWNMOUSE",
    "TRACKPADPAN", "TRACKPADZOOM", "MOUSEROTATE", "MOUSESMARTZOOM", "NDOF_MOTION",
}


class ModalJobMixin:
    """Timer, progress bar, status text, Esc and finishing of an operator that polls a worker-thread job."""

    def _begin_modal(self, context):
        """Progress bar, timer and modal handler, once per run (a planning phase may have started them)."""
        if getattr(self, "_timer", None) is not None:
            return
        wm = context.window_manager
        wm.progress_begin(0.0, 1.0)
        self._timer = wm.event_timer_add(0.1, window=context.window)
        wm.modal_handler_add(self)

    def _end_modal(self, context):
        """Remove the timer and the progress bar (if this run started them) and clear the status text."""
        wm = context.window_manager
        timer = getattr(self, "_timer", None)
        if timer is not None:
            wm.event_timer_remove(timer)
            self._timer = None
            wm.progress_end()
        self._status(context, None)

    @staticmethod
    def _status(context, text):
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(text)

    def _poll_job(self, context, event, job, cancelling: str, running, finished) -> set:
        """One modal event while ``job`` runs.

        Esc asks the job to stop and shows ``cancelling``; each timer event
        moves the progress bar, shows ``running(job)`` (until a cancel was
        asked for) and, once the worker has ended, returns ``finished(job)``.
        Navigation events pass through; everything else is held back.
        """
        if event.type == "ESC" and event.value == "PRESS" and not job.cancel_requested:
            job.cancel()
            self._status(context, cancelling)
        if event.type == "TIMER":
            context.window_manager.progress_update(job.fraction)
            if not job.cancel_requested:
                self._status(context, running(job))
            if job.done:
                return finished(job)
        if event.type in NAVIGATION_EVENTS:
            return {"PASS_THROUGH"}
        return {"RUNNING_MODAL"}

    @staticmethod
    def _stop_job(job) -> None:
        """Blender aborts the operator (file load, window closed): stop the worker and wait for it."""
        if job is not None:
            job.cancel()
            job.join(timeout=10.0)
