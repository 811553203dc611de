"""`ur5e_bilateral_leader`: the action is the wrench the operator applies at the leader's F/T handle.

Each `get_action` first mirrors the follower: the leader reads the follower's TCP pose (on hardware straight
from the follower controller, since lerobot-record does not call `send_feedback`) and servos to it, so the
operator feels the follower's motion and contacts; then it returns the operator's wrench from the handle.

Calibration (`lerobot-calibrate --teleop.type=ur5e_bilateral_leader ...`) identifies the handle's weight on its
sensor, for a leader whose handle has one (the real arm; the twin's handle is massless). It is saved where LeRobot
keeps teleoperator calibrations, `<HF_LEROBOT_CALIBRATION>/teleoperators/ur5e_bilateral_leader/<id>.json`, and
`connect(calibrate=True)` runs it when none is saved.
"""

import logging
from functools import cached_property
from pathlib import Path
from typing import Any

from lerobot.teleoperators.teleoperator import Teleoperator
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.arm.calibration_file import read_calibration, write_calibration
from wrench_act.arm.interface import HandleCalibration
from wrench_act.backends import make_leader_backend
from wrench_act.errors import SafetyFaultError
from wrench_act.features import GRIPPER_NAME, POSE_NAMES, WRENCH_NAMES, wrench_action_features
from wrench_act.teleop.ur5e_bilateral_leader.config_ur5e_bilateral_leader import UR5eBilateralLeaderConfig

logger = logging.getLogger(__name__)


class UR5eBilateralLeader(Teleoperator):
    config_class = UR5eBilateralLeaderConfig
    name = "ur5e_bilateral_leader"

    def __init__(self, config: UR5eBilateralLeaderConfig) -> None:
        self.handle: HandleCalibration | None = None
        super().__init__(config)  # loads a saved calibration through `_load_calibration`
        self.config = config
        self.arm = None
        self._mirroring = False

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
        """A handle calibration is saved, or the leader's handle needs none (the twin's)."""
        needs = self.arm is None or self.arm.requires_handle_calibration
        return self.handle is not None or not needs

    def connect(self, calibrate: bool = True) -> None:
        """Connect; calibrate the handle if it needs it and `calibrate`; then align with the follower and mirror.
        Without a calibration the leader stays connected but does not mirror, and `get_action` says why."""
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        c = self.config
        self.arm = make_leader_backend(c.backend, c.task, c.twin_id, c.seed, c.follower_ip, c.leader_ip, c.leader)
        self.arm.connect()
        try:
            if not self.is_calibrated and calibrate:
                self.calibrate()
            if self.is_calibrated:
                self._start_mirroring()
            else:
                logger.warning("%s: the handle is not calibrated; run lerobot-calibrate before teleoperating", self)
        except BaseException:
            self.disconnect()
            raise
        logger.info("%s connected (backend=%s, task=%s)", self, c.backend, c.task)

    def _start_mirroring(self) -> None:
        self.arm.start_mirroring(self.handle)
        self._mirroring = True

    def calibrate(self) -> None:
        """Identify the handle's mass, centre of mass and the sensor's bias (the leader tilts through five
        orientations; hands off the handle), save them, and mirror again if the leader was mirroring."""
        if not self.arm.requires_handle_calibration:
            logger.info("%s: the %s leader's handle needs no calibration", self, self.config.backend)
            return
        was_mirroring = self._mirroring
        if was_mirroring:  # a fresh control script: mirroring's watchdog must not run during the calibration's moves
            self.arm.disconnect()
            self._mirroring = False
            self.arm.connect()
        self.handle = self.arm.identify_handle()
        self._save_calibration()
        logger.info("%s: handle calibration saved to %s", self, self.calibration_fpath)
        if was_mirroring:
            self._start_mirroring()

    def _load_calibration(self, fpath: Path | None = None) -> None:
        self.handle = read_calibration(HandleCalibration, self.calibration_fpath if fpath is None else fpath)

    def _save_calibration(self, fpath: Path | None = None) -> None:
        write_calibration(self.handle, self.calibration_fpath if fpath is None else fpath)

    def configure(self) -> None:
        """Servo parameters are applied on connect."""

    def get_action(self) -> dict[str, float]:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        if not self._mirroring:
            raise SafetyFaultError(
                f"{self}: the handle is not calibrated, so the leader does not mirror; run lerobot-calibrate "
                f"--teleop.type={self.name} --teleop.backend={self.config.backend} --teleop.id={self.id} first"
            )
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
            self._mirroring = False
