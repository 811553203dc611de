"""`ur5e_vr_pose`: the action is a TCP pose target `ee.x ee.y ee.z ee.wx ee.wy ee.wz gripper.pos`."""

from functools import cached_property
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.backends import make_vr_controller_backend
from wrench_act.features import GRIPPER_NAME, POSE_NAMES, action_features
from wrench_act.teleop.ur5e_vr_pose.config_ur5e_vr_pose import UR5eVRPoseConfig


class UR5eVRPose(Teleoperator):
    config_class = UR5eVRPoseConfig
    name = "ur5e_vr_pose"

    def __init__(self, config: UR5eVRPoseConfig) -> None:
        super().__init__(config)
        self.config = config
        self.controller = None  # a pose source with connect(), read_target() and disconnect()

    @cached_property
    def action_features(self) -> dict[str, type]:
        return action_features("pose")

    @cached_property
    def feedback_features(self) -> dict[str, type]:
        return {}

    @property
    def is_connected(self) -> bool:
        return self.controller is not None and self.controller.is_connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        c = self.config
        self.controller = make_vr_controller_backend(c.backend, c.task, c.twin_id, c.seed)
        self.controller.connect()

    def calibrate(self) -> None:
        """Nothing to calibrate."""

    def configure(self) -> None:
        """Nothing to configure."""

    def get_action(self) -> dict[str, float]:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        pose, gripper = self.controller.read_target()
        action = {name: float(v) for name, v in zip(POSE_NAMES, pose, strict=True)}
        action[GRIPPER_NAME] = float(gripper)
        return action

    def send_feedback(self, feedback: dict[str, Any]) -> None:
        """A VR controller gives no haptic feedback (that is the point of the baseline)."""

    def disconnect(self) -> None:
        if self.controller is None:
            raise DeviceNotConnectedError(f"{self} is not connected.")
        self.controller.disconnect()
        self.controller = None
