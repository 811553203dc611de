"""The `Literal` choices that draccus checks (`wrench_act.choices`) are exactly the code's own sets."""

from typing import get_args

from wrench_act.backends import FOLLOWER_BUILDERS, LEADER_BUILDERS, VR_BACKENDS
from wrench_act.choices import ActionSpace, Backend, TaskName, TwinClock, VRBackend
from wrench_act.features import ACTION_SPACES
from wrench_act.sim.tasks import TASKS


def test_literal_choices_equal_the_sets_the_code_dispatches_on() -> None:
    assert set(get_args(Backend)) == set(FOLLOWER_BUILDERS) == set(LEADER_BUILDERS)
    assert set(get_args(VRBackend)) == set(VR_BACKENDS)
    assert set(get_args(ActionSpace)) == set(ACTION_SPACES)
    assert set(get_args(TaskName)) == set(TASKS)
    assert set(get_args(TwinClock)) == {"lockstep", "wall"}
