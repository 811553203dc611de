"""The fake leader's scripted person holds the handle through a grip, so the handle's motion feeds back into the
push, as a hand's does; nothing here talks to a driver: the person's grip is checked on the leader fake's twin."""

import numpy as np
import pytest

from wrench_act.fake_ur.controller import FakeURController
from wrench_act.fake_ur.handle import HandGrip
from wrench_act.fake_ur.person import PersonSettings, ScriptedPerson
from wrench_act.sim.config_twin import TwinConfig


@pytest.fixture
def person():
    leader = FakeURController(TwinConfig(image_height=16, image_width=16))
    leader.twin.disable_contacts()
    yield ScriptedPerson(leader, PersonSettings("127.0.0.1", grip=HandGrip(stiffness_n_m=1000.0, damping_ns_m=10.0)))
    leader.close()


def _force_in_base(person: ScriptedPerson) -> np.ndarray:
    with person.leader.lock:
        person.leader.twin.forward()
        r_base_sensor = person.leader.twin.ft_sensor_pose()[1]
    return r_base_sensor @ person.sensor_wrench()[:3]


def test_the_scripted_hand_pushes_its_intent_and_the_grip_spring_answers_the_handle_moving(person) -> None:
    """The person decides a 5 N push along +x: the sensor reads it at once; the handle then moves 2 mm along +x
    (the leader mirroring a follower that yields) with the hand still: the push drops by 1,000 N/m x 2 mm."""
    assert np.allclose(person.sensor_wrench(), 0.0), "hands off before the first decision"
    person._hold(np.array([5.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(_force_in_base(person), [5.0, 0.0, 0.0], atol=0.05)

    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    with person.leader.lock:
        twin = person.leader.twin
        start = twin.tcp_pose_matrix()[0].copy()
        while twin.tcp_pose_matrix()[0][0] - start[0] < 0.002:
            twin.step_twist(twist)
        for _ in range(200):  # come to rest, so the grip's damping reads nothing
            twin.step_twist(np.zeros(6))
        moved_m = twin.tcp_pose_matrix()[0][0] - start[0]
    force = _force_in_base(person)
    assert force[0] == pytest.approx(5.0 - 1000.0 * moved_m, abs=0.1), (force, moved_m)
