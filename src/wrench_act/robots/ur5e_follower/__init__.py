from wrench_act.robots.ur5e_follower.config_ur5e_follower import UR5eFollowerConfig
from wrench_act.robots.ur5e_follower.ur5e_follower import UR5eFollower

__all__ = ["UR5eFollower", "UR5eFollowerConfig"]
