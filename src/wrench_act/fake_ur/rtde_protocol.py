"""The RTDE wire format (port 30004) as a UR e-Series controller speaks it: framing, types and recipes.

Every message is `uint16 size` (big-endian, header included), `uint8 type`, payload; all numbers big-endian.
Field types follow UR's RTDE guide; ur_rtde decodes outputs with its own name -> type table, so a wrong type
here would silently shift every later field (the receive-interface test reads every served field back).
"""

import re
import struct
from dataclasses import dataclass

HEADER = struct.Struct(">HB")

REQUEST_PROTOCOL_VERSION = ord("V")
GET_URCONTROL_VERSION = ord("v")
TEXT_MESSAGE = ord("M")
DATA_PACKAGE = ord("U")
SETUP_OUTPUTS = ord("O")
SETUP_INPUTS = ord("I")
START = ord("S")
PAUSE = ord("P")

TYPE_FORMATS = {
    "DOUBLE": "d",
    "UINT32": "I",
    "INT32": "i",
    "UINT64": "Q",
    "UINT8": "B",
    "BOOL": "?",
    "VECTOR3D": "3d",
    "VECTOR6D": "6d",
    "VECTOR6INT32": "6i",
    "VECTOR6UINT32": "6I",
}

_VECTOR6D_OUTPUTS = [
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
    "actual_current_as_torque",
]
_DOUBLE_OUTPUTS = [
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
    "tool_analog_input0",
    "tool_analog_input1",
    "tool_output_current",
    "tool_temperature",
]

OUTPUT_TYPES: dict[str, str] = {
    **{name: "VECTOR6D" for name in _VECTOR6D_OUTPUTS},
    **{name: "DOUBLE" for name in _DOUBLE_OUTPUTS},
    "actual_digital_input_bits": "UINT64",
    "actual_digital_output_bits": "UINT64",
    "robot_mode": "INT32",
    "safety_mode": "INT32",
    "safety_status": "INT32",
    "joint_mode": "VECTOR6INT32",
    "actual_tool_accelerometer": "VECTOR3D",
    "payload_cog": "VECTOR3D",
    "elbow_position": "VECTOR3D",
    "elbow_velocity": "VECTOR3D",
    "runtime_state": "UINT32",
    "robot_status_bits": "UINT32",
    "safety_status_bits": "UINT32",
    "analog_io_types": "UINT32",
    "io_current": "DOUBLE",
    "tool_mode": "UINT32",
    "tool_analog_input_types": "UINT32",
    "tool_output_voltage": "INT32",
    "output_bit_registers0_to_31": "UINT32",
    "output_bit_registers32_to_63": "UINT32",
}

INPUT_TYPES: dict[str, str] = {
    "external_force_torque": "VECTOR6D",
    "speed_slider_mask": "UINT32",
    "speed_slider_fraction": "DOUBLE",
    "standard_digital_output_mask": "UINT8",
    "standard_digital_output": "UINT8",
    "configurable_digital_output_mask": "UINT8",
    "configurable_digital_output": "UINT8",
    "tool_digital_output_mask": "UINT8",
    "tool_digital_output": "UINT8",
    "standard_analog_output_mask": "UINT8",
    "standard_analog_output_type": "UINT8",
    "standard_analog_output_0": "DOUBLE",
    "standard_analog_output_1": "DOUBLE",
    "input_bit_registers0_to_31": "UINT32",
    "input_bit_registers32_to_63": "UINT32",
}

_OUTPUT_REGISTER = re.compile(r"output_(int|double)_register_(\d+)$")
_INPUT_REGISTER = re.compile(r"input_(int|double)_register_(\d+)$")
REGISTER_COUNT = 48  # general purpose registers 0..47 (24..47 the "upper range")


def _register_type(match: re.Match | None) -> str | None:
    if match is None or int(match.group(2)) >= REGISTER_COUNT:
        return None
    return "INT32" if match.group(1) == "int" else "DOUBLE"


def output_type(name: str) -> str | None:
    """The RTDE type of an output variable, or None if the controller has no such output."""
    return OUTPUT_TYPES.get(name) or _register_type(_OUTPUT_REGISTER.match(name))


def input_type(name: str) -> str | None:
    """The RTDE type of an input variable, or None if the controller has no such input."""
    return INPUT_TYPES.get(name) or _register_type(_INPUT_REGISTER.match(name))


def parse_names(payload: bytes) -> list[str]:
    """Comma-separated variable names; ur_rtde ends the list with a comma, UR's own client does not."""
    return [name for name in payload.decode("ascii", errors="replace").strip().split(",") if name]


@dataclass(frozen=True)
class Recipe:
    """An ordered set of variables with their types, packed as one struct."""

    recipe_id: int
    names: tuple[str, ...]
    types: tuple[str, ...]

    def __post_init__(self) -> None:
        object.__setattr__(self, "_struct", struct.Struct(">" + "".join(TYPE_FORMATS[t] for t in self.types)))

    @property
    def size(self) -> int:
        return self._struct.size

    def pack(self, values: dict[str, object]) -> bytes:
        flat: list = []
        for name, kind in zip(self.names, self.types, strict=True):
            value = values[name]
            if kind.startswith("VECTOR"):
                flat.extend(value)  # type: ignore[arg-type]
            else:
                flat.append(value)
        return self._struct.pack(*flat)

    def unpack(self, payload: bytes) -> dict[str, object]:
        flat = list(self._struct.unpack(payload))
        out: dict[str, object] = {}
        for name, kind in zip(self.names, self.types, strict=True):
            width = 6 if kind.startswith("VECTOR6") else 3 if kind == "VECTOR3D" else 1
            out[name] = flat[:width] if width > 1 else flat[0]
            del flat[:width]
        return out


def frame(message_type: int, payload: bytes = b"") -> bytes:
    return HEADER.pack(HEADER.size + len(payload), message_type) + payload


def setup_reply(recipe_id: int, types: list[str]) -> bytes:
    """The controller's answer to SETUP_OUTPUTS / SETUP_INPUTS: the recipe id and one type name per variable."""
    return struct.pack(">B", recipe_id) + ",".join(types).encode("ascii")
