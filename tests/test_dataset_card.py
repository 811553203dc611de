"""Every twin dataset carries the hub card a stranger needs to reuse it: the task and its success rule, how it was
collected and by which operator, the action space and any conversion with its gains, the task's tolerances, the
camera sizes and the episode count, in LeRobot's own card template."""

import re
from pathlib import Path

import pytest

from tests.cli import run_cli

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def datasets(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    tmp = tmp_path_factory.mktemp("cards")
    src, dst = tmp / "bilateral", tmp / "pose"
    generated = run_cli(
        "wrench-act-generate", "--repo-id=local/card_src", f"--root={src}", "--num-episodes=1", "--seed=3",
        "--camera-height=16", "--camera-width=24", "--vcodec=h264",
    )  # fmt: skip
    assert generated.returncode == 0, generated.stdout[-2000:]
    converted = run_cli(
        "wrench-act-convert", "--src-repo-id=local/card_src", f"--src-root={src}", "--dst-repo-id=local/card_dst",
        f"--dst-root={dst}",
    )  # fmt: skip
    assert converted.returncode == 0, converted.stdout[-2000:]
    return src, dst


def _header_tags(card: str) -> list[str]:
    header = card.split("---")[1]
    return re.findall(r"^- (\S+)$", header.split("tags:")[1].split("task_categories:")[0], flags=re.MULTILINE)


def test_a_generated_dataset_carries_a_card_saying_what_it_holds_and_how_it_was_made(datasets) -> None:
    card = (datasets[0] / "README.md").read_text()
    assert {"LeRobot", "wrench-act", "peg_insertion", "bilateral", "wrench-actions"} <= set(_header_tags(card))
    assert "This dataset was created using [LeRobot]" in card  # LeRobot's template, filled in
    assert "Success rule: the peg tip is at least `success_depth_m` below the hole entrance" in card
    assert "bilateral teleoperation: the person pushes the leader arm's handle" in card
    assert "scripted, `PegInsertionOperator`" in card
    assert "| `clearance_m` |" in card and "| `lateral_tolerance_m` | 0.002 |" in card
    assert re.search(r"\| cameras \| top 16 x 24, side 16 x 24, wrist 16 x 24 \|", card)
    assert "| disturbance |" not in card  # demonstrations without a push say nothing of one
    assert re.search(r"\| episodes \| 1 \(the operator succeeded in 1 of \d+ attempts\) \|", card)
    assert "`wrench.fx`, `wrench.fy`, `wrench.fz`, `wrench.tx`, `wrench.ty`, `wrench.tz`, `gripper.pos`" in card
    assert "Wrench-ACT: Enhancing Robot Policies for Contact Rich Behavior" in card  # the paper and its citation
    assert '"total_episodes": 1' in card  # LeRobot's dataset structure section


def test_a_converted_dataset_card_names_its_source_the_impedance_model_and_its_gains(datasets) -> None:
    card = (datasets[1] / "README.md").read_text()
    assert {"peg_insertion", "bilateral", "pose-actions"} <= set(_header_tags(card))
    assert "converted from the wrench actions of `local/card_src`" in card
    assert "w = Kp (x_des - x) + Kd (xdot_des - xdot)" in card
    assert "| `kp_linear_n_m` | [500.0, 500.0, 500.0] |" in card
    assert "`ee.x`, `ee.y`, `ee.z`" in card
    assert "scripted, `PegInsertionOperator`" in card  # who collected the source demonstrations
    assert re.search(r"\| episodes \| 1 \(", card)
