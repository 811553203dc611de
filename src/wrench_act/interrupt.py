"""Ctrl-C (SIGINT) and SIGTERM during a recording loop, taken at the loop's step boundary instead of wherever the
main thread happens to be.

A `KeyboardInterrupt` raised at an arbitrary instruction can land inside LeRobot's `add_frame`, in the middle of
the image writer queue's `Condition.notify`: the notify then wakes no one, and the writer's clean-up waits for a
worker forever (`wrench-act-rollout` hung this way after Ctrl-C on a loaded machine). Under `DeferredInterrupt`
the first signal only sets a flag; the loop raises `KeyboardInterrupt` from `raise_if_requested` at its next step
(one control period later at most), and the usual clean-up runs: force mode stopped, saved episodes finalized.
A second signal raises at once, for a user who wants out whatever state is left.
"""

import signal
import threading
from collections.abc import Iterable
from types import FrameType, TracebackType


class DeferredInterrupt:
    """Context manager: each of `signals` sets `requested` (the first) or raises `KeyboardInterrupt` (the next).
    A signal the process ignores (a shell's background job ignores SIGINT) stays ignored."""

    def __init__(self, signals: Iterable[signal.Signals] = (signal.SIGINT, signal.SIGTERM)) -> None:
        self.signals = tuple(signals)
        self.requested = False
        self._previous: dict[signal.Signals, object] = {}

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def raise_if_requested(self) -> None:
        """At a point where stopping leaves nothing half done: raise `KeyboardInterrupt` if a signal came."""
        if self.requested:
            raise KeyboardInterrupt

    def __enter__(self) -> "DeferredInterrupt":
        if threading.current_thread() is threading.main_thread():  # signal handlers belong to the main thread
            for signum in self.signals:
                if signal.getsignal(signum) != signal.SIG_IGN:
                    self._previous[signum] = signal.signal(signum, self._on_signal)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
        if exc_type is None:
            self.raise_if_requested()  # a signal during the clean-up still ends the command as interrupted
