"""Ctrl-C during a rollout, taken at the control loop's step boundary instead of wherever the main thread is.

A `KeyboardInterrupt` raised at an arbitrary instruction can land inside LeRobot's `add_frame`, in the middle of
the image writer queue's `Condition.notify`: the notify then wakes no one, and the writer's clean-up waits for a
worker forever (a rollout hung this way after Ctrl-C on a loaded machine). Under `DeferredInterrupt` the first
SIGINT only sets a flag; the loop raises `KeyboardInterrupt` from `raise_if_requested` at its next step, at
most one control period later, and the usual clean-up runs (force mode stopped, saved episodes finalized). A
second SIGINT raises at once, for a user who wants out whatever state is left.
"""

import signal
import threading
from types import FrameType, TracebackType


class DeferredInterrupt:
    """Context manager: SIGINT sets `requested` (the first) or raises `KeyboardInterrupt` (the second)."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: signal.Handlers | None = None
        self._installed = False

    def _on_sigint(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def raise_if_requested(self) -> None:
        """At a point where stopping leaves nothing half done: raise `KeyboardInterrupt` if Ctrl-C came."""
        if self.requested:
            raise KeyboardInterrupt

    def __enter__(self) -> "DeferredInterrupt":
        # Signal handlers belong to the main thread; elsewhere (a test's thread) SIGINT keeps its behaviour.
        # A command started with SIGINT ignored (a shell's background job) keeps ignoring it.
        if threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) != signal.SIG_IGN:
            self._previous = signal.signal(signal.SIGINT, self._on_sigint)
            self._installed = True
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False
        if exc_type is None:
            self.raise_if_requested()  # Ctrl-C during the clean-up still ends the command as interrupted
