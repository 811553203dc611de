"""Worker processes for the commands that generate several datasets side by side, stopped cleanly by Ctrl-C.

A terminal's Ctrl-C reaches every process of the group at once. The workers ignore it; the parent, on its
`KeyboardInterrupt`, cancels what has not started and sends each worker one SIGTERM, which a worker busy with a
task turns into a `KeyboardInterrupt` inside it (a generator defers it to its next step, `wrench_act.interrupt`):
the task's own clean-up runs (a generator finalises the episodes it saved). The parent re-raises once every worker
has exited.
"""

import multiprocessing
import signal
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any

_busy = False  # in a worker: a task is running


def _stop_task(signum: int, frame: object) -> None:
    if _busy:
        signal.signal(signal.SIGTERM, signal.SIG_IGN)  # once: the clean-up must not be interrupted in turn
        raise KeyboardInterrupt


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _stop_task)


def _run_task(fn: Callable[..., Any], *args: Any) -> Any:
    """In a worker: `fn(*args)` as a task that the parent's SIGTERM stops."""
    global _busy
    _busy = True
    try:
        return fn(*args)
    finally:
        _busy = False


@contextmanager
def worker_pool(max_workers: int) -> Iterator[Callable[..., Future]]:
    """Spawned workers (each builds its own MuJoCo model and renderer context); yields `submit(fn, *args)`, which
    runs `fn(*args)` in a worker as a stoppable task and returns its future."""
    pool = ProcessPoolExecutor(
        max_workers=max_workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker
    )

    def submit(fn: Callable[..., Any], *args: Any) -> Future:
        return pool.submit(_run_task, fn, *args)

    try:
        yield submit
    except KeyboardInterrupt:
        for child in multiprocessing.active_children():
            child.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
