"""`wrench-act-generate` writes what lerobot-record writes, fast, resumably, from seeded scenes."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli import BIN, default_sigint, run_cli, wait_until
from wrench_act.features import STATE_NAMES

pytestmark = pytest.mark.slow
H, W = 32, 48


def _schema(root: Path) -> dict:
    info = json.loads((root / "meta" / "info.json").read_text())
    return {"fps": info["fps"], "robot_type": info["robot_type"], "features": info["features"]}


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("gen") / "ds"
    proc = run_cli(
        "wrench-act-generate",
        "--repo-id=local/gen_test",
        f"--root={root}",
        "--num-episodes=2",
        "--seed=10",
        f"--camera-height={H}",
        f"--camera-width={W}",
        "--vcodec=h264",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout
    (root.parent / "console.txt").write_text(proc.stdout)
    return root


def test_generator_console_is_one_progress_bar_without_ffmpeg_chatter(generated: Path) -> None:
    """LeRobot hands logging back to FFmpeg at INFO after each video: x264 settings, muxer passes, `Map:` bars."""
    console = (generated.parent / "console.txt").read_text()
    assert "demos" in console  # the generator's own progress bar
    for chatter in ("libx264", "[mp4 @", "h264_mp4toannexb", "Map:"):
        assert chatter not in console, chatter


def test_generated_dataset_has_exactly_the_schema_lerobot_record_writes(generated: Path, tmp_path: Path) -> None:
    recorded = tmp_path / "recorded"
    proc = run_cli(
        "lerobot-record",
        "--robot.type=ur5e_follower",
        f"--robot.camera_height={H}",
        f"--robot.camera_width={W}",
        "--teleop.type=ur5e_bilateral_leader",
        "--dataset.repo_id=local/rec_schema",
        f"--dataset.root={recorded}",
        "--dataset.fps=50",
        "--dataset.num_episodes=1",
        "--dataset.episode_time_s=1",
        "--dataset.reset_time_s=0",
        "--dataset.single_task=Insert the peg into the hole.",
        "--dataset.push_to_hub=false",
        "--dataset.no_stamp=true",
        "--dataset.rgb_encoder.vcodec=h264",
        "--play_sounds=false",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert _schema(generated) == _schema(recorded)


def test_generated_episodes_are_successful_demonstrations(generated: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("local/gen_test", root=generated)
    assert ds.num_episodes == 2
    progress = json.loads((generated / "meta" / "wrench_act_generation.json").read_text())
    kept = [a for a in progress["attempts"] if a["success"]]
    assert len(kept) == 2 and kept[0]["seed"] == 10
    z = STATE_NAMES.index("ee.z")
    episodes = np.array(ds.hf_dataset["episode_index"])
    states = np.stack(ds.hf_dataset["observation.state"])
    for ep in range(2):
        # The peg tip starts 0.08 m above the hole entrance and ends inserted >= 0.02 m: the TCP drops >= 0.1 m.
        assert states[episodes == ep][0][z] - states[episodes == ep][-1][z] >= 0.1
    assert ds[0]["task"] == "Insert the peg into the hole."


def test_rerunning_with_more_episodes_resumes_with_the_next_seeds(generated: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    before = json.loads((generated / "meta" / "wrench_act_generation.json").read_text())
    proc = run_cli(
        "wrench-act-generate",
        "--repo-id=local/gen_test",
        f"--root={generated}",
        "--num-episodes=3",
        "--seed=10",
        f"--camera-height={H}",
        f"--camera-width={W}",
        "--vcodec=h264",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    after = json.loads((generated / "meta" / "wrench_act_generation.json").read_text())
    assert after["attempts"][: len(before["attempts"])] == before["attempts"]
    assert after["attempts"][len(before["attempts"])]["seed"] == 10 + len(before["attempts"])
    assert LeRobotDataset("local/gen_test", root=generated).num_episodes == 3


def test_resuming_with_another_seed_is_refused(generated: Path) -> None:
    proc = run_cli("wrench-act-generate", "--repo-id=local/gen_test", f"--root={generated}", "--seed=99")
    assert proc.returncode == 2 and "cannot be resumed" in proc.stdout.splitlines()[-1]
    assert "Traceback" not in proc.stdout


def _episodes(root: Path) -> list[dict[str, np.ndarray]]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    table = LeRobotDataset("local/gen_test", root=root).hf_dataset.with_format("numpy")
    index = np.asarray(table["episode_index"])
    return [
        {key: np.stack(table[key])[index == e] for key in ("action", "observation.state")}
        for e in np.unique(index)
    ]


def test_interrupted_generation_keeps_its_episodes_and_resumes_to_the_uninterrupted_dataset(tmp_path: Path) -> None:
    """SIGINT while the second episode is being written; the rerun resumes, and the dataset equals, episode for
    episode, one generated without the interruption."""
    import os
    import signal
    import subprocess

    args = ["--repo-id=local/gen_test", "--num-episodes=3", "--seed=20", f"--camera-height={H}",
            f"--camera-width={W}", "--vcodec=h264"]
    reference = run_cli("wrench-act-generate", f"--root={tmp_path / 'reference'}", *args)
    assert reference.returncode == 0, reference.stdout[-3000:]

    root = tmp_path / "interrupted"
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    proc = subprocess.Popen([str(BIN / "wrench-act-generate"), f"--root={root}", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, preexec_fn=default_sigint)
    progress = root / "meta" / "wrench_act_generation.json"

    def saved_attempts() -> int:
        return len(json.loads(progress.read_text() or "{}").get("attempts", [])) if progress.exists() else 0

    wait_until(lambda: saved_attempts() >= 1, 120.0, "the first saved episode")
    saved_before = saved_attempts()
    proc.send_signal(signal.SIGINT)
    output, _ = proc.communicate(timeout=60)
    assert proc.returncode == 130, f"the interruption ends the run with the shell's SIGINT status: {output[-3000:]}"
    assert output.strip().splitlines()[-1] == "wrench-act-generate: interrupted", output[-2000:]
    kept = json.loads(progress.read_text())["attempts"]
    assert saved_before <= len(kept) < 3, "every episode saved before the interruption is kept, the rest are not"
    on_disk = json.loads((root / "meta" / "info.json").read_text())["total_episodes"]
    assert on_disk == sum(a["success"] for a in kept), "the progress file and the dataset agree"

    resumed = run_cli("wrench-act-generate", f"--root={root}", *args)
    assert resumed.returncode == 0, resumed.stdout[-3000:]
    expected, got = _episodes(tmp_path / "reference"), _episodes(root)
    assert len(got) == len(expected) == 3
    for e, (a, b) in enumerate(zip(expected, got, strict=True)):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"episode {e} {key}")


def test_hub_push_goes_to_the_network_boundary_and_keeps_the_dataset(tmp_path: Path) -> None:
    """Offline, the real push path reaches the hub API and fails cleanly; the local dataset stays complete."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "ds"
    proc = run_cli(
        "wrench-act-generate",
        "--repo-id=wrench-act-tests/push_probe",
        f"--root={root}",
        "--num-episodes=1",
        f"--camera-height={H}",
        f"--camera-width={W}",
        "--vcodec=h264",
        "--push-to-hub",
    )
    assert proc.returncode != 0
    assert "pushing wrench-act-tests/push_probe to the Hugging Face hub failed" in proc.stdout
    assert "OfflineModeIsEnabled" in proc.stdout and "huggingface.co" in proc.stdout
    assert LeRobotDataset("wrench-act-tests/push_probe", root=root).num_episodes == 1
    assert "wrench-act" in (root / "README.md").read_text()  # the card it would have pushed is on disk
