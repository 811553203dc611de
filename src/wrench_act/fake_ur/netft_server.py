"""A fake ATI Net F/T (Axia80) sensor: answers the RDT protocol on a loopback UDP port.

It speaks the protocol of `wrench_act.drivers.netft`: 8-byte requests `'!HHI'` (0x1234, command, count) and 36-byte
records `'!IIIiiiiii'` (rdt_sequence, ft_sequence, status, Fx..Tz counts), network byte order.

- 0x0002, 0x0001 or 0x0003 with a count (0 = infinite) starts streaming to the sender's address at `rate_hz`,
  rdt_sequence restarting at 1 for each request; ft_sequence is a free-running counter of samples sent.
  Multi-block (0x0003) is answered with single records, one per datagram.
- 0x0000 stops streaming; 0x0042 sets a bias: later samples have the load of that moment subtracted.
- Malformed packets (wrong length or header, unknown command) are logged once each and ignored.

The wrench comes from `wrench_source()` (6,): Fx Fy Fz (N), Tx Ty Tz (Nm) in the SENSOR frame, the load applied to
the sensor (the real sensor's convention). Fault injection for tests: `pause_stream()`, `resume_stream()`,
`set_status(bits)`.
"""

import ipaddress
import logging
import select
import socket
import struct
import threading
import time
import urllib.parse
from collections.abc import Callable
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Self

import numpy as np

logger = logging.getLogger(__name__)

_REQUEST = struct.Struct("!HHI")
_RECORD = struct.Struct("!IIIiiiiii")
_HEADER = 0x1234
_START_COMMANDS = (0x0001, 0x0002, 0x0003)
_INT32_MIN, _INT32_MAX = -(1 << 31), (1 << 31) - 1


def _zero_wrench() -> np.ndarray:
    return np.zeros(6)


class FakeNetFT:
    """A fake Net F/T sensor on `host:port` (loopback only; port 0 = ephemeral, read `.port` after `start()`)."""

    def __init__(
        self,
        host: str,
        port: int = 49152,
        wrench_source: Callable[[], np.ndarray] | None = None,
        rate_hz: float = 1000.0,
        counts_per_force: float = 1e6,
        counts_per_torque: float = 1e6,
    ) -> None:
        if not ipaddress.ip_address(host).is_loopback:
            raise ValueError(f"FakeNetFT serves on loopback addresses only, got {host!r}")
        if not rate_hz > 0.0 or not counts_per_force > 0.0 or not counts_per_torque > 0.0:
            raise ValueError("FakeNetFT needs positive rate_hz, counts_per_force and counts_per_torque")
        self.host = host
        self.port = int(port)
        self.wrench_source = wrench_source or _zero_wrench
        self.period_s = 1.0 / rate_hz
        self._scale = np.array([counts_per_force] * 3 + [counts_per_torque] * 3)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._client: tuple[str, int] | None = None  # streaming to this address; None = not streaming
        self._remaining: int | None = None  # records left in a counted request; None = infinite
        self._rdt = 0
        self._ft = 0
        self._status = 0
        self._paused = False
        self._bias_counts = np.zeros(6, dtype=np.int64)
        self.records_sent = 0
        self.requests_received = 0

    @property
    def streaming(self) -> bool:
        """True while a start request is being answered (also while paused)."""
        return self._client is not None

    @property
    def counts_per_unit(self) -> tuple[float, float]:
        """(counts per N, counts per Nm): the calibration this sensor's records are scaled by."""
        return float(self._scale[0]), float(self._scale[3])

    def set_rate_hz(self, rate_hz: float) -> None:
        """The RDT output rate (Hz), as the sensor's `comm.cgi?comrdtrate` sets it."""
        if not 0.0 < rate_hz <= 10_000.0:
            raise ValueError(f"RDT rate {rate_hz} Hz is outside 1..10000")
        self.period_s = 1.0 / rate_hz

    def pause_stream(self) -> None:
        """Stop sending records without ending the stream (a stalled sensor or cable)."""
        self._paused = True

    def resume_stream(self) -> None:
        self._paused = False

    def set_status(self, bits: int) -> None:
        """Put `bits` into the status word of every following record (0 = healthy)."""
        self._status = int(bits) & 0xFFFFFFFF

    def start(self) -> Self:
        if self._thread is not None and self._thread.is_alive():
            return self
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((self.host, self.port))
        self._sock.setblocking(False)
        self.port = self._sock.getsockname()[1]
        self._stop.clear()
        self._thread = threading.Thread(target=self._serve, name=f"fake-netft-{self.port}", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving: end the thread (bounded join) and close the socket. Idempotent."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        if self._sock is not None:
            self._sock.close()
            self._sock = None
        self._client = None

    def __enter__(self) -> Self:
        return self.start()

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _counts(self) -> np.ndarray:
        wrench = np.asarray(self.wrench_source(), dtype=float).reshape(6)
        return np.clip(np.rint(wrench * self._scale), _INT32_MIN, _INT32_MAX).astype(np.int64)

    def _handle(self, data: bytes, addr: tuple[str, int]) -> None:
        if len(data) != _REQUEST.size:
            logger.warning("fake Net F/T: ignoring a %d-byte packet from %s (requests are 8 bytes)", len(data), addr)
            return
        header, command, count = _REQUEST.unpack(data)
        if header != _HEADER:
            logger.warning("fake Net F/T: ignoring a packet with header 0x%04X from %s", header, addr)
            return
        self.requests_received += 1
        with self._lock:
            if command in _START_COMMANDS:
                self._client, self._remaining, self._rdt = addr, (count or None), 0
            elif command == 0x0000:
                self._client = None
            elif command == 0x0042:
                self._bias_counts = self._counts()
            else:
                logger.warning("fake Net F/T: ignoring unknown command 0x%04X from %s", command, addr)

    def _send_record(self) -> None:
        with self._lock:
            client = self._client
            if client is None:
                return
            counts = np.clip(self._counts() - self._bias_counts, _INT32_MIN, _INT32_MAX)
            self._rdt = (self._rdt + 1) & 0xFFFFFFFF
            self._ft = (self._ft + 1) & 0xFFFFFFFF
            packet = _RECORD.pack(self._rdt, self._ft, self._status, *(int(c) for c in counts))
            if self._remaining is not None:
                self._remaining -= 1
                if self._remaining <= 0:
                    self._client = None
        assert self._sock is not None
        self._sock.sendto(packet, client)
        self.records_sent += 1

    def _serve(self) -> None:
        sock = self._sock
        assert sock is not None
        next_send = time.monotonic()
        while not self._stop.is_set():
            active = self._client is not None and not self._paused
            wait = max(0.0, next_send - time.monotonic()) if active else 0.05
            try:
                readable, _, _ = select.select([sock], [], [], wait)
                if readable:
                    data, addr = sock.recvfrom(2048)
            except (BlockingIOError, ConnectionError):
                continue
            except OSError as exc:
                if not self._stop.is_set():
                    logger.error("fake Net F/T: socket failed, stops serving: %s", exc)
                return
            if readable:
                try:
                    self._handle(data, addr)
                except Exception as exc:  # noqa: BLE001 (a broken wrench_source must not kill the server)
                    logger.error("fake Net F/T: cannot handle a request: %s", exc)
                continue
            now = time.monotonic()
            if not active:
                next_send = now
                continue
            if now >= next_send:
                try:
                    self._send_record()
                except Exception as exc:  # noqa: BLE001 (a broken wrench_source must not kill the server)
                    logger.error("fake Net F/T: cannot send a record: %s", exc)
                next_send += self.period_s
                if now - next_send > 10 * self.period_s:  # after a stall, do not burst to catch up
                    next_send = now + self.period_s


class FakeNetFTWeb:
    """The fake sensor's web server, what a driver configures a Net F/T through: `GET /netftcalapi.xml` (its
    calibration, `calcpf` and `calcpt`), `GET /comm.cgi?comrdtrate=<Hz>` (its RDT output rate) and
    `GET /setting.cgi?setuserfilter=<code>` (its low-pass filter code, stored: the fake does not filter)."""

    def __init__(self, sensor: FakeNetFT, host: str, port: int = 80) -> None:
        self.sensor, self.host, self.port = sensor, host, port
        self.filter_code: int | None = None
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None

    def start(self) -> Self:
        web = self

        class Handler(BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (http.server's name)
                status, body = web.answer(self.path)
                data = body.encode()
                self.send_response(status)
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args: object) -> None:
                logger.debug("fake Net F/T web: " + args[0], *args[1:])

        self._server = ThreadingHTTPServer((self.host, self.port), Handler)
        self.port = self._server.server_address[1]
        self._thread = threading.Thread(target=self._server.serve_forever, args=(0.1,), daemon=True)
        self._thread.start()
        return self

    def answer(self, path: str) -> tuple[int, str]:
        """(HTTP status, body) for a GET of `path`."""
        url = urllib.parse.urlsplit(path)
        query = dict(urllib.parse.parse_qsl(url.query))
        per_force, per_torque = self.sensor.counts_per_unit
        if url.path == "/netftcalapi.xml":
            return 200, (
                '<?xml version="1.0"?><netftCalibration>'
                f"<calcpf>{per_force:g}</calcpf><calcpt>{per_torque:g}</calcpt></netftCalibration>"
            )
        try:
            if url.path == "/comm.cgi" and "comrdtrate" in query:
                self.sensor.set_rate_hz(float(query["comrdtrate"]))
                return 200, f"RDT rate {query['comrdtrate']} Hz"
            if url.path == "/setting.cgi" and "setuserfilter" in query:
                code = int(query["setuserfilter"])
                if not 0 <= code <= 8:
                    raise ValueError(f"filter code {code}")
                self.filter_code = code
                return 200, f"filter {code}"
        except ValueError as exc:
            return 400, str(exc)
        return 404, f"not served by the fake Net F/T: {path}"

    def close(self) -> None:
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            self._server = None
