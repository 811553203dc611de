"""The 50 Hz rollout loop: observe, take the scheduled action, command the robot, record the frame.

The loop runs on the wall clock in 20 ms control periods, for `duration_s` (as lerobot-record's episodes). Each
period's step has a deadline, the end of its period. A step whose command goes out after it misses its deadline;
a step that overran by whole periods skips them (each counted as missed, no frame recorded for them), so the loop
never runs behind the clock. Missed deadlines where the loop went to sleep on time and the OS woke it more than
half a period late are also counted apart, as the machine's stalls (a shared VM has them; a lab PC with a
real-time kernel does not; `docs/performance.md`). A step without a fresh enough action (see
`schedule.py`) releases the robot to zero wrench plus damping: it never executes a stale action, and the step is
counted and logged.
"""

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wrench_act.interrupt import DeferredInterrupt

logger = logging.getLogger(__name__)

# Observations before an episode's clock starts: at least the first, at most the second number, one a period apart,
# until one takes less than a period (the cameras' first frames are slow: a GL context, a RealSense starting).
WARMUP_PERIODS = (2, 25)
MISSED_PERIODS_REPORTED = 20  # the summary lists the first this many missed periods (where in the episode)


@dataclass
class EpisodeTiming:
    """What one rollout episode's control loop did; times in s."""

    steps: int = 0  # periods served (a frame each)
    deadline_misses: int = 0  # periods whose command went out late or not at all (machine stalls included)
    machine_stalls: int = 0  # of those, steps that slept on time and were woken more than half a period late
    stale_steps: int = 0  # steps released to zero wrench plus damping: no fresh enough action
    waiting_steps: int = 0  # steps before the episode's first inference result
    inferences: int = 0  # steps that executed from a new inference result
    action_ages_s: list[float] = field(default_factory=list)  # executed actions: now - their observation time
    missed_periods: list[int] = field(default_factory=list)  # which periods missed their deadline
    duration_s: float = 0.0

    def summary(self) -> dict[str, float]:
        ages = np.asarray(self.action_ages_s, dtype=float)
        return {
            "steps": self.steps,
            "deadline_misses": self.deadline_misses,
            "machine_stalls": self.machine_stalls,
            "stale_steps": self.stale_steps,
            "waiting_steps": self.waiting_steps,
            "reinference_hz": self.inferences / self.duration_s if self.duration_s > 0 else 0.0,
            "action_age_p50_ms": float(np.percentile(ages, 50) * 1e3) if ages.size else math.nan,
            "action_age_p99_ms": float(np.percentile(ages, 99) * 1e3) if ages.size else math.nan,
            "first_missed_periods": self.missed_periods[:MISSED_PERIODS_REPORTED],
        }


def run_episode(
    robot,
    schedule,
    features: dict[str, dict],
    control_hz: float,
    duration_s: float,
    on_frame=None,
    events: dict[str, bool] | None = None,
    interrupt: DeferredInterrupt | None = None,
) -> EpisodeTiming:
    """Run one episode of `duration_s` on `robot` with `schedule`; `on_frame(frame)` gets each recorded frame
    (observation and the action actually commanded, in LeRobot's dataset layout). A Ctrl-C deferred by
    `interrupt` raises `KeyboardInterrupt` at the next period's start."""
    from lerobot.utils.feature_utils import build_dataset_frame

    period_s = 1.0 / control_hz
    action_names = list(robot.action_features)
    timing = EpisodeTiming()
    periods = math.ceil(duration_s * control_hz - 1e-9)
    # Observations before time zero, a period apart, until observing fits in a period: cameras deliver their
    # first frames (a twin camera thread creates its OpenGL context, a RealSense starts streaming) outside the
    # episode's deadlines.
    fewest, most = WARMUP_PERIODS
    for k in range(most):
        if interrupt is not None:
            interrupt.raise_if_requested()
        observe_start_s = time.monotonic()
        robot.get_observation()
        if k + 1 >= fewest and time.monotonic() - observe_start_s < period_s:
            break
        time.sleep(period_s)
    start_s = time.monotonic()
    period = 0
    while period < periods:
        if interrupt is not None:
            interrupt.raise_if_requested()
        if events is not None and (events.get("exit_early") or events.get("stop_recording")):
            break
        due_s = start_s + period * period_s
        remaining_s = due_s - time.monotonic()
        if remaining_s > 0.0:
            time.sleep(remaining_s)
        woke_s = time.monotonic()
        observation = robot.get_observation()
        frame = build_dataset_frame(features, observation, prefix="observation")
        result = schedule.step(period, woke_s, frame)
        if result.action is None:
            robot.release()
            sent = _held_action(robot, observation, action_names)
            if math.isfinite(result.age_s):
                timing.stale_steps += 1
                logger.warning(
                    "period %d: no action fresher than the age limit (%.0f ms); zero wrench", period, result.age_s * 1e3
                )
            else:
                timing.waiting_steps += 1
        else:
            sent = robot.send_action(dict(zip(action_names, map(float, result.action), strict=True)))
            timing.action_ages_s.append(result.age_s)
            timing.inferences += int(result.inferred)
        sent_s = time.monotonic()
        timing.steps += 1
        if on_frame is not None:
            on_frame({**frame, **build_dataset_frame(features, sent, prefix="action")})
        if sent_s > due_s + period_s:
            timing.deadline_misses += 1
            timing.missed_periods.append(period)
            timing.machine_stalls += int(remaining_s > 0.0 and woke_s > due_s + period_s / 2)
        # The next period not yet over; the ones in between are missed.
        following = max(period + 1, int((time.monotonic() - start_s) / period_s))
        timing.deadline_misses += min(following, periods) - period - 1
        timing.missed_periods.extend(range(period + 1, min(following, periods)))
        period = following
    timing.duration_s = time.monotonic() - start_s
    return timing


def _held_action(robot, observation: dict[str, Any], action_names: list[str]) -> dict[str, float]:
    """What a released step commands, in the action space's terms: zero wrench, or (pose actions) the measured
    pose the damped arm comes to rest near; the gripper keeps its position."""
    action = {name: 0.0 for name in action_names}
    if robot.config.action_space == "pose":
        action.update({name: float(observation[name]) for name in action_names if name in observation})
    gripper = action_names[-1]
    action[gripper] = float(observation.get(gripper, 0.0))
    return action
