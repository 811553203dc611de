"""`wrench-act-generate-study` makes every task's dataset in both styles in one command, resumably, and says what
each cost."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli import BIN, default_sigint, run_cli, wait_until
from wrench_act.dataset_card import GENERATION_FILE
from wrench_act.features import POSE_ACTION_NAMES, WRENCH_ACTION_NAMES
from wrench_act.scripts.generate_study import REPORT_FILE, format_report

pytestmark = pytest.mark.slow


def _study_args(root: Path, episodes: int) -> list[str]:
    return [
        f"--root={root}",
        "--repo-prefix=local/study_",
        f"--num-episodes={episodes}",
        "--tasks=peg_insertion",
        "--camera-height=16",
        "--camera-width=16",
        "--jobs=2",
    ]


def _study(root: Path, episodes: int, *extra: str) -> dict:
    proc = run_cli("wrench-act-generate-study", *_study_args(root, episodes), "--convert", *extra)
    assert proc.returncode == 0, proc.stdout[-3000:]
    assert "Traceback" not in proc.stdout
    return json.loads((root / REPORT_FILE).read_text())["runs"][-1]


def test_study_makes_four_datasets_per_task_and_extends_them_on_rerun(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = tmp_path / "study"
    first = _study(root, episodes=1)
    by_style = {r["style"]: r for r in first["datasets"]}
    assert set(by_style) == {"bilateral", "vr"}
    for style, names in (("bilateral", WRENCH_ACTION_NAMES), ("vr", POSE_ACTION_NAMES)):
        record = by_style[style]
        assert record["repo_id"] == f"local/study_peg_insertion_{style}"
        dataset = LeRobotDataset(record["repo_id"], root=root / f"peg_insertion_{style}")
        assert dataset.num_episodes == 1 and dataset.meta.features["action"]["names"] == list(names)
        assert record["episodes_added"] == 1 and record["sim_s"] > 1.0 and record["wall_s"] > 0.0
        assert record["frames_total"] == dataset.num_frames
    # --convert: each style's data also in the other action space, same episodes (the paper's four conditions).
    converted = {c["repo_id"]: c for c in first["conversions"]}
    for name, names in (("bilateral_pose", POSE_ACTION_NAMES), ("vr_wrench", WRENCH_ACTION_NAMES)):
        dataset = LeRobotDataset(f"local/study_peg_insertion_{name}", root=root / f"peg_insertion_{name}")
        assert dataset.meta.features["action"]["names"] == list(names) and dataset.num_episodes == 1
        assert converted[f"local/study_peg_insertion_{name}"]["converted"]
    # Rerun with more episodes: each dataset continues where it stopped, and the report covers what was added.
    second = _study(root, episodes=2)
    for record in second["datasets"]:
        assert record["episodes_total"] == 2 and record["episodes_added"] == 1
        assert LeRobotDataset(record["repo_id"], root=Path(record["root"])).num_episodes == 2
    assert all(c["converted"] and c["episodes_total"] == 2 for c in second["conversions"])  # re-converted
    assert second["episodes_added"] == 2 and second["machine_min_per_100_episodes"] > 0
    assert len(json.loads((root / REPORT_FILE).read_text())["runs"]) == 2  # the first run's timings are kept
    assert "peg_insertion | vr | 2 |" in format_report(second)


def test_study_refuses_the_evaluation_only_task(tmp_path: Path) -> None:
    proc = run_cli("wrench-act-generate-study", f"--root={tmp_path}", "--tasks=pen_writing_raised")
    assert proc.returncode == 2 and "argument --tasks: 'pen_writing_raised' is not one of" in proc.stdout
    assert not (tmp_path / REPORT_FILE).exists()


def _episodes(root: Path, repo_id: str) -> list[dict[str, np.ndarray]]:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    table = LeRobotDataset(repo_id, root=root).hf_dataset.with_format("numpy")
    index = np.asarray(table["episode_index"])
    return [
        {key: np.stack(table[key])[index == e] for key in ("action", "observation.state")} for e in np.unique(index)
    ]


def test_ctrl_c_keeps_every_saved_episode_and_the_rerun_equals_an_uninterrupted_study(tmp_path: Path) -> None:
    """Ctrl-C as a terminal sends it (to the whole process group) while both workers write: exit 130 with one
    line, no traceback, the saved episodes kept; the rerun finishes, and each dataset equals, episode for episode,
    the one an uninterrupted study makes."""
    import os
    import signal
    import subprocess

    reference = tmp_path / "reference"
    proc = run_cli("wrench-act-generate-study", *_study_args(reference, 2))
    assert proc.returncode == 0, proc.stdout[-3000:]

    root = tmp_path / "interrupted"
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    study = subprocess.Popen(
        [str(BIN / "wrench-act-generate-study"), *_study_args(root, 2)],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
        preexec_fn=default_sigint,
    )
    progress = [root / f"peg_insertion_{style}" / "meta" / GENERATION_FILE for style in ("bilateral", "vr")]
    wait_until(
        lambda: any(p.exists() and json.loads(p.read_text() or "{}").get("attempts") for p in progress),
        180.0,
        "a first saved episode",
    )
    os.killpg(study.pid, signal.SIGINT)
    output, _ = study.communicate(timeout=120)
    assert study.returncode == 130, output[-3000:]
    assert "Traceback" not in output, output[-3000:]
    assert output.strip().splitlines()[-1] == "wrench-act-generate-study: interrupted", output[-2000:]
    for style in ("bilateral", "vr"):
        dataset = root / f"peg_insertion_{style}"
        info = dataset / "meta" / "info.json"
        on_disk = json.loads(info.read_text())["total_episodes"] if info.exists() else 0
        assert f"{dataset} keeps {on_disk} episodes" in output, "each dataset reports the episodes it kept"

    resumed = run_cli("wrench-act-generate-study", *_study_args(root, 2))
    assert resumed.returncode == 0, resumed.stdout[-3000:]
    for style in ("bilateral", "vr"):
        name, repo_id = f"peg_insertion_{style}", f"local/study_peg_insertion_{style}"
        expected, got = _episodes(reference / name, repo_id), _episodes(root / name, repo_id)
        assert len(got) == len(expected) == 2
        for e, (a, b) in enumerate(zip(expected, got, strict=True)):
            for key in a:
                np.testing.assert_array_equal(a[key], b[key], err_msg=f"{style} episode {e} {key}")
