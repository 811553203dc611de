"""The fake controller's servoL behaves like a UR's servoj: it trails a moving target by its lookahead time, rings
with a high gain and a short lookahead, settles without overshoot with a low gain and a long one, and a value
outside the controller's ranges stops the program (a runtime error), as on the real controller."""

import numpy as np
import pytest

from wrench_act.fake_ur.controller import FakeURController
from wrench_act.sim.config_twin import TwinConfig

CYCLE_S = 0.002


@pytest.fixture
def controller():
    c = FakeURController(TwinConfig(image_height=16, image_width=16))
    c.twin.disable_contacts()
    c.start_program(register_offset=0)
    yield c
    c.close()


def _tcp_x(c: FakeURController) -> float:
    return float(c.twin.tcp_pose()[0])


def _servo_along_x(c: FakeURController, targets_x: list[float], lookahead_s: float, gain: float) -> np.ndarray:
    """Stream one servoL per 2 ms cycle with the TCP pose's x replaced; returns the TCP's x after each cycle."""
    pose = np.array(c.twin.tcp_pose(), dtype=float)
    xs = []
    for x in targets_x:
        target = pose.copy()
        target[0] = x
        c.servo_l(target, CYCLE_S, lookahead_s, gain)
        c.cycle()
        xs.append(_tcp_x(c))
    return np.asarray(xs)


def test_servol_trails_a_target_moving_at_constant_speed_by_its_lookahead_time(controller) -> None:
    speed_m_s, lookahead_s = 0.05, 0.1
    x0 = _tcp_x(controller)
    targets = [x0 + speed_m_s * CYCLE_S * (k + 1) for k in range(750)]  # 1.5 s, 7.5 cm
    xs = _servo_along_x(controller, targets, lookahead_s, gain=300.0)
    lag_m = targets[-1] - xs[-1]
    assert lag_m == pytest.approx(speed_m_s * lookahead_s, rel=0.15), lag_m


def test_a_high_gain_with_a_short_lookahead_overshoots_a_step_and_a_low_gain_with_a_long_one_does_not(
    controller,
) -> None:
    step_m = 0.01
    x0 = _tcp_x(controller)
    ringing = _servo_along_x(controller, [x0 + step_m] * 500, lookahead_s=0.03, gain=2000.0)
    assert ringing.max() - (x0 + step_m) > 0.03 * step_m  # damping ratio 0.67: about 6 % overshoot
    x1 = _tcp_x(controller)
    smooth = _servo_along_x(controller, [x1 + step_m] * 1000, lookahead_s=0.2, gain=100.0)
    assert smooth.max() - (x1 + step_m) < 0.01 * step_m  # damping ratio 1: no overshoot
    assert smooth[-1] == pytest.approx(x1 + step_m, abs=2e-4)


@pytest.mark.parametrize(("lookahead_s", "gain"), [(0.01, 300.0), (0.3, 300.0), (0.1, 50.0), (0.1, 3000.0)])
def test_servol_outside_the_controllers_ranges_stops_the_program(controller, lookahead_s: float, gain: float) -> None:
    start = controller.twin.tcp_pose().copy()
    target = start.copy()
    target[0] += 0.01
    controller.servo_l(target, CYCLE_S, lookahead_s, gain)
    for _ in range(50):
        controller.cycle()
    assert not controller.is_playing()
    assert any("servoj" in event for event in controller.events)
    np.testing.assert_allclose(controller.twin.tcp_pose()[:3], start[:3], atol=1e-4)
