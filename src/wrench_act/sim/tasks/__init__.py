"""Twin tasks: a scene, its randomisation and its physical success rule, one module per task."""

from wrench_act.sim.tasks.base import Task
from wrench_act.sim.tasks.connector_insertion import ConnectorInsertion
from wrench_act.sim.tasks.fan_insertion import FanInsertion
from wrench_act.sim.tasks.fuse_clipping import FuseClipping
from wrench_act.sim.tasks.peg_insertion import PegInsertion
from wrench_act.sim.tasks.pen_writing import PenWriting, PenWritingRaised

TASKS: dict[str, type[Task]] = {
    "peg_insertion": PegInsertion,
    "connector_insertion": ConnectorInsertion,
    "fuse_clipping": FuseClipping,
    "fan_insertion": FanInsertion,
    "pen_writing": PenWriting,
    "pen_writing_raised": PenWritingRaised,
}
# The paper's five tasks, on which demonstrations are collected; `pen_writing_raised` is evaluation only (the
# box-height robustness ablation).
TRAINING_TASKS: tuple[str, ...] = (
    "peg_insertion",
    "connector_insertion",
    "fuse_clipping",
    "fan_insertion",
    "pen_writing",
)


def make_task(name: str) -> Task:
    """The task called `name`; raises ValueError listing the available ones."""
    try:
        return TASKS[name]()
    except KeyError:
        raise ValueError(f"unknown twin task {name!r}; available: {sorted(TASKS)}") from None


__all__ = ["TASKS", "TRAINING_TASKS", "Task", "make_task"]
