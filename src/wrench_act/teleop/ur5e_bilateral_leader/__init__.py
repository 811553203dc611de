from wrench_act.teleop.ur5e_bilateral_leader.config_ur5e_bilateral_leader import UR5eBilateralLeaderConfig
from wrench_act.teleop.ur5e_bilateral_leader.ur5e_bilateral_leader import UR5eBilateralLeader

__all__ = ["UR5eBilateralLeader", "UR5eBilateralLeaderConfig"]
