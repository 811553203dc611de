"""The rollout's inference schedules in simulated time, for `lerobot-eval`: which chunk each control step executes.

`lerobot-eval` calls `policy.select_action` once per 50 Hz env step and the env waits for it, so time here is
counted in control steps, not read from a clock. Two knobs of `WrenchACTConfig` reproduce the rollout's
(`wrench_act.rollout.schedule`) timing on the twin:
- `inference_hz`: the policy is queried at exactly that rate (`is_inference_step`, the rollout's rule) and the steps
  between two queries execute the newest chunk open loop: 50, 30, 15, 5, 1 Hz are 1, 1-2, 3-4, 10, 50 actions per
  inference (the paper's frequency ablation).
- `inference_latency_s`: an inference started at step k delivers its chunk `ceil(latency * fps)` steps later, as
  the asynchronous schedule does on a robot. Until then the steps execute the previous chunk, and every step takes
  the action predicted for *now*: index = step - (the step whose observation the chunk was predicted from). At an
  episode's first step there is no previous chunk: the episode waits for its first one, as a robot holds still
  until its first action arrives.
"""

import math
from collections import deque

from torch import Tensor

from wrench_act.inference_rate import is_inference_step


def latency_steps(latency_s: float, fps: int) -> int:
    """Whole control steps until a chunk inferred at a step can be executed (0: the same step)."""
    return math.ceil(latency_s * fps - 1e-9)


def max_chunk_index(inference_hz: float, fps: int, latency_s: float) -> int:
    """The largest chunk index a step executes: the longest open-loop run plus the latency, in steps."""
    return math.ceil(fps / inference_hz - 1e-9) - 1 + latency_steps(latency_s, fps)


class StepSchedule:
    """Chunks (B, T, D) in, one action (B, D) per control step out."""

    def __init__(self, inference_hz: float, fps: int, latency_s: float) -> None:
        self.inference_hz, self.fps = inference_hz, fps
        self.latency = latency_steps(latency_s, fps)
        self.reset()

    def reset(self) -> None:
        """A new episode: step 0, no chunk."""
        self.step = 0
        self._pending: deque[tuple[int, Tensor]] = deque()  # (step observed, chunk) not yet delivered
        self._current: tuple[int, Tensor] | None = None

    def wants_inference(self) -> bool:
        """Whether this step queries the policy."""
        return is_inference_step(self.step, self.inference_hz, self.fps)

    def action(self, new_chunk: Tensor | None) -> Tensor:
        """This step's action, given the chunk inferred from this step's observation (or None); then next step."""
        if new_chunk is not None:
            self._pending.append((self.step, new_chunk))
        while self._pending and self._pending[0][0] + self.latency <= self.step:
            self._current = self._pending.popleft()
        if self._current is None:
            self._current = self._pending.popleft()  # the episode's first chunk: the step waited for it
        observed_step, chunk = self._current
        index = self.step - observed_step
        if index >= chunk.shape[1]:
            raise RuntimeError(
                f"step {self.step} needs action {index} of a {chunk.shape[1]}-action chunk: "
                "inference_hz and inference_latency_s leave the chunk too short"
            )
        self.step += 1
        return chunk[:, index]
