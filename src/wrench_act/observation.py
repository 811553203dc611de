"""One mapping from an arm state to the 19 state values, shared by the robot, the env and the generator."""

import numpy as np

from wrench_act.arm.interface import ArmState
from wrench_act.features import STATE_NAMES


def _state_values(state: ArmState) -> np.ndarray:
    """(19,) float64 in `STATE_NAMES` order: TCP pose (m, rad), twist (m/s, rad/s), F/T wrench (N, Nm), gripper."""
    return np.concatenate([state.tcp_pose, state.tcp_twist, state.tcp_wrench, [state.gripper_pos]])


def state_vector(state: ArmState) -> np.ndarray:
    """The (19,) float32 state, as the env's `agent_pos`."""
    return _state_values(state).astype(np.float32)


def state_dict(state: ArmState) -> dict[str, float]:
    """The same 19 values keyed by feature name, as `Robot.get_observation` returns them."""
    return {name: float(v) for name, v in zip(STATE_NAMES, _state_values(state), strict=True)}
