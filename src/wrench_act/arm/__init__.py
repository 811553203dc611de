"""The small force-mode arm interface that the twin and the ur_rtde driver implement."""

from wrench_act.arm.interface import ArmState, ForceModeArm, ForceModeSettings

__all__ = ["ArmState", "ForceModeArm", "ForceModeSettings"]
