"""The bilateral pair's 500 Hz force path: the leader's driver streams the operator's wrench to the follower's.

LeRobot's record loop runs at the dataset rate (50 Hz) and waits on cameras; closed through it, the hand -> leader
-> follower -> leader loop has 50-130 ms of delay, too much against a hand's grip stiffness (`docs/
bilateral_delays.md`). So the leader's 500 Hz driver loop sends each cycle's operator wrench (follower base frame
at the TCP, N, Nm) in one UDP datagram to the follower's driver process on the PC's loopback, and the follower's
500 Hz loop holds the newest one as its target, through the same command loop and safety layer as any target.
The record loop only records: the action is the mean of the wrenches the leader streamed over its period.

A datagram is 64 bytes: magic, version, flags (bit 0: the enabling input is held; clear, the follower targets zero
wrench whatever the datagram carries), a sequence number and the wrench as six little-endian doubles. Anything
else arriving on the port is counted and dropped.
"""

import logging
import math
import socket
import struct
from dataclasses import dataclass

import numpy as np

from wrench_act.drivers.config_ur_rtde import LeaderStreamSettings

logger = logging.getLogger(__name__)

MAGIC = b"WAFS"
VERSION = 1
ENABLED_FLAG = 1
_PACKET = struct.Struct("<4sHHQ6d")
# Datagrams drained per follower cycle at most: the leader sends one per 2 ms, so a backlog this long means the
# follower loop stalled; the newest of them wins either way.
MAX_DRAIN = 64


@dataclass(frozen=True)
class StreamedWrench:
    """One cycle of the leader: the operator's wrench (6,) (follower base frame at the TCP, N, Nm)."""

    seq: int
    enabled: bool
    wrench: np.ndarray

    @property
    def target(self) -> np.ndarray:
        """The follower's wrench target (6,): the streamed wrench while the enabling input is held, zero (the
        follower damps to rest) while it is released, whatever the datagram carries."""
        return self.wrench if self.enabled else np.zeros(6)


def encode(seq: int, enabled: bool, wrench: np.ndarray) -> bytes:
    values = [float(v) for v in np.asarray(wrench, dtype=float).reshape(6)]
    return _PACKET.pack(MAGIC, VERSION, ENABLED_FLAG if enabled else 0, seq, *values)


def decode(datagram: bytes) -> StreamedWrench | None:
    """The datagram's content, or None when it is not one of ours (size, magic, version, a non-finite value)."""
    if len(datagram) != _PACKET.size:
        return None
    magic, version, flags, seq, *values = _PACKET.unpack(datagram)
    if magic != MAGIC or version != VERSION or not all(math.isfinite(v) for v in values):
        return None
    return StreamedWrench(seq, bool(flags & ENABLED_FLAG), np.array(values))


class LeaderStreamSender:
    """The leader's end: one datagram per cycle, never blocking (nobody listening is not an error: the follower
    may run a policy, or not be connected yet)."""

    def __init__(self, settings: LeaderStreamSettings) -> None:
        self._address = (settings.host, settings.port)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.setblocking(False)
        self._seq = 0

    def send(self, wrench: np.ndarray, enabled: bool) -> None:
        self._seq += 1
        try:
            self._sock.sendto(encode(self._seq, enabled, wrench), self._address)
        except OSError:  # a full buffer or an unreachable port: the next cycle sends a newer one
            pass

    def close(self) -> None:
        self._sock.close()


class LeaderStreamReceiver:
    """The follower's end: bound on connect; `newest()` drains what arrived since the last call."""

    def __init__(self, settings: LeaderStreamSettings) -> None:
        self.settings = settings
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((settings.host, settings.port))
        except OSError as exc:
            self._sock.close()
            raise OSError(
                f"cannot listen for the leader's wrench stream on {settings.host}:{settings.port} ({exc}); "
                "another follower driver holds it, or set --robot.ur_rtde.leader_stream.port"
            ) from exc
        self._sock.setblocking(False)
        self.dropped = 0  # datagrams that were not a valid wrench

    def newest(self) -> StreamedWrench | None:
        """The newest valid wrench received since the last call, or None."""
        newest = None
        for _ in range(MAX_DRAIN):
            try:
                datagram = self._sock.recv(_PACKET.size + 1)
            except BlockingIOError:
                break
            sample = decode(datagram)
            if sample is None:
                if self.dropped == 0:
                    logger.warning(
                        "leader stream %s:%d: dropped a datagram that is not a wrench (%d bytes)",
                        *self._sock.getsockname(),
                        len(datagram),
                    )
                self.dropped += 1
            else:
                newest = sample
        return newest

    def close(self) -> None:
        self._sock.close()
