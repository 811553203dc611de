"""What a scripted operator sees and does: it feels the follower through the leader and pushes the handle."""

import abc
from dataclasses import dataclass

import numpy as np

from wrench_act.spatial import rotation_error, rotvec_to_matrix


@dataclass
class OperatorInput:
    """One observation of the operator (base frame, m, rad, N)."""

    time_s: float  # time since the episode started
    tcp_pose: np.ndarray  # (6,) follower TCP pose, mirrored on the leader
    tcp_twist: np.ndarray  # (6,)
    tcp_wrench: np.ndarray  # (6,) measured at the follower, felt through the mirrored motion
    gripper_pos: float  # the follower's finger closure as the person sees it, 0 open .. 1 closed
    goal: dict[str, np.ndarray]  # what the person sees in the scene; "tool_rotation" (3, 3) aligns tool and part


class ScriptedOperator(abc.ABC):
    """A person at the leader's handle: returns the wrench they apply (N, Nm, base frame) and a gripper command."""

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)
        self.reset()

    def new_episode(self, scene_seed: int | None) -> None:
        """Forget the previous episode; with the scene's seed, draw this episode's randomness from it, so that an
        episode is the same whichever episodes came before it (a resumed generation equals an uninterrupted one)."""
        if scene_seed is not None:
            self.rng = np.random.default_rng(scene_seed)
        self.reset()

    @abc.abstractmethod
    def reset(self) -> None:
        """Forget the previous episode."""

    @abc.abstractmethod
    def act(self, obs: OperatorInput) -> tuple[np.ndarray, float]:
        """The hand wrench (6,) and the gripper command (0 open .. 1 closed)."""

    @staticmethod
    def hold_orientation(obs: OperatorInput, stiffness_nm_rad: float, damping_nms_rad: float) -> np.ndarray:
        """Torque (3,) a wrist applies to keep the tool aligned with the part (`goal["tool_rotation"]`)."""
        rot = rotvec_to_matrix(obs.tcp_pose[3:])
        error = rotation_error(obs.goal["tool_rotation"], rot)
        return stiffness_nm_rad * error - damping_nms_rad * obs.tcp_twist[3:]


class ScriptedPoseOperator(ScriptedOperator):
    """A person with a VR controller: `act` returns the TCP pose target they point at (m, rotation vector rad,
    base frame) and a gripper command. The Cartesian impedance controller turns the pose into a wrench."""
