"""The arm roles the robot and teleoperator classes use, whatever backend (twin or real UR5e) runs them."""

from wrench_act.arm.interface import (
    ArmState,
    FollowerArm,
    ForceModeSettings,
    LeaderArm,
    ResettableScene,
    RezeroableForceSensor,
)

__all__ = ["ArmState", "FollowerArm", "ForceModeSettings", "LeaderArm", "ResettableScene", "RezeroableForceSensor"]
