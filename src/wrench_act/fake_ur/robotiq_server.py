"""A fake Robotiq 2F-85 behind the Robotiq_Grippers URCap's ASCII socket, served on a loopback address.

It speaks what `wrench_act.drivers.robotiq` speaks: `SET VAR val [VAR val ...]\\n` -> `ack`, `GET VAR\\n` ->
`VAR <int>`; every reply ends with a newline. Anything else gets `?` and one log line, and the server keeps serving.
Several clients share one gripper. Robotiq POS runs 0 (open) .. 255 (closed); the callbacks speak 0 open .. 1 closed.
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections.abc import Callable

from wrench_act.fake_ur.tcp_service import TcpService

logger = logging.getLogger(__name__)

_POS_MAX = 255
# Writable variables and their value ranges (inclusive).
_WRITABLE = {"ACT": 1, "GTO": 1, "ATR": 1, "ADR": 1, "FOR": _POS_MAX, "SPE": _POS_MAX, "POS": _POS_MAX}
_READ_ONLY = ("STA", "PRE", "OBJ", "FLT")
_BEFORE_ACTIVATION = {"ACT", "ATR", "ADR"}  # the only writes accepted until STA == 3 (reset and activation)
_AT_DESTINATION_COUNTS = 3  # the finger within this many counts of the request is at destination (OBJ 3)
_MAX_LINE_BYTES = 1024
_REFUSED = "?"


class FakeRobotiq(TcpService):
    """A threaded TCP server that behaves like the Robotiq URCap on port 63352, for tests and the twin.

    on_position(pos_0_1) is called whenever a SET leaves GTO=1 with POS or GTO in it (the twin's gripper command).
    GET POS reads position_source() (0..1, mapped to 0..255) when given, else the commanded POS. STA goes 0 (reset)
    -> 1 (activating) -> 3 (active) `activation_delay_s` after ACT=1. `reply_delay_s` (s, may be changed while
    serving) delays every reply, to imitate a slow link. port=0 binds a free port; read it from `.port`. Binds
    loopback addresses only.
    """

    name = "robotiq"
    client_timeout_s = 0.05  # recv wakes up this often to see close() (s)

    def __init__(
        self,
        host: str,
        port: int = 63352,
        on_position: Callable[[float], None] | None = None,
        position_source: Callable[[], float] | None = None,
        activation_delay_s: float = 0.05,
        reply_delay_s: float = 0.0,
    ) -> None:
        super().__init__(host, port)
        if not (math.isfinite(activation_delay_s) and activation_delay_s >= 0.0):
            raise ValueError(f"activation_delay_s must be a non-negative number of seconds, got {activation_delay_s}")
        if not (math.isfinite(reply_delay_s) and reply_delay_s >= 0.0):
            raise ValueError(f"reply_delay_s must be a non-negative number of seconds, got {reply_delay_s}")
        self.on_position = on_position
        self.position_source = position_source
        self.activation_delay_s = activation_delay_s
        self.reply_delay_s = reply_delay_s
        self._lock = threading.Lock()
        self._vars = dict.fromkeys(_WRITABLE, 0)
        self._vars["FLT"] = 0
        self._act_since: float | None = None  # monotonic time of the last ACT 0 -> 1
        self._lines: list[str] = []

    def received_lines(self) -> list[str]:
        """Every request line received so far, from all clients, in order (stripped)."""
        with self._lock:
            return list(self._lines)

    # --- serving --------------------------------------------------------------------------------------------------

    def serve_client(self, sock: socket.socket) -> None:
        peer = sock.getpeername()
        buffer = b""
        while not self.stopping:
            try:
                chunk = sock.recv(_MAX_LINE_BYTES)
            except TimeoutError:
                continue
            if not chunk:
                return
            buffer += chunk
            while b"\n" in buffer:
                raw, _, buffer = buffer.partition(b"\n")
                reply = self._handle(raw.decode("ascii", errors="replace").strip())
                if self.reply_delay_s > 0.0 and self._stopping.wait(self.reply_delay_s):
                    return
                sock.sendall(reply.encode("ascii") + b"\n")
            if len(buffer) > _MAX_LINE_BYTES:
                logger.warning("FakeRobotiq: line from %s:%d longer than %d bytes; dropped", *peer, _MAX_LINE_BYTES)
                buffer = b""
                sock.sendall(_REFUSED.encode("ascii") + b"\n")

    # --- protocol -------------------------------------------------------------------------------------------------

    def _handle(self, line: str) -> str:
        """One request line -> its reply (without newline)."""
        with self._lock:
            self._lines.append(line)
        tokens = line.split()
        if len(tokens) == 2 and tokens[0] == "GET":
            return self._get(tokens[1])
        if len(tokens) >= 3 and len(tokens) % 2 == 1 and tokens[0] == "SET":
            return self._set(line, list(zip(tokens[1::2], tokens[2::2], strict=True)))
        logger.warning("FakeRobotiq: malformed line %r (expected 'GET VAR' or 'SET VAR val [VAR val ...]')", line)
        return _REFUSED

    def _get(self, name: str) -> str:
        if name == "POS":
            value = self._finger_counts()
        elif name == "OBJ":
            finger = self._finger_counts()
            with self._lock:
                at_goal = self._vars["GTO"] == 1 and abs(finger - self._vars["POS"]) <= _AT_DESTINATION_COUNTS
            value = 3 if at_goal else 0
        else:
            with self._lock:
                if name == "STA":
                    value = self._status()
                elif name == "PRE":
                    value = self._vars["POS"]
                elif name in self._vars:
                    value = self._vars[name]
                else:
                    value = None
            if value is None:
                logger.warning("FakeRobotiq: GET of unknown variable %r", name)
                return _REFUSED
        return f"{name} {value}"

    def _set(self, line: str, pairs: list[tuple[str, str]]) -> str:
        values: dict[str, int] = {}
        for name, text in pairs:
            if name not in _WRITABLE:
                kind = "read-only" if name in _READ_ONLY else "unknown"
                logger.warning("FakeRobotiq: SET of %s variable %r in %r", kind, name, line)
                return _REFUSED
            if not text.isdigit() or int(text) > _WRITABLE[name]:
                logger.warning("FakeRobotiq: %s needs an int in 0..%d, got %r in %r", name, _WRITABLE[name], text, line)
                return _REFUSED
            values[name] = int(text)
        with self._lock:
            if self._status() != 3 and not values.keys() <= _BEFORE_ACTIVATION:
                logger.warning("FakeRobotiq: %r refused, the gripper is not activated (STA != 3)", line)
                return _REFUSED
            for name, value in values.items():
                if name == "ACT" and value != self._vars["ACT"]:
                    self._act_since = time.monotonic() if value == 1 else None
                    if value == 0:
                        self._vars["GTO"] = 0
                self._vars[name] = value
            move_to = self._vars["POS"] if self._vars["GTO"] == 1 and values.keys() & {"POS", "GTO"} else None
        if move_to is not None and self.on_position is not None:
            try:
                self.on_position(move_to / _POS_MAX)
            except Exception:
                logger.exception("FakeRobotiq: on_position(%r) failed for %r", move_to / _POS_MAX, line)
                return _REFUSED
        return "ack"

    def _status(self) -> int:
        """STA: 0 reset, 1 activating, 3 active. Call with the lock held."""
        if self._vars["ACT"] == 0 or self._act_since is None:
            return 0
        return 3 if time.monotonic() - self._act_since >= self.activation_delay_s else 1

    def _finger_counts(self) -> int:
        """Finger position in counts: position_source() when given (0..1), else the commanded POS."""
        if self.position_source is not None:
            pos = float(self.position_source())
            if math.isfinite(pos):
                return round(min(max(pos, 0.0), 1.0) * _POS_MAX)
            logger.warning("FakeRobotiq: position_source() returned %r; reporting the commanded POS", pos)
        with self._lock:
            return self._vars["POS"]
