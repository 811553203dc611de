"""Builds the arm backend a robot, teleoperator or env config asks for; the device classes hold no backend code.

One builder per backend (`FOLLOWER_BUILDERS`, `LEADER_BUILDERS`), keyed by the `Backend` literal.
"""

from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from wrench_act.arm.interface import FollowerArm, LeaderArm
from wrench_act.choices import Backend, VRBackend, check_backend
from wrench_act.drivers.config_ur_rtde import DriverProcessSettings, LeaderSettings
from wrench_act.follower_settings import FollowerSettings, UrRtdeFollowerSettings

if TYPE_CHECKING:
    from wrench_act.drivers.webxr_controller import WebXRSettings


class TwinCamera:
    """A scene camera of the follower twin, read like a LeRobot camera (RGB uint8, H x W x 3)."""

    def __init__(self, render: Callable[[str], np.ndarray], name: str) -> None:
        self._render, self.name = render, name

    def connect(self) -> None:
        """Rendered on demand: nothing to open."""

    def read(self) -> np.ndarray:
        return self._render(self.name)

    def disconnect(self) -> None:
        """Nothing to close (the twin frees its renderer)."""


class DeviceCamera:
    """A LeRobot camera (RealSense, OpenCV, the fake UR's) read like the twin's: the newest frame, RGB uint8.

    A read never waits for the next frame (only for the first after connect): the recorder's loop is paced by its
    own clock, not gated by a camera, and a frame is up to one camera period old, as on the twin's background
    renderer. A camera slower than the dataset repeats frames; the shipped real-pair config runs them at 60 fps.
    """

    def __init__(self, camera, timeout_ms: float = 200.0, max_age_ms: int = 1000) -> None:
        self._camera, self.timeout_ms, self.max_age_ms = camera, timeout_ms, max_age_ms

    def connect(self) -> None:
        self._camera.connect()

    def read(self) -> np.ndarray:
        """The newest frame, at most `max_age_ms` old (older: the camera's error); before the first frame has
        arrived, the first one, waited for up to `timeout_ms`."""
        try:
            return self._camera.read_latest(max_age_ms=self.max_age_ms)
        except RuntimeError:  # no frame yet
            return self._camera.async_read(timeout_ms=self.timeout_ms)

    def disconnect(self) -> None:
        if self._camera.is_connected:
            self._camera.disconnect()


Camera = TwinCamera | DeviceCamera
FollowerBackend = tuple[FollowerArm, dict[str, Camera]]


def make_follower_backend(
    backend: Backend,
    settings: FollowerSettings,
    *,
    seed: int = 0,
    twin_id: str = "default",
    real: UrRtdeFollowerSettings | None = None,
) -> FollowerBackend:
    """The follower arm (not yet connected) and its cameras (name -> camera with `read()`).

    `seed` and `twin_id` are the twin's (first scene, pairing name); `real` says how to reach a real arm.
    """
    check_backend(backend)
    return FOLLOWER_BUILDERS[backend](settings, seed, twin_id, real)


def _twin_follower(
    settings: FollowerSettings, seed: int, twin_id: str, real: UrRtdeFollowerSettings | None
) -> FollowerBackend:
    from wrench_act.features import CAMERA_NAMES
    from wrench_act.sim.config_twin import TwinConfig
    from wrench_act.sim.follower_arm import TwinFollowerArm

    twin_config = TwinConfig(
        task=settings.task,
        seed=seed,
        image_height=settings.camera_height,
        image_width=settings.camera_width,
        force_mode=settings.force_mode,
        physics=settings.twin_physics,
    )
    arm = TwinFollowerArm(
        twin_config,
        settings.safety,
        settings.wrench_law,
        twin_id=twin_id,
        action_space=settings.action_space,
        impedance=settings.impedance,
    )
    return arm, {name: TwinCamera(arm.render, name) for name in CAMERA_NAMES}


def _ur_rtde_follower(
    settings: FollowerSettings, seed: int, twin_id: str, real: UrRtdeFollowerSettings | None
) -> FollowerBackend:
    from lerobot.cameras.utils import make_cameras_from_configs

    from wrench_act.control.command_loop import make_command_loop
    from wrench_act.drivers.driver_process import FollowerDriverProcess
    from wrench_act.drivers.ur.follower import build_follower_arm

    real = real or UrRtdeFollowerSettings()
    kwargs = {
        "robot_ip": real.robot_ip,
        "loop": make_command_loop(settings.action_space, settings.safety, settings.wrench_law, settings.impedance),
        "force_mode": settings.force_mode,
        "settings": real.ur_rtde,
        "action_space": settings.action_space,
        "robotiq_port": real.robotiq_port,
    }
    arm = _in_driver_process(
        FollowerDriverProcess,
        f"UR5e {real.robot_ip}",
        real.robot_ip,
        build_follower_arm,
        kwargs,
        real.ur_rtde.process,
    )
    cameras = make_cameras_from_configs(real.cameras)
    return arm, {name: DeviceCamera(cam) for name, cam in cameras.items()}


FOLLOWER_BUILDERS: dict[Backend, Callable[..., FollowerBackend]] = {
    "twin": _twin_follower,
    "ur_rtde": _ur_rtde_follower,
}


def _in_driver_process(
    process_class: type,
    name: str,
    robot_ip: str,
    factory: Callable,
    kwargs: dict,
    process: DriverProcessSettings,
):
    """The driver `factory(**kwargs)` builds, in its own process (a `process_class`) unless `process.enabled` is
    False. If that process ends without its stop sequence, the controller's program is stopped from its
    dashboard."""
    if not process.enabled:
        return factory(**kwargs)
    from wrench_act.drivers.ur.dashboard import stop_program

    return process_class(
        name,
        factory,
        kwargs,
        settings=process,
        on_unexpected_exit=lambda: stop_program(robot_ip, timeout_s=process.exit_timeout_s),
    )


def make_leader_backend(
    backend: Backend,
    task: str,
    twin_id: str,
    seed: int,
    follower_ip: str = "",
    leader_ip: str = "",
    leader: LeaderSettings | None = None,
) -> LeaderArm:
    """The leader arm: the twin's scripted person, or the real leader UR5e with its Axia80 handle."""
    check_backend(backend)
    return LEADER_BUILDERS[backend](task, twin_id, seed, follower_ip, leader_ip, leader or LeaderSettings())


def _twin_leader(
    task: str, twin_id: str, seed: int, follower_ip: str, leader_ip: str, leader: LeaderSettings
) -> LeaderArm:
    from wrench_act.sim.leader_arm import TwinLeaderArm

    return TwinLeaderArm(task, twin_id=twin_id, seed=seed)


def _ur_rtde_leader(
    task: str, twin_id: str, seed: int, follower_ip: str, leader_ip: str, leader: LeaderSettings
) -> LeaderArm:
    from wrench_act.drivers.driver_process import LeaderDriverProcess
    from wrench_act.drivers.ur.leader import UrRtdeLeaderArm

    kwargs = {"leader_ip": leader_ip, "follower_ip": follower_ip, "settings": leader}
    return _in_driver_process(
        LeaderDriverProcess,
        f"leader UR5e {leader_ip}",
        leader_ip,
        UrRtdeLeaderArm,
        kwargs,
        leader.process,
    )


LEADER_BUILDERS: dict[Backend, Callable[..., LeaderArm]] = {"twin": _twin_leader, "ur_rtde": _ur_rtde_leader}


VR_BACKENDS: tuple[VRBackend, ...] = ("twin", "webxr")


def make_vr_controller_backend(
    backend: VRBackend,
    *,
    task: str,
    seed: int,
    twin_id: str,
    follower_backend: Backend,
    follower_ip: str,
    webxr: "WebXRSettings",
):
    """The VR pose source: the twin's scripted person pointing a controller, or a real one over WebXR whose target
    starts at the follower's pose (read from the twin `twin_id` or the real follower at `follower_ip`)."""
    if backend not in VR_BACKENDS:
        raise ValueError(f"ur5e_vr_pose backend {backend!r} is not available; available: {list(VR_BACKENDS)}")
    if backend == "webxr":
        from functools import partial

        from wrench_act.drivers.webxr_controller import WebXRController, ur_rtde_follower_pose

        check_backend(follower_backend)
        if follower_backend == "ur_rtde":
            follower = partial(ur_rtde_follower_pose, follower_ip)
        else:
            follower = partial(_twin_follower_pose, twin_id)
        return WebXRController(webxr, follower)
    from wrench_act.sim.vr_controller import TwinVRController

    return TwinVRController(task, twin_id=twin_id, seed=seed)


def _twin_follower_pose(twin_id: str):
    """Where the twin follower paired under `twin_id` is, for the WebXR controller (`FollowerPose`)."""
    from wrench_act.drivers.webxr_controller import FollowerPose
    from wrench_act.sim import registry

    def follower():
        return registry.find_follower(twin_id)

    return FollowerPose(
        tcp_pose=lambda: follower().read_state().tcp_pose, episode=lambda: follower().twin.episode_index
    )
