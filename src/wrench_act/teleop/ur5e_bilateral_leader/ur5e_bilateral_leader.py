"""`ur5e_bilateral_leader`: the action is the wrench the operator applies at the leader's F/T handle.

Each `get_action` first mirrors the follower: the leader reads the follower's TCP pose (on hardware straight
from the follower controller, since lerobot-record does not call `send_feedback`) and servos to it, so the
operator feels the follower's motion and contacts; then it returns the operator's wrench from the handle.
"""

import logging
from functools import cached_property
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.backends import make_leader_backend
from wrench_act.features import GRIPPER_NAME, POSE_NAMES, WRENCH_NAMES, wrench_action_features
from wrench_act.teleop.ur5e_bilateral_leader.config_ur5e_bilateral_leader import UR5eBilateralLeaderConfig

logger = logging.getLogger(__name__)


class UR5eBilateralLeader(Teleoperator):
    config_class = UR5eBilateralLeaderConfig
    name = "ur5e_bilateral_leader"

    def __init__(self, config: UR5eBilateralLeaderConfig) -> None:
        super().__init__(config)
        self.config = config
        self.arm = None

    @cached_property
    def action_features(self) -> dict[str, type]:
        return wrench_action_features()

    @cached_property
    def feedback_features(self) -> dict[str, type]:
        """The follower TCP pose the leader mirrors (m, rad); also read directly from the follower each step."""
        return dict.fromkeys(POSE_NAMES, float)

    @property
    def is_connected(self) -> bool:
        return self.arm is not None and self.arm.is_connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        c = self.config
        self.arm = make_leader_backend(c.backend, c.task, c.twin_id, c.seed, c.follower_ip, c.leader_ip, c.leader)
        self.arm.connect()
        logger.info("%s connected (backend=%s, task=%s)", self, c.backend, c.task)

    def calibrate(self) -> None:
        """Nothing to calibrate; the handle F/T is tared by the backend while nobody touches it."""

    def configure(self) -> None:
        """Servo parameters are applied on connect."""

    def get_action(self) -> dict[str, float]:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        follower = self.arm.read_follower_state()
        self.arm.servo_to_pose(follower.tcp_pose)
        leader = self.arm.read_state()
        action = {name: float(v) for name, v in zip(WRENCH_NAMES, leader.tcp_wrench, strict=True)}
        action[GRIPPER_NAME] = float(leader.gripper_pos)
        return action

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """Mirror a follower pose given as `ee.*` values (used when a caller forwards observations)."""
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        if all(name in feedback for name in POSE_NAMES):
            self.arm.servo_to_pose([float(feedback[name]) for name in POSE_NAMES])

    def disconnect(self) -> None:
        if self.arm is None:
            raise DeviceNotConnectedError(f"{self} is not connected.")
        try:
            self.arm.stop()
            self.arm.disconnect()
        finally:
            self.arm = None
