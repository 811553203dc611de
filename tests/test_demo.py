"""`wrench-act-demo`, the README's main job: generate, stock lerobot-train, stock lerobot-eval, one report."""

import json
import re
from pathlib import Path

import pytest

from tests.cli import run_cli

pytestmark = pytest.mark.slow
SMALL = [
    "--episodes=2",
    "--pretrain-steps=2",
    "--camera-height=32",
    "--camera-width=48",
    "--batch-size=2",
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
    # Trained with bf16 autocast where the CPU has bf16 instructions; evaluated in float32, as the robot runs it.
    from wrench_act.policies.wrench_act.mixed_precision import cpu_has_native_bf16

    assert train_cfg["policy"]["use_amp"] is cpu_has_native_bf16()
    assert "'use_amp': False" in (out / "eval.log").read_text()
    # What was measured, and how, in one file: the recipe, the seeds, the outcome and where the code came from.
    result = json.loads((out / "result.json").read_text())
    assert (result["task"], result["policy"], result["action_space"]) == ("peg_insertion", "BW", "wrench")
    assert result["seeds"]["evaluation"] == [100_000, 100_000]
    assert result["seeds"]["demonstration_attempts"] == [[0, 0], [10_000, 10_000]]
    assert result["eval"]["episodes"] == 1 and 0.0 <= result["eval"]["wilson95"][0] <= result["eval"]["wilson95"][1]
    assert result["recipe"]["train_steps"] == 2 and result["versions"]["lerobot"] == "0.6.1"
    assert result["commit"] and result["backbone"]["start"] == "own"
    # Where each episode ended, in the peg task's terms (a 2-step policy does not insert it).
    assert set(result["eval"]["episodes_detail"][0]["outcome"]) == {"insertion_depth_mm", "lateral_error_mm"}
    if not result["eval"]["successes"]:
        assert result["eval"]["median_outcome_of_failures"] == result["eval"]["episodes_detail"][0]["outcome"]

    # Asking for more training in the same folder must not evaluate the 2-step policy under a 3-step label.
    again = run_cli("wrench-act-demo", f"--output-dir={out}", "--train-steps=3", *SMALL)
    assert again.returncode != 0
    assert "holds a policy trained for 2 steps, not the 3 asked for" in again.stdout


def test_the_other_action_space_trains_on_the_impedance_models_conversion_of_the_same_demonstrations(
    tmp_path: Path,
) -> None:
    """BP: bilateral demonstrations, pose actions. The policy trains on the demonstrations converted through the
    impedance model and is evaluated with pose actions; the result names it and where its data came from."""
    from wrench_act.features import POSE_ACTION_NAMES

    out = tmp_path / "bp"
    proc = run_cli("wrench-act-demo", f"--output-dir={out}", "--train-steps=2", "--action-space=pose", *SMALL)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "converting the demonstrations to pose actions" in proc.stdout
    result = json.loads((out / "result.json").read_text())
    assert (result["policy"], result["policy_style"], result["action_space"]) == ("BP", "bilateral", "pose")
    assert result["converted_from"] == {
        "repo_id": "local/peg_insertion_bilateral_wrench", "root": str(out / "dataset"), "episodes": 2
    }  # fmt: skip
    train_cfg = json.loads(
        (out / "train" / "checkpoints" / "last" / "pretrained_model" / "train_config.json").read_text()
    )
    assert train_cfg["dataset"]["root"] == str(out / "dataset_pose")
    assert train_cfg["policy"]["action_names"] == list(POSE_ACTION_NAMES)
    info = json.loads((out / "dataset_pose" / "meta" / "info.json").read_text())
    assert info["features"]["action"]["names"] == list(POSE_ACTION_NAMES) and info["total_episodes"] == 2
    assert len((out / "eval" / "episodes.jsonl").read_text().splitlines()) == 1


def _tiny_recipes(path: Path) -> Path:
    """The packaged recipes at test scale, every task starting from a shared backbone of two small datasets."""
    from wrench_act.package_files import packaged_config

    recipes = json.loads(packaged_config("learning_recipes.json").read_text())
    recipes["default"].update(
        backbone="shared", episodes=2, camera_height=32, camera_width=48, train_steps=2, batch_size=2, eval_episodes=1
    )
    recipes["shared_backbone"].update(
        tasks=["peg_insertion"], episodes=2, camera_height=32, camera_width=48,
        pretraining={**recipes["shared_backbone"]["pretraining"], "steps": 2, "batch_size": 4, "frame_stride": 10},
    )  # fmt: skip
    path.write_text(json.dumps(recipes))
    return path


def test_vr_style_trains_a_pose_policy_and_both_styles_share_the_machine_s_backbone(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from wrench_act.features import POSE_ACTION_NAMES

    monkeypatch.setenv("WRENCH_ACT_CACHE", str(tmp_path / "cache"))
    recipes = _tiny_recipes(tmp_path / "recipes.json")
    results = tmp_path / "results"
    common = [f"--recipes={recipes}", f"--results-dir={results}", "--task=peg_insertion"]

    vp = run_cli("wrench-act-demo", f"--output-dir={tmp_path / 'vp'}", "--policy-style=vr", *common)
    assert vp.returncode == 0, vp.stdout[-3000:]
    assert "building (once per machine) the shared backbone" in vp.stdout
    bw = run_cli("wrench-act-demo", f"--output-dir={tmp_path / 'bw'}", *common)
    assert bw.returncode == 0, bw.stdout[-3000:]
    assert "reusing the shared backbone" in bw.stdout

    recorded = json.loads((results / "peg_insertion.json").read_text())["policies"]
    assert sorted(recorded) == ["BW", "VP"]
    assert recorded["VP"]["action_space"] == "pose" and recorded["BW"]["action_space"] == "wrench"
    assert recorded["VP"]["backbone"]["built_this_run"] and not recorded["BW"]["backbone"]["built_this_run"]
    assert recorded["VP"]["backbone"]["path"] == recorded["BW"]["backbone"]["path"]
    assert recorded["VP"]["recipe"] == recorded["BW"]["recipe"], "one recipe for both policies of a task"
    checkpoint = tmp_path / "vp" / "train" / "checkpoints" / "last" / "pretrained_model"
    vp_cfg = json.loads((checkpoint / "train_config.json").read_text())
    assert vp_cfg["policy"]["action_names"] == list(POSE_ACTION_NAMES)
    assert vp_cfg["policy"]["pretrained_backbone_weights_path"] == recorded["VP"]["backbone"]["path"]
    info = json.loads((tmp_path / "vp" / "dataset" / "meta" / "info.json").read_text())
    assert info["features"]["action"]["names"] == list(POSE_ACTION_NAMES)
    assert "twin.object_positions" not in info["features"], "a shared backbone needs no labels in the run's data"


def test_recorded_task_results_keep_every_policy_and_say_which_run_wrote_them(tmp_path) -> None:
    """A BW then a VP result land in one `<task>.json`: both kept, each with its own provenance, and the file's
    top level carries the commit and command of the run that wrote it last."""
    import json

    from wrench_act.scripts.demo import record_result

    path = tmp_path / "learning" / "peg_insertion.json"
    record_result({"task": "peg_insertion", "policy": "BW", "commit": "aaaa"}, path)
    record_result({"task": "peg_insertion", "policy": "VP", "commit": "bbbb"}, path)
    recorded = json.loads(path.read_text())
    assert {name: r["commit"] for name, r in recorded["policies"].items()} == {"BW": "aaaa", "VP": "bbbb"}
    assert {"commit", "command", "versions", "machine"} <= set(recorded)
