"""When a policy is queried, and which of its predicted actions a 50 Hz control step executes.

A policy predicts a chunk: actions for the times `t_obs, t_obs + dt, ...` of the observation it saw (dt = one
control period, 20 ms). The schedules:
- `sync`: the control step waits for the inference. With `inference_hz` = the control rate (50) it is one action
  per inference (the paper's default); below it, the steps between two inferences execute the chunk open loop,
  which is "k actions per inference" with k = 50 / inference_hz (the paper's frequency ablation: 50, 30, 15, 5 and
  1 Hz are 1, 1-2, 3-4, 10 and 50 actions per inference; a rate that does not divide 50 alternates, e.g. 30 Hz
  runs 2, 2, 1, 2, 2, 1, ... steps per inference, exactly 30 inferences per 50 steps).
- `ensemble`: ACT's temporal ensembling (LeRobot's `ACTTemporalEnsembler`): an inference every step, the executed
  action a weighted mean of every chunk's prediction for this step.
- `async`: a worker thread infers from the newest observation while the control loop runs on; each step executes,
  from the freshest chunk, the action predicted for *now* (index round((now - t_obs) / dt)), not the one for when
  the observation was taken. The control loop never waits for an inference.

An action whose age (now - t_obs) exceeds `max_action_age_s`, or a chunk that no longer reaches now, is stale:
the step gets no action, and the caller releases the arm to zero wrench plus damping (the safety layer's
watchdog path). Times are seconds on the caller's clock (wall clock on a robot, simulated time in the env).
"""

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from wrench_act.inference_rate import is_inference_step

logger = logging.getLogger(__name__)

ScheduleMode = Literal["sync", "ensemble", "async"]
# The paper's inference-frequency ablation (Hz).
PAPER_INFERENCE_HZ = (50.0, 30.0, 15.0, 5.0, 1.0)


@dataclass
class InferenceSchedule:
    """How a policy is queried during a rollout; rates in Hz, times in s."""

    mode: ScheduleMode = "async"
    # Policy queries per second (<= control_hz). sync: the steps between queries run the chunk open loop.
    # async: the worker starts at most this many inferences per second.
    inference_hz: float = 50.0
    control_hz: float = 50.0
    # An executed action may be at most this old (since the observation it was predicted from); older is stale.
    # At least one inference period: open-loop steps are old by design (1 s at 1 Hz).
    max_action_age_s: float = 1.0
    # ACT's temporal ensembling weight exp(-coeff * i), i = 0 the oldest prediction (ACT's paper: 0.01).
    ensemble_coeff: float = 0.01

    def __post_init__(self) -> None:
        if self.mode not in ("sync", "ensemble", "async"):
            raise ValueError(f"--inference.mode {self.mode!r} is unknown; choose sync, ensemble or async")
        if not 0.0 < self.inference_hz <= self.control_hz:
            raise ValueError(
                f"--inference.inference_hz {self.inference_hz} must lie in (0, {self.control_hz}] "
                "(0 < rate <= --inference.control_hz)"
            )
        if self.max_action_age_s < 1.0 / self.inference_hz:
            raise ValueError(
                f"--inference.max_action_age_s ({self.max_action_age_s} s) is shorter than one inference period "
                f"({1.0 / self.inference_hz:.3f} s): every open-loop step would be stale"
            )
        if self.mode == "ensemble" and self.inference_hz != self.control_hz:
            raise ValueError(
                "--inference.mode=ensemble infers every control step: leave --inference.inference_hz at control_hz"
            )

    @property
    def period_s(self) -> float:
        return 1.0 / self.control_hz


@dataclass
class Chunk:
    """One inference: actions (T, D) for the times observed_at_s + k * dt."""

    actions: np.ndarray
    observed_at_s: float
    ready_at_s: float


@dataclass
class StepAction:
    """What a control step executes. `action` None: stale, hold zero wrench. `age_s`: now - the observation time."""

    action: np.ndarray | None
    age_s: float
    inferred: bool  # a new inference result was used for the first time at this step


# A policy as the schedules see it: observation -> chunk (T, D) of unnormalized actions.
ChunkPredictor = Callable[[Any], np.ndarray]


class SyncSchedule:
    """The control step waits for the inference; `inference_hz` below the control rate runs the chunk open loop."""

    def __init__(self, predict: ChunkPredictor, schedule: InferenceSchedule, clock: Callable[[], float]) -> None:
        self.predict, self.schedule, self.clock = predict, schedule, clock
        self._chunk: Chunk | None = None
        self._chunk_step = 0

    def reset(self) -> None:
        self._chunk = None

    def step(self, step: int, now_s: float, observation: Any) -> StepAction:
        inferred = is_inference_step(step, self.schedule.inference_hz, self.schedule.control_hz)
        if inferred or self._chunk is None:
            actions = np.asarray(self.predict(observation))
            self._chunk, self._chunk_step, inferred = Chunk(actions, now_s, self.clock()), step, True
        index = step - self._chunk_step
        age_s = self.clock() - self._chunk.observed_at_s
        if index >= len(self._chunk.actions) or age_s > self.schedule.max_action_age_s:
            return StepAction(None, age_s, inferred)
        return StepAction(self._chunk.actions[index], age_s, inferred)

    def close(self) -> None:
        """Nothing runs in the background."""


class EnsembleSchedule:
    """ACT's temporal ensembling, with LeRobot's own ensembler, on every step's fresh chunk. Ensembling is a
    weighted mean, so it commutes with the per-axis unnormalization the chunks have already been through."""

    def __init__(
        self, predict: ChunkPredictor, schedule: InferenceSchedule, clock: Callable[[], float], chunk_size: int
    ) -> None:
        from lerobot.policies.act.modeling_act import ACTTemporalEnsembler

        self.predict, self.schedule, self.clock = predict, schedule, clock
        self._ensembler = ACTTemporalEnsembler(schedule.ensemble_coeff, chunk_size)

    def reset(self) -> None:
        self._ensembler.reset()

    def step(self, step: int, now_s: float, observation: Any) -> StepAction:
        import torch

        actions = np.asarray(self.predict(observation), dtype=np.float32)
        action = self._ensembler.update(torch.from_numpy(actions)[None])[0].numpy()
        age_s = self.clock() - now_s
        return StepAction(action if age_s <= self.schedule.max_action_age_s else None, age_s, True)

    def close(self) -> None:
        """Nothing runs in the background."""


class AsyncSchedule:
    """A worker thread infers from the newest observation; each control step takes the freshest chunk's action
    for now. The step itself only copies a reference and indexes an array: it never waits for the policy."""

    def __init__(self, predict: ChunkPredictor, schedule: InferenceSchedule, clock: Callable[[], float]) -> None:
        self.predict, self.schedule, self.clock = predict, schedule, clock
        self._lock = threading.Condition()
        self._observation: tuple[Any, float] | None = None  # the newest (observation, time), not yet inferred
        self._chunk: Chunk | None = None
        self._used: Chunk | None = None  # the chunk the previous step executed from
        self._running = True
        self._error: BaseException | None = None
        self.inferences = 0
        self._thread = threading.Thread(target=self._work, name="policy inference", daemon=True)
        self._thread.start()

    def reset(self) -> None:
        """A new episode: no chunk of the previous one may be executed."""
        with self._lock:
            self._observation, self._chunk, self._used = None, None, None

    def _work(self) -> None:
        min_gap_s = 1.0 / self.schedule.inference_hz
        last_start_s = -math.inf
        while True:
            with self._lock:
                while self._running and self._observation is None:
                    self._lock.wait(timeout=0.1)
                if not self._running:
                    return
                observation, observed_at_s = self._observation
                self._observation = None
            wait_s = last_start_s + min_gap_s - self.clock()
            if wait_s > 0.0:
                time.sleep(wait_s)
                with self._lock:  # a newer observation came while waiting for the rate limit: use it
                    if self._observation is not None:
                        observation, observed_at_s = self._observation
                        self._observation = None
            last_start_s = self.clock()
            try:
                actions = np.asarray(self.predict(observation))
            except BaseException as exc:  # noqa: BLE001 - raised again from the control loop's next step
                with self._lock:
                    self._error = exc
                return
            with self._lock:
                if self._running:
                    self._chunk = Chunk(actions, observed_at_s, self.clock())
                    self.inferences += 1

    def step(self, step: int, now_s: float, observation: Any) -> StepAction:
        with self._lock:
            if self._error is not None:
                raise self._error
            self._observation = (observation, now_s)
            self._lock.notify()
            chunk = self._chunk
        if chunk is None:
            return StepAction(None, math.inf, False)
        inferred, self._used = chunk is not self._used, chunk
        age_s = now_s - chunk.observed_at_s
        index = round(age_s / self.schedule.period_s)
        if index >= len(chunk.actions) or age_s > self.schedule.max_action_age_s:
            return StepAction(None, age_s, inferred)
        return StepAction(chunk.actions[index], age_s, inferred)

    def close(self) -> None:
        with self._lock:
            self._running = False
            self._lock.notify()
        self._thread.join(timeout=5.0)


def make_schedule(
    predict: ChunkPredictor, schedule: InferenceSchedule, clock: Callable[[], float], chunk_size: int
) -> SyncSchedule | EnsembleSchedule | AsyncSchedule:
    if schedule.mode == "sync":
        return SyncSchedule(predict, schedule, clock)
    if schedule.mode == "ensemble":
        return EnsembleSchedule(predict, schedule, clock, chunk_size)
    return AsyncSchedule(predict, schedule, clock)
