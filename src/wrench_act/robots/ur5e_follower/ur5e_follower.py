"""`ur5e_follower`: observations are TCP pose, twist, F/T wrench, gripper and three cameras; the action is a wrench.

Calibration (`lerobot-calibrate --robot.type=ur5e_follower --robot.backend=ur_rtde ...`) checks a real arm's
payload setting and saves the check where LeRobot keeps robot calibrations,
`<HF_LEROBOT_CALIBRATION>/robots/ur5e_follower/<id>.json`; the twin needs none.
"""

import logging
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from lerobot.robots.robot import Robot
from lerobot.utils.errors import DeviceAlreadyConnectedError, DeviceNotConnectedError

from wrench_act.arm.calibration_file import read_calibration, write_calibration
from wrench_act.arm.interface import (
    FollowerArm,
    PayloadCheck,
    PayloadCheckable,
    ResettableScene,
    RezeroableForceSensor,
)
from wrench_act.backends import make_follower_backend
from wrench_act.errors import InvalidWrenchError, PayloadNotCheckedError
from wrench_act.features import GRIPPER_NAME, action_features, action_names, camera_features, state_features
from wrench_act.observation import state_dict
from wrench_act.robots.ur5e_follower.config_ur5e_follower import UR5eFollowerConfig, is_lerobot_record

logger = logging.getLogger(__name__)


class UR5eFollower(Robot):
    """A UR5e follower in force mode. `send_action` returns the wrench target accepted by the safety layer."""

    config_class = UR5eFollowerConfig
    name = "ur5e_follower"

    def __init__(self, config: UR5eFollowerConfig) -> None:
        self.payload_check: PayloadCheck | None = None
        super().__init__(config)  # loads a saved payload check through `_load_calibration`
        self.config = config
        self.arm: FollowerArm | None = None
        self.cameras: dict[str, Any] = {}
        if is_lerobot_record():
            self.require_payload_check("lerobot-record refuses to record")

    @cached_property
    def observation_features(self) -> dict[str, type | tuple]:
        c = self.config
        cameras = camera_features(c.camera_height, c.camera_width)
        return {**state_features(), **{name: cameras[name] for name in c.camera_names}}

    @cached_property
    def action_features(self) -> dict[str, type]:
        return action_features(self.config.action_space)

    @property
    def is_connected(self) -> bool:
        return self.arm is not None and self.arm.is_connected

    @property
    def is_calibrated(self) -> bool:
        """A passed payload check is saved for the configured payload, or the backend needs none (the twin)."""
        if self.arm is not None and not isinstance(self.arm, PayloadCheckable):
            return True
        check, settings = self.payload_check, self.config.ur_rtde
        if check is None or settings.payload_mass_kg is None:
            return False
        cog = settings.payload_cog_m if settings.payload_cog_m is not None else check.configured_cog_m
        return check.configured_mass_kg == settings.payload_mass_kg and tuple(check.configured_cog_m) == tuple(cog)

    def require_payload_check(self, refusal: str) -> None:
        """Raise `PayloadNotCheckedError`, with `refusal` (what the caller refuses to do), when the backend has a
        payload to check (a real arm) and no passed check is saved for the configured payload; call it before
        connecting. A wrong payload is a wrench that force mode adds to every command and that turns with the tool."""
        if self.config.backend == "ur_rtde" and not self.is_calibrated:
            raise PayloadNotCheckedError(self._unchecked_payload_message(refusal))

    def connect(self, calibrate: bool = True) -> None:
        if self.is_connected:
            raise DeviceAlreadyConnectedError(f"{self} is already connected")
        c = self.config
        self.arm, self.cameras = make_follower_backend(c.backend, c, seed=c.seed, twin_id=c.twin_id, real=c)
        self.arm.connect()
        try:
            for camera in self.cameras.values():
                camera.connect()
        except Exception:
            self._close()
            raise
        if not self.is_calibrated:
            logger.warning(self._unchecked_payload_message("connected anyway"))
        logger.info("%s connected (backend=%s, task=%s)", self, c.backend, c.task)

    def _unchecked_payload_message(self, consequence: str) -> str:
        c = self.config
        return (
            f"{self}: no passed payload check is saved at {self.calibration_fpath} for payload_mass_kg="
            f"{c.ur_rtde.payload_mass_kg}, payload_cog_m={c.ur_rtde.payload_cog_m} ({consequence}); a wrong payload "
            f"makes force mode drift as the tool turns. Check it once, tool in free space: lerobot-calibrate "
            f"--robot.type={self.name} --robot.backend={c.backend} --robot.id={self.id} ... (the tool tilts about "
            "its TCP; keep clear)"
        )

    def calibrate(self) -> None:
        """The payload check, where the backend has one (a real arm; the twin's compensation is exact): force mode
        stops, the tool tilts about its TCP through five orientations at rest and returns (keep clear), the check is
        saved where LeRobot keeps robot calibrations, and force mode starts again. A failed check raises
        `PayloadMismatchError` naming the field to correct, with force mode off and nothing saved. It never runs
        on connect: a follower that turns its tool unasked could strike the scene around it."""
        arm = self._require()
        if not isinstance(arm, PayloadCheckable):
            logger.info("%s: the %s backend's payload needs no check", self, self.config.backend)
            return
        arm.disconnect()  # the check's moves run before force mode, on a fresh control script
        self.payload_check = arm.connect_checking_payload()
        self._save_calibration()
        logger.info("%s: payload check passed, saved to %s", self, self.calibration_fpath)

    def _load_calibration(self, fpath: Path | None = None) -> None:
        self.payload_check = read_calibration(PayloadCheck, self.calibration_fpath if fpath is None else fpath)

    def _save_calibration(self, fpath: Path | None = None) -> None:
        write_calibration(self.payload_check, self.calibration_fpath if fpath is None else fpath)

    def configure(self) -> None:
        """Force-mode settings are applied on connect."""

    def _require(self) -> FollowerArm:
        if not self.is_connected:
            raise DeviceNotConnectedError(f"{self} is not connected. Run `.connect()` first.")
        return self.arm

    def get_observation(self) -> dict[str, Any]:
        arm = self._require()
        obs: dict[str, Any] = state_dict(arm.read_state())
        for name, camera in self.cameras.items():
            obs[name] = camera.read()
        return obs

    def send_action(self, action: dict[str, Any]) -> dict[str, Any]:
        """Hold `action` until the next call; returns what was accepted (after the magnitude limits).

        Wrench action space: N, Nm, base frame at the TCP. Pose action space: m, rotation vector rad, base frame.
        """
        arm = self._require()
        names = action_names(self.config.action_space)
        try:
            target, gripper = self._parse_action(action)
        except InvalidWrenchError:
            arm.clear_target()
            raise
        if self.config.action_space == "wrench":
            accepted = arm.command_wrench(target, gripper)
        else:
            accepted = arm.command_pose(target, gripper)
        sent = {name: float(v) for name, v in zip(names[:6], accepted, strict=True)}
        sent[GRIPPER_NAME] = gripper
        return sent

    def release(self) -> None:
        """Drop the held target: from the next force-mode cycle zero wrench plus damping, the safety layer's
        watchdog path (a rollout with no fresh action)."""
        self._require().clear_target()

    def reset_scene(self, seed: int) -> bool:
        """A new scene for the next episode where the backend can make one (the twin: scene `seed`, force mode
        re-entered at rest); False on a real arm, whose scene a person resets."""
        arm = self._require()
        if not isinstance(arm, ResettableScene):
            return False
        arm.reset_scene(seed)
        return True

    def rezero_force_sensor(self) -> bool:
        """Re-zero the F/T sensor at rest between episodes where it drifts (a real arm: it must be at rest and
        unloaded, else `ZeroingRefusedError` and the old zero is kept); False where it does not (the twin)."""
        arm = self._require()
        if not isinstance(arm, RezeroableForceSensor):
            return False
        arm.rezero_force_sensor()
        return True

    def _parse_action(self, action: dict[str, Any]) -> tuple[np.ndarray, float]:
        """The target (6,) and gripper command from an action dict, or `InvalidWrenchError` naming the problem."""
        names = action_names(self.config.action_space)
        missing = [name for name in names if name not in action]
        if missing:
            raise InvalidWrenchError(f"action lacks {missing}; expected keys {list(names)}; holding zero wrench")
        values = []
        for name in names:
            try:
                value = float(action[name])
            except (TypeError, ValueError):
                raise InvalidWrenchError(
                    f"action[{name!r}] = {action[name]!r} is not a number; holding zero wrench"
                ) from None
            if not np.isfinite(value):
                raise InvalidWrenchError(f"non-finite action[{name!r}] = {value}; holding zero wrench")
            values.append(value)
        return np.array(values[:6]), float(np.clip(values[6], 0.0, 1.0))

    def disconnect(self) -> None:
        if self.arm is None:
            raise DeviceNotConnectedError(f"{self} is not connected.")
        self._close()
        logger.info("%s disconnected, force mode stopped", self)

    def _close(self) -> None:
        """Force mode off first, then the cameras; whatever fails, nothing is left open."""
        try:
            self.arm.disconnect()
        finally:
            cameras, self.arm, self.cameras = self.cameras, None, {}
            for camera in cameras.values():
                camera.disconnect()
