"""Re-zeroing the follower's F/T sensor between episodes: the ur_rtde follower driver against `wrench-act-fake-ur`,
whose sensor drifts on request (`fake ft_drift`), as the e-Series sensor does with temperature.

A drifted reading is a force that is not there: force mode, holding zero wrench plus damping, moves the arm to
cancel it. Re-zeroing at rest removes it; re-zeroing under load would bake the load into every later reading, so
the driver refuses it and keeps the old zero.
"""

import time

import numpy as np
import pytest

from tests.cli import wait_until
from tests.fake_ur import TEST_DRIVER, dashboard, fake_ur, follower_on_a_fresh_scene
from wrench_act.drivers.config_ur_rtde import UrRtdeSettings
from wrench_act.errors import ZeroingRefusedError

HOST = "127.0.0.23"
PERIOD_S = 0.02
DRIVER = UrRtdeSettings(max_cycle_gap_s=0.2, max_stream_age_s=0.5, controller_watchdog_hz=5.0, **TEST_DRIVER)
ZERO_ACTION = {**{f"wrench.{axis}": 0.0 for axis in ("fx", "fy", "fz", "tx", "ty", "tz")}, "gripper.pos": 0.0}


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory):
    with fake_ur(HOST, tmp_path_factory.mktemp("fake_ur") / "fake_ur.log") as proc:
        yield proc


@pytest.fixture
def follower(fake, make_follower):
    """A follower in force mode, at rest on a fresh scene, holding zero wrench."""
    robot = follower_on_a_fresh_scene(make_follower, HOST, DRIVER)
    for _ in range(10):
        robot.send_action(ZERO_ACTION)
        time.sleep(PERIOD_S)
    yield robot
    dashboard(HOST, "fake ft_drift 0 0 0")
    dashboard(HOST, "fake lean 0 0 0")


def creep_m(robot, duration_s: float) -> float:
    """How far (m) the TCP moves over `duration_s` while the robot holds zero wrench."""
    start = np.array([robot.get_observation()[f"ee.{axis}"] for axis in "xyz"])
    end_s = time.monotonic() + duration_s
    while time.monotonic() < end_s:
        robot.send_action(ZERO_ACTION)
        time.sleep(PERIOD_S)
    end = np.array([robot.get_observation()[f"ee.{axis}"] for axis in "xyz"])
    return float(np.linalg.norm(end - start))


def test_a_drifted_sensor_makes_force_mode_creep_until_it_is_re_zeroed_at_rest(follower) -> None:
    """The sensor drifts by 0.08 N: the arm creeps at a few mm/s, slower than the zeroing's 5 mm/s rest limit, as
    an arm left in force mode overnight would. The re-zeroing takes the drift out of the reading and the creep
    stops."""
    assert dashboard(HOST, "fake ft_drift 0 0 0.08").startswith("fake:")
    drifting = creep_m(follower, 1.0)
    assert drifting > 0.001, f"a 0.08 N drift should make force mode creep; it moved {drifting * 1e3:.2f} mm in 1 s"

    assert follower.rezero_force_sensor() is True
    readings = []
    for _ in range(25):  # the sensor's noise is about the drift's size in one sample: average over 0.5 s
        readings.append(follower.get_observation()["ft.fz"])
        follower.send_action(ZERO_ACTION)
        time.sleep(PERIOD_S)
    assert abs(float(np.mean(readings))) < 0.03, f"the drift is still read after re-zeroing: {np.mean(readings):.3f} N"
    rezeroed = creep_m(follower, 1.0)
    print(f"creep in 1 s: {drifting * 1e3:.2f} mm drifting, {rezeroed * 1e3:.2f} mm after re-zeroing")
    assert rezeroed < 0.2 * drifting
    words = dashboard(HOST, "fake status").split()[1:]
    assert dict(zip(words[::2], words[1::2], strict=False))["motion"] == "force", "force mode is back on after it"


def test_re_zeroing_under_a_load_is_refused_and_keeps_the_old_zero(follower) -> None:
    """Something rests on the tool with 12 N (`fake lean`, more than the 5 N zeroing limit): zeroing now would make
    force mode push back 12 N later. The driver refuses, names the load, and the reading still shows it."""
    assert dashboard(HOST, "fake lean 0 0 -12").startswith("fake:")
    wait_until(lambda: abs(follower.get_observation()["ft.fz"]) > 10.0, 1.0, "the driver to read the load")
    with pytest.raises(ZeroingRefusedError, match="under load or in motion"):
        follower.rezero_force_sensor()
    assert abs(follower.get_observation()["ft.fz"]) > 10.0, "a refused zeroing must keep the old zero"
    follower.send_action(ZERO_ACTION)  # the arm runs on: a refusal is not a fault
