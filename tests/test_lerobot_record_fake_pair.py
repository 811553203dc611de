"""End to end on the real-arm path: stock `lerobot-record` with `--robot.backend=ur_rtde --teleop.backend=ur_rtde`
against two `wrench-act-fake-ur` processes (follower and leader with its scripted person), through the unmodified
ur_rtde wheel, the Net F/T reader, the Robotiq client and the fake's camera server."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from tests.cli import BIN, run_cli
from tests.fake_ur import REAL_TIME_ON_SHARED_CORES, TEST_DRIVER, dashboard, fake_ur
from wrench_act.features import CAMERA_NAMES, POSE_ACTION_NAMES, STATE_NAMES, WRENCH_ACTION_NAMES

pytestmark = [pytest.mark.slow, REAL_TIME_ON_SHARED_CORES]

FOLLOWER, LEADER = "127.0.0.41", "127.0.0.42"
VR_PAGE_HOST, VR_PAGE_PORT = "127.0.0.43", 4443
HEIGHT, WIDTH, FPS, EPISODE_S = 48, 64, 50, 4
RECORDING_ATTEMPTS = 3
CONFIG = Path(__file__).resolve().parents[1] / "configs" / "record_fake_pair.json"
CALIBRATE_CONFIG = CONFIG.with_name("calibrate_fake_follower.json")


def _config(tmp: Path, repo_id: str, num_episodes: int) -> Path:
    """The shipped fake-pair config, pointed at this test's loopback addresses and image size."""
    config = json.loads(CONFIG.read_text())
    robot, teleop, dataset = config["robot"], config["teleop"], config["dataset"]
    robot.update(
        robot_ip=FOLLOWER, camera_height=HEIGHT, camera_width=WIDTH, calibration_dir=str(tmp / "follower_calibration")
    )
    for camera in robot["cameras"].values():
        camera.update(host=FOLLOWER, width=WIDTH, height=HEIGHT, fps=FPS)
    teleop.update(leader_ip=LEADER, follower_ip=FOLLOWER, calibration_dir=str(tmp / "leader_calibration"))
    # Both fakes, the recorder, its encoder and the test share 2 cores here: dead-man limits of 0.5 s keep a
    # scheduling stall from ending a recording (the faults themselves are pinned in test_ur_rtde_*.py).
    robot["ur_rtde"] = {"max_cycle_gap_s": 0.5, "max_stream_age_s": 0.5, "controller_watchdog_hz": 2.0, **TEST_DRIVER}
    teleop["leader"] = {"sensor_stale_after_s": 0.5, "max_cycle_gap_s": 0.5, "controller_watchdog_hz": 2.0}
    dataset.update(
        repo_id=repo_id,
        root=str(tmp / repo_id.split("/")[1]),
        fps=FPS,
        episode_time_s=EPISODE_S,
        reset_time_s=0.5,
        num_episodes=num_episodes,
        push_to_hub=False,
    )
    path = tmp / f"{repo_id.split('/')[1]}.json"
    path.write_text(json.dumps(config))
    return path


def _check_followers_payload(tmp: Path) -> None:
    """The bring-up step lerobot-record requires of a real follower: the stock lerobot-calibrate with the shipped
    payload-check config saves the check where the recording looks for it."""
    proc = run_cli(
        "lerobot-calibrate",
        f"--config_path={CALIBRATE_CONFIG}",
        f"--robot.robot_ip={FOLLOWER}",
        f"--robot.calibration_dir={tmp / 'follower_calibration'}",
        "--robot.ur_rtde.max_cycle_gap_s=0.5",
        "--robot.ur_rtde.controller_watchdog_hz=2.0",
        timeout_s=180,
    )
    assert proc.returncode == 0, proc.stdout[-3000:]


@pytest.fixture(scope="module")
def pair(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("fake_pair")
    with fake_ur(FOLLOWER, tmp / "follower.log", "--camera-height", str(HEIGHT), "--camera-width", str(WIDTH)):
        with fake_ur(LEADER, tmp / "leader.log", "--role", "leader", "--follower-host", FOLLOWER):
            _check_followers_payload(tmp)
            yield tmp


@pytest.fixture(scope="module")
def recording(pair: Path) -> dict:
    """One recording, tried up to three times: the tests' reruns reuse this module fixture, so a recording that a
    shared-core stall faulted is retried here (a fresh dataset folder each time); a wrong path fails all three."""
    config = _config(pair, "local/fake_pair", num_episodes=2)
    root = pair / "fake_pair"
    for attempt in range(RECORDING_ATTEMPTS):
        proc = run_cli("lerobot-record", f"--config_path={config}", "--dataset.rgb_encoder.vcodec=h264", timeout_s=300)
        if proc.returncode == 0:
            break
        print(f"recording attempt {attempt + 1} failed:\n{proc.stdout[-1500:]}")
        shutil.rmtree(root, ignore_errors=True)
    return {"proc": proc, "root": root}


def test_record_through_two_fake_controllers_exits_cleanly(recording: dict) -> None:
    proc = recording["proc"]
    assert proc.returncode == 0, proc.stdout[-4000:]
    assert "Traceback" not in proc.stdout, proc.stdout[-4000:]


def test_record_calibrates_the_leaders_handle_when_none_is_saved(recording: dict, pair: Path) -> None:
    """No handle calibration was saved, so lerobot-record's `teleop.connect()` ran it (the scripted person keeps
    hands off until the follower is in force mode) and saved the fake's 0.4 kg handle where it was told to."""
    teleop_id = json.loads(CONFIG.read_text())["teleop"]["id"]
    saved = json.loads((pair / "leader_calibration" / f"{teleop_id}.json").read_text())
    assert saved["mass_kg"] == pytest.approx(0.4, abs=0.01), saved
    assert saved["residual_force_n"] < 0.05, saved


def test_fake_pair_dataset_has_the_twin_backends_schema(recording: dict) -> None:
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("local/fake_pair", root=recording["root"])
    features = ds.meta.features
    assert features["observation.state"]["names"] == list(STATE_NAMES)
    assert features["action"]["names"] == list(WRENCH_ACTION_NAMES)
    for name in CAMERA_NAMES:
        assert tuple(features[f"observation.images.{name}"]["shape"]) == (HEIGHT, WIDTH, 3)
    assert ds.meta.total_episodes == 2
    frame = ds[ds.num_frames - 1]
    assert frame["observation.images.top"].shape == (3, HEIGHT, WIDTH)


def test_fake_pair_actions_are_the_persons_pushes_and_the_follower_feels_them(recording: dict) -> None:
    from lerobot.datasets import LeRobotDataset

    ds = LeRobotDataset("local/fake_pair", root=recording["root"])
    actions = np.stack([ds.hf_dataset[i]["action"].numpy() for i in range(ds.num_frames)])
    states = np.stack([ds.hf_dataset[i]["observation.state"].numpy() for i in range(ds.num_frames)])
    fz = WRENCH_ACTION_NAMES.index("wrench.fz")
    # The scripted person pushes the peg down through the leader's handle: the recorded action is that push.
    assert actions[:, fz].min() < -2.0, f"no downward push recorded (min fz {actions[:, fz].min():.2f} N)"
    z = STATE_NAMES.index("ee.z")
    assert np.ptp(states[:, z]) > 0.01, "the follower did not move under the recorded wrenches"


def test_record_keeps_saved_episodes_when_the_follower_protective_stops(pair: Path) -> None:
    """A protective stop in the second episode: lerobot-record stops with our error naming it, force mode is off,
    and the episode saved before the fault is intact on disk."""
    import os
    import subprocess
    import time

    from lerobot.datasets import LeRobotDataset

    config = _config(pair, "local/fake_pair_fault", num_episodes=3)
    log_path = pair / "record_fault.log"
    env = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", "HF_DATASETS_OFFLINE": "1"}
    command = [str(BIN / "lerobot-record"), f"--config_path={config}", "--dataset.rgb_encoder.vcodec=h264"]
    with log_path.open("w") as log:
        proc = subprocess.Popen(command, stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            deadline = time.monotonic() + 120
            while "Recording episode 1" not in log_path.read_text():
                assert proc.poll() is None, log_path.read_text()[-3000:]
                assert time.monotonic() < deadline, "the second episode never started"
                time.sleep(0.1)
            time.sleep(1.0)
            assert dashboard(FOLLOWER, "fake protective_stop").startswith("fake:")
            returncode = proc.wait(timeout=120)
            status = dashboard(FOLLOWER, "fake status")  # before the stops are cleared below
        finally:
            if proc.poll() is None:
                proc.kill()
            dashboard(FOLLOWER, "fake clear_stops")
    output = log_path.read_text()
    assert returncode != 0
    assert "protective stop" in output, output[-3000:]
    assert "motion idle" in status or "motion stopping" in status, f"force mode still on after the fault: {status}"
    ds = LeRobotDataset("local/fake_pair_fault", root=pair / "fake_pair_fault")
    assert ds.meta.total_episodes == 1, "the episode recorded before the fault was lost"
    ds[ds.num_frames - 1]  # its last frame decodes


def test_webxr_page_records_pose_demonstrations_through_the_real_driver(pair: Path) -> None:
    """The shipped fake VR config: a loopback client speaking the WebXR page's messages drives the follower
    through the ur_rtde driver in the pose action space; 3 cm of forward hand motion (the robot's +y with the
    saved calibration) shows in the recorded actions and the arm's path."""
    from lerobot.datasets import LeRobotDataset

    from tests.webxr_page import record_moving_forward
    from wrench_act.teleop.ur5e_vr_pose.ur5e_vr_pose import YAW_KEY

    config = json.loads((CONFIG.parent / "record_fake_vr.json").read_text())
    robot, teleop, dataset = config["robot"], config["teleop"], config["dataset"]
    # The pair's payload check: the same arm and tool.
    robot.update(
        robot_ip=FOLLOWER, camera_height=HEIGHT, camera_width=WIDTH, calibration_dir=str(pair / "follower_calibration")
    )
    for camera in robot["cameras"].values():
        camera.update(host=FOLLOWER, width=WIDTH, height=HEIGHT, fps=FPS)
    robot["ur_rtde"] = {"max_cycle_gap_s": 0.5, "max_stream_age_s": 0.5, "controller_watchdog_hz": 2.0, **TEST_DRIVER}
    calibration = pair / "vr_calibration"
    calibration.mkdir(exist_ok=True)
    (calibration / f"{teleop['id']}.json").write_text(json.dumps({YAW_KEY: np.pi / 2}))
    teleop.update(follower_ip=FOLLOWER, calibration_dir=str(calibration))
    teleop["webxr"]["server"].update(host=VR_PAGE_HOST, port=VR_PAGE_PORT, tls=False)
    dataset.update(
        repo_id="local/fake_vr",
        root=str(pair / "fake_vr"),
        fps=FPS,
        episode_time_s=EPISODE_S,
        reset_time_s=0.5,
        num_episodes=1,
        push_to_hub=False,
    )
    path = pair / "fake_vr.json"
    path.write_text(json.dumps(config))
    assert dashboard(FOLLOWER, "fake reset 0").startswith("fake: scene reset")  # away from the last task's hole

    command = [BIN / "lerobot-record", f"--config_path={path}", "--dataset.rgb_encoder.vcodec=h264"]
    url = f"ws://{VR_PAGE_HOST}:{VR_PAGE_PORT}/ws"
    returncode, output = record_moving_forward(command, pair / "record_vr.log", url, 0.03, 1.0)
    assert returncode == 0 and "Traceback" not in output, output[-4000:]
    ds = LeRobotDataset("local/fake_vr", root=pair / "fake_vr")
    assert ds.meta.features["action"]["names"] == list(POSE_ACTION_NAMES)
    assert ds.meta.features["observation.state"]["names"] == list(STATE_NAMES)
    actions = np.stack([ds.hf_dataset[i]["action"].numpy() for i in (0, ds.num_frames - 1)])
    np.testing.assert_allclose(actions[1, :3] - actions[0, :3], [0.0, 0.03, 0.0], atol=3e-3)
    y = STATE_NAMES.index("ee.y")
    moved = ds.hf_dataset[ds.num_frames - 1]["observation.state"][y] - ds.hf_dataset[0]["observation.state"][y]
    assert 0.02 < float(moved) < 0.04, f"the follower moved {float(moved) * 100:.1f} cm along +y, not ~3 cm"
