"""Which control steps query the policy at a given inference rate: the one rule that the robot rollout
(`rollout.schedule`) and the policy's own schedule under lerobot-eval (`policies.wrench_act.step_schedule`) share."""

import math


def is_inference_step(step: int, inference_hz: float, control_hz: float) -> bool:
    """Whether control step `step` (0, 1, ...) queries the policy: exactly `inference_hz` queries per second,
    spread as evenly as whole steps allow (step 0 always queries)."""
    ratio = inference_hz / control_hz
    return step == 0 or math.floor(step * ratio + 1e-9) > math.floor((step - 1) * ratio + 1e-9)
