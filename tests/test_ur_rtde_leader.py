"""The real leader driver (servoL mirroring, Axia80 handle) against two `wrench-act-fake-ur` processes.

The leader fake runs without its scripted person here: `fake push` puts a known hand wrench (base frame at the
TCP) on its handle, and the fake serves what the handle's Net F/T then reads (sensor frame, about its origin).
"""

import time

import numpy as np
import pytest

from tests.cli import wait_until
from tests.fake_ur import dashboard, fake_ur
from wrench_act.cameras import fake_ur_cameras
from wrench_act.drivers.config_ur_rtde import LeaderSettings, UrRtdeSettings
from wrench_act.drivers.netft import FTSensorFault, FTSensorStale, FTTareRefused
from wrench_act.errors import SafetyFaultError
from wrench_act.features import WRENCH_NAMES
from wrench_act.teleop.ur5e_bilateral_leader import UR5eBilateralLeader, UR5eBilateralLeaderConfig

FOLLOWER, LEADER = "127.0.0.51", "127.0.0.52"
PERIOD_S = 0.02
DEADBAND_N = LeaderSettings().force_deadband_n
# Three processes with 500 Hz loops share this 2-core VM here (stalls of 110 ms seen): the dead-man limits are
# loosened so that a scheduling stall never stops an arm mid-test (the follower's own faults are pinned in
# test_ur_rtde_faults.py; the handle sensor's stall is still detected, at 0.3 s).
LOOSE_FOLLOWER = UrRtdeSettings(max_cycle_gap_s=0.5, max_stream_age_s=0.5, controller_watchdog_hz=2.0)
LOOSE_LEADER = LeaderSettings(sensor_stale_after_s=0.3, max_cycle_gap_s=0.5, controller_watchdog_hz=2.0)


@pytest.fixture(scope="module")
def fakes(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("fake_leader")
    with fake_ur(FOLLOWER, tmp / "follower.log"), fake_ur(LEADER, tmp / "leader.log", "--role", "leader"):
        yield


@pytest.fixture
def pair(fakes, make_follower):
    """Teleop first, then the robot, as lerobot-record connects them; both disconnected at the end."""
    for host in (FOLLOWER, LEADER):
        dashboard(host, "fake clear_stops")
    dashboard(LEADER, "fake push 0 0 0 0 0 0")
    dashboard(LEADER, "fake netft_status 0")
    dashboard(LEADER, "fake netft_resume")
    dashboard(FOLLOWER, "fake reset 0")
    teleop = UR5eBilateralLeader(
        UR5eBilateralLeaderConfig(backend="ur_rtde", leader_ip=LEADER, follower_ip=FOLLOWER, leader=LOOSE_LEADER)
    )
    teleop.connect()
    robot = make_follower(
        backend="ur_rtde", robot_ip=FOLLOWER, ur_rtde=LOOSE_FOLLOWER, camera_configs=fake_ur_cameras(FOLLOWER, 32, 32)
    )
    yield teleop, robot
    # The follower first, as lerobot-record does: ur_rtde's disconnect holds the GIL for 0.5 s per interface.
    if robot.is_connected:
        robot.disconnect()
    if teleop.is_connected:
        teleop.disconnect()


def teleoperate(teleop, robot, seconds: float) -> list[dict]:
    """The lerobot-record loop at 50 Hz: the leader's action goes to the follower; the actions."""
    actions = []
    for _ in range(round(seconds / PERIOD_S)):
        action = teleop.get_action()
        robot.send_action(action)
        actions.append(action)
        time.sleep(PERIOD_S)
    return actions


@pytest.mark.parametrize(
    "push",
    [
        pytest.param((0.0, 0.0, -10.0, 0.0, 0.0, 0.0), id="down_10N"),
        pytest.param((4.0, -3.0, 0.0, 0.0, 0.0, 0.0), id="sideways_5N"),
        pytest.param((0.0, 0.0, 0.0, 0.0, 0.0, 0.5), id="twist_tz_0.5Nm"),
    ],
)
def test_known_push_on_the_handle_becomes_that_follower_wrench(pair, push) -> None:
    teleop, robot = pair
    assert dashboard(LEADER, "fake push " + " ".join(map(str, push))).startswith("fake: pushing")
    time.sleep(0.1)
    action = np.array([teleop.get_action()[name] for name in WRENCH_NAMES])

    # The operator pushes the handle; the follower is asked to apply that wrench to its environment (base frame):
    # pushing the handle down is fz < 0, the sign the follower's own F/T shows when it presses on the table.
    expected = np.asarray(push)
    force_norm = np.linalg.norm(expected[:3])
    if force_norm > 0:
        expected[:3] *= (force_norm - DEADBAND_N) / force_norm
    else:
        expected[5] -= np.sign(expected[5]) * LeaderSettings().torque_deadband_nm
    np.testing.assert_allclose(action, expected, atol=0.05)


def test_leader_mirrors_the_follower_moving_under_the_handle_push(pair) -> None:
    teleop, robot = pair
    dashboard(LEADER, "fake push 5 0 0 0 0 0")
    teleoperate(teleop, robot, 1.0)
    dashboard(LEADER, "fake push 0 0 0 0 0 0")
    teleoperate(teleop, robot, 0.5)

    follower = teleop.arm.read_follower_state().tcp_pose
    leader = teleop.arm.read_state().tcp_pose
    assert follower[0] > 0.47, f"the follower did not move along +x under the push (x = {follower[0]:.3f} m)"
    assert np.linalg.norm(leader[:3] - follower[:3]) < 0.003, f"leader {leader[:3]} vs follower {follower[:3]}"


@pytest.mark.parametrize(
    ("command", "error_type", "named"),
    [
        pytest.param("fake netft_pause", FTSensorStale, "no sample", id="sensor_stream_stops"),
        pytest.param("fake netft_status 0x80000000", FTSensorFault, "0x80000000", id="sensor_status_fault"),
    ],
)
def test_handle_sensor_fault_is_a_clear_error_and_the_follower_falls_back_to_zero_wrench(
    pair, command, error_type, named
) -> None:
    teleop, robot = pair
    dashboard(LEADER, "fake push 0 0 -5 0 0 0")
    teleoperate(teleop, robot, 0.3)
    assert dashboard(LEADER, command).startswith("fake:")
    start = time.monotonic()
    with pytest.raises(error_type, match=named) as error:
        while time.monotonic() - start < 2.0:
            teleop.get_action()
            time.sleep(0.005)
    assert LEADER in str(error.value)
    assert time.monotonic() - start < 2 * LOOSE_LEADER.sensor_stale_after_s + 0.1

    # No fresh action reaches the follower: its watchdog replaces the held push with zero wrench plus damping.
    time.sleep(0.3)
    state = robot.arm.read_state()
    assert np.linalg.norm(state.commanded_wrench) < 0.5, f"follower still commands {state.commanded_wrench}"
    assert state.watchdog_tripped


def test_leader_stops_mirroring_a_follower_in_protective_stop(pair) -> None:
    teleop, robot = pair
    teleoperate(teleop, robot, 0.2)
    dashboard(FOLLOWER, "fake protective_stop")
    time.sleep(0.2)
    with pytest.raises(SafetyFaultError, match="follower stopped"):
        teleop.get_action()
    status = dashboard(LEADER, "fake status")
    assert "motion servo" not in status, f"the leader still servos: {status}"


def test_leader_latches_a_fault_when_the_follower_s_program_stops(pair) -> None:
    """The follower's driver ends its program (here: it disconnects): the leader stops servoing, and its next
    action is an error naming why, not a handle push that no follower executes."""
    teleop, robot = pair
    teleoperate(teleop, robot, 0.2)
    robot.disconnect()
    wait_until(lambda: "motion servo" not in dashboard(LEADER, "fake status"), 2.0, "the leader to stop servoing")
    with pytest.raises(SafetyFaultError, match="follower's program stopped"):
        teleop.get_action()


def test_a_hand_shaking_the_handle_refuses_the_tare_with_its_own_error(fakes) -> None:
    """Connecting while a hand rests on the handle and shakes it: the tare is refused and says why (a safety
    fault naming the tare, not a lost link), and the leader is left without a program running."""
    dashboard(LEADER, "fake clear_stops")
    dashboard(LEADER, "fake push 0 0 0 0 0 0")
    assert dashboard(LEADER, "fake tremor 1.0").startswith("fake: tremor")
    teleop = UR5eBilateralLeader(
        UR5eBilateralLeaderConfig(backend="ur_rtde", leader_ip=LEADER, follower_ip=FOLLOWER, leader=LOOSE_LEADER)
    )
    try:
        with pytest.raises(FTTareRefused, match="tare refused"):
            teleop.connect()
    finally:
        dashboard(LEADER, "fake tremor 0")
    assert not teleop.is_connected
    assert "motion servo" not in dashboard(LEADER, "fake status")
