"""Action-space conversion through the impedance model: exact inverse, round trips, replay on the twin."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.cli import run_cli
from wrench_act.control.impedance import ImpedanceGains, impedance_wrench, pose_error
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.conversion import pose_to_wrench, wrench_to_pose
from wrench_act.features import POSE_ACTION_NAMES, STATE_NAMES
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig

DT = 0.02


def _trajectory(n: int = 80) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth pointing-down TCP path with a pose target leading it by a few mm and a few mrad."""
    t = np.arange(n) * DT
    poses = np.zeros((n, 6))
    poses[:, 0] = 0.45 + 0.03 * np.sin(t)
    poses[:, 1] = 0.02 * np.cos(1.3 * t)
    poses[:, 2] = 0.15 - 0.02 * t
    poses[:, 3:] = np.array([np.pi * 0.7071, -np.pi * 0.7071, 0.0]) + 0.05 * np.sin(t)[:, None] * [1, 0.5, 0.2]
    twists = np.gradient(poses, DT, axis=0)
    targets = poses + np.concatenate([0.004 * np.ones((n, 3)), 0.01 * np.ones((n, 3))], axis=1)
    return targets, poses, twists


def test_pose_to_wrench_evaluates_the_impedance_model() -> None:
    targets, poses, twists = _trajectory()
    gains = ImpedanceGains()
    wrench = pose_to_wrench(targets, poses, twists, gains, DT)
    k = 10
    twist_des = pose_error(targets[k], targets[k - 1]) / DT
    np.testing.assert_allclose(wrench[k], impedance_wrench(targets[k], poses[k], twist_des, twists[k], gains))
    # 4 mm of position error at 500 N/m is 2 N of spring force, plus damping.
    assert abs(wrench[0, 0] - (500.0 * 0.004 - 20.0 * twists[0, 0])) < 1e-9


@pytest.mark.parametrize("law", [None, WrenchLawGains()])
def test_wrench_to_pose_is_the_exact_argmin_and_round_trips(law) -> None:
    targets, poses, twists = _trajectory()
    gains = ImpedanceGains()
    law_kd = None if law is None else law.as_vector()
    wrench = pose_to_wrench(targets, poses, twists, gains, DT, law_kd)
    recovered = wrench_to_pose(wrench, poses, twists, gains, DT, law_kd)
    np.testing.assert_allclose(recovered[:, :3], targets[:, :3], atol=1e-9)  # translation: exact
    np.testing.assert_allclose(recovered[:, 3:], targets[:, 3:], atol=2e-4)  # rotation: first-order composition
    # And the recovered poses reproduce the wrench: the argmin's residual is ~0.
    np.testing.assert_allclose(
        pose_to_wrench(recovered, poses, twists, gains, DT, law_kd)[:, :3], wrench[:, :3], atol=1e-6
    )


def _replay(root: Path, repo_id: str, action_space: str, seed: int) -> tuple[float, bool]:
    """Replay episode 0's actions on a fresh twin of the same seed: max TCP deviation (m) and success."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset(repo_id, root=root)
    table = ds.hf_dataset.with_format("numpy")
    episode = np.asarray(table["episode_index"]) == 0
    actions, states = np.stack(table["action"])[episode], np.stack(table["observation.state"])[episode]
    names = ds.meta.features["action"]["names"]
    robot = UR5eFollower(
        UR5eFollowerConfig(
            seed=seed, action_space=action_space, camera_height=16, camera_width=16, twin_id=f"replay-{repo_id}"
        )
    )
    robot.connect()
    robot.cameras = {}
    deviation = 0.0
    for action, recorded in zip(actions, states, strict=True):
        obs = robot.get_observation()
        xyz = np.array([obs[n] for n in STATE_NAMES[:3]])
        deviation = max(deviation, float(np.linalg.norm(xyz - recorded[:3])))
        robot.send_action(dict(zip(names, action.tolist(), strict=True)))
    success = robot.arm.twin.is_success()
    robot.disconnect()
    return deviation, success


@pytest.mark.slow
def test_bilateral_dataset_converted_to_pose_replays_the_recorded_trajectory(tmp_path: Path) -> None:
    src, dst = tmp_path / "bilateral", tmp_path / "pose"
    gen = run_cli(
        "wrench-act-generate",
        "--repo-id=local/conv_src",
        f"--root={src}",
        "--num-episodes=1",
        "--seed=3",
        "--camera-height=16",
        "--camera-width=16",
        "--vcodec=h264",
    )
    assert gen.returncode == 0, gen.stdout[-2000:]
    conv = run_cli(
        "wrench-act-convert",
        "--src-repo-id=local/conv_src",
        f"--src-root={src}",
        "--dst-repo-id=local/conv_dst",
        f"--dst-root={dst}",
    )
    assert conv.returncode == 0, conv.stdout[-2000:]
    info = json.loads((dst / "meta" / "info.json").read_text())
    assert info["features"]["action"]["names"] == list(POSE_ACTION_NAMES)
    assert (
        info["features"]["observation.state"]
        == json.loads((src / "meta" / "info.json").read_text())["features"]["observation.state"]
    )
    made = json.loads((dst / "meta" / "wrench_act_conversion.json").read_text())
    assert made["source"]["action_space"] == "wrench" and made["gains"]["kp_linear_n_m"] == [500.0] * 3
    stats = json.loads((dst / "meta" / "stats.json").read_text())
    assert len(stats["action"]["mean"]) == 7
    # The recorded wrench replays the trajectory: the twin is deterministic, but the dataset stores float32 actions
    # and the peg's wall contacts in the 0.05 mm fit amplify that rounding to a fraction of a millimetre ...
    original, ok = _replay(src, "local/conv_src", "wrench", seed=3)
    assert original < 0.001 and ok
    # ... and the converted pose targets, executed by the impedance controller, follow it and still insert the peg.
    # While searching, the operator slides the peg on the block, where stick-slip amplifies the difference between
    # the controller's 500 Hz position feedback and a wrench held for 20 ms: 0.7-2.8 mm on seeds 3-6, inside the
    # search's 3.5 mm ring.
    deviation, ok = _replay(dst, "local/conv_dst", "pose", seed=3)
    assert deviation < 0.0035 and ok, f"deviated {deviation * 1e3:.2f} mm, inserted: {ok}"
