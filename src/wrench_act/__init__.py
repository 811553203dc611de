"""wrench_act: force-domain imitation learning on LeRobot. Importing it registers every wrench_act type."""

import os

if "DISPLAY" not in os.environ and "WAYLAND_DISPLAY" not in os.environ:
    # No screen (a server, CI, the fake controller): MuJoCo must render offscreen; its GLFW default cannot.
    os.environ.setdefault("MUJOCO_GL", "egl")

# A real arm's driver process (drivers/driver_process.py) needs only the drivers: no LeRobot types, torch or MuJoCo.
if os.environ.get("WRENCH_ACT_DRIVER_PROCESS") != "1":
    from wrench_act.cameras import FakeURCamera, FakeURCameraConfig
    from wrench_act.envs import WrenchActSimEnvConfig
    from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig
    from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
    from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
    from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig

__version__ = "0.1.0"

__all__ = [
    "FakeURCamera",
    "FakeURCameraConfig",
    "UR5eBilateralLeader",
    "UR5eBilateralLeaderConfig",
    "UR5eFollower",
    "UR5eFollowerConfig",
    "UR5eVRPose",
    "UR5eVRPoseConfig",
    "WrenchACTConfig",
    "WrenchActSimEnvConfig",
]
