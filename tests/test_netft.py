"""Net F/T RDT reader against the fake sensor and against raw sockets, all over real loopback UDP."""

import http.server
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from wrench_act.drivers.netft import (
    FTSensorFault,
    FTSensorNotResponding,
    FTSensorStale,
    FTTareRefused,
    NetFTConfig,
    NetFTReader,
    configure_stream,
    fetch_calibration,
    parse_calibration_xml,
)
from wrench_act.errors import SafetyFaultError
from wrench_act.fake_ur.netft_server import FakeNetFT, FakeNetFTWeb

pytestmark = pytest.mark.timeout(10)

HOST = "127.0.0.1"
CPF, CPT = 1_000_000.0, 250_000.0  # counts per N, counts per Nm (different on purpose)
RECORD = struct.Struct("!IIIiiiiii")
REQUEST = struct.Struct("!HHI")


def wait_for(condition: Callable[[], bool], timeout_s: float = 2.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.002)
    return condition()


class Source:
    """A wrench source the test changes while the fake serves it (N, Nm, sensor frame)."""

    def __init__(self, wrench: np.ndarray | None = None) -> None:
        self.wrench = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        self.noise = np.zeros(6)  # peak amplitude of a 50 Hz sine on every axis
        self.t0 = time.monotonic()

    def __call__(self) -> np.ndarray:
        return self.wrench + self.noise * np.sin(2 * np.pi * 50.0 * (time.monotonic() - self.t0))


@pytest.fixture
def source() -> Source:
    return Source()


@pytest.fixture
def fake(source: Source) -> Iterator[FakeNetFT]:
    with FakeNetFT(HOST, port=0, wrench_source=source, counts_per_force=CPF, counts_per_torque=CPT) as server:
        yield server


@pytest.fixture
def make_reader() -> Iterator[Callable[..., NetFTReader]]:
    readers: list[NetFTReader] = []

    def _make(port: int, **fields) -> NetFTReader:
        fields.setdefault("stale_after_s", 0.5)
        cfg = NetFTConfig(
            sensor_ip=HOST, port=port, counts_per_force=CPF, counts_per_torque=CPT, local_ip=HOST, **fields
        )
        reader = NetFTReader(cfg)
        readers.append(reader)
        return reader

    yield _make
    for reader in readers:
        reader.stop()


def test_known_wrench_reads_back_scaled_in_newtons_and_newton_metres(fake, source, make_reader):
    source.wrench = np.array([1.5, -2.25, 12.0, 0.125, -0.3, 0.05])
    reader = make_reader(fake.port)
    reader.start()
    sample = reader.latest()
    np.testing.assert_allclose(sample.wrench_sensor[:3], source.wrench[:3], atol=1.0 / CPF)
    np.testing.assert_allclose(sample.wrench_sensor[3:], source.wrench[3:], atol=1.0 / CPT)
    assert sample.status == 0 and sample.rdt_sequence >= 1
    assert abs(time.monotonic() - sample.time_s) < 0.5


def _start_against_raw_sensor(reader: NetFTReader, sensor: socket.socket) -> tuple[tuple[str, int], threading.Thread]:
    """Run reader.start() while `sensor` (a raw socket) answers the start request with record 1."""
    starter = threading.Thread(target=reader.start, daemon=True)
    starter.start()
    request, client = sensor.recvfrom(64)
    assert REQUEST.unpack(request) == (0x1234, 0x0002, 0)
    return client, starter


def _record(seq: int, fz_counts: int, status: int = 0) -> bytes:
    return RECORD.pack(seq, 1000 + seq % 1000, status, 0, 0, fz_counts, 0, 0, 0)


@pytest.fixture
def raw_sensor() -> Iterator[socket.socket]:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind((HOST, 0))
    sock.settimeout(2.0)
    yield sock
    sock.close()


def test_duplicate_and_out_of_order_records_are_dropped_and_the_rest_averaged_per_read(raw_sensor, make_reader):
    reader = make_reader(raw_sensor.getsockname()[1], stale_after_s=2.0)
    client, starter = _start_against_raw_sensor(reader, raw_sensor)
    raw_sensor.sendto(_record(1, 1_000_000), client)
    starter.join(2.0)
    assert reader.is_running
    # 3 (record 2 lost), 2 (late: drop), 3 (duplicate: drop), 5 (record 4 lost), then garbage of a wrong length.
    for seq in (3, 2, 3, 5):
        raw_sensor.sendto(_record(seq, seq * 1_000_000), client)
    raw_sensor.sendto(b"\x00" * 35, client)
    assert wait_for(lambda: reader.stats.ignored == 1)
    stats = reader.stats
    assert (stats.received, stats.dropped, stats.lost) == (5, 2, 2)
    sample = reader.latest()
    assert sample.rdt_sequence == 5
    # The mean of the accepted records 1, 3 and 5 since the first read; the dropped ones count for nothing.
    assert sample.wrench_sensor[2] == pytest.approx(3.0)
    assert reader.latest().wrench_sensor[2] == pytest.approx(3.0)  # nothing new: the same reading
    raw_sensor.sendto(_record(6, 6_000_000), client)
    assert wait_for(lambda: reader.stats.received == 6)
    assert reader.latest().wrench_sensor[2] == pytest.approx(6.0)  # only what arrived since the last read


def test_rdt_sequence_rollover_is_not_a_drop(raw_sensor, make_reader):
    reader = make_reader(raw_sensor.getsockname()[1], stale_after_s=2.0)
    client, starter = _start_against_raw_sensor(reader, raw_sensor)
    top = (1 << 32) - 1
    raw_sensor.sendto(_record(top - 1, 1), client)
    starter.join(2.0)
    for seq in (top, 0, top, 1):  # the second `top` is late after the rollover
        raw_sensor.sendto(_record(seq, 7), client)
    assert wait_for(lambda: reader.stats.received == 5)
    assert (reader.stats.dropped, reader.stats.lost) == (1, 0)
    assert reader.latest().rdt_sequence == 1


def test_nonzero_status_latches_a_fault_naming_the_status(fake, make_reader):
    reader = make_reader(fake.port)
    reader.start()
    reader.latest()
    fake.set_status(0x80000000)
    with pytest.raises(FTSensorFault, match="0x80000000"):
        assert wait_for(lambda: reader.latest() is None, timeout_s=1.0)
    fake.set_status(0)
    time.sleep(0.02)
    with pytest.raises(FTSensorFault, match="0x80000000"):  # latched: a healthy record does not clear it
        reader.latest()
    assert issubclass(FTSensorFault, SafetyFaultError)


def test_stopped_stream_makes_latest_raise_stale_within_a_few_periods(fake, make_reader):
    stale = 0.05
    reader = make_reader(fake.port, stale_after_s=stale)
    reader.start()
    assert wait_for(lambda: reader.stats.received > 20)
    reader.latest()
    fake.pause_stream()
    paused_at = time.monotonic()
    with pytest.raises(FTSensorStale, match=r"Net F/T 127\.0\.0\.1: no sample for \d+ ms \(limit 50 ms\)"):
        while time.monotonic() - paused_at < 10 * stale:
            reader.latest()
            time.sleep(0.001)
    assert time.monotonic() - paused_at < 4 * stale
    fake.resume_stream()
    assert wait_for(lambda: _healthy(reader))


def _healthy(reader: NetFTReader) -> bool:
    try:
        reader.latest()
    except FTSensorStale:
        return False
    return True


def test_tare_removes_a_constant_offset(fake, source, make_reader):
    source.wrench = np.array([3.0, -1.0, 20.0, 0.2, 0.1, -0.4])
    reader = make_reader(fake.port, tare_samples=50)
    reader.start()
    bias = reader.tare()
    np.testing.assert_allclose(bias, source.wrench, atol=1.0 / CPT)
    np.testing.assert_allclose(reader.latest().wrench_sensor, 0.0, atol=1.0 / CPT)
    source.wrench = source.wrench + np.array([0.0, 0.0, -5.0, 0.0, 0.0, 0.0])
    assert wait_for(lambda: abs(reader.latest().wrench_sensor[2] + 5.0) < 1e-5)


def test_tare_refuses_while_the_load_varies_and_keeps_the_old_bias(fake, source, make_reader):
    source.wrench = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
    reader = make_reader(fake.port, tare_samples=50, tare_max_spread_n=0.5, tare_max_spread_nm=0.05)
    reader.start()
    old = reader.tare()
    source.noise = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])  # 4 N peak to peak on Fz, 50 Hz
    with pytest.raises(FTTareRefused, match=r"varied by \d+\.\d+ N"):
        reader.tare()
    np.testing.assert_array_equal(reader.bias, old)


def test_start_against_a_silent_port_raises_within_the_retry_bound(raw_sensor, make_reader):
    timeout_s, retries = 0.05, 3
    port = raw_sensor.getsockname()[1]
    reader = make_reader(port, start_timeout_s=timeout_s, start_retries=retries)
    started = time.monotonic()
    with pytest.raises(FTSensorNotResponding, match=rf"127\.0\.0\.1:{port} after 3 start requests"):
        reader.start()
    elapsed = time.monotonic() - started
    assert timeout_s * retries * 0.9 <= elapsed < timeout_s * retries + 0.5
    assert not reader.is_running
    requests = []
    raw_sensor.settimeout(0.1)
    with pytest.raises(TimeoutError):
        while True:
            requests.append(REQUEST.unpack(raw_sensor.recvfrom(64)[0]))
    assert requests.count((0x1234, 0x0002, 0)) == retries  # plus the stop request on the way out
    assert requests[-1] == (0x1234, 0x0000, 0)


def test_stop_ends_the_thread_and_the_fake_stream(fake, make_reader):
    reader = make_reader(fake.port)
    reader.start()
    assert reader.is_running and fake.streaming
    stop_at = time.monotonic()
    reader.stop()
    assert time.monotonic() - stop_at < 0.2
    assert not reader.is_running
    assert wait_for(lambda: not fake.streaming, timeout_s=1.0)
    sent = fake.records_sent
    time.sleep(0.05)
    assert fake.records_sent == sent
    reader.stop()  # idempotent
    with pytest.raises(FTSensorStale, match="not streaming"):
        reader.latest()


def test_hardware_bias_command_zeroes_the_fake(fake, source, make_reader):
    source.wrench = np.array([0.0, 0.0, 9.0, 0.0, 0.5, 0.0])
    reader = make_reader(fake.port)
    reader.start()
    reader.hardware_bias()
    assert wait_for(lambda: np.allclose(reader.latest().wrench_sensor, 0.0, atol=1.0 / CPT))


def test_fake_ignores_malformed_packets_and_keeps_serving(fake, make_reader):
    junk = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        junk.sendto(b"hello", (HOST, fake.port))
        junk.sendto(REQUEST.pack(0xBEEF, 0x0002, 0), (HOST, fake.port))
    finally:
        junk.close()
    time.sleep(0.02)
    assert not fake.streaming
    reader = make_reader(fake.port)
    reader.start()
    assert reader.latest().rdt_sequence >= 1


def test_fake_counted_request_sends_that_many_records(fake):
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind((HOST, 0))
    client.settimeout(0.2)
    try:
        client.sendto(REQUEST.pack(0x1234, 0x0001, 3), (HOST, fake.port))
        records = []
        with pytest.raises(TimeoutError):
            while True:
                records.append(RECORD.unpack(client.recvfrom(64)[0]))
    finally:
        client.close()
    assert [r[0] for r in records] == [1, 2, 3]
    assert records[0][1] < records[1][1] < records[2][1]


CAL_XML = """<?xml version="1.0" encoding="utf-8"?>
<netft><calsn>FT12345</calsn><calfu>2</calfu><caltu>3</caltu>
<calcpf>1000000</calcpf><calcpt>250000.5</calcpt></netft>"""


def test_calibration_xml_gives_counts_per_force_and_torque():
    assert parse_calibration_xml(CAL_XML) == (1_000_000.0, 250_000.5)
    with pytest.raises(ValueError, match="calcpt"):
        parse_calibration_xml("<netft><calcpf>1000000</calcpf></netft>")
    with pytest.raises(ValueError, match="does not parse"):
        parse_calibration_xml("<netft>")


def test_calibration_is_fetched_over_http():
    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            body = CAL_XML.encode() if self.path == "/netftcalapi.xml" else b""
            self.send_response(200 if body else 404)
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: object) -> None:
            pass

    server = http.server.HTTPServer((HOST, 0), Handler)
    thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.05}, daemon=True)
    thread.start()
    try:
        assert fetch_calibration(HOST, http_port=server.server_address[1], timeout_s=1.0) == (1_000_000.0, 250_000.5)
    finally:
        server.shutdown()
        server.server_close()


def test_the_driver_sets_the_sensors_rate_and_filter_and_reads_its_scale_over_its_web_server(source) -> None:
    """configure_stream sets the fake sensor's RDT rate and filter code through its web server (real HTTP on
    loopback), and the calibration it serves scales the records: a reader built from it reads the true wrench."""
    source.wrench = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.3])
    with FakeNetFT(
        HOST, port=0, wrench_source=source, rate_hz=100.0, counts_per_force=CPF, counts_per_torque=CPT
    ) as fake:
        web = FakeNetFTWeb(fake, HOST, port=0).start()
        try:
            configure_stream(HOST, web.port, rdt_rate_hz=1000, filter_code=2)
            assert fake.period_s == pytest.approx(1e-3) and web.filter_code == 2
            per_force, per_torque = fetch_calibration(HOST, http_port=web.port)
            with pytest.raises(FTSensorNotResponding, match="RDT rate"):
                configure_stream(HOST, web.port, rdt_rate_hz=100_000, filter_code=None)
        finally:
            web.close()
        config = NetFTConfig(
            sensor_ip=HOST, port=fake.port, counts_per_force=per_force, counts_per_torque=per_torque, local_ip=HOST
        )
        with NetFTReader(config) as reader:
            start, before = time.monotonic(), fake.records_sent
            time.sleep(0.2)
            rate_hz = (fake.records_sent - before) / (time.monotonic() - start)
            np.testing.assert_allclose(reader.latest().wrench_sensor, source.wrench, atol=1e-5)
    assert rate_hz > 500.0, f"the sensor streamed at {rate_hz:.0f} Hz after being set to 1 kHz"


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("port", 0, "port"),
        ("counts_per_force", 0.0, "counts_per_force"),
        ("stale_after_s", -1.0, "stale_after_s"),
        ("start_retries", 0, "start_retries"),
        ("tare_samples", 1, "tare_samples"),
        ("tare_max_spread_n", float("nan"), "tare_max_spread_n"),
    ],
)
def test_config_rejects_bad_values(field, value, message):
    with pytest.raises(ValueError, match=message):
        NetFTConfig(sensor_ip=HOST, **{field: value})
