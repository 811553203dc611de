"""Every `wrench-act-*` command refuses bad input before any work: exit status 2, the last line of its output
names the argument, no traceback, no hub request, and no file created.

The first case of each command runs the installed console script in a subprocess; the others call the same
`main` in this process, which is what the console script runs (a subprocess would only add LeRobot's import)."""

import importlib
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.cli import BIN

MAINS = {
    "wrench-act-generate": "wrench_act.scripts.generate",
    "wrench-act-generate-study": "wrench_act.scripts.generate_study",
    "wrench-act-convert": "wrench_act.scripts.convert",
    "wrench-act-demo": "wrench_act.scripts.demo",
    "wrench-act-pretrain-backbone": "wrench_act.scripts.pretrain_backbone",
    "wrench-act-fake-ur": "wrench_act.scripts.fake_ur",
    "wrench-act-rollout": "wrench_act.scripts.rollout",
}

G = ["--repo_id=local/x", "--root={tmp}/new"]
C = ["--src_repo_id=local/a", "--src_root={tmp}/dataset", "--dst_repo_id=local/b", "--dst_root={tmp}/new"]
R = [
    "--robot.type=ur5e_follower", "--dataset.repo_id=local/rollout_x", "--dataset.root={tmp}/new",
    "--dataset.single_task=x",
]
P = ["--repo_id=local/a", "--root={tmp}/dataset", "--output={tmp}/new/wrist.safetensors"]
CASES = [
    ("wrench-act-generate", [*G, "--task=bad"], "--task"),
    # The earlier argparse spellings still parse, for one release.
    ("wrench-act-generate", ["--repo-id", "local/x", "--root={tmp}/new", "--num-episodes", "-3"], "--num_episodes"),
    ("wrench-act-generate-study", ["--root={tmp}/new", "--tasks", "peg_insertion", "bad"], "--tasks"),
    ("wrench-act-generate", [*G, "--style=bad"], "--style"),
    ("wrench-act-generate", [*G, "--num_episodes=-3"], "--num_episodes"),
    ("wrench-act-generate", [*G, "--camera_height=0"], "--camera_height"),
    ("wrench-act-generate", ["--repo_id=local/x", "--root={tmp}/other"], "--root"),
    ("wrench-act-generate", ["--repo_id=local/x", "--root={tmp}/a_file/sub"], "--root"),
    ("wrench-act-generate-study", ["--root={tmp}/new", "--num_episodes=0"], "--num_episodes"),
    ("wrench-act-generate-study", ["--root={tmp}/new", "--jobs=0"], "--jobs"),
    ("wrench-act-generate-study", ["--root={tmp}/new", "--tasks", "bad"], "--tasks"),
    ("wrench-act-convert", [*C[:1], "--src_root=/nonexistent", *C[2:]], "--src_root"),
    ("wrench-act-convert", [*C[:1], "--src_root={tmp}/other", *C[2:]], "--src_root"),
    ("wrench-act-convert", [*C[:3], "--dst_root={tmp}/other"], "--dst_root"),
    ("wrench-act-convert", [*C, "--kp_linear=-1"], "--kp_linear"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--episodes=0"], "--episodes"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--train_steps=0"], "--train_steps"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--eval_episodes=-1"], "--eval_episodes"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--n_action_steps=51"], "--n_action_steps"),
    ("wrench-act-demo", ["--output_dir={tmp}/other"], "--output_dir"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--train_config=/nonexistent.json"], "--train_config"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--pretrain_camera=top", "--train_config={tmp}/wrist_only.json"],
     "--pretrain_camera"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--gen_jobs=20"], "--eval_seed"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--backbone=shared", "--eval_seed=50010"], "--eval_seed"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--backbone=shared", "--camera_height=32"], "--backbone"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--policy_style=pose"], "--policy_style"),
    ("wrench-act-demo", ["--output_dir={tmp}/new", "--recipes=/nonexistent.json"], "--recipes"),
    ("wrench-act-pretrain-backbone", [*P[:1], "--root=/nonexistent", *P[2:]], "--root"),
    ("wrench-act-pretrain-backbone", [*P[:2], "--output={tmp}/new/wrist.pth"], "--output"),
    ("wrench-act-pretrain-backbone", [*P[:2], "--output={tmp}/a_file"], "--output"),
    ("wrench-act-pretrain-backbone", [*P, "--steps=0"], "--steps"),
    ("wrench-act-pretrain-backbone", [*P, "--camera=bad"], "--camera"),
    ("wrench-act-fake-ur", ["--host=10.0.0.1"], "--host"),
    ("wrench-act-fake-ur", ["--camera_height=0"], "--camera_height"),
    ("wrench-act-rollout", [*R, "--policy.path=/nonexistent"], "--policy.path"),
    ("wrench-act-rollout", [*R, "--policy.path={tmp}/dataset", "--inference.mode=bad"], "--inference.mode"),
    ("wrench-act-rollout", [*R, "--policy.path={tmp}/dataset", "--dataset.num_episodes=0"], "--dataset.num_episodes"),
    ("wrench-act-rollout", [*R, "--policy.path={tmp}/dataset", "--inference.inference_hz=0"],
     "--inference.inference_hz"),
    ("wrench-act-rollout", [*R, "--policy.path={tmp}/dataset", "--inference.max_action_age_s=0.001"],
     "--inference.max_action_age_s"),
    ("wrench-act-rollout", [*R, "--policy.path={tmp}/dataset", "--dataset.fps=30"], "--dataset.fps"),
    ("wrench-act-rollout", [*R[:2], "--dataset.root={tmp}/other", *R[3:], "--policy.path={tmp}/dataset"],
     "--dataset.root"),
]




def _params() -> list:
    """Each case once; the first of each command as a (slow) subprocess of the installed console script."""
    seen, params = set(), []
    for command, args, argument in CASES:
        in_subprocess = command not in seen
        seen.add(command)
        marks = [pytest.mark.slow] if in_subprocess else []
        name = f"{command}{args[-1]}{' (console script)' if in_subprocess else ''}"
        params.append(pytest.param(command, args, argument, in_subprocess, marks=marks, id=name))
    return params


def _snapshot(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


def _run_console_script(command: str, args: list[str], cwd: Path) -> tuple[int, str]:
    env = {**os.environ, "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1", "MUJOCO_GL": "egl"}
    env.pop("WRENCH_ACT_DEBUG", None)
    proc = subprocess.run(
        [str(BIN / command), *args], cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        timeout=120, check=False,
    )
    return proc.returncode, proc.stdout


def _run_main(command: str, args: list[str], monkeypatch: pytest.MonkeyPatch, capfd) -> tuple[int, str]:
    monkeypatch.delenv("WRENCH_ACT_DEBUG", raising=False)
    monkeypatch.setattr(sys, "argv", [command, *args])  # wrench-act-rollout's draccus parser reads sys.argv
    module = importlib.import_module(MAINS[command])
    with pytest.raises(SystemExit) as exited:
        module.main() if command == "wrench-act-rollout" else module.main(args)
    captured = capfd.readouterr()
    return exited.value.code, captured.out + captured.err


@pytest.mark.parametrize(("command", "args", "argument", "in_subprocess"), _params())
def test_bad_input_is_one_line_naming_the_argument_with_exit_status_2(
    command, args, argument, in_subprocess, tmp_path, monkeypatch, capfd
) -> None:
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("something else")
    (tmp_path / "a_file").write_text("a file, not a folder")
    (tmp_path / "wrist_only.json").write_text('{"policy": {"type": "wrench_act", "camera_names": ["wrist"]}}')
    (tmp_path / "dataset" / "meta").mkdir(parents=True)
    (tmp_path / "dataset" / "meta" / "info.json").write_text("{}")
    before = _snapshot(tmp_path)
    args = [a.format(tmp=tmp_path) for a in args]
    monkeypatch.chdir(tmp_path)
    if in_subprocess:
        code, output = _run_console_script(command, args, tmp_path)
    else:
        code, output = _run_main(command, args, monkeypatch, capfd)
    lines = [line for line in output.splitlines() if line.strip()]

    assert code == 2, output[-2000:]
    assert lines and "error" in lines[-1] and argument in lines[-1], output[-2000:]
    assert "Traceback" not in output
    assert "huggingface.co" not in output
    assert _snapshot(tmp_path) == before, "bad input created files"
