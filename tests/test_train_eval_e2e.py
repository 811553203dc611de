"""End to end, offline: generate -> stock lerobot-train -> stock lerobot-eval / lerobot-rollout on the twin."""

import json
from pathlib import Path

import pytest

from tests.cli import run_cli

pytestmark = pytest.mark.slow
H, W = 32, 48
# A small ACT (same architecture, smaller sizes) so that training and 50 Hz evaluation take seconds here.
TINY_ACT = [
    "--policy.dim_model=64",
    "--policy.n_heads=2",
    "--policy.dim_feedforward=128",
    "--policy.n_encoder_layers=1",
    "--policy.n_vae_encoder_layers=1",
    "--policy.chunk_size=10",
    "--policy.n_action_steps=5",
]


def _train_tiny(tmp: Path, style: str) -> Path:
    """Generate 2 demonstrations of `style` and train a tiny wrench_act for 3 steps; returns the checkpoint."""
    root = tmp / "dataset"
    gen = run_cli(
        "wrench-act-generate",
        f"--repo-id=local/pipe_{style}",
        f"--root={root}",
        "--num-episodes=2",
        f"--style={style}",
        f"--camera-height={H}",
        f"--camera-width={W}",
        "--vcodec=h264",
    )
    assert gen.returncode == 0, gen.stdout[-3000:]
    train = run_cli(
        "lerobot-train",
        "--policy.type=wrench_act",
        *TINY_ACT,
        *(["--policy.check_feature_layout=false"] if style == "vr" else []),
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        f"--dataset.repo_id=local/pipe_{style}",
        f"--dataset.root={root}",
        "--steps=3",
        "--batch_size=2",
        "--num_workers=0",
        "--save_freq=3",
        "--log_freq=1",
        "--env_eval_freq=0",
        "--wandb.enable=false",
        f"--output_dir={tmp / 'train'}",
    )
    assert train.returncode == 0, train.stdout[-3000:]
    assert "Traceback" not in train.stdout
    return tmp / "train" / "checkpoints" / "last" / "pretrained_model"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _train_tiny(tmp_path_factory.mktemp("pipeline"), "bilateral")


def _eval_one_episode(checkpoint: Path, tmp_path: Path, log: Path, *extra: str):
    """Stock lerobot-eval of `checkpoint`: one 25-step peg episode on the twin, its episode line in `log`."""
    return run_cli(
        "lerobot-eval",
        f"--policy.path={checkpoint}",
        "--policy.device=cpu",
        *extra,
        "--env.type=wrench_act_sim",
        "--env.task=peg_insertion",
        f"--env.camera_height={H}",
        f"--env.camera_width={W}",
        "--env.episode_length=25",
        f"--env.episode_log={log}",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        f"--output_dir={tmp_path / 'eval'}",
    )


def test_lerobot_eval_runs_the_checkpoint_on_the_twin_and_records_contact_forces(
    checkpoint: Path, tmp_path: Path
) -> None:
    log = tmp_path / "episodes.jsonl"
    proc = _eval_one_episode(checkpoint, tmp_path, log)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
    assert 0.0 <= info["overall"]["pc_success"] <= 100.0
    (episode,) = [json.loads(line) for line in log.read_text().splitlines()]
    assert episode["steps"] == 25 and episode["task"] == "peg_insertion"
    assert episode["p99_force_n"] >= 0.0 and episode["max_force_n"] >= episode["p99_force_n"]
    videos = list((tmp_path / "eval" / "videos").rglob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000


def test_lerobot_eval_takes_the_inference_rate_and_latency_knobs_for_a_trained_checkpoint(
    checkpoint: Path, tmp_path: Path
) -> None:
    log = tmp_path / "episodes.jsonl"
    proc = _eval_one_episode(checkpoint, tmp_path, log, "--policy.inference_hz=15", "--policy.inference_latency_s=0.06")
    assert proc.returncode == 0, proc.stdout[-3000:]
    (episode,) = [json.loads(line) for line in log.read_text().splitlines()]
    assert episode["steps"] == 25
    # The checkpoint itself was trained (and saved) with ACT's queue of n_action_steps actions.
    saved = json.loads((checkpoint / "config.json").read_text())
    assert saved.get("inference_hz") is None and saved.get("inference_latency_s", 0.0) == 0.0


def test_vectorised_lerobot_eval_runs_every_scene_once_in_processes_side_by_side(
    checkpoint: Path, tmp_path: Path
) -> None:
    """`--eval.batch_size=2` with LeRobot's async vector env: 3 scenes in two batches, each scene's record once."""
    from wrench_act.scripts.demo import read_episode_log

    log = tmp_path / "episodes.jsonl"
    proc = run_cli(
        "lerobot-eval", f"--policy.path={checkpoint}", "--policy.device=cpu", "--env.type=wrench_act_sim",
        "--env.task=peg_insertion", f"--env.camera_height={H}", f"--env.camera_width={W}", "--env.episode_length=25",
        f"--env.episode_log={log}", "--eval.n_episodes=3", "--eval.batch_size=2", "--eval.use_async_envs=true",
        "--seed=100", f"--output_dir={tmp_path / 'eval'}",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]["n_episodes"] == 3
    logged = [json.loads(line)["seed"] for line in log.read_text().splitlines()]
    assert sorted(logged) == [100, 101, 102, 103]  # the last batch's second scene runs too; lerobot-eval drops it
    assert [e["seed"] for e in read_episode_log(log, 100, 3)] == [100, 101, 102]
    assert all(e["steps"] == 25 for e in read_episode_log(log, 100, 3))


def _rollout(checkpoint: Path):
    """Stock lerobot-rollout of the checkpoint on the follower twin for 1 s at 50 Hz."""
    return run_cli(
        "lerobot-rollout",
        "--robot.type=ur5e_follower",
        f"--robot.camera_height={H}",
        f"--robot.camera_width={W}",
        f"--policy.path={checkpoint}",
        "--policy.device=cpu",
        "--fps=50",
        "--duration=1",
        "--task=Insert the peg into the hole.",
        "--return_to_initial_position=false",
        "--play_sounds=false",
        timeout_s=300,
    )


@pytest.mark.xfail(
    strict=True,
    reason="lerobot 0.6.1 lerobot-rollout keeps only robot features named *.pos / *.vel "
    "(lerobot/rollout/context.py, observation_features_hw and action_features_hw), so it drops the wrench action "
    "and 18 of the 19 state values; strict so that this test says when upstream lifts the filter",
)
def test_lerobot_rollout_drives_the_follower_twin_with_the_checkpoint(checkpoint: Path) -> None:
    proc = _rollout(checkpoint)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout


def test_lerobot_rollout_failure_is_a_clear_error_that_leaves_zero_wrench(checkpoint: Path) -> None:
    """Until upstream keeps our features, rollout must fail loudly and safely, not drive the arm with a stale wrench."""
    proc = _rollout(checkpoint)
    assert proc.returncode != 0
    assert "InvalidWrenchError" in proc.stdout and "holding zero wrench" in proc.stdout
    assert "force mode stopped" in proc.stdout


def test_pose_policy_is_evaluated_by_lerobot_eval_like_a_wrench_policy(tmp_path: Path) -> None:
    checkpoint = _train_tiny(tmp_path, "vr")
    proc = run_cli(
        "lerobot-eval",
        f"--policy.path={checkpoint}",
        "--policy.device=cpu",
        "--env.type=wrench_act_sim",
        "--env.action_space=pose",
        f"--env.camera_height={H}",
        f"--env.camera_width={W}",
        "--env.episode_length=10",
        "--eval.n_episodes=1",
        "--eval.batch_size=1",
        f"--output_dir={tmp_path / 'eval'}",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert json.loads((tmp_path / "eval" / "eval_info.json").read_text())["overall"]["n_episodes"] == 1
