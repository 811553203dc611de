"""Configuration of the `ur5e_vr_pose` teleoperator: VR-style pose teleoperation (the paper's position baseline)."""

from dataclasses import dataclass

from lerobot.teleoperators.config import TeleoperatorConfig

from wrench_act.choices import Backend, TaskName


@TeleoperatorConfig.register_subclass("ur5e_vr_pose")
@dataclass
class UR5eVRPoseConfig(TeleoperatorConfig):
    """A VR controller commanding TCP poses; pair it with `--robot.action_space=pose`.

    On the twin a scripted person points the controller. A real headset backend (Meta Quest) is not built yet.
    """

    backend: Backend = "twin"
    task: TaskName = "peg_insertion"
    seed: int = 0
    twin_id: str = "default"

    def __post_init__(self) -> None:
        if self.backend != "twin":
            raise ValueError(f"ur5e_vr_pose backend {self.backend!r} is not available; available: ['twin']")
