"""The plugin's entry: importing it registers every wrench_act type with LeRobot's registries (robot,
teleoperators, policy, env, camera). LeRobot's CLIs import it through the `lerobot_robot_wrench_act` shim."""

from wrench_act.cameras import FakeURCamera, FakeURCameraConfig
from wrench_act.envs import WrenchActSimEnvConfig
from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_vr_pose import UR5eVRPose, UR5eVRPoseConfig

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
