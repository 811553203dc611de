"""The leader -> follower wrench stream over real UDP sockets on loopback."""

import socket
import struct
import time

import numpy as np
import pytest

from wrench_act.drivers.config_ur_rtde import LeaderStreamSettings
from wrench_act.drivers.leader_stream import LeaderStreamReceiver, LeaderStreamSender, encode

STREAM = LeaderStreamSettings(host="127.0.0.61", port=30061)


@pytest.fixture
def receiver():
    r = LeaderStreamReceiver(STREAM)
    yield r
    r.close()


def _drain(receiver: LeaderStreamReceiver, timeout_s: float = 1.0):
    """The newest wrench once one has arrived (loopback delivers within microseconds), or None after `timeout_s`."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        time.sleep(0.002)
        if (sample := receiver.newest()) is not None:
            return sample
    return None


def test_the_follower_takes_the_newest_wrench_the_leader_sent(receiver) -> None:
    sender = LeaderStreamSender(STREAM)
    try:
        for fz in (-1.0, -2.0, -3.0):
            sender.send(np.array([0.0, 0.0, fz, 0.0, 0.0, 0.1]), enabled=True)
        sample = _drain(receiver)
    finally:
        sender.close()
    assert sample is not None
    np.testing.assert_array_equal(sample.wrench, [0.0, 0.0, -3.0, 0.0, 0.0, 0.1])
    assert sample.enabled and sample.seq == 3
    assert receiver.newest() is None, "a datagram is taken once"


def test_a_released_enabling_input_targets_zero_whatever_wrench_the_datagram_carries(receiver) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(encode(7, False, np.array([5.0, 0.0, -10.0, 0.0, 0.0, 0.2])), (STREAM.host, STREAM.port))
    sample = _drain(receiver)
    assert sample is not None and not sample.enabled
    np.testing.assert_array_equal(sample.target, np.zeros(6))
    sender = LeaderStreamSender(STREAM)
    try:
        sender.send(np.array([5.0, 0.0, -10.0, 0.0, 0.0, 0.2]), enabled=True)
        sample = _drain(receiver)
    finally:
        sender.close()
    np.testing.assert_array_equal(sample.target, [5.0, 0.0, -10.0, 0.0, 0.0, 0.2])


@pytest.mark.parametrize(
    "datagram",
    [
        pytest.param(b"hello", id="wrong_size"),
        pytest.param(b"XXXX" + encode(1, True, np.zeros(6))[4:], id="wrong_magic"),
        pytest.param(encode(1, True, np.zeros(6))[:-8] + struct.pack("<d", float("nan")), id="non_finite_torque"),
    ],
)
def test_a_datagram_that_is_not_a_finite_wrench_is_dropped(receiver, datagram: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(datagram, (STREAM.host, STREAM.port))
        s.sendto(encode(2, False, np.ones(6)), (STREAM.host, STREAM.port))
    sample = _drain(receiver)
    assert sample is not None and sample.seq == 2 and not sample.enabled
    assert receiver.dropped == 1


def test_a_second_follower_on_the_same_stream_port_is_refused_with_the_port_named(receiver) -> None:
    with pytest.raises(OSError, match=f"{STREAM.host}:{STREAM.port}"):
        LeaderStreamReceiver(STREAM)


def test_sending_with_nobody_listening_is_not_an_error() -> None:
    sender = LeaderStreamSender(LeaderStreamSettings(host="127.0.0.61", port=30062))
    try:
        for _ in range(10):
            sender.send(np.zeros(6), enabled=True)
    finally:
        sender.close()
