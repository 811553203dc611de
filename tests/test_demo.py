"""`wrench-act-demo`, the README's main job: generate, stock lerobot-train, stock lerobot-eval, one report."""

import json
import re
from pathlib import Path

import pytest

from tests.cli import run_cli

pytestmark = pytest.mark.slow
SMALL = [
    "--episodes=2", "--pretrain-steps=2", "--camera-height=32", "--camera-width=48", "--batch-size=2",
    "--eval-episodes=1",
]


def test_demo_trains_evaluates_and_reports_and_never_reuses_a_policy_of_other_steps(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    proc = run_cli("wrench-act-demo", f"--output-dir={out}", "--train-steps=2", *SMALL)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout
    assert re.search(r"success rate: [01]/1 = \d+ % \(95 % Wilson CI \d+-\d+ %\)", proc.stdout)
    assert (out / "report.md").read_text().startswith("# wrench-act demo: peg_insertion")
    episodes = [json.loads(line) for line in (out / "eval" / "episodes.jsonl").read_text().splitlines()]
    assert len(episodes) == 1 and episodes[0]["seed"] == 100_000  # evaluation scenes are not training scenes
    assert (
        json.loads((out / "train" / "checkpoints" / "last" / "training_state" / "training_step.json").read_text())[
            "step"
        ]
        == 2
    )
    # Two shards, one per core, with disjoint scenes, merged into one dataset that stock LeRobot reads.
    shards = json.loads((out / "dataset" / "meta" / "wrench_act_shards.json").read_text())
    assert [s["seed"] for s in shards] == [0, 10_000] and not (out / "shards").exists()
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    dataset = LeRobotDataset("local/peg_insertion_bilateral_wrench", root=out / "dataset", video_backend="pyav")
    assert dataset.num_episodes == 2
    assert dataset.num_frames == sum(a["frames"] for s in shards for a in s["attempts"] if a["success"])
    # The policy starts from the pretrained backbone, and sees only the robot's state and the cameras.
    checkpoint = out / "train" / "checkpoints" / "last" / "pretrained_model"
    train_cfg = json.loads((checkpoint / "train_config.json").read_text())
    assert train_cfg["policy"]["pretrained_backbone_weights_path"] == str(out / "backbone" / "wrist.safetensors")
    assert "observation.environment_state" not in train_cfg["policy"]["input_features"]

    # Asking for more training in the same folder must not evaluate the 2-step policy under a 3-step label.
    again = run_cli("wrench-act-demo", f"--output-dir={out}", "--train-steps=3", *SMALL)
    assert again.returncode != 0
    assert "holds a policy trained for 2 steps, not the 3 asked for" in again.stdout
