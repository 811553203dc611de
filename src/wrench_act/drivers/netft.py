"""Reader for an ATI Axia80 (SCHUNK FTN-AXIA80) or any ATI Net F/T box over RDT (Raw Data Transfer) on UDP.

Protocol (network byte order throughout):

- request, 8 bytes `'!HHI'`: header 0x1234, command, sample count (0 = infinite). Commands used here:
  0x0002 start streaming, 0x0000 stop, 0x0042 set the sensor's own bias. The sensor answers the IP and port that
  sent the request.
- record, 36 bytes `'!IIIiiiiii'`: rdt_sequence (1 at each request, rolls over after 2**32 - 1), ft_sequence (the
  sensor's free-running sample counter), status (0 = healthy), Fx Fy Fz Tx Ty Tz in counts.
  F = counts / counts_per_force (N), T = counts / counts_per_torque (Nm); read both from the sensor's calibration
  (`netftcalapi.xml`, fields `calcpf` and `calcpt`) and check there that the units are N and Nm.

Sign and frame: the Net F/T reports the load that the tool side applies TO the sensor, in the SENSOR frame. For a
tool pressed on a table that is the table's reaction, i.e. the force of the environment on the tool. This module
never changes sign or frame: the arm driver converts to the project's convention (the wrench the tool applies to
its environment, base frame at the TCP), using the sensor-to-TCP transform.

Threading: `start()` binds a UDP socket and starts a daemon thread that receives records; `latest()` returns the
mean of the samples since its previous call and raises `FTSensorFault` / `FTSensorStale` when the data must not
be used. Every socket wait is bounded, so the thread exits within about 0.1 s of `stop()`.
"""

import logging
import math
import socket
import struct
import threading
import time
import urllib.request
import xml.etree.ElementTree as ET
from collections import deque
from dataclasses import dataclass
from typing import Self

import numpy as np

from wrench_act.errors import SafetyFaultError, WrenchActError

logger = logging.getLogger(__name__)

RDT_HEADER = 0x1234
CMD_STOP = 0x0000
CMD_START_STREAMING = 0x0002
CMD_SET_BIAS = 0x0042
REQUEST = struct.Struct("!HHI")
RECORD = struct.Struct("!IIIiiiiii")
_SEQ_MOD = 1 << 32
_RECV_TIMEOUT_S = 0.05  # bound on every blocking receive of the reader thread


class FTSensorFault(SafetyFaultError):
    """The F/T sensor reported a non-zero status word (latched until the next `start()`), or receiving failed."""


class FTSensorStale(SafetyFaultError):
    """No F/T sample arrived for longer than the configured limit (cable, switch or sensor stalled)."""


class FTSensorNotResponding(SafetyFaultError):
    """The F/T sensor did not answer the start-streaming request."""


class FTTareRefused(WrenchActError, RuntimeError):
    """A tare was refused because the load varied during the window (someone touches the handle or tool)."""


@dataclass
class NetFTConfig:
    """Where the sensor is and how its counts scale. Data only."""

    sensor_ip: str
    port: int = 49152  # the sensor's RDT port (UDP)
    counts_per_force: float = 1_000_000.0  # counts per N (calibration field calcpf)
    counts_per_torque: float = 1_000_000.0  # counts per Nm (calibration field calcpt)
    stale_after_s: float = 0.01  # no new sample for this long (s) is a fault
    start_timeout_s: float = 1.0  # wait for the first record after each start request (s)
    start_retries: int = 10  # start requests sent before giving up (UDP may drop one)
    tare_samples: int = 100  # consecutive samples averaged by tare()
    average_max_samples: int = 10  # latest() averages at most this many newest samples (20 ms at 500 Hz)
    tare_max_spread_n: float = 0.5  # max peak-to-peak force on any axis in a tare window (N)
    tare_max_spread_nm: float = 0.05  # max peak-to-peak torque on any axis in a tare window (Nm)
    local_ip: str = ""  # local address to bind ("" = all interfaces), port chosen by the OS

    def __post_init__(self) -> None:
        if not isinstance(self.sensor_ip, str) or not self.sensor_ip:
            raise ValueError(f"NetFTConfig.sensor_ip must be a non-empty host name or IP, got {self.sensor_ip!r}")
        if not 1 <= int(self.port) <= 65535:
            raise ValueError(f"NetFTConfig.port must lie in 1..65535, got {self.port}")
        for name in ("counts_per_force", "counts_per_torque", "stale_after_s", "start_timeout_s"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f"NetFTConfig.{name} must be positive and finite, got {value}")
        for name in ("tare_max_spread_n", "tare_max_spread_nm"):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f"NetFTConfig.{name} must be >= 0 and finite, got {value}")
        if int(self.start_retries) < 1:
            raise ValueError(f"NetFTConfig.start_retries must be >= 1, got {self.start_retries}")
        if int(self.average_max_samples) < 1:
            raise ValueError(f"NetFTConfig.average_max_samples must be >= 1, got {self.average_max_samples}")
        if int(self.tare_samples) < 2:
            raise ValueError(
                f"NetFTConfig.tare_samples must be >= 2 (a spread needs two samples), got {self.tare_samples}"
            )


@dataclass(frozen=True)
class NetFTSample:
    """One tared reading: wrench (Fx Fy Fz in N, Tx Ty Tz in Nm) in the SENSOR frame, load applied to the sensor."""

    wrench_sensor: np.ndarray  # (6,) N, Nm, sensor frame, software bias removed
    time_s: float  # time.monotonic() when the record was received (s)
    rdt_sequence: int
    ft_sequence: int
    status: int


@dataclass(frozen=True)
class NetFTStats:
    """Record counters since the last `start()`."""

    received: int  # well-formed records received from the sensor
    dropped: int  # records whose rdt_sequence did not increase (duplicate or out of order)
    lost: int  # gaps in rdt_sequence: records the network never delivered
    ignored: int  # datagrams of a wrong length or from another address


def parse_calibration_xml(xml_text: str) -> tuple[float, float]:
    """(counts_per_force per N, counts_per_torque per Nm) from the text of the sensor's `netftcalapi.xml`.

    Reads the fields `calcpf` and `calcpt` wherever they sit in the document. The units are whatever the sensor is
    configured for; the caller checks that they are N and Nm.
    """
    try:
        root = ET.fromstring(xml_text)
    except ET.ParseError as exc:
        raise ValueError(f"Net F/T calibration XML does not parse: {exc}") from exc
    values = []
    for field_name in ("calcpf", "calcpt"):
        element = root if root.tag == field_name else root.find(f".//{field_name}")
        if element is None or element.text is None:
            raise ValueError(f"Net F/T calibration XML has no <{field_name}> field")
        try:
            value = float(element.text.strip())
        except ValueError as exc:
            raise ValueError(f"Net F/T calibration <{field_name}> is not a number: {element.text!r}") from exc
        if not math.isfinite(value) or value <= 0.0:
            raise ValueError(f"Net F/T calibration <{field_name}> must be positive, got {value}")
        values.append(value)
    return values[0], values[1]


def _http_get(sensor_ip: str, url: str, timeout_s: float, what: str) -> str:
    """GET `url` from the sensor's web server (no proxy, bounded); its text, or `FTSensorNotResponding`."""
    opener = urllib.request.build_opener(urllib.request.ProxyHandler({}))
    try:
        with opener.open(url, timeout=timeout_s) as response:
            return response.read(1 << 20).decode("utf-8", errors="replace")
    except OSError as exc:
        raise FTSensorNotResponding(f"Net F/T {sensor_ip}: cannot {what} ({url}): {exc}") from exc


def fetch_calibration(sensor_ip: str, http_port: int = 80, timeout_s: float = 1.0) -> tuple[float, float]:
    """Fetch `http://<sensor_ip>:<http_port>/netftcalapi.xml` (no proxy, bounded) and parse calcpf / calcpt."""
    url = f"http://{sensor_ip}:{http_port}/netftcalapi.xml"
    return parse_calibration_xml(_http_get(sensor_ip, url, timeout_s, "read its calibration"))


def configure_stream(
    sensor_ip: str, http_port: int, rdt_rate_hz: int | None, filter_code: int | None, timeout_s: float = 1.0
) -> None:
    """Set the sensor's RDT output rate (Hz, `comm.cgi?comrdtrate`) and its low-pass filter (`setting.cgi?
    setuserfilter`, the code its manual lists: 0 = off) over its web server; None leaves a setting as it is."""
    base = f"http://{sensor_ip}:{http_port}"
    if rdt_rate_hz is not None:
        _http_get(sensor_ip, f"{base}/comm.cgi?comrdtrate={int(rdt_rate_hz)}", timeout_s, "set its RDT rate")
    if filter_code is not None:
        _http_get(sensor_ip, f"{base}/setting.cgi?setuserfilter={int(filter_code)}", timeout_s, "set its filter")


class NetFTReader:
    """Streams RDT records from one Net F/T sensor in a daemon thread; `latest()` gives the tared mean of the
    samples since its last call."""

    def __init__(self, config: NetFTConfig) -> None:
        self.config = config
        self._scale = np.array([config.counts_per_force] * 3 + [config.counts_per_torque] * 3)
        self._lock = threading.Lock()
        self._bias = np.zeros(6)
        self._sock: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._first = threading.Event()
        self._sensor_addr: tuple[str, int] = ("", 0)
        self._reset_stream_state()

    def _reset_stream_state(self) -> None:
        self._raw: np.ndarray | None = None  # newest scaled wrench, bias not removed (N, Nm, sensor frame)
        self._recent: deque[np.ndarray] = deque(maxlen=self.config.average_max_samples)
        self._since_read = 0  # samples received since the last `latest()`
        self._time_s = 0.0
        self._rdt = 0
        self._ft = 0
        self._status = 0
        self._last_rdt: int | None = None
        self._fault: str | None = None
        self._received = self._dropped = self._lost = self._ignored = 0
        self._tare_buf: list[np.ndarray] | None = None
        self._tare_done = threading.Event()

    @property
    def _name(self) -> str:
        return f"Net F/T {self.config.sensor_ip}"

    @property
    def is_running(self) -> bool:
        """True while the reader thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def bias(self) -> np.ndarray:
        """The software bias (6,) subtracted from every sample (N, Nm, sensor frame)."""
        with self._lock:
            return self._bias.copy()

    @property
    def stats(self) -> NetFTStats:
        with self._lock:
            return NetFTStats(self._received, self._dropped, self._lost, self._ignored)

    def _send(self, command: int, count: int = 0) -> None:
        assert self._sock is not None
        self._sock.sendto(REQUEST.pack(RDT_HEADER, command, count), self._sensor_addr)

    def start(self) -> None:
        """Bind, request streaming (retried) and wait for the first record; raises `FTSensorNotResponding`."""
        if self.is_running:
            return
        cfg = self.config
        try:
            ip = socket.getaddrinfo(cfg.sensor_ip, cfg.port, socket.AF_INET, socket.SOCK_DGRAM)[0][4][0]
        except OSError as exc:
            raise FTSensorNotResponding(f"{self._name}: cannot resolve the sensor address: {exc}") from exc
        self._sensor_addr = (ip, int(cfg.port))
        with self._lock:
            self._reset_stream_state()
        self._stop.clear()
        self._first.clear()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.bind((cfg.local_ip, 0))
        self._sock.settimeout(_RECV_TIMEOUT_S)
        self._thread = threading.Thread(target=self._run, name=f"netft-{cfg.sensor_ip}", daemon=True)
        self._thread.start()
        for _ in range(int(cfg.start_retries)):
            try:
                self._send(CMD_START_STREAMING)
            except OSError as exc:
                logger.warning("%s: start request failed: %s", self._name, exc)
            if self._first.wait(cfg.start_timeout_s):
                return
        self.stop()
        raise FTSensorNotResponding(
            f"{self._name}: no RDT record from {ip}:{cfg.port} after {cfg.start_retries} start requests "
            f"({cfg.start_timeout_s:g} s each); check the IP, the port, the cable and that RDT is enabled"
        )

    def stop(self) -> None:
        """Request stop (0x0000), end the thread and close the socket. Idempotent."""
        if self._sock is None:
            return
        try:
            self._send(CMD_STOP)
        except OSError:
            pass
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            if self._thread.is_alive():
                logger.error("%s: reader thread did not exit within 1 s", self._name)
        self._sock.close()
        self._sock = None

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.stop()

    def _run(self) -> None:
        sock = self._sock
        assert sock is not None
        while not self._stop.is_set():
            try:
                data, addr = sock.recvfrom(4096)
            except TimeoutError:
                continue
            except OSError as exc:
                if not self._stop.is_set():
                    with self._lock:
                        self._fault = self._fault or f"{self._name}: receive failed: {exc}"
                    logger.error("%s: receive failed, reader stops: %s", self._name, exc)
                return
            now = time.monotonic()
            if addr[0] != self._sensor_addr[0] or not data or len(data) % RECORD.size:
                with self._lock:
                    self._ignored += 1
                continue
            for offset in range(0, len(data), RECORD.size):  # several records if the sensor sends multi-block
                self._handle_record(RECORD.unpack_from(data, offset), now)

    def _handle_record(self, record: tuple[int, ...], now: float) -> None:
        rdt, ft, status = record[:3]
        with self._lock:
            self._received += 1
            if self._last_rdt is not None:
                step = (rdt - self._last_rdt) % _SEQ_MOD
                if step == 0 or step >= _SEQ_MOD // 2:
                    self._dropped += 1
                    return
                self._lost += step - 1
            self._last_rdt = rdt
            raw = np.asarray(record[3:], dtype=float) / self._scale
            self._raw, self._time_s, self._rdt, self._ft, self._status = raw, now, rdt, ft, status
            self._recent.append(raw)
            self._since_read += 1
            if status != 0 and self._fault is None:
                self._fault = f"{self._name}: status 0x{status:08X} in record {rdt} (sensor reports an error; latched)"
                logger.error("%s", self._fault)
            if self._tare_buf is not None and len(self._tare_buf) < self.config.tare_samples:
                self._tare_buf.append(raw)
                if len(self._tare_buf) >= self.config.tare_samples:
                    self._tare_done.set()
        self._first.set()

    def latest(self) -> NetFTSample:
        """The tared mean of the samples received since the previous call, at most the newest `average_max_samples`
        (the newest one if none arrived since), stamped with the newest's time. Raises `FTSensorFault` (status
        latched) or `FTSensorStale` (too old, not running). Averaging lowers the noise of a sensor streaming faster
        than it is read."""
        with self._lock:
            fault, raw, t = self._fault, self._raw, self._time_s
            if self._since_read > 0:
                n = min(self._since_read, len(self._recent))
                raw = np.mean(list(self._recent)[-n:], axis=0)
                self._raw, self._since_read = raw, 0
            sample_fields = (self._rdt, self._ft, self._status)
            bias = self._bias
        if fault is not None:
            raise FTSensorFault(fault)
        if raw is None or self._sock is None:
            raise FTSensorStale(f"{self._name}: not streaming (call start())")
        age = time.monotonic() - t
        limit = self.config.stale_after_s
        if age > limit:
            raise FTSensorStale(f"{self._name}: no sample for {age * 1e3:.0f} ms (limit {limit * 1e3:.0f} ms)")
        return NetFTSample(raw - bias, t, *sample_fields)

    def mean_at_rest(self) -> np.ndarray:
        """The mean raw reading (6,) over `tare_samples` consecutive samples (N, Nm, sensor frame, no bias removed).

        Refuses with `FTTareRefused` when any force axis varies by more than `tare_max_spread_n` or any torque axis
        by more than `tare_max_spread_nm` (peak to peak) in the window: something touches the handle or tool.
        """
        cfg = self.config
        self.latest()  # raises if faulted or stale
        with self._lock:
            self._tare_buf = []
            self._tare_done.clear()
        # Worst case that is not yet a stale fault: one sample per stale period.
        done = self._tare_done.wait(cfg.tare_samples * cfg.stale_after_s + 0.1)
        with self._lock:
            window, self._tare_buf = self._tare_buf, None
        self.latest()  # a fault or stall during the window wins over the reading
        if not done or window is None:
            raise FTSensorStale(f"{self._name}: got fewer than {cfg.tare_samples} samples in time")
        samples = np.stack(window)
        spread = samples.max(axis=0) - samples.min(axis=0)
        force_spread, torque_spread = float(spread[:3].max()), float(spread[3:].max())
        if force_spread > cfg.tare_max_spread_n or torque_spread > cfg.tare_max_spread_nm:
            raise FTTareRefused(
                f"{self._name}: reading at rest refused, the load varied by {force_spread:.3f} N / "
                f"{torque_spread:.4f} Nm over {cfg.tare_samples} samples (limits {cfg.tare_max_spread_n} N / "
                f"{cfg.tare_max_spread_nm} Nm); do not touch the handle or tool, the old bias is kept"
            )
        return samples.mean(axis=0)

    def tare(self) -> np.ndarray:
        """Set the software bias to `mean_at_rest()` and return it (N, Nm); a refused reading keeps the old bias."""
        bias = self.mean_at_rest()
        self.set_bias(bias)
        return bias.copy()

    def set_bias(self, bias: np.ndarray) -> None:
        """The software bias (6,) subtracted from every later sample (N, Nm, sensor frame)."""
        with self._lock:
            self._bias = np.asarray(bias, dtype=float).copy()

    def hardware_bias(self) -> None:
        """Ask the sensor to bias itself (0x0042) at the current load, and reset the software bias to zero."""
        if self._sock is None:
            raise FTSensorStale(f"{self._name}: not streaming (call start())")
        self._send(CMD_SET_BIAS)
        with self._lock:
            self._bias = np.zeros(6)
