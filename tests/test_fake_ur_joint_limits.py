"""The fake controller's safety system stops the arm at its joint limits, as a UR's joint position and joint speed
limits do, whatever its client commands: a speedL that turns the wrist forever ends in a protective stop before
the joint's end stop, and a turn faster than the joint speed limit is stopped at once."""

import numpy as np
import pytest

from wrench_act.fake_ur.controller import FakeURController
from wrench_act.fake_ur.rtde_outputs import SAFETY_MODE_NORMAL, SAFETY_MODE_PROTECTIVE_STOP
from wrench_act.sim.config_twin import TwinConfig

WRIST_3 = 5


@pytest.fixture
def fake():
    controller = FakeURController(TwinConfig(image_height=16, image_width=16))
    controller.twin.disable_contacts()
    yield controller
    controller.close()


def _turn_tool_about_base_z(fake: FakeURController, rate_rad_s: float, max_s: float) -> float:
    """speedL about the base z axis (the tool points down: it turns wrist 3) until the controller stops the arm or
    `max_s` passes; the controller time it took (s)."""
    fake.motion.speed_l(np.array([0.0, 0.0, 0.0, 0.0, 0.0, rate_rad_s]), 10.0, 0.0, fake.timestamp_s)
    start_s = fake.timestamp_s
    while fake.safety_mode == SAFETY_MODE_NORMAL and fake.timestamp_s - start_s < max_s:
        fake.cycle()
    return fake.timestamp_s - start_s


def test_turning_the_wrist_forever_protective_stops_before_the_joints_end_stop(fake) -> None:
    lo_rad, hi_rad = fake.twin.joint_range_rad()
    q0 = fake.twin.joint_positions()[WRIST_3]
    taken_s = _turn_tool_about_base_z(fake, rate_rad_s=2.0, max_s=10.0)
    assert fake.safety_mode == SAFETY_MODE_PROTECTIVE_STOP, f"no stop after {taken_s:.1f} s"
    assert any("wrist_3_joint" in e and "position limits" in e for e in fake.events), fake.events
    for _ in range(500):  # 1 s: the motion ended, the wrist comes to rest and nothing turns it further
        fake.cycle()
    q = fake.twin.joint_positions()[WRIST_3]
    assert abs(q - q0) > 5.5  # it turned most of the way round first ...
    clearance_rad = min(q - lo_rad[WRIST_3], hi_rad[WRIST_3] - q)
    assert clearance_rad > 0.5 * fake.settings.joint_position_margin_rad  # ... and came to rest short of the end
    assert abs(fake.twin.joint_velocities()[WRIST_3]) < 0.01


def test_a_turn_faster_than_the_joint_speed_limit_is_stopped_within_the_hold_time(fake) -> None:
    limit_rad_s = fake.settings.joint_speed_limit_rad_s
    taken_s = _turn_tool_about_base_z(fake, rate_rad_s=1.5 * limit_rad_s, max_s=2.0)
    assert fake.safety_mode == SAFETY_MODE_PROTECTIVE_STOP
    assert any("joint speed limit" in e for e in fake.events), fake.events
    accelerating_s = limit_rad_s / 10.0  # speedL's 10 rad/s^2 takes it past the limit, then the 8 ms hold
    assert taken_s < accelerating_s + fake.settings.safety_limit_hold_s + 0.05


def test_a_turn_within_the_limits_runs_without_a_stop(fake) -> None:
    _turn_tool_about_base_z(fake, rate_rad_s=0.5 * fake.settings.joint_speed_limit_rad_s, max_s=1.0)
    assert fake.safety_mode == SAFETY_MODE_NORMAL and not fake.events
