"""Can a robot's own control clock pace LeRobot 0.6.1's record loop? A model of the loop, run in simulated time.

`lerobot_record.record_loop` measures each step from its own start (`start_loop_t`, just before
`robot.get_observation()`) and then `precise_sleep`s what is left of the period: `time.sleep` until 5 ms before
the end when more than 10 ms are left, then a spin. The model runs that loop on a simulated clock whose
`time.sleep` wakes up late by a uniform 0..`late` (a loaded machine), with steps of uniform 4-12 ms, and counts
the periods lost over `--steps` steps, for three pacings:

- `lerobot`: the loop alone (what LeRobot does today): the periods its late wake-ups and long steps cost;
- `observation_on_robot_clock`: `get_observation` waits for the next tick of a clock started at connect
  (absolute deadlines), losing the ticks a call comes after;
- `send_on_robot_clock`: `send_action` waits for the next tick instead, after the step's observation and action.

Run: `.venv/bin/python benchmarks/record_pacing_model.py --json results/record_pacing_model/lerobot_0_6_1.json`
(seconds).
"""

import argparse
import math
import random
from pathlib import Path

PERIOD_S = 0.02
SPIN_THRESHOLD_S, SLEEP_MARGIN_S, SPIN_OVERSHOOT_S = 0.010, 0.005, 1e-5
PACINGS = ("lerobot", "observation_on_robot_clock", "send_on_robot_clock")


class SimulatedClock:
    def __init__(self, late_s: float, seed: int) -> None:
        self.t, self._late_s, self._rng = 0.0, late_s, random.Random(seed)

    def sleep(self, duration_s: float) -> None:
        self.t += duration_s + self._rng.uniform(0.0, self._late_s)

    def precise_sleep(self, duration_s: float) -> None:
        """LeRobot's `precise_sleep` on Linux."""
        if duration_s <= 0:
            return
        end = self.t + duration_s
        if duration_s > SPIN_THRESHOLD_S:
            self.sleep(duration_s - SLEEP_MARGIN_S)
        self.t = max(self.t, end + SPIN_OVERSHOOT_S)

    def work(self, low_s: float, high_s: float) -> None:
        self.t += self._rng.uniform(low_s, high_s)


class RobotTicks:
    """Ticks every period from t = 0; `wait` goes to the tick after the last one, or the next still to come."""

    def __init__(self, clock: SimulatedClock) -> None:
        self.clock, self.tick, self.lost = clock, -1, 0

    def wait(self) -> None:
        due = self.tick + 1
        if self.clock.t > due * PERIOD_S:
            upcoming = math.floor(self.clock.t / PERIOD_S) + 1
            self.lost += upcoming - due if self.tick >= 0 else 0
            due = upcoming
        self.tick = due
        if due * PERIOD_S > self.clock.t:
            self.clock.sleep(due * PERIOD_S - self.clock.t)


def lost_periods(pacing: str, late_s: float, steps: int, seed: int) -> int:
    """Periods lost over `steps` record-loop steps (a step takes 4-12 ms: 3-9 before the action is sent)."""
    clock = SimulatedClock(late_s, seed)
    ticks = RobotTicks(clock)
    for _ in range(steps):
        start = clock.t
        if pacing == "observation_on_robot_clock":
            ticks.wait()
        clock.work(0.003, 0.009)  # observation, action
        if pacing == "send_on_robot_clock":
            ticks.wait()
        clock.work(0.001, 0.003)  # add_frame, display
        clock.precise_sleep(PERIOD_S - (clock.t - start))
    if pacing == "lerobot":
        return round(clock.t / PERIOD_S) - steps
    return ticks.lost


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=30_000, help="record-loop steps (30,000: 10 minutes at 50 Hz)")
    p.add_argument("--late-ms", type=float, nargs="+", default=[0.5, 3.0, 8.0], help="largest late wake-up (ms)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", type=Path, default=None)
    args = p.parse_args()
    rows = []
    for late_ms in args.late_ms:
        row = {"late_wake_up_up_to_ms": late_ms}
        for pacing in PACINGS:
            row[pacing] = lost_periods(pacing, late_ms / 1000.0, args.steps, args.seed)
        rows.append(row)
        print(f"late wake-ups up to {late_ms:4.1f} ms: " + ", ".join(f"{k} {row[k]}" for k in PACINGS))
    if args.json is not None:
        from wrench_act.provenance import write_result

        write_result(args.json, {"model": "lerobot 0.6.1 record_loop", "steps": args.steps, "lost_periods": rows})


if __name__ == "__main__":
    main()
