"""`wrench-act-rollout`: a trained checkpoint on `ur5e_follower` at 50 Hz, on the twin and on the real-arm driver
against `wrench-act-fake-ur`, and the rollout loop's safety when the policy stalls."""

import json
import time
from pathlib import Path

import numpy as np
import pytest

from tests.cli import interrupt_after, run_cli
from tests.fake_ur import REAL_TIME_ON_SHARED_CORES, TEST_DRIVER, dashboard, fake_ur
from wrench_act.features import CAMERA_NAMES, STATE_NAMES, WRENCH_ACTION_NAMES

pytestmark = pytest.mark.slow

HEIGHT, WIDTH = 32, 48
FAKE_HOST = "127.0.0.81"
CONFIGS = Path(__file__).resolve().parents[1] / "configs"


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A wrench_act policy trained for 2 steps on 2 scripted demonstrations (its actions are what it learned in 2
    steps; the rollout's mechanics are what these tests pin)."""
    tmp = tmp_path_factory.mktemp("policy")
    proc = run_cli(
        "wrench-act-generate", "--repo-id=local/peg", f"--root={tmp / 'data'}", "--num-episodes=2",
        f"--camera-height={HEIGHT}", f"--camera-width={WIDTH}",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    proc = run_cli(
        "lerobot-train", f"--config_path={CONFIGS / 'train_wrench_act_cpu_smoke.json'}",
        "--dataset.repo_id=local/peg", f"--dataset.root={tmp / 'data'}", "--steps=2", "--save_freq=2",
        "--batch_size=2", f"--output_dir={tmp / 'train'}",
    )
    assert proc.returncode == 0, proc.stdout[-3000:]
    return tmp / "train" / "checkpoints" / "last" / "pretrained_model"


def rollout_args(checkpoint: Path, root: Path, timing: Path, episodes: int, seconds: float) -> list[str]:
    return [
        "--robot.type=ur5e_follower", f"--robot.camera_height={HEIGHT}", f"--robot.camera_width={WIDTH}",
        f"--policy.path={checkpoint}", "--dataset.repo_id=local/rollout_peg", f"--dataset.root={root}",
        "--dataset.fps=50", f"--dataset.num_episodes={episodes}", f"--dataset.episode_time_s={seconds}",
        "--dataset.single_task=Insert the peg into the hole.", "--dataset.push_to_hub=false",
        "--dataset.rgb_encoder.vcodec=h264", f"--timing_log_path={timing}",
    ]


def assert_rollout_dataset(root: Path, episodes: int, frames: int) -> None:
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("local/rollout_peg", root=root)
    assert ds.num_episodes == episodes
    assert ds.meta.features["action"]["names"] == list(WRENCH_ACTION_NAMES)
    assert ds.meta.features["observation.state"]["names"] == list(STATE_NAMES)
    for name in CAMERA_NAMES:
        assert ds.meta.features[f"observation.images.{name}"]["shape"] == (HEIGHT, WIDTH, 3)
    assert ds.num_frames == frames, "one frame per control period served"
    actions = np.stack([ds[i]["action"].numpy() for i in range(0, ds.num_frames, 5)])
    assert np.isfinite(actions).all()
    assert np.abs(actions[:, :6]).max() > 0.0, "the policy's wrenches were recorded, not only released steps"


def test_rollout_on_the_twin_records_a_dataset_of_the_policy_s_actions(checkpoint: Path, tmp_path: Path) -> None:
    timing = tmp_path / "timing.json"
    # 2 s episodes: on a loaded 2-core VM one inference of the niced policy process takes up to about 0.8 s.
    proc = run_cli("wrench-act-rollout", *rollout_args(checkpoint, tmp_path / "rollout", timing, 2, 2.0),
                   "--inference.mode=async")
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "Traceback" not in proc.stdout

    episodes = json.loads(timing.read_text())["episodes"]
    assert len(episodes) == 2, episodes
    # 2 s at 50 Hz: 100 periods, each served (one frame) or counted missed (an overloaded 2-core VM skips some).
    assert all(e["steps"] + e["deadline_misses"] >= 100 and e["steps"] >= 50 for e in episodes), episodes
    assert all(e["reinference_hz"] > 0.0 for e in episodes), episodes
    assert_rollout_dataset(tmp_path / "rollout", episodes=2, frames=sum(e["steps"] for e in episodes))


def test_rollout_runs_the_checkpoint_on_the_onnxruntime_engine_at_50_hz_sync(checkpoint: Path, tmp_path: Path) -> None:
    """`--engine.backend=onnxruntime`: the same LeRobot checkpoint, exported on load, re-inferred every period."""
    timing = tmp_path / "timing.json"
    proc = run_cli("wrench-act-rollout", *rollout_args(checkpoint, tmp_path / "rollout", timing, 1, 1.0),
                   "--inference.mode=sync", "--inference.inference_hz=50", "--engine.backend=onnxruntime")
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "engine onnxruntime" in proc.stdout, proc.stdout[-4000:]
    (episode,) = json.loads(timing.read_text())["episodes"]
    assert episode["reinference_hz"] > 0.0, episode
    assert_rollout_dataset(tmp_path / "rollout", episodes=1, frames=episode["steps"])


@REAL_TIME_ON_SHARED_CORES
def test_rollout_through_the_real_driver_against_the_fake_ur_controller(checkpoint: Path, tmp_path: Path) -> None:
    """The same command on `--robot.backend=ur_rtde`: the unmodified ur_rtde wheel, the driver process, the fake's
    cameras; between its two episodes the F/T sensor is re-zeroed at rest; at the end force mode is stopped on the
    controller."""
    robot = json.loads((CONFIGS / "record_fake_pair.json").read_text())["robot"]  # the shipped fake-pair robot
    robot.update(robot_ip=FAKE_HOST, camera_height=HEIGHT, camera_width=WIDTH)
    for camera in robot["cameras"].values():
        camera.update(host=FAKE_HOST, width=WIDTH, height=HEIGHT)
    # The fake, the rollout, its policy process and the encoder share 2 cores: loose dead-man limits.
    robot["ur_rtde"] = {"max_cycle_gap_s": 0.5, "max_stream_age_s": 0.5, "controller_watchdog_hz": 2.0, **TEST_DRIVER}
    robot["calibration_dir"] = str(tmp_path / "follower_calibration")
    config_path = tmp_path / "rollout_fake.json"
    config_path.write_text(json.dumps({"robot": robot}))
    with fake_ur(FAKE_HOST, tmp_path / "fake_ur.log", "--camera-width", str(WIDTH)):
        check = run_cli(  # the bring-up step the rollout requires of a real follower: the payload check
            "lerobot-calibrate", f"--config_path={CONFIGS / 'calibrate_fake_follower.json'}",
            f"--robot.robot_ip={FAKE_HOST}", f"--robot.calibration_dir={robot['calibration_dir']}",
            "--robot.ur_rtde.max_cycle_gap_s=0.5", "--robot.ur_rtde.controller_watchdog_hz=2.0", timeout_s=180,
        )  # fmt: skip
        assert check.returncode == 0, check.stdout[-3000:]
        zeroings_before = _fake_status()["ft_zeroings"]  # the check's own connection zeroed the sensor too
        args = [a for a in rollout_args(checkpoint, tmp_path / "rollout", tmp_path / "timing.json", 2, 2.0)
                if not a.startswith(("--robot.type", "--robot.camera"))]
        proc = run_cli(
            "wrench-act-rollout", f"--config_path={config_path}", *args, "--inference.mode=async",
            "--dataset.reset_time_s=1.0",
        )  # fmt: skip
        status = _fake_status()
    assert proc.returncode == 0, proc.stdout[-4000:]
    episodes = json.loads((tmp_path / "timing.json").read_text())["episodes"]
    assert_rollout_dataset(tmp_path / "rollout", episodes=2, frames=sum(e["steps"] for e in episodes))
    assert status["motion"] != "force", f"force mode outlived the rollout: {status}"
    # Zeroed on connect, and again after the reset phase, the arm released to zero wrench and come to rest.
    assert int(status["ft_zeroings"]) - int(zeroings_before) == 2, (zeroings_before, status, proc.stdout[-4000:])


def _fake_status() -> dict[str, str]:
    """The fake controller's `fake status` dashboard reply as name -> value."""
    words = dashboard(FAKE_HOST, "fake status").split()[1:]
    return dict(zip(words[::2], words[1::2], strict=False))


def test_a_rollout_on_a_real_follower_without_a_saved_payload_check_is_refused_before_anything_connects(
    checkpoint: Path, tmp_path: Path
) -> None:
    """Nobody holds the arm in a rollout, so a wrong payload would move it as the tool turns: with an empty
    calibration folder the command stops in one line naming lerobot-calibrate, before it loads the policy, connects
    an arm (none answers on 127.0.0.9) or creates a dataset."""
    robot = json.loads((CONFIGS / "record_fake_pair.json").read_text())["robot"]
    robot.update(robot_ip="127.0.0.9", calibration_dir=str(tmp_path / "no_checks"))
    config_path = tmp_path / "rollout_real.json"
    config_path.write_text(json.dumps({"robot": robot}))
    root = tmp_path / "rollout"
    args = [a for a in rollout_args(checkpoint, root, tmp_path / "timing.json", 1, 1.0) if not a.startswith("--robot.")]
    proc = run_cli("wrench-act-rollout", f"--config_path={config_path}", *args, timeout_s=120)
    errors = [line for line in proc.stdout.splitlines() if line.startswith("wrench-act-rollout: error:")]
    assert proc.returncode == 2 and len(errors) == 1, proc.stdout[-3000:]
    assert "lerobot-calibrate --robot.type=ur5e_follower --robot.backend=ur_rtde" in errors[0], errors[0]
    assert "Traceback" not in proc.stdout and "policy ready" not in proc.stdout, proc.stdout[-3000:]
    assert not root.exists()


def test_ctrl_c_mid_episode_stops_force_mode_and_keeps_the_saved_episodes(checkpoint: Path, tmp_path: Path) -> None:
    """SIGINT (Ctrl-C) during episode 2 of 3: force mode stops, episode 1 stays in a dataset stock LeRobotDataset
    reads, and the command ends with one line and the shell's SIGINT status, without a traceback."""
    from lerobot.datasets import LeRobotDataset

    root, log = tmp_path / "rollout", tmp_path / "rollout.log"
    args = rollout_args(checkpoint, root, tmp_path / "timing.json", 3, 3.0)
    status = interrupt_after("wrench-act-rollout", [*args, "--inference.mode=async"], log, "episode 0: ")
    text = log.read_text()
    assert status == 130, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    assert "force mode stopped" in text, text[-3000:]
    assert text.strip().splitlines()[-1] == "wrench-act-rollout: interrupted; the episode in progress was dropped"
    ds = LeRobotDataset("local/rollout_peg", root=root)
    assert ds.num_episodes == 1
    assert ds[ds.num_frames - 1]["episode_index"].item() == 0


def test_stalled_policy_releases_the_arm_to_zero_wrench_plus_damping(make_follower) -> None:
    """The stand-in policy pushes 5 N along +x, then stalls 1 s on its 4th inference: with a 0.2 s age limit the
    loop releases the arm, so force mode gets only the damping -Kd xdot (braking, opposite to the motion), and the
    recorded action of each released step is zero wrench."""
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from wrench_act.rollout.loop import run_episode
    from wrench_act.rollout.schedule import AsyncSchedule, InferenceSchedule
    from wrench_act.sim.config_twin import TwinPhysics

    calls = {"n": 0}

    def push_then_stall(observation) -> np.ndarray:
        calls["n"] += 1
        time.sleep(1.0 if calls["n"] == 4 else 0.03)
        chunk = np.zeros((50, 7))
        chunk[:, 0] = 5.0
        return chunk

    robot = make_follower(cameras=True, twin_physics=TwinPhysics(clock="wall"))
    features = {
        **hw_to_dataset_features(robot.action_features, "action", True),
        **hw_to_dataset_features(robot.observation_features, "observation", True),
    }
    frames: list[tuple[float, float, float]] = []

    def on_frame(frame: dict) -> None:
        state = robot.arm.read_state()
        frames.append((float(frame["action"][0]), float(state.commanded_wrench[0]), float(state.tcp_twist[0])))

    schedule = AsyncSchedule(push_then_stall, InferenceSchedule(mode="async", max_action_age_s=0.2), time.monotonic)
    try:
        timing = run_episode(robot, schedule, features, 50.0, 1.5, on_frame=on_frame)
    finally:
        schedule.close()

    assert timing.stale_steps >= 20, timing.summary()
    released = [f for f in frames if f[0] == 0.0][5:]  # a few steps in: the arm is braking
    assert released, frames
    kd = robot.config.wrench_law.kd_linear_ns_m[0]
    for action_fx, commanded_fx, vx in released:
        assert commanded_fx == pytest.approx(-kd * vx, abs=0.05), (commanded_fx, vx)
    assert any(vx > 1e-3 for *_, vx in released), "the 5 N push had the arm moving when the policy stalled"


@REAL_TIME_ON_SHARED_CORES
def test_slow_first_camera_frame_comes_before_the_episode_clock(make_follower) -> None:
    """A camera whose first frame takes 150 ms (a RealSense starting, a twin camera thread creating its OpenGL
    context): the loop observes before time zero, so the first periods still meet their deadlines. Observed at time
    zero instead, the 150 ms would overrun periods 0-6 whatever the load; a training run beside this test made
    period 2 miss once in a rehearsal, hence the reruns."""
    from lerobot.utils.feature_utils import hw_to_dataset_features

    from wrench_act.rollout.loop import run_episode
    from wrench_act.rollout.schedule import InferenceSchedule, SyncSchedule
    from wrench_act.sim.config_twin import TwinPhysics

    robot = make_follower(cameras=True, twin_physics=TwinPhysics(clock="wall"))
    observe, calls = robot.get_observation, {"n": 0}

    def slow_first_frame() -> dict:
        calls["n"] += 1
        if calls["n"] == 1:
            time.sleep(0.15)
        return observe()

    robot.get_observation = slow_first_frame
    features = {
        **hw_to_dataset_features(robot.action_features, "action", True),
        **hw_to_dataset_features(robot.observation_features, "observation", True),
    }
    schedule = SyncSchedule(lambda observation: np.zeros((50, 7)), InferenceSchedule(mode="sync"), time.monotonic)
    timing = run_episode(robot, schedule, features, 50.0, 0.5)
    assert timing.steps >= 20 and not {0, 1, 2} & set(timing.missed_periods), timing.summary()
