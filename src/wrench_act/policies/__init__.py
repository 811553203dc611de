"""Policies of wrench_act. Importing this package registers every policy type with LeRobot."""

from wrench_act.policies.wrench_act import WrenchACTConfig

__all__ = ["WrenchACTConfig"]
