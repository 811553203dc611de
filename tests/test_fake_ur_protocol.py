"""`wrench-act-fake-ur` pinned against what a real UR e-Series controller (PolyScope 5.15) does on the wire.

The fake runs as a real subprocess on 127.0.0.61 and is driven over real loopback sockets, either by the real,
unmodified ur_rtde 1.6.5 wheel or by a raw RTDE client written here (frame: uint16 size including the 3-byte
header, uint8 type, payload; big-endian). ur_rtde's constructors hold the GIL, so every ur_rtde client runs in a
child Python process (`run_client`) that prints one `RESULT {json}` line for the test to judge; the child is
always bounded by a timeout.

Reference: /work/shared/reference/ur_rtde_protocol.md (what ur_rtde sends and expects), UR's RTDE guide for the
field types. Between tests the fake is left with its stops cleared, the program stopped and the scene at home
(`fake clear_stops`, `fake reset 0`); a fake whose 500 Hz loop died is restarted.
"""

import itertools
import json
import math
import socket
import statistics
import struct
import subprocess
import sys
import textwrap
import time
from contextlib import ExitStack
from pathlib import Path
from typing import Self

import pytest

from tests.fake_ur import dashboard, fake_ur

HOST = "127.0.0.61"
RTDE_PORT = 30004
CLIENT_TIMEOUT_S = 15.0
HOME_TCP_M = (0.45, 0.0, 0.15)  # the twin's home keyframe (fake reset 0)

# Every test body is bounded; the module fixture's fake start (MuJoCo import, scene build) is bounded by
# tests.fake_ur's own ready timeout.
pytestmark = pytest.mark.timeout(20, func_only=True)

# ------------------------------------------------------------------------------------------ RTDE field types
# Output types as UR's RTDE guide documents them (ur_rtde decodes with its own table of the same types).
_VECTOR6D = [
    "target_q",
    "target_qd",
    "target_qdd",
    "target_current",
    "target_moment",
    "actual_q",
    "actual_qd",
    "actual_current",
    "joint_control_output",
    "actual_TCP_pose",
    "actual_TCP_speed",
    "actual_TCP_force",
    "target_TCP_pose",
    "target_TCP_speed",
    "joint_temperatures",
    "actual_joint_voltage",
    "ft_raw_wrench",
    "payload_inertia",
]
_DOUBLE = [
    "timestamp",
    "actual_execution_time",
    "speed_scaling",
    "target_speed_fraction",
    "actual_momentum",
    "actual_main_voltage",
    "actual_robot_voltage",
    "actual_robot_current",
    "standard_analog_input0",
    "standard_analog_input1",
    "standard_analog_output0",
    "standard_analog_output1",
    "payload",
]
UR_OUTPUT_TYPES: dict[str, str] = {
    **dict.fromkeys(_VECTOR6D, "VECTOR6D"),
    **dict.fromkeys(_DOUBLE, "DOUBLE"),
    "actual_digital_input_bits": "UINT64",
    "actual_digital_output_bits": "UINT64",
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "joint_mode": "VECTOR6INT32",
    "actual_tool_accelerometer": "VECTOR3D",
    "payload_cog": "VECTOR3D",
    "runtime_state": "UINT32",
    "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32",
    "output_int_register_2": "INT32",
    **{f"output_int_register_{i}": "INT32" for i in range(12, 20)},
    **{f"output_double_register_{i}": "DOUBLE" for i in range(12, 20)},
}
# More documented outputs the fake also advertises (not requested by ur_rtde's receive interface at 5.15).
UR_MORE_OUTPUT_TYPES = {
    "safety_status": "INT32",
    "elbow_position": "VECTOR3D",
    "elbow_velocity": "VECTOR3D",
    "actual_current_as_torque": "VECTOR6D",
    "analog_io_types": "UINT32",
    "io_current": "DOUBLE",
    "tool_mode": "UINT32",
    "tool_analog_input_types": "UINT32",
    "tool_analog_input0": "DOUBLE",
    "tool_output_voltage": "INT32",
    "tool_output_current": "DOUBLE",
    "tool_temperature": "DOUBLE",
    "output_bit_registers0_to_31": "UINT32",
    "output_double_register_47": "DOUBLE",
}
TYPE_SIZES = {"DOUBLE": 8, "UINT32": 4, "INT32": 4, "UINT64": 8, "VECTOR3D": 24, "VECTOR6D": 48, "VECTOR6INT32": 24}

# ------------------------------------------------------------------------------------------ fixtures, helpers


class FakeProcess:
    """The fake controller subprocess of this module; restartable, each run logging to its own file."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = log_dir
        self.starts = 0
        self._stack: ExitStack | None = None

    @property
    def log_path(self) -> Path:
        return self.log_dir / f"fake_ur-{self.starts}.log"

    def start(self) -> None:
        self.starts += 1
        stack = ExitStack()
        stack.enter_context(fake_ur(HOST, self.log_path))
        self._stack = stack

    def stop(self) -> None:
        if self._stack is not None:
            self._stack.close()
            self._stack = None

    def restart(self) -> None:
        self.stop()
        self.start()

    def log(self) -> str:
        return self.log_path.read_text()


def fake_status() -> dict[str, str]:
    """`fake status` as a dict: cycles, overrun_cycles, runtime_state, safety_mode, motion, events."""
    reply = dashboard(HOST, "fake status")
    assert reply.startswith("fake: cycles"), reply
    words = reply.split()[1:]
    return dict(zip(words[::2], words[1::2], strict=False))


def controller_cycling() -> bool:
    """The fake's 500 Hz loop is alive: its cycle count advances."""
    before = int(fake_status()["cycles"])
    time.sleep(0.1)
    return int(fake_status()["cycles"]) > before


@pytest.fixture(scope="module")
def fake(tmp_path_factory: pytest.TempPathFactory):
    proc = FakeProcess(tmp_path_factory.mktemp("fake_ur_protocol"))
    proc.start()
    try:
        yield proc
    finally:
        proc.stop()


def _clean() -> None:
    assert dashboard(HOST, "fake clear_stops").startswith("fake: stops cleared"), "fake clear_stops failed"
    assert dashboard(HOST, "fake reset 0").startswith("fake: scene reset"), "fake reset 0 failed"


@pytest.fixture(autouse=True)
def clean_fake(fake: FakeProcess):
    """Each test starts on a cycling fake with no stops, no program and the home scene; and leaves it so."""
    if not controller_cycling():
        fake.restart()
    _clean()
    yield fake
    if controller_cycling():  # a dead fake is restarted by the next test's setup, not at the module's end
        _clean()


_PRELUDE = f"""
import json, math, socket, sys, time
import dashboard_client, rtde_control, rtde_receive
HOST = {HOST!r}

def db(command):
    with socket.create_connection((HOST, 29999), timeout=2.5) as sock:
        stream = sock.makefile("rw", newline="\\n")
        stream.readline()
        stream.write(command + "\\n")
        stream.flush()
        return stream.readline().strip()

def emit(**results):
    print("RESULT " + json.dumps(results), flush=True)
"""


def run_client(code: str, timeout_s: float = CLIENT_TIMEOUT_S) -> dict:
    """Run `code` (with ur_rtde imported, `HOST`, `db(command)` and `emit(**results)`) in a child Python process,
    bounded by `timeout_s`; the results of its last `emit`."""
    script = _PRELUDE + textwrap.dedent(code)
    try:
        done = subprocess.run(
            [sys.executable, "-c", script], capture_output=True, text=True, timeout=timeout_s, check=False
        )
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        pytest.fail(f"ur_rtde client still running after {timeout_s} s (killed); output:\n{out[-3000:]}")
    results = [line for line in done.stdout.splitlines() if line.startswith("RESULT ")]
    assert done.returncode == 0 and results, (
        f"client exited {done.returncode}\nstdout:\n{done.stdout[-3000:]}\nstderr:\n{done.stderr[-3000:]}"
    )
    print(done.stdout[-2000:])
    return json.loads(results[-1][len("RESULT ") :])


class RawRTDE:
    """A plain-socket RTDE client."""

    def __init__(self, timeout_s: float = 2.0) -> None:
        self.sock = socket.create_connection((HOST, RTDE_PORT), timeout=timeout_s)

    def send(self, kind: str | int, payload: bytes = b"") -> None:
        kind = ord(kind) if isinstance(kind, str) else kind
        self.sock.sendall(struct.pack(">HB", 3 + len(payload), kind) + payload)

    def _exact(self, n: int) -> bytes:
        data = b""
        while len(data) < n:
            chunk = self.sock.recv(n - len(data))
            if not chunk:
                raise ConnectionError("the controller closed the connection")
            data += chunk
        return data

    def recv(self) -> tuple[str, bytes]:
        size, kind = struct.unpack(">HB", self._exact(3))
        return chr(kind), self._exact(size - 3)

    def request(self, kind: str, payload: bytes = b"") -> bytes:
        """Send one message; the payload of the controller's reply, which must be of the same type. Data packages
        ('U') already in flight while streaming (a pause request races the 500 Hz stream) are skipped."""
        self.send(kind, payload)
        reply_kind, reply = self.recv()
        while reply_kind == "U" and kind != "U":
            reply_kind, reply = self.recv()
        assert reply_kind == kind, f"asked {kind!r}, the controller answered {reply_kind!r} {reply!r}"
        return reply

    def setup_outputs(self, names: list[str], frequency_hz: float = 500.0) -> tuple[int, list[str]]:
        reply = self.request("O", struct.pack(">d", frequency_hz) + "".join(n + "," for n in names).encode())
        return reply[0], reply[1:].decode().split(",")

    def setup_inputs(self, names: list[str]) -> tuple[int, list[str]]:
        reply = self.request("I", "".join(n + "," for n in names).encode())
        return reply[0], reply[1:].decode().split(",")

    def close(self) -> None:
        self.sock.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def all_finite(values) -> bool:
    return all(math.isfinite(v) for v in values)


# ------------------------------------------------------------------------------ 1. the receive interface


def test_every_default_receive_field_decodes_to_a_sane_value_through_the_wheel() -> None:
    """RTDEReceiveInterface(host, 500.0) requests every default field; ur_rtde decodes them with its own type
    table, so one wrong type in the fake shifts every later field. Fields early, middle and late in the recipe
    (up to output_double_register_19, the last) are checked against the values the controller serves."""
    res = run_client(
        """
        r = rtde_receive.RTDEReceiveInterface(HOST, 500.0)
        time.sleep(0.1)
        names = '''getTimestamp getTargetQ getTargetQd getActualQ getActualQd getActualCurrent getTargetCurrent
            getTargetMoment getJointControlOutput getActualTCPPose getActualTCPSpeed getActualTCPForce
            getTargetTCPPose getTargetTCPSpeed getActualDigitalInputBits getJointTemperatures getActualExecutionTime
            getRobotMode getJointMode getSafetyMode getActualToolAccelerometer getSpeedScaling
            getTargetSpeedFraction getActualMomentum getActualMainVoltage getActualRobotVoltage
            getActualRobotCurrent getActualJointVoltage getActualDigitalOutputBits getRuntimeState
            getStandardAnalogInput0 getStandardAnalogInput1 getStandardAnalogOutput0 getStandardAnalogOutput1
            getRobotStatus getSafetyStatusBits getFtRawWrench getPayload getPayloadCog getPayloadInertia
            isProtectiveStopped isEmergencyStopped getSpeedScalingCombined'''.split()
        v = {name: getattr(r, name)() for name in names}
        v["getOutputIntRegister"] = [r.getOutputIntRegister(i) for i in range(12, 20)]
        v["getOutputDoubleRegister"] = [r.getOutputDoubleRegister(i) for i in range(12, 20)]
        t0, w0 = r.getTimestamp(), time.monotonic()
        time.sleep(1.0)
        t1, w1 = r.getTimestamp(), time.monotonic()
        r.disconnect()
        emit(values=v, timestamp_rate=(t1 - t0) / (w1 - w0))
        """
    )
    v = res["values"]
    assert v["getRobotMode"] == 7  # RUNNING
    assert v["getSafetyMode"] == 1  # NORMAL
    assert v["getJointTemperatures"] == [30.0] * 6
    assert v["getActualMainVoltage"] == 48.0
    assert v["getActualRobotVoltage"] == 48.0
    assert v["getActualRobotCurrent"] == 1.0
    assert v["getActualToolAccelerometer"] == pytest.approx([0.0, 0.0, 9.81])
    assert v["getSpeedScaling"] == 1.0
    assert v["getTargetSpeedFraction"] == 1.0
    assert v["getSpeedScalingCombined"] == 1.0
    assert v["getActualMomentum"] == 0.0
    assert v["getActualExecutionTime"] == pytest.approx(0.3)
    assert v["getActualJointVoltage"] == [48.0] * 6
    assert v["getJointMode"] == [253] * 6
    assert v["getRuntimeState"] == 1  # STOPPED: no program after fake clear_stops
    assert v["getRobotStatus"] == 1  # power on, no program running
    assert v["getSafetyStatusBits"] == 1  # normal mode only
    assert v["isProtectiveStopped"] is False and v["isEmergencyStopped"] is False
    assert v["getActualDigitalInputBits"] == 0 and v["getActualDigitalOutputBits"] == 0
    for name in ("getStandardAnalogInput0", "getStandardAnalogInput1", "getStandardAnalogOutput0"):
        assert v[name] == 0.0, name
    assert v["getStandardAnalogOutput1"] == 0.0
    assert 0.5 < v["getPayload"] < 2.0, v["getPayload"]  # the twin's payload, about 1 kg
    assert v["getPayloadCog"] == [0.0, 0.0, 0.0]
    assert v["getPayloadInertia"] == [0.0] * 6
    for name in ("getTargetCurrent", "getTargetMoment", "getActualCurrent", "getJointControlOutput"):
        assert v[name] == [0.0] * 6, name
    assert v["getOutputIntRegister"] == [0] * 8
    assert v["getOutputDoubleRegister"] == [0.0] * 8
    for name in (
        "getActualQ",
        "getActualQd",
        "getTargetQ",
        "getTargetQd",
        "getActualTCPSpeed",
        "getActualTCPForce",
        "getFtRawWrench",
        "getTargetTCPPose",
        "getTargetTCPSpeed",
    ):
        assert len(v[name]) == 6 and all_finite(v[name]), (name, v[name])
    assert max(abs(x) for x in v["getActualQd"]) < 1e-3  # at rest
    assert v["getActualQ"] == pytest.approx(v["getTargetQ"], abs=1e-3)
    assert max(abs(x) for x in v["getActualTCPForce"][:3]) < 5.0  # free space, zeroed at home
    pose = v["getActualTCPPose"]
    assert len(pose) == 6 and all_finite(pose)
    assert pose[:3] == pytest.approx(HOME_TCP_M, abs=5e-3), pose
    assert math.pi - 0.1 < math.hypot(*pose[3:]) <= math.pi + 1e-6  # pointing down: a rotation of about pi
    assert v["getTimestamp"] > 0.0
    # Wall-clock 500 Hz; a loaded 2-core VM starves the fake for a while (0.745 s per s seen in a full suite run).
    assert 0.5 < res["timestamp_rate"] < 1.2, f"controller time ran at {res['timestamp_rate']:.3f} s per second"


# ----------------------------------------------------------------------------------------- 2. raw RTDE


def test_setup_outputs_answers_the_documented_type_of_every_field_ur_rtde_requests() -> None:
    """The setup reply names the controller's type per field; a data package of the default recipe is exactly
    as long as those documented types add up to."""
    names = list(UR_OUTPUT_TYPES)
    with RawRTDE() as client:
        assert client.request("V", struct.pack(">H", 2)) == b"\x01"
        recipe_id, types = client.setup_outputs(names)
        assert recipe_id != 0
        wrong = {n: (t, UR_OUTPUT_TYPES[n]) for n, t in zip(names, types, strict=True) if t != UR_OUTPUT_TYPES[n]}
        assert not wrong, f"fake type != documented type: {wrong}"
        assert client.request("S") == b"\x01"
        kind, package = client.recv()
        assert kind == "U"
        assert package[0] == recipe_id
        assert len(package) - 1 == sum(TYPE_SIZES[UR_OUTPUT_TYPES[n]] for n in names)
        assert client.request("P") == b"\x01"


def test_setup_outputs_answers_the_documented_type_of_further_outputs() -> None:
    """Outputs outside ur_rtde's default list, as UR documents them (set up only, not streamed)."""
    names = list(UR_MORE_OUTPUT_TYPES)
    with RawRTDE() as client:
        recipe_id, types = client.setup_outputs(names)
    wrong = {n: (t, UR_MORE_OUTPUT_TYPES[n]) for n, t in zip(names, types, strict=True) if t != UR_MORE_OUTPUT_TYPES[n]}
    assert not wrong, f"fake type != documented type: {wrong}"
    assert recipe_id != 0


def test_setup_outputs_with_an_unknown_variable_is_answered_not_found() -> None:
    with RawRTDE() as client:
        recipe_id, types = client.setup_outputs(["timestamp", "no_such_variable", "output_int_register_48"])
        assert types == ["DOUBLE", "NOT_FOUND", "NOT_FOUND"]
        assert recipe_id == 0
        # The connection still works: a valid recipe afterwards is accepted.
        recipe_id, types = client.setup_outputs(["timestamp"])
        assert recipe_id != 0 and types == ["DOUBLE"]


def test_output_stream_runs_at_the_requested_frequency() -> None:
    """125 Hz requested: one package every 4 controller cycles, controller timestamps 8 ms apart."""
    with RawRTDE() as client:
        client.setup_outputs(["timestamp"], frequency_hz=125.0)
        assert client.request("S") == b"\x01"
        stamps, start = [], time.monotonic()
        while time.monotonic() - start < 1.0:
            kind, package = client.recv()
            assert kind == "U"
            stamps.append(struct.unpack(">d", package[1:])[0])
        client.send("P")
    gaps = [b - a for a, b in itertools.pairwise(stamps)]
    assert statistics.median(gaps) == pytest.approx(0.008, abs=1e-6)
    assert 90 <= len(stamps) <= 160, f"{len(stamps)} packages in 1 s at 125 Hz"


def test_input_claimed_by_another_connection_is_in_use() -> None:
    """Inputs are exclusive across connections (IN_USE), shared within one (recipes numbered 1, 2, ... per
    connection), and free again once the owning connection closes."""
    with RawRTDE() as b:
        a = RawRTDE()
        try:
            assert a.setup_inputs(["input_int_register_0"]) == (1, ["INT32"])
            assert a.setup_inputs(["input_int_register_0", "input_double_register_0"]) == (2, ["INT32", "DOUBLE"])
            recipe_id, types = b.setup_inputs(["input_int_register_0"])
            assert "IN_USE" in types and recipe_id == 0
            assert b.setup_inputs(["input_int_register_1"]) == (1, ["INT32"])  # a free one: still fine
        finally:
            a.close()
        deadline = time.monotonic() + 2.0
        while True:
            recipe_id, types = b.setup_inputs(["input_int_register_0"])
            if types == ["INT32"] or time.monotonic() > deadline:
                break
            time.sleep(0.05)
        assert (recipe_id, types) == (2, ["INT32"]), "input_int_register_0 not released by its closed owner"


def test_unknown_message_type_is_ignored_and_the_connection_still_answers() -> None:
    with RawRTDE() as client:
        client.send(0x01, b"garbage")
        client.send("Z")
        # No reply to either: the next message is the answer to GET_URCONTROL_VERSION.
        reply = client.request("v")
        assert struct.unpack(">IIII", reply) == (5, 15, 0, 0)


def test_unparseable_size_closes_only_that_connection() -> None:
    """A size field below the 3-byte header cannot be framed: that connection is closed, the others and new
    ones are served."""
    with RawRTDE() as bystander, RawRTDE() as bad:
        bad.sock.sendall(struct.pack(">HB", 1, ord("v")))
        try:
            closed = bad.sock.recv(16) == b""
        except ConnectionResetError:
            closed = True
        except TimeoutError:
            closed = False
        assert closed, "the connection with an unparseable frame was not closed"
        assert struct.unpack(">IIII", bystander.request("v")) == (5, 15, 0, 0)
    with RawRTDE() as fresh:
        assert fresh.request("V", struct.pack(">H", 2)) == b"\x01"
        assert struct.unpack(">IIII", fresh.request("v")) == (5, 15, 0, 0)


# --------------------------------------------------------------------------------- 3. setExternalForceTorque


def test_set_external_force_torque_sends_a_short_package_for_recipe_21() -> None:
    """ur_rtde 1.6.5's setExternalForceTorque packs i0 and 6 doubles (52 bytes) for recipe 21, whose fields are
    i0, d0-d5, i1 (56 bytes): an upstream bug, pinned here with the fake's wire evidence. ur_rtde reports
    success. The fake ignores the short package and the next command works; how a real controller reacts to a
    short data package is unverified."""
    res = run_client(
        """
        c = rtde_control.RTDEControlInterface(HOST)
        result = c.setExternalForceTorque([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
        time.sleep(0.05)
        t = time.monotonic()
        zeroed = c.zeroFtSensor()
        zero_s = time.monotonic() - t
        c.stopScript()
        c.disconnect()
        emit(result=result, zeroed=zeroed, zero_s=zero_s)
        """
    )
    assert res["result"] is True  # ur_rtde: a realtime command, "sent" = success
    assert res["zeroed"] is True and res["zero_s"] < 1.0, res
    bad = dashboard(HOST, "fake bad_packages")
    assert "recipe 21" in bad and "52 bytes" in bad and "56" in bad, bad


# ------------------------------------------------------------------------------- 4. unsupported commands


def test_unsupported_command_fails_with_a_log_line_and_the_fake_keeps_serving(fake: FakeProcess) -> None:
    """moveJ (cmd 1) is not emulated: the program stops as on a URScript error, the client's call returns False
    (never a silent success), the fake logs the command by name, and a new control interface starts again."""
    res = run_client(
        """
        c = rtde_control.RTDEControlInterface(HOST)
        try:
            result = c.moveJ([0.0] * 6, 1.0, 1.0)
        except RuntimeError as exc:
            result = "raised: " + str(exc)
        running_after = c.isProgramRunning()
        last_event = db("fake last_event")
        c.disconnect()
        c2 = rtde_control.RTDEControlInterface(HOST)
        emit(result=result, running_after=running_after, last_event=last_event,
             restarted=c2.isProgramRunning(), zeroed=c2.zeroFtSensor())
        c2.stopScript()
        c2.disconnect()
        """
    )
    assert res["result"] is False or str(res["result"]).startswith("raised"), res
    assert res["running_after"] is False
    assert "moveJ" in res["last_event"] and "not emulated" in res["last_event"], res["last_event"]
    assert res["restarted"] is True and res["zeroed"] is True, res
    assert any("moveJ" in line and "not emulated" in line for line in fake.log().splitlines()), fake.log()[-2000:]
    assert fake_status()["runtime_state"] == "1"


# -------------------------------------------------------------------------------------------- 5. dashboard


def test_dashboard_answers_ur_rtde_dashboard_client() -> None:
    res = run_client(
        """
        d = dashboard_client.DashboardClient(HOST)
        d.connect()
        out = dict(version=d.polyscopeVersion(), remote=d.isInRemoteControl(), serial=d.getSerialNumber(),
                   safety=str(d.safetystatus()), running_idle=d.running())
        c = rtde_control.RTDEControlInterface(HOST)
        out["running_program"] = d.running()
        c.stopScript()
        out["running_stopped"] = d.running()
        d.stop()  # raises unless the reply is exactly "Stopped"
        c.disconnect()
        d.disconnect()
        emit(**out)
        """
    )
    assert "5.15" in res["version"], res
    assert res["remote"] is True
    assert res["serial"].isdigit(), res["serial"]
    assert "NORMAL" in res["safety"], res["safety"]
    assert res["running_idle"] is False
    assert res["running_program"] is True
    assert res["running_stopped"] is False


def test_dashboard_answers_an_unknown_command_could_not_understand() -> None:
    assert dashboard(HOST, "frobnicate the arm") == "could not understand: 'frobnicate the arm'"
    assert dashboard(HOST, "PolyscopeVersion").startswith("URSoftware 5.15.")  # the connection protocol holds


# -------------------------------------------------------------------------------------------- 6. watchdog


def test_watchdog_stops_the_program_when_the_client_goes_silent() -> None:
    """setWatchdog(5 Hz): kicks every 50 ms keep the program running; 0.5 s of silence stops it."""
    res = run_client(
        """
        c = rtde_control.RTDEControlInterface(HOST)
        armed = c.setWatchdog(5.0)
        t0 = time.monotonic()
        while time.monotonic() - t0 < 0.6:
            c.kickWatchdog()
            time.sleep(0.05)
        kicked = dict(running=c.isProgramRunning(), status=db("fake status"))
        time.sleep(0.5)
        silent = dict(running=c.isProgramRunning(), status=db("fake status"), event=db("fake last_event"))
        c.disconnect()
        emit(armed=armed, kicked=kicked, silent=silent)
        """
    )
    assert res["armed"] is True
    assert res["kicked"]["running"] is True and "runtime_state 2" in res["kicked"]["status"], res["kicked"]
    assert res["silent"]["running"] is False
    assert "runtime_state 1" in res["silent"]["status"], res["silent"]
    assert "watchdog" in res["silent"]["event"], res["silent"]["event"]
    assert fake_status()["runtime_state"] == "1"


# -------------------------------------------------------------------------------- 7. upper-range registers


def test_upper_range_registers_zero_the_sensor_and_drive_force_mode() -> None:
    """FLAG_UPPER_RANGE_REGISTERS moves every register by 24 in the client and in the uploaded script; the
    fake must follow on both the control and the receive side. +10 N on z (compliant z only, 5 cm/s limit)
    for 0.5 s lifts the TCP in free space."""
    res = run_client(
        """
        C = rtde_control.RTDEControlInterface
        c = C(HOST, 500.0, C.FLAG_UPLOAD_SCRIPT | C.FLAG_UPPER_RANGE_REGISTERS)
        r = rtde_receive.RTDEReceiveInterface(HOST, 500.0, [], False, True)
        out = dict(running=c.isProgramRunning(), registers=[r.getOutputIntRegister(i) for i in range(36, 44)])
        out["zeroed"] = c.zeroFtSensor()
        p0 = r.getActualTCPPose()
        oks = []
        for _ in range(250):
            t = c.initPeriod()
            oks.append(c.forceMode([0.0] * 6, [0, 0, 1, 0, 0, 0], [0.0, 0.0, 10.0, 0.0, 0.0, 0.0], 2,
                                   [0.1, 0.1, 0.05, 0.5, 0.5, 0.5]))
            c.waitPeriod(t)
        p1 = r.getActualTCPPose()
        out.update(all_ok=all(oks), stopped=c.forceModeStop(), p0=p0, p1=p1)
        c.stopScript()
        c.disconnect()
        r.disconnect()
        emit(**out)
        """
    )
    assert res["running"] is True
    assert res["registers"] == [0] * 8
    assert res["zeroed"] is True
    assert res["all_ok"] is True and res["stopped"] is True
    p0, p1 = res["p0"], res["p1"]
    assert p1[2] - p0[2] > 0.01, f"the TCP rose {1e3 * (p1[2] - p0[2]):.1f} mm"
    assert p1[2] - p0[2] < 0.05 * 0.6 + 0.005, "faster than the 5 cm/s limit"
    assert math.hypot(p1[0] - p0[0], p1[1] - p0[1]) < 0.002  # x, y not compliant


# ------------------------------------------------------------------------ a bug this suite found, now fixed


def test_every_output_the_fake_accepts_is_streamed_and_the_controller_keeps_cycling() -> None:
    """A real controller streams every output it accepts. Here: UR-documented outputs beyond ur_rtde's default
    list that the fake accepts in SETUP_OUTPUTS must then arrive in data packages."""
    names = ["timestamp", *UR_MORE_OUTPUT_TYPES]
    with RawRTDE() as client:
        recipe_id, types = client.setup_outputs(names)
        assert recipe_id != 0 and "NOT_FOUND" not in types, types
        assert client.request("S") == b"\x01"
        try:
            kind, package = client.recv()
        except TimeoutError:
            kind, package = None, b""
    assert kind == "U", "no data package within 2 s of START"
    assert len(package) - 1 == sum(TYPE_SIZES[t] for t in types)
    assert controller_cycling(), "the fake's 500 Hz loop stopped"
