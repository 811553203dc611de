"""The real-arm driver in its own process (`wrench_act.drivers.driver_process`), against `wrench-act-fake-ur`.

The host process and the driver process can each die or stall while the arm is in force mode; in every case
force mode must end, and the surviving side must say why. The faults of the driver process itself (SIGSTOP,
SIGKILL, a segfault after a lost link) are pinned in `test_ur_rtde_faults.py`.
"""

import gc
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.fake_ur import TEST_DRIVER, dashboard, fake_ur, follower_on_a_fresh_scene
from wrench_act.drivers.config_ur_rtde import DriverProcessSettings, UrRtdeSettings
from wrench_act.drivers.driver_process import FollowerDriverProcess
from wrench_act.errors import ArmConnectionLostError

HOST = "127.0.0.24"
DRIVER = UrRtdeSettings(max_cycle_gap_s=0.2, max_stream_age_s=0.5, controller_watchdog_hz=5.0, **TEST_DRIVER)
ROOT = Path(__file__).resolve().parents[1]

HOST_SCRIPT = """
import sys, time
from wrench_act.cameras import fake_ur_cameras
from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
from wrench_act.robots.ur5e_follower import UR5eFollower, UR5eFollowerConfig
host = sys.argv[1]
robot = UR5eFollower(UR5eFollowerConfig(backend="ur_rtde", robot_ip=host, camera_height=32, camera_width=32,
                                        cameras=fake_ur_cameras(host, 32, 32),
                                        ur_rtde=UrRtdeSettings(max_cycle_gap_s=0.2, max_stream_age_s=0.5,
                                                               controller_watchdog_hz=5.0,
                                                               busy_wait_pacing=False,
                                                               payload_mass_kg=1.05)))
robot.connect()
print("driver", robot.arm.pid, flush=True)
act = dict.fromkeys(robot.action_features, 0.0)
act["wrench.fx"] = 3.0
while True:
    robot.send_action(act)
    time.sleep(0.02)
"""


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory):
    with fake_ur(HOST, tmp_path_factory.mktemp("fake_ur") / "fake_ur.log") as proc:
        yield proc


def fake_status() -> dict[str, str]:
    words = dashboard(HOST, "fake status").split()[1:]
    return dict(zip(words[::2], words[1::2], strict=False))


def wait_for(condition, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.02)
    return condition()


def test_host_killed_in_force_mode_makes_the_driver_process_stop_the_arm(fake) -> None:
    """A recording process killed outright (SIGKILL: no finally, no disconnect) while it pushes 3 N: its driver
    process reads EOF on the pipe and runs the arm's own stop sequence (forceModeStop, stopScript), faster than
    the controller's watchdog would, and then exits."""
    assert dashboard(HOST, "fake clear_stops").startswith("fake:")
    assert dashboard(HOST, "fake reset 0").startswith("fake: scene reset")
    host = subprocess.Popen(
        [sys.executable, "-c", HOST_SCRIPT, HOST],
        stdout=subprocess.PIPE,
        text=True,
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )
    try:
        line = host.stdout.readline()
        assert line.startswith("driver "), f"the host did not connect: {line!r}"
        driver_pid = int(line.split()[1])
        assert wait_for(lambda: fake_status()["motion"] == "force", 5.0), "the host never entered force mode"
        host.kill()
        host.wait(timeout=5.0)

        assert wait_for(lambda: fake_status()["motion"] in ("idle", "stopping"), 1.0), "force mode outlived its host"
        # forceModeStop first, then (once the arm is at rest, up to the driver's stop timeout) stopScript.
        assert wait_for(
            lambda: "stopScript() from the client" in dashboard(HOST, "fake last_event"), DRIVER.stop_timeout_s + 1.0
        ), f"the stop sequence, not a watchdog: {dashboard(HOST, 'fake last_event')}"
        assert wait_for(lambda: not _alive(driver_pid), DRIVER.process.exit_timeout_s), "the driver process lingers"
    finally:
        if host.poll() is None:
            host.kill()
            host.wait()


def test_ctrl_c_is_the_host_s_to_handle_the_driver_process_keeps_force_mode(fake, make_follower) -> None:
    """Ctrl-C signals the whole foreground process group. The driver process ignores SIGINT, so that the host's
    own handling (LeRobot saves the episode, then disconnects the robot) decides how force mode ends."""
    robot = follower_on_a_fresh_scene(make_follower, HOST, DRIVER)
    os.kill(robot.arm.pid, signal.SIGINT)
    time.sleep(0.1)

    assert robot.arm.read_state().time_s > 0.0, "the driver process must answer after SIGINT"
    assert fake_status()["motion"] == "force"
    robot.disconnect()
    assert fake_status()["motion"] in ("idle", "stopping")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (exited, not yet reaped by the init that inherited it) counts as gone
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except FileNotFoundError:
        return False


class RestingArm:
    """An arm that connects and answers, for the pipe's own behaviour (built in the driver process)."""

    def connect(self) -> None:
        pass

    def read_state(self) -> float:
        return time.monotonic()

    def stop(self) -> None:
        pass

    def disconnect(self) -> None:
        pass


def _bytesio_views_in(error: BaseException | None) -> list[str]:
    """Every view of a BytesIO's buffer held by the frames of `error`'s traceback and of the errors it chains."""
    found, seen = [], set()
    while error is not None and id(error) not in seen:
        seen.add(id(error))
        tb = error.__traceback__
        while tb is not None:
            frame = tb.tb_frame
            found += [f"{frame.f_code.co_name}.{k}" for k, v in frame.f_locals.items() if _views_a_bytesio(v)]
            tb = tb.tb_next
        error = error.__cause__ or error.__context__
    return found


def _views_a_bytesio(value: object) -> bool:
    return isinstance(value, memoryview) and type(value.obj).__name__ == "_BytesIOBuffer"


def test_a_call_to_a_killed_driver_process_leaves_no_buffer_view_for_the_garbage_collector() -> None:
    """The call after the driver process was killed raises a lost-link error whose traceback holds no view of a
    pickling buffer: on CPython 3.12.1 the garbage collector segfaults the recording when it frees such a view in
    a cycle (python/cpython#111049), which a full-suite run hit after exactly this fault."""
    arm = FollowerDriverProcess("resting arm", RestingArm, {}, DriverProcessSettings())
    arm.connect()
    try:
        assert arm.read_state() > 0.0
        pid = arm.pid
        os.kill(pid, signal.SIGKILL)
        # Reaped by the arm's watcher, not only a zombie: the pipe's far end is closed, so the next send fails.
        assert wait_for(lambda: not os.path.exists(f"/proc/{pid}"), 2.0)
        try:
            arm.read_state()
        except ArmConnectionLostError as exc:  # not pytest.raises, which clears the traceback's frames
            error = exc
        else:
            pytest.fail("a call to a killed driver process returned")
        assert "SIGKILL" in str(error) and isinstance(error.__context__, BrokenPipeError), repr(error.__context__)
        assert _bytesio_views_in(error) == []
    finally:
        arm.disconnect()
    gc.collect()
