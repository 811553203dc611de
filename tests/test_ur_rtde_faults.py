"""Faults on the real-arm path: the ur_rtde follower driver against `wrench-act-fake-ur`, faults injected at the
controller (dashboard `fake ...` commands) or in the host process.

Each fault must end with force mode stopped or the link gone, zero wrench, and a clear error naming the fault
from the next call on the robot. The bound asserted on how fast the error appears is the driver's own dead-man
limit (0.1 s): this 2-core VM stalls a bare 2 ms sleep loop by up to 30-90 ms, so one 20 ms control step is the
typical latency (printed by each test), not a bound a test here can hold every time.
"""

import math
import sys
import time

import numpy as np
import pytest

from tests.fake_ur import dashboard, fake_ur
from wrench_act.cameras import fake_ur_cameras
from wrench_act.drivers.ur_rtde_arm import UrRtdeSettings
from wrench_act.errors import ArmConnectionLostError, InvalidWrenchError, SafetyFaultError

HOST = "127.0.0.22"
PERIOD_S = 0.02
DETECTION_BOUND_S = UrRtdeSettings().max_cycle_gap_s
WRENCH_KEYS = ("wrench.fx", "wrench.fy", "wrench.fz", "wrench.tx", "wrench.ty", "wrench.tz")


def action(wrench=(0.0,) * 6, gripper: float = 0.0) -> dict[str, float]:
    act = dict(zip(WRENCH_KEYS, map(float, wrench), strict=True))
    act["gripper.pos"] = gripper
    return act


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory):
    with fake_ur(HOST, tmp_path_factory.mktemp("fake_ur") / "fake_ur.log") as proc:
        yield proc


@pytest.fixture
def follower(fake, make_follower):
    """A follower in force mode on a fresh scene, with the driver's default safety settings, moving at 2 cm/s."""
    assert dashboard(HOST, "fake clear_stops").startswith("fake:")
    assert dashboard(HOST, "fake reset 0").startswith("fake: scene reset")
    robot = make_follower(backend="ur_rtde", robot_ip=HOST, camera_configs=fake_ur_cameras(HOST, 32, 32))
    for _ in range(10):
        robot.send_action(action((3.0, 0.0, 0.0, 0.0, 0.0, 0.0)))
        time.sleep(PERIOD_S)
    return robot


def fake_status() -> dict[str, str]:
    words = dashboard(HOST, "fake status").split()[1:]
    return dict(zip(words[::2], words[1::2], strict=False))


def first_error(robot, timeout_s: float = 2.0) -> tuple[Exception, float]:
    """Poll the robot as a 1 kHz caller would until a call raises; the error and the seconds it took."""
    start = time.monotonic()
    while time.monotonic() - start < timeout_s:
        try:
            robot.get_observation()
        except Exception as exc:  # noqa: BLE001 - the error is what the test inspects
            return exc, time.monotonic() - start
        time.sleep(0.001)
    pytest.fail(f"no error within {timeout_s} s of the fault")


def assert_force_mode_ended() -> None:
    status = fake_status()
    assert status["motion"] in ("idle", "stopping"), f"the fake still runs {status['motion']!r} after the fault"


@pytest.mark.parametrize(
    ("command", "error_type", "named"),
    [
        pytest.param("fake protective_stop", SafetyFaultError, "protective stop", id="protective_stop"),
        pytest.param("fake emergency_stop", SafetyFaultError, "emergency stop", id="emergency_stop"),
        pytest.param("fake drop_connections", ArmConnectionLostError, "connection", id="controller_drops_link"),
    ],
)
def test_controller_fault_stops_force_mode_with_a_clear_error(follower, command, error_type, named) -> None:
    assert dashboard(HOST, command).startswith("fake:")
    error, latency_s = first_error(follower)

    assert isinstance(error, error_type), f"{type(error).__name__}: {error}"
    assert named in str(error) and HOST in str(error), str(error)
    print(f"{command}: error after {latency_s * 1e3:.1f} ms")
    assert latency_s < DETECTION_BOUND_S, f"the fault surfaced after {latency_s * 1e3:.0f} ms"
    if error_type is ArmConnectionLostError:
        # The host cannot reach the controller any more: the controller's own watchdog ends force mode.
        time.sleep(1.5 / UrRtdeSettings().controller_watchdog_hz)
    assert_force_mode_ended()
    follower.disconnect()  # every exit path: disconnecting a faulted arm is clean


def test_host_loop_stall_is_a_fault_that_stops_force_mode(follower) -> None:
    # A real host stall: this thread keeps the GIL for 0.15 s, starving the 500 Hz driver thread.
    previous = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    try:
        end = time.perf_counter() + 0.15
        while time.perf_counter() < end:
            math.sqrt(2.0)
    finally:
        sys.setswitchinterval(previous)
    error, _ = first_error(follower)

    assert isinstance(error, SafetyFaultError), f"{type(error).__name__}: {error}"
    assert "overran" in str(error), str(error)
    time.sleep(0.1)
    assert_force_mode_ended()


def test_controller_watchdog_stops_force_mode_when_the_host_goes_silent(fake, make_follower) -> None:
    """The controller-side watchdog (setWatchdog) catches a host that stops sending, whatever the host does."""
    assert dashboard(HOST, "fake clear_stops").startswith("fake:")
    assert dashboard(HOST, "fake reset 0").startswith("fake: scene reset")
    robot = make_follower(backend="ur_rtde", robot_ip=HOST, camera_configs=fake_ur_cameras(HOST, 32, 32))
    robot.arm._running.clear()  # the driver thread ends without its stop sequence, as if the process hung
    robot.arm._thread.join(timeout=1.0)
    time.sleep(1.5 / UrRtdeSettings().controller_watchdog_hz)

    assert_force_mode_ended()
    assert fake_status()["runtime_state"] == "1", "the watchdog should stop the program"
    assert "watchdog" in dashboard(HOST, "fake last_event")


def test_nan_action_is_refused_and_leaves_zero_wrench_plus_damping(follower) -> None:
    with pytest.raises(InvalidWrenchError, match="non-finite"):
        follower.send_action(action((float("nan"), 0.0, 0.0, 0.0, 0.0, 0.0)))
    time.sleep(0.3)
    state = follower.arm.read_state()

    # Nothing is held: force mode gets only the damping -Kd xdot, which vanishes as the arm comes to rest.
    assert np.linalg.norm(state.tcp_twist[:3]) < 0.002, f"still moving at {state.tcp_twist[:3]} m/s"
    assert np.linalg.norm(state.commanded_wrench) < 0.5, f"commanded {state.commanded_wrench} after a NaN action"
    assert fake_status()["motion"] == "force", "a refused action keeps force mode on, holding zero wrench"
