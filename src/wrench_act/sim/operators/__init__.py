"""Scripted operators: the simulated person at the leader's handle, one module per task."""

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator, ScriptedPoseOperator
from wrench_act.sim.operators.connector_insertion import ConnectorInsertionOperator, ConnectorInsertionVROperator
from wrench_act.sim.operators.peg_insertion import PegInsertionOperator
from wrench_act.sim.operators.peg_insertion_vr import PegInsertionVROperator
from wrench_act.sim.operators.pen_writing import PenWritingOperator, PenWritingVROperator
from wrench_act.sim.operators.pick_and_place import (
    FanInsertionOperator,
    FanInsertionVROperator,
    FuseClippingOperator,
    FuseClippingVROperator,
)

OPERATORS: dict[str, type[ScriptedOperator]] = {
    "peg_insertion": PegInsertionOperator,
    "connector_insertion": ConnectorInsertionOperator,
    "fuse_clipping": FuseClippingOperator,
    "fan_insertion": FanInsertionOperator,
    "pen_writing": PenWritingOperator,
    "pen_writing_raised": PenWritingOperator,
}
VR_OPERATORS: dict[str, type[ScriptedPoseOperator]] = {
    "peg_insertion": PegInsertionVROperator,
    "connector_insertion": ConnectorInsertionVROperator,
    "fuse_clipping": FuseClippingVROperator,
    "fan_insertion": FanInsertionVROperator,
    "pen_writing": PenWritingVROperator,
    "pen_writing_raised": PenWritingVROperator,
}


def make_operator(task: str, seed: int = 0) -> ScriptedOperator:
    """The scripted bilateral operator for `task`; raises ValueError listing the available ones."""
    try:
        return OPERATORS[task](seed=seed)
    except KeyError:
        raise ValueError(f"no scripted operator for task {task!r}; available: {sorted(OPERATORS)}") from None


def make_vr_operator(task: str, seed: int = 0) -> ScriptedPoseOperator:
    """The scripted VR (pose) operator for `task`; raises ValueError listing the available ones."""
    try:
        return VR_OPERATORS[task](seed=seed)
    except KeyError:
        raise ValueError(f"no scripted VR operator for task {task!r}; available: {sorted(VR_OPERATORS)}") from None


__all__ = [
    "OPERATORS",
    "VR_OPERATORS",
    "OperatorInput",
    "ScriptedOperator",
    "ScriptedPoseOperator",
    "make_operator",
    "make_vr_operator",
]
