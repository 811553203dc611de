"""Configuration of the `ur5e_follower` robot: a UR5e in force mode whose action is the TCP wrench."""

import sys
from dataclasses import dataclass
from pathlib import Path

from lerobot.robots.config import RobotConfig

from wrench_act.choices import Backend, check_backend
from wrench_act.features import CAMERA_NAMES, action_names
from wrench_act.follower_settings import FollowerSettings, UrRtdeFollowerSettings


@RobotConfig.register_subclass("ur5e_follower")
@dataclass
class UR5eFollowerConfig(FollowerSettings, UrRtdeFollowerSettings, RobotConfig):
    """The follower UR5e. The default backend is the MuJoCo twin: `--robot.type=ur5e_follower` moves no hardware.

    The follower's behaviour (action space, force mode, safety, wrench law, impedance, twin physics, camera size)
    is `FollowerSettings`, shared with the `wrench_act_sim` env; how to reach a real arm is `UrRtdeFollowerSettings`.
    """

    # "twin" (MuJoCo) or "ur_rtde" (the real arm).
    backend: Backend = "twin"
    # Twin only: the first episode's scene seed and the pairing name a twin leader looks up.
    seed: int = 0
    twin_id: str = "default"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_backend(self.backend)
        action_names(self.action_space)
        if self.backend == "ur_rtde":
            self._check_payload()
            self._check_cameras()

    @property
    def camera_names(self) -> tuple[str, ...]:
        """The cameras the observation carries: all three, or none for a real arm's bring-up without them."""
        if self.backend == "ur_rtde" and self.bring_up_without_cameras and not self.cameras:
            return ()
        return CAMERA_NAMES

    def _check_payload(self) -> None:
        if self.ur_rtde.payload_mass_kg is None:
            raise ValueError(
                "backend='ur_rtde' needs --robot.ur_rtde.payload_mass_kg (kg: the tool and what it holds) and "
                "--robot.ur_rtde.payload_cog_m (m, flange frame): with six compliant axes a wrong payload makes "
                "force mode drift as the tool turns"
            )

    def _check_cameras(self) -> None:
        if self.bring_up_without_cameras and not self.cameras:
            if is_lerobot_record():
                raise ValueError(
                    "lerobot-record with --robot.bring_up_without_cameras=true would record a dataset without the "
                    f"cameras {list(CAMERA_NAMES)} that the policies need: give --robot.cameras to record, or use "
                    "lerobot-teleoperate for bring-up"
                )
            return
        if sorted(self.cameras) != sorted(CAMERA_NAMES):
            raise ValueError(
                f"backend='ur_rtde' needs --robot.cameras with exactly {list(CAMERA_NAMES)}, "
                f"got {sorted(self.cameras)} "
                "(see configs/record_fake_pair.json and configs/record_real_pair.json); for bring-up before the "
                "cameras are mounted, --robot.bring_up_without_cameras=true"
            )
        for name, cam in self.cameras.items():
            if (cam.height, cam.width) != (self.camera_height, self.camera_width):
                raise ValueError(
                    f"camera {name!r} is {cam.height}x{cam.width}; the robot's camera_height x camera_width is "
                    f"{self.camera_height}x{self.camera_width}: make them equal"
                )


def is_lerobot_record() -> bool:
    """Whether this process is LeRobot's recorder (`lerobot-record`, or `python -m lerobot.scripts.lerobot_record`)."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    return Path(sys.argv[0]).name == "lerobot-record" or getattr(spec, "name", None) == "lerobot.scripts.lerobot_record"
