"""Training beyond one process: stock `lerobot-train` data-parallel through `accelerate launch`, as on a
multi-GPU machine, smoke-tested here on the CPU with two processes on the gloo backend."""

import os
import subprocess
from pathlib import Path

import pytest

from tests.cli import generate_dataset
from wrench_act.package_files import packaged_config
from wrench_act.scripts.demo import parse_args, train_command


@pytest.mark.slow
def test_lerobot_train_runs_data_parallel_in_two_gloo_processes_through_accelerate_launch(tmp_path: Path) -> None:
    generate_dataset(tmp_path / "data", "local/ddp", 2, 0, 16, 16)
    out = tmp_path / "train"
    command = [
        *train_command(2), f"--config_path={packaged_config('train_wrench_act_cpu_smoke.json')}",
        "--dataset.repo_id=local/ddp", f"--dataset.root={tmp_path / 'data'}", "--steps=2", "--save_freq=2",
        "--batch_size=1", "--num_workers=0", "--policy.device=cpu", f"--output_dir={out}",
    ]  # fmt: skip
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    proc = subprocess.run(command, capture_output=True, text=True, timeout=600, env=env)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-3000:]
    assert "Effective batch size: 1 x 2 = 2" in log  # two processes, each with its share of the batch
    assert "[rank1]" in log  # the second process joined the gloo process group
    assert (out / "checkpoints" / "last" / "pretrained_model" / "model.safetensors").exists()


def test_one_process_trains_with_lerobot_train_itself() -> None:
    assert [Path(part).name for part in train_command(1)] == ["lerobot-train"]


def test_the_recipes_batch_must_split_evenly_across_the_training_processes(capsys) -> None:
    with pytest.raises(SystemExit):
        parse_args(["--task=peg_insertion", "--batch_size=8", "--train_processes=3"])
    assert "argument --train_processes: the batch of 8 does not split into 3" in capsys.readouterr().err
