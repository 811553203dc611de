"""One mapping from an arm state to the 19 state values, shared by the robot, the env and the generator."""

import numpy as np

from wrench_act.arm.interface import ArmState
from wrench_act.features import STATE_NAMES


def state_vector(state: ArmState) -> np.ndarray:
    """The (19,) float32 state in `STATE_NAMES` order: TCP pose, TCP twist, F/T wrench, gripper."""
    return np.concatenate([state.tcp_pose, state.tcp_twist, state.tcp_wrench, [state.gripper_pos]]).astype(np.float32)


def state_dict(state: ArmState) -> dict[str, float]:
    """The same 19 values keyed by feature name, as `Robot.get_observation` returns them."""
    values = np.concatenate([state.tcp_pose, state.tcp_twist, state.tcp_wrench, [state.gripper_pos]])
    return {name: float(v) for name, v in zip(STATE_NAMES, values, strict=True)}
