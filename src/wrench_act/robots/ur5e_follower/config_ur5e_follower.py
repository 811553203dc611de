"""Configuration of the `ur5e_follower` robot: a UR5e in force mode whose action is the TCP wrench."""

from dataclasses import dataclass, field

from lerobot.cameras import CameraConfig
from lerobot.robots.config import RobotConfig

from wrench_act.arm.interface import ForceModeSettings
from wrench_act.choices import ActionSpace, Backend, TaskName
from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.drivers.ur_rtde_arm import UrRtdeSettings
from wrench_act.safety import SafetyLimits
from wrench_act.sim.config_twin import TwinPhysics


@RobotConfig.register_subclass("ur5e_follower")
@dataclass
class UR5eFollowerConfig(RobotConfig):
    """The follower UR5e. The default backend is the MuJoCo twin: `--robot.type=ur5e_follower` moves no hardware."""

    # "twin" (MuJoCo) or "ur_rtde" (the real arm).
    backend: Backend = "twin"
    # "wrench": the action is the TCP wrench (force mode + w_cmd = w_pred - Kd xdot). "pose": the action is a TCP
    # pose executed by the Cartesian impedance law on top of force mode (the VR-style baseline).
    action_space: ActionSpace = "wrench"
    # Real arm only: controller IP, driver settings (watchdogs, payload, F/T zeroing) and the Robotiq URCap port
    # (None: no gripper).
    robot_ip: str = "192.168.1.102"
    ur_rtde: UrRtdeSettings = field(default_factory=UrRtdeSettings)
    robotiq_port: int | None = 63352
    # Real arm only: LeRobot camera configs named `top`, `side` and `wrist`, each camera_height x camera_width
    # (RealSense by serial number, OpenCV, or `wrench_act_fake_ur` for the fake controller). The twin renders its own.
    cameras: dict[str, CameraConfig] = field(default_factory=dict)
    # Twin only: the task scene, the first episode's seed and the pairing name a twin leader looks up.
    task: TaskName = "peg_insertion"
    seed: int = 0
    twin_id: str = "default"
    # Camera images (pixels) for `top`, `side` and `wrist`.
    camera_height: int = 240
    camera_width: int = 320
    force_mode: ForceModeSettings = field(default_factory=ForceModeSettings)
    safety: SafetyLimits = field(default_factory=SafetyLimits)
    wrench_law: WrenchLawGains = field(default_factory=WrenchLawGains)
    impedance: ImpedanceGains = field(default_factory=ImpedanceGains)
    twin_physics: TwinPhysics = field(default_factory=TwinPhysics)

    def __post_init__(self) -> None:
        super().__post_init__()
        from wrench_act.backends import check_backend
        from wrench_act.features import action_names

        check_backend(self.backend)
        action_names(self.action_space)
        if self.backend == "ur_rtde":
            self._check_cameras()

    def _check_cameras(self) -> None:
        from wrench_act.features import CAMERA_NAMES

        if sorted(self.cameras) != sorted(CAMERA_NAMES):
            raise ValueError(
                f"backend='ur_rtde' needs --robot.cameras with exactly {list(CAMERA_NAMES)}, "
                f"got {sorted(self.cameras)} "
                "(see configs/record_fake_pair.json and configs/record_real_pair.json)"
            )
        for name, cam in self.cameras.items():
            if (cam.height, cam.width) != (self.camera_height, self.camera_width):
                raise ValueError(
                    f"camera {name!r} is {cam.height}x{cam.width}; the robot's camera_height x camera_width is "
                    f"{self.camera_height}x{self.camera_width}: make them equal"
                )
