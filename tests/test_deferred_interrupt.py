"""Ctrl-C during a recording loop takes effect at the loop's step boundary (`wrench_act.interrupt`)."""

import os
import signal
import time

import pytest

from wrench_act.interrupt import DeferredInterrupt


@pytest.fixture(autouse=True)
def python_s_ctrl_c():
    """Python's own SIGINT handler, as in a terminal: CI may run the suite as a background job, SIGINT ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def _ctrl_c() -> None:
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(0.05)  # the handler runs in the main thread at its next bytecode boundary


def test_the_first_ctrl_c_waits_for_the_step_boundary_and_the_second_raises_at_once() -> None:
    with pytest.raises(KeyboardInterrupt):  # the block ends with the request still pending
        with DeferredInterrupt() as interrupt:
            _ctrl_c()
            assert interrupt.requested, "the first Ctrl-C was not seen"
            with pytest.raises(KeyboardInterrupt):
                _ctrl_c()


def test_a_deferred_ctrl_c_raises_where_the_loop_checks_and_the_old_handler_comes_back() -> None:
    before = signal.getsignal(signal.SIGINT)
    steps_after_ctrl_c = 0
    with pytest.raises(KeyboardInterrupt):
        with DeferredInterrupt() as interrupt:
            _ctrl_c()
            steps_after_ctrl_c += 1  # the rest of the step runs to its end
            interrupt.raise_if_requested()
            steps_after_ctrl_c += 1
    assert steps_after_ctrl_c == 1
    assert signal.getsignal(signal.SIGINT) is before


def test_an_ignored_ctrl_c_stays_ignored() -> None:
    """A command started with SIGINT ignored (nohup, a background job) is not made interruptible by the loop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with DeferredInterrupt(signals=(signal.SIGINT,)) as interrupt:
        _ctrl_c()
        assert not interrupt.requested
    assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN


def test_a_ctrl_c_during_the_clean_up_still_ends_as_interrupted() -> None:
    with pytest.raises(KeyboardInterrupt):
        with DeferredInterrupt():
            _ctrl_c()  # after the loop's last check: the clean-up finishes, then the interrupt is raised
