from wrench_act.teleop.ur5e_vr_pose.config_ur5e_vr_pose import UR5eVRPoseConfig
from wrench_act.teleop.ur5e_vr_pose.ur5e_vr_pose import UR5eVRPose

__all__ = ["UR5eVRPose", "UR5eVRPoseConfig"]
