"""Scripted operators: the simulated person at the leader's handle, one module per task."""

from wrench_act.sim.operators.base import OperatorInput, ScriptedOperator
from wrench_act.sim.operators.peg_insertion import PegInsertionOperator

OPERATORS: dict[str, type[ScriptedOperator]] = {"peg_insertion": PegInsertionOperator}


def make_operator(task: str, seed: int = 0) -> ScriptedOperator:
    """The scripted bilateral operator for `task`; raises ValueError listing the available ones."""
    try:
        return OPERATORS[task](seed=seed)
    except KeyError:
        raise ValueError(f"no scripted operator for task {task!r}; available: {sorted(OPERATORS)}") from None


__all__ = ["OPERATORS", "OperatorInput", "ScriptedOperator", "make_operator"]
