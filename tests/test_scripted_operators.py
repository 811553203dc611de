"""Both scripted operator styles solve every twin task (the ingredients of the study's two datasets)."""

import pytest

from wrench_act.scripts.scripted_episode import STYLES, run_scripted_episode
from wrench_act.sim.tasks import TASKS


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("task", sorted(TASKS))
def test_scripted_operator_solves_the_task(task: str, style: str) -> None:
    episode = run_scripted_episode(task, style, seed=11)
    assert episode.success, f"{style} operator failed {task} (seed 11)"
    assert episode.sim_time_s < TASKS[task]().time_limit_s


def test_unknown_style_lists_the_available_ones() -> None:
    with pytest.raises(ValueError, match="bilateral"):
        run_scripted_episode("peg_insertion", "telepathy", seed=0)
