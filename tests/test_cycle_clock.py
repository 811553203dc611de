"""The drivers' sleep-paced 500 Hz loops: absolute deadlines keep the rate, a stall is not paid back in a burst.
On a simulated clock whose every sleep wakes up 0.3 ms late, as a loaded host's does."""

import pytest

from wrench_act.drivers.ur import pacing

PERIOD_S = 0.002
OVERSHOOT_S = 0.0003


class LateWakingClock:
    """Stands in for the `time` module: monotonic seconds, and a sleep that overshoots by `OVERSHOOT_S`."""

    def __init__(self) -> None:
        self.now_s = 100.0

    def monotonic(self) -> float:
        return self.now_s

    def sleep(self, seconds: float) -> None:
        self.now_s += seconds + OVERSHOOT_S

    def work(self, seconds: float) -> None:
        self.now_s += seconds


@pytest.fixture
def clock(monkeypatch) -> LateWakingClock:
    fake = LateWakingClock()
    monkeypatch.setattr(pacing, "time", fake)
    return fake


def test_a_sleep_paced_loop_keeps_its_rate_although_every_sleep_overshoots(clock) -> None:
    """500 cycles of 0.5 ms work take 1 s: a loop that slept one period from each cycle's start would take
    1.15 s, losing one cycle in seven."""
    cycles = pacing.CycleClock(PERIOD_S)
    start_s = clock.monotonic()
    for _ in range(500):
        clock.work(0.0005)
        cycles.wait()
    assert clock.monotonic() - start_s == pytest.approx(500 * PERIOD_S, abs=2 * OVERSHOOT_S)


def test_a_stalled_loop_resumes_at_its_rate_instead_of_running_the_missed_cycles_back_to_back(clock) -> None:
    cycles = pacing.CycleClock(PERIOD_S)
    cycles.wait()
    clock.work(20 * PERIOD_S)  # a stall of 20 periods
    cycles.wait()  # late: the next cycle starts at once
    resumed_s = clock.monotonic()
    for _ in range(5):
        clock.work(0.0005)
        cycles.wait()
    assert clock.monotonic() - resumed_s == pytest.approx(5 * PERIOD_S, abs=2 * OVERSHOOT_S)
