"""The RTDE server of the fake controller (port 30004): recipes, synchronisation and the 500 Hz output stream.

What a connection may send, and what the fake answers (as a PolyScope 5 controller does):
- V (protocol version) -> accepted; v (controller version) -> major, minor, bugfix, build;
- O (outputs at a frequency) -> a recipe id and the variable types, `NOT_FOUND` for unknown names;
- I (inputs) -> a recipe id numbered 1, 2, ... per connection, `NOT_FOUND` for unknown names, `IN_USE` for an
  input another connection owns;
- S / P -> start / pause the stream; U -> an input package, sampled by the next controller cycle.
A malformed message is logged and skipped; the connection and the server keep going.
"""

import logging
import socket
import struct
import threading

from wrench_act.fake_ur import rtde_protocol as rtde
from wrench_act.fake_ur.controller import FakeURController
from wrench_act.fake_ur.tcp_service import TcpService

logger = logging.getLogger(__name__)

CONTROLLER_HZ = 500.0
MAX_PENDING_BYTES = 1 << 20  # a client this far behind on the stream is gone


class _Connection:
    """One RTDE client."""

    def __init__(self, server: "RTDEServer", sock: socket.socket, peer: str) -> None:
        self.server, self.sock, self.peer = server, sock, peer
        self.inputs: dict[int, rtde.Recipe] = {}
        self.output: rtde.Recipe | None = None
        self.decimation = 1
        self.streaming = False
        self._pending = b""
        self._send_lock = threading.Lock()
        self._published_period = -1  # the latest controller cycle // decimation that was streamed
        self.closed = False

    # ---------------------------------------------------------------------------------------------- sending
    def send(self, message: bytes) -> None:
        """A reply: sent in full, after whatever stream bytes are still pending."""
        with self._send_lock:
            data, self._pending = self._pending + message, b""
            self.sock.sendall(data)

    def publish(self) -> None:
        """After a controller cycle: the output package, without ever blocking the controller's loop."""
        if not self.streaming or self.output is None or self.closed:
            return
        period = self.server.controller.cycles // self.decimation
        if period == self._published_period:
            return
        self._published_period = period
        try:
            body = self.output.pack(self.server.values())
        except (KeyError, TypeError, struct.error) as exc:
            logger.error(
                "RTDE %s: cannot pack output %s (%r); closing this connection", self.peer, self.output.names, exc
            )
            self.close()
            return
        package = rtde.frame(rtde.DATA_PACKAGE, bytes([self.output.recipe_id]) + body)
        if not self._send_lock.acquire(blocking=False):
            return
        try:
            data = self._pending + package
            try:
                sent = self.sock.send(data, socket.MSG_DONTWAIT)
            except BlockingIOError:
                sent = 0
            except OSError:
                self.close()
                return
            self._pending = data[sent:]
            if len(self._pending) > MAX_PENDING_BYTES:
                logger.warning("RTDE client %s stopped reading; closing its connection", self.peer)
                self.close()
        finally:
            self._send_lock.release()

    # -------------------------------------------------------------------------------------------- receiving
    def _recv_exact(self, n: int) -> bytes | None:
        data = b""
        while len(data) < n:
            if self.server.stopping:
                return None
            try:
                chunk = self.sock.recv(n - len(data))
            except TimeoutError:
                continue
            except OSError:
                return None
            if not chunk:
                return None
            data += chunk
        return data

    def serve(self) -> None:
        try:
            while not self.closed:
                header = self._recv_exact(rtde.HEADER.size)
                if header is None:
                    break
                size, kind = rtde.HEADER.unpack(header)
                if size < rtde.HEADER.size:
                    logger.warning("RTDE %s: message size %d below the header size; closing", self.peer, size)
                    break
                payload = self._recv_exact(size - rtde.HEADER.size)
                if payload is None:
                    break
                try:
                    self._handle(kind, payload)
                except (struct.error, ValueError, IndexError) as exc:
                    logger.warning("RTDE %s: malformed %r message skipped (%s)", self.peer, chr(kind), exc)
        finally:
            self.close()

    def _handle(self, kind: int, payload: bytes) -> None:
        if kind == rtde.REQUEST_PROTOCOL_VERSION:
            (version,) = struct.unpack(">H", payload[:2])
            self.send(rtde.frame(kind, bytes([1 if version in (1, 2) else 0])))
        elif kind == rtde.GET_URCONTROL_VERSION:
            self.send(rtde.frame(kind, struct.pack(">IIII", *self.server.controller.settings.version)))
        elif kind == rtde.SETUP_OUTPUTS:
            (frequency,) = struct.unpack(">d", payload[:8])
            self._setup_outputs(frequency, rtde.parse_names(payload[8:]))
        elif kind == rtde.SETUP_INPUTS:
            self._setup_inputs(rtde.parse_names(payload))
        elif kind == rtde.START:
            self.streaming = self.output is not None
            self.send(rtde.frame(kind, bytes([1 if self.streaming else 0])))
        elif kind == rtde.PAUSE:
            self.streaming = False
            self.send(rtde.frame(kind, bytes([1])))
        elif kind == rtde.DATA_PACKAGE:
            self._data_package(payload)
        else:
            logger.warning("RTDE %s: unknown message type %d ignored", self.peer, kind)

    def _setup_outputs(self, frequency: float, names: list[str]) -> None:
        types = [rtde.output_type(name) or "NOT_FOUND" for name in names]
        if "NOT_FOUND" in types or not names:
            missing = [n for n, t in zip(names, types, strict=True) if t == "NOT_FOUND"]
            logger.warning("RTDE %s: output variables not found: %s", self.peer, missing)
            self.send(rtde.frame(rtde.SETUP_OUTPUTS, rtde.setup_reply(0, types)))
            return
        if not 0.0 < frequency <= CONTROLLER_HZ:
            frequency = CONTROLLER_HZ
        self.output = rtde.Recipe(1, tuple(names), tuple(types))
        self.decimation = max(1, round(CONTROLLER_HZ / frequency))
        self.send(rtde.frame(rtde.SETUP_OUTPUTS, rtde.setup_reply(1, types)))

    def _setup_inputs(self, names: list[str]) -> None:
        types = []
        for name in names:
            kind = rtde.input_type(name)
            if kind is None:
                types.append("NOT_FOUND")
            elif not self.server.claim_input(name, self):
                types.append("IN_USE")
            else:
                types.append(kind)
        if "NOT_FOUND" in types or "IN_USE" in types or not names:
            bad = [f"{n}:{t}" for n, t in zip(names, types, strict=True) if t in ("NOT_FOUND", "IN_USE")]
            logger.warning("RTDE %s: input recipe refused: %s", self.peer, bad)
            used = {n for recipe in self.inputs.values() for n in recipe.names}
            self.server.unclaim(
                [n for n, t in zip(names, types, strict=True) if t not in ("NOT_FOUND", "IN_USE") and n not in used],
                self,
            )
            self.send(rtde.frame(rtde.SETUP_INPUTS, rtde.setup_reply(0, types)))
            return
        recipe_id = len(self.inputs) + 1
        self.inputs[recipe_id] = rtde.Recipe(recipe_id, tuple(names), tuple(types))
        self.send(rtde.frame(rtde.SETUP_INPUTS, rtde.setup_reply(recipe_id, types)))

    def _data_package(self, payload: bytes) -> None:
        recipe = self.inputs.get(payload[0]) if payload else None
        if recipe is None:
            logger.warning("RTDE %s: data package for unknown input recipe %s ignored", self.peer, payload[:1])
            return
        if len(payload) - 1 != recipe.size:
            self.server.note_bad_package(
                f"input package of {len(payload) - 1} bytes for recipe {recipe.recipe_id}, which needs "
                f"{recipe.size} ({','.join(recipe.names)}); ignored"
            )
            return
        self.server.controller.write_inputs(recipe.unpack(payload[1:]))

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self.streaming = False
        self.server.release(self)
        try:
            self.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        self.sock.close()


class RTDEServer(TcpService):
    """Accepts RTDE clients on (host, 30004) and streams the controller's state to them."""

    name = "rtde"

    def __init__(self, controller: FakeURController, host: str, port: int = 30004) -> None:
        super().__init__(host, port)
        self.controller = controller
        self._lock = threading.Lock()
        self._connections: list[_Connection] = []
        self._input_owner: dict[str, _Connection] = {}
        self.bad_packages: list[str] = []
        controller.add_publisher(self._publish)

    def values(self) -> dict[str, object]:
        return self.controller.outputs()

    def serve_client(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        host, port = sock.getpeername()[:2]
        conn = _Connection(self, sock, f"{host}:{port}")
        with self._lock:
            self._connections.append(conn)
        conn.serve()

    def _publish(self) -> None:
        for conn in list(self._connections):
            conn.publish()

    def claim_input(self, name: str, conn: _Connection) -> bool:
        """Inputs are exclusive across connections; within one connection many recipes may share a field."""
        with self._lock:
            owner = self._input_owner.setdefault(name, conn)
            return owner is conn

    def unclaim(self, names: list[str], conn: _Connection) -> None:
        """Give back inputs a refused recipe claimed."""
        with self._lock:
            for name in names:
                if self._input_owner.get(name) is conn:
                    del self._input_owner[name]

    def release(self, conn: _Connection) -> None:
        with self._lock:
            if conn in self._connections:
                self._connections.remove(conn)
            for name in [n for n, c in self._input_owner.items() if c is conn]:
                del self._input_owner[name]

    def note_bad_package(self, message: str) -> None:
        if message not in self.bad_packages:
            logger.warning("RTDE: %s", message)
            self.bad_packages.append(message)

    def drop_connections(self) -> None:
        """Fault injection: every client loses its link at once (a pulled cable, a controller reboot)."""
        for conn in list(self._connections):
            conn.close()

    def close(self) -> None:
        self._stopping.set()
        self.controller.remove_publisher(self._publish)
        self.drop_connections()
        super().close()
