"""Builds the arm backend a robot or teleoperator config asks for; the device classes hold no backend code."""

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from wrench_act.arm.interface import ForceModeArm, ForceModeSettings
from wrench_act.control.command_loop import make_command_loop
from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.drivers.driver_process import DriverProcess, DriverProcessSettings
from wrench_act.drivers.ur_rtde_arm import UrRtdeSettings
from wrench_act.drivers.ur_rtde_leader import LeaderSettings
from wrench_act.safety import SafetyLimits
from wrench_act.sim.config_twin import TwinConfig, TwinPhysics

if TYPE_CHECKING:
    from wrench_act.teleop.ur5e_vr_pose.config_ur5e_vr_pose import UR5eVRPoseConfig

BACKENDS = ("twin", "ur_rtde")


class TwinCamera:
    """A scene camera of the follower twin, read like a LeRobot camera (RGB uint8, H x W x 3)."""

    def __init__(self, arm: "ForceModeArm", name: str) -> None:
        self._arm, self.name = arm, name

    def connect(self) -> None:
        """Rendered on demand: nothing to open."""

    def read(self) -> np.ndarray:
        return self._arm.twin.render(self.name)

    def disconnect(self) -> None:
        """Nothing to close (the twin frees its renderer)."""


class DeviceCamera:
    """A LeRobot camera (RealSense, OpenCV, the fake UR's) read like the twin's: the newest frame, RGB uint8."""

    def __init__(self, camera, timeout_ms: float = 200.0, max_age_ms: int = 1000) -> None:
        self._camera, self.timeout_ms, self.max_age_ms = camera, timeout_ms, max_age_ms

    def connect(self) -> None:
        self._camera.connect()

    def read(self) -> np.ndarray:
        """The next frame; if none comes within `timeout_ms`, the newest one up to `max_age_ms` old (a slow frame
        repeats one image rather than end a recording); older than that, the camera's error."""
        try:
            return self._camera.async_read(timeout_ms=self.timeout_ms)
        except TimeoutError:
            return self._camera.read_latest(max_age_ms=self.max_age_ms)

    def disconnect(self) -> None:
        if self._camera.is_connected:
            self._camera.disconnect()


@dataclass
class FollowerBackendSpec:
    """Everything a follower backend needs, gathered from the robot or env config."""

    backend: str
    task: str
    seed: int
    camera_height: int
    camera_width: int
    twin_id: str
    force_mode: ForceModeSettings
    safety: SafetyLimits
    wrench_law: WrenchLawGains
    twin_physics: TwinPhysics
    robot_ip: str = ""
    action_space: str = "wrench"
    impedance: ImpedanceGains | None = None
    ur_rtde: UrRtdeSettings | None = None
    # Real arm: the Robotiq URCap socket port on the controller; None: no gripper.
    robotiq_port: int | None = 63352
    # Real arm: LeRobot camera configs for `top`, `side`, `wrist` (RealSense, OpenCV or the fake UR's).
    cameras: dict | None = None


def check_backend(backend: str) -> None:
    if backend not in BACKENDS:
        raise ValueError(f"unknown arm backend {backend!r}; available: {list(BACKENDS)}")


def make_follower_backend(spec: FollowerBackendSpec) -> tuple[ForceModeArm, dict[str, TwinCamera]]:
    """The follower arm and its cameras (name -> camera with `read()`)."""
    check_backend(spec.backend)
    if spec.backend == "ur_rtde":
        from lerobot.cameras.utils import make_cameras_from_configs

        cameras = make_cameras_from_configs(spec.cameras or {})
        return _make_ur_rtde_follower(spec), {name: DeviceCamera(cam) for name, cam in cameras.items()}
    from wrench_act.features import CAMERA_NAMES
    from wrench_act.sim.follower_arm import TwinFollowerArm

    twin_config = TwinConfig(
        task=spec.task,
        seed=spec.seed,
        image_height=spec.camera_height,
        image_width=spec.camera_width,
        force_mode=spec.force_mode,
        physics=spec.twin_physics,
    )
    arm = TwinFollowerArm(
        twin_config,
        spec.safety,
        spec.wrench_law,
        twin_id=spec.twin_id,
        action_space=spec.action_space,
        impedance=spec.impedance,
    )
    return arm, {name: TwinCamera(arm, name) for name in CAMERA_NAMES}


def _make_ur_rtde_follower(spec: FollowerBackendSpec) -> ForceModeArm:
    from wrench_act.drivers.ur_rtde_arm import build_follower_arm

    settings = spec.ur_rtde or UrRtdeSettings()
    kwargs = {
        "robot_ip": spec.robot_ip,
        "loop": make_command_loop(spec.action_space, spec.safety, spec.wrench_law, spec.impedance),
        "force_mode": spec.force_mode,
        "settings": settings,
        "action_space": spec.action_space,
        "robotiq_port": spec.robotiq_port,
    }
    name = f"UR5e {spec.robot_ip}"
    return _in_driver_process(
        name, spec.robot_ip, build_follower_arm, kwargs, settings.process, settings.max_cycle_gap_s
    )


def _in_driver_process(
    name: str, robot_ip: str, factory, kwargs: dict, process: DriverProcessSettings, max_cycle_gap_s: float
) -> ForceModeArm:
    """The driver `factory(**kwargs)` builds, in its own process unless `process.enabled` is False. If that process
    ends without its stop sequence, the controller's program is stopped from its dashboard."""
    if not process.enabled:
        return factory(**kwargs)
    from wrench_act.drivers.ur_dashboard import stop_program

    return DriverProcess(
        name,
        factory,
        kwargs,
        # An ordinary call is answered within the driver's dead-man limit, or the driver is not keeping up.
        reply_timeout_s=max_cycle_gap_s,
        settings=process,
        on_unexpected_exit=lambda: stop_program(robot_ip, timeout_s=process.exit_timeout_s),
    )


def make_leader_backend(
    backend: str,
    task: str,
    twin_id: str,
    seed: int,
    follower_ip: str = "",
    leader_ip: str = "",
    leader: LeaderSettings | None = None,
) -> ForceModeArm:
    """The leader arm: the twin's scripted person, or the real leader UR5e with its Axia80 handle."""
    check_backend(backend)
    if backend == "ur_rtde":
        from wrench_act.drivers.ur_rtde_leader import UrRtdeLeaderArm

        settings = leader or LeaderSettings()
        kwargs = {"leader_ip": leader_ip, "follower_ip": follower_ip, "settings": settings}
        name = f"leader UR5e {leader_ip}"
        return _in_driver_process(
            name, leader_ip, UrRtdeLeaderArm, kwargs, settings.process, settings.max_cycle_gap_s
        )
    from wrench_act.sim.leader_arm import TwinLeaderArm

    return TwinLeaderArm(task, twin_id=twin_id, seed=seed)


VR_BACKENDS = ("twin", "webxr")


def make_vr_controller_backend(config: "UR5eVRPoseConfig"):
    """The VR pose source: the twin's scripted person pointing a controller, or a real one over WebXR."""
    if config.backend not in VR_BACKENDS:
        raise ValueError(f"ur5e_vr_pose backend {config.backend!r} is not available; available: {list(VR_BACKENDS)}")
    if config.backend == "webxr":
        from functools import partial

        from wrench_act.drivers.webxr_controller import WebXRController, twin_follower_pose, ur_rtde_follower_pose

        check_backend(config.follower_backend)
        if config.follower_backend == "ur_rtde":
            follower = partial(ur_rtde_follower_pose, config.follower_ip)
        else:
            follower = partial(twin_follower_pose, config.twin_id)
        return WebXRController(config.webxr, follower)
    from wrench_act.sim.vr_controller import TwinVRController

    return TwinVRController(config.task, twin_id=config.twin_id, seed=config.seed)
