"""How the drivers' 500 Hz host loops wait for their next cycle: absolute deadlines on the monotonic clock."""

import time


class CycleClock:
    """Deadlines at whole periods (s, monotonic clock) from the first cycle. A plain sleep overshoots by a fraction
    of a millisecond, so sleeping "one period after this cycle started" runs the loop slower than its rate; waiting
    for the absolute deadline keeps the rate. A loop more than one period late starts its next cycle at once and
    drops the deadlines it missed: each cycle reads the newest state, so cycles run back to back add nothing."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._deadline_s = time.monotonic()

    def wait(self) -> None:
        """Sleep until the next cycle's deadline."""
        self._deadline_s += self.period_s
        now_s = time.monotonic()
        if now_s < self._deadline_s:
            time.sleep(self._deadline_s - now_s)
        elif now_s - self._deadline_s > self.period_s:
            self._deadline_s = now_s
