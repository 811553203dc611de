"""Both scripted operator styles solve every twin task (the ingredients of the study's two datasets), and what the
bilateral peg expert's action reads from the error."""

import numpy as np
import pytest

from wrench_act.scripts.scripted_episode import STYLES, run_scripted_episode
from wrench_act.sim.tasks import TASKS


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("task", sorted(TASKS))
def test_scripted_operator_solves_the_task(task: str, style: str) -> None:
    episode = run_scripted_episode(task, style, seed=11)
    assert episode.success, f"{style} operator failed {task} (seed 11)"
    assert episode.sim_time_s < TASKS[task]().time_limit_s


def test_a_scripted_episode_is_not_reset_by_a_pause_of_its_caller() -> None:
    """A benchmark starved of the CPU for longer than the twin's scene-reset gap (0.3 s) still runs one episode:
    a loaded machine must not turn into failed experts."""
    import time

    episodes, steps = [], []

    def pause_once(twin) -> None:
        steps.append(twin.time_s)
        if len(steps) == 150:  # 3 s in, past the twin's shortest episode before a reset
            time.sleep(0.5)
        episodes.append(twin.episode_index)

    episode = run_scripted_episode("peg_insertion", "bilateral", seed=11, on_step=pause_once)
    assert len(steps) > 150 and set(episodes) == {episodes[0]}
    assert episode.success


def test_unknown_style_lists_the_available_ones() -> None:
    with pytest.raises(ValueError, match="bilateral"):
        run_scripted_episode("peg_insertion", "telepathy", seed=0)


@pytest.mark.parametrize("task", ["peg_insertion", "connector_insertion"])
def test_the_bilateral_peg_expert_pushes_towards_its_aim_at_least_1_n_per_mm_off_it(task: str) -> None:
    """At rest at the hover height, 2 mm beside the hole (the aim exact): the hand pushes towards the aim with at
    least 1 N per mm of error, so that a policy's push that is 1 N off leaves the peg within 1 mm of the aim (a
    250 N/m hand left it 4 mm off, and the peg policy's failures touched down there)."""
    from wrench_act.sim.operators import make_operator
    from wrench_act.sim.operators.base import OperatorInput

    operator = make_operator(task)
    operator.params.aim_noise_m = 0.0
    hole = np.array([0.5, 0.0, 0.1])
    tip = hole + np.array([0.002, 0.0, operator.params.hover_height_m])
    goal = {"hole_top": hole, "peg_tip": tip, "tool_rotation": np.eye(3)}
    wrench, _ = operator.act(OperatorInput(0.0, np.r_[tip, 0.0, 0.0, 0.0], np.zeros(6), np.zeros(6), 0.0, goal))
    assert wrench[0] <= -2.0 and abs(wrench[1]) < 1e-9, wrench[:3]
