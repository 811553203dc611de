"""`wrench_act` policy: stock ACT predicting 6-D wrench + gripper chunks.

Only the configuration is imported eagerly (that is what registers the type with LeRobot); LeRobot imports the
sibling `modeling_wrench_act` and `processor_wrench_act` modules itself, by naming convention, when it needs them.
"""

from wrench_act.policies.wrench_act.configuration_wrench_act import WrenchACTConfig, make_wrench_act_features

__all__ = ["WrenchACTConfig", "make_wrench_act_features"]
