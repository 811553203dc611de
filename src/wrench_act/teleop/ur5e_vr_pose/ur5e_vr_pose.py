"""`ur5e_vr_pose`: the action is a TCP pose target `ee.x ee.y ee.z ee.wx ee.wy ee.wz gripper.pos`."""

import json
from functools import cached_property
from pathlib import Path
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.backends import make_vr_controller_backend
from wrench_act.features import GRIPPER_NAME, POSE_NAMES, action_features
from wrench_act.teleop.ur5e_vr_pose.config_ur5e_vr_pose import UR5eVRPoseConfig

# The calibration file's one entry: the yaw (rad) of the robot's +x axis in the headset's frame.
YAW_KEY = "xr_to_base_yaw_rad"


class UR5eVRPose(Teleoperator):
    config_class = UR5eVRPoseConfig
    name = "ur5e_vr_pose"

    def __init__(self, config: UR5eVRPoseConfig) -> None:
        self.yaw_rad: float | None = None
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
        """The twin needs no calibration; a headset needs the yaw between its frame and the robot's."""
        return self.config.backend == "twin" or self.yaw_rad is not None

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        c = self.config
        self.controller = make_vr_controller_backend(
            c.backend,
            task=c.task,
            seed=c.seed,
            twin_id=c.twin_id,
            follower_backend=c.follower_backend,
            follower_ip=c.follower_ip,
            webxr=c.webxr,
        )
        self.controller.connect()
        if self.config.backend == "webxr":
            if not self.is_calibrated and calibrate:
                self.calibrate()
            elif self.is_calibrated:
                self.controller.start(self.yaw_rad)

    def calibrate(self) -> None:
        """Headset: the operator moves the controller along the robot's +x; the yaw is saved for later sessions."""
        if self.config.backend != "webxr":
            return
        self.yaw_rad = self.controller.calibrate()
        self._save_calibration()
        print(f"VR calibration saved to {self.calibration_fpath}")
        self.controller.start(self.yaw_rad)

    def _load_calibration(self, fpath: Path | None = None) -> None:
        data = json.loads((fpath or self.calibration_fpath).read_text())
        self.yaw_rad = float(data[YAW_KEY])

    def _save_calibration(self, fpath: Path | None = None) -> None:
        (fpath or self.calibration_fpath).write_text(json.dumps({YAW_KEY: self.yaw_rad}, indent=4) + "\n")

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
