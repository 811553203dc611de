"""The dashboard server of the fake controller (port 29999): one text line in, one text line out.

It answers the commands ur_rtde's DashboardClient sends with the replies it checks for (`Stopped`,
`Starting program`, a `d.d.d.d` PolyScope version, a digits-only serial number, ...). An unknown command gets
the controller's own reply, `could not understand: '<command>'`.

Fake-only commands, for rehearsing faults (a real controller answers them "could not understand"):
`fake reset [seed]` (a new scene; the program and force mode go on), `fake clear_stops` (stops released, program
stopped), `fake protective_stop`, `fake emergency_stop`, `fake drop_connections`, `fake status`, `fake last_event`,
`fake state` (JSON: what the scripted person at the leader sees of this follower and its scene).
"""

import json
import logging
import socket
from collections.abc import Callable

from wrench_act.fake_ur.controller import (
    RUNTIME_PAUSED,
    RUNTIME_PLAYING,
    SAFETY_MODE_NORMAL,
    SAFETY_MODE_PROTECTIVE_STOP,
    SAFETY_MODE_ROBOT_EMERGENCY_STOP,
    FakeURController,
)
from wrench_act.fake_ur.tcp_service import TcpService

logger = logging.getLogger(__name__)

BANNER = "Connected: Universal Robots Dashboard Server"
PROGRAM = "rtde_control"
_SAFETY_NAMES = {
    SAFETY_MODE_NORMAL: "NORMAL",
    SAFETY_MODE_PROTECTIVE_STOP: "PROTECTIVE_STOP",
    SAFETY_MODE_ROBOT_EMERGENCY_STOP: "ROBOT_EMERGENCY_STOP",
}


class DashboardServer(TcpService):
    """Serves the dashboard protocol for one controller; `on_drop_connections` cuts the RTDE links."""

    name = "dashboard"

    def __init__(
        self,
        controller: FakeURController,
        host: str,
        port: int = 29999,
        on_drop_connections: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(host, port)
        self.controller = controller
        self.on_drop_connections = on_drop_connections
        # More `fake <name> ...` commands, registered by the fake robot for its peripherals: name -> handler(args).
        self.fake_commands: dict[str, Callable[[list[str]], str]] = {}
        self.commands: list[str] = []  # every command received, for tests and the log

    def serve_client(self, sock: socket.socket) -> None:
        buffer = b""
        with sock:
            try:
                sock.sendall((BANNER + "\n").encode())
                while not self.stopping:
                    try:
                        chunk = sock.recv(4096)
                    except TimeoutError:
                        continue
                    if not chunk:
                        return
                    buffer += chunk
                    while b"\n" in buffer:
                        raw, buffer = buffer.split(b"\n", 1)
                        line = raw.decode("utf-8", errors="replace").strip()
                        reply = self.reply(line)
                        sock.sendall((reply + "\n").encode())
                        if line == "quit":
                            return
            except OSError:
                return

    def reply(self, line: str) -> str:
        """The controller's answer to one dashboard command."""
        self.commands.append(line)
        c = self.controller
        version = ".".join(str(v) for v in c.settings.version)
        if line.startswith("fake "):
            return self._fake(line[5:].split())
        simple = {
            "PolyscopeVersion": f"URSoftware {version} (fake twin)",
            "get serial number": c.settings.serial_number,
            "is in remote control": "true",
            "get robot model": "UR5",
            "robotmode": "Robotmode: RUNNING",
            "safetymode": f"Safetymode: {_SAFETY_NAMES.get(c.safety_mode, 'FAULT')}",
            "safetystatus": f"Safetystatus: {_SAFETY_NAMES.get(c.safety_mode, 'FAULT')}",
            "running": f"Program running: {'true' if c.is_playing() else 'false'}",
            "isProgramSaved": f"True {PROGRAM}",
            "get loaded program": f"Loaded program: {PROGRAM}",
            "close popup": "closing popup",
            "close safety popup": "closing safety popup",
            "power on": "Powering on",
            "power off": "Powering off",
            "brake release": "Brake releasing",
            "quit": "Disconnected",
        }
        if line in simple:
            return simple[line]
        if line == "stop":
            c.stop_program("dashboard stop")
            return "Stopped"
        if line == "pause":
            with c.lock:
                if c.runtime_state == RUNTIME_PLAYING:
                    c.runtime_state = RUNTIME_PAUSED
            return "Pausing program"
        if line == "play":
            with c.lock:
                if c.script is None or c.safety_mode != SAFETY_MODE_NORMAL:
                    return "Failed to execute: play"
                c.runtime_state = RUNTIME_PLAYING
            return "Starting program"
        if line == "programState":
            state = {RUNTIME_PLAYING: "PLAYING", RUNTIME_PAUSED: "PAUSED"}.get(c.runtime_state, "STOPPED")
            return f"{state} {PROGRAM}"
        if line == "unlock protective stop":
            return "Protective stop releasing" if c.unlock_protective_stop() else "Cannot unlock protective stop"
        if line.startswith(("popup ", "addToLog ", "setUserRole ", "load ")):
            return f"Loading program: {line[5:]}" if line.startswith("load ") else "ok"
        logger.info("dashboard: could not understand %r", line)
        return f"could not understand: '{line}'"

    def _fake(self, words: list[str]) -> str:
        c = self.controller
        if words[:1] == ["reset"]:
            c.reset_scene(int(words[1]) if len(words) > 1 and words[1].lstrip("-").isdigit() else None)
            return f"fake: scene reset (episode {c.twin.episode_index})"
        if words == ["clear_stops"]:
            c.clear_stops()
            return "fake: stops cleared, program stopped"
        if words == ["state"]:
            return "fake: " + json.dumps(c.person_state(), separators=(",", ":"))
        if words == ["protective_stop"]:
            c.protective_stop("injected from the dashboard")
            return "fake: protective stop"
        if words == ["emergency_stop"]:
            c.emergency_stop("injected from the dashboard")
            return "fake: emergency stop"
        if words == ["drop_connections"] and self.on_drop_connections is not None:
            self.on_drop_connections()
            return "fake: RTDE connections dropped"
        if words and words[0] in self.fake_commands:
            return self.fake_commands[words[0]](words[1:])
        if words == ["last_event"]:
            return f"fake: {c.events[-1] if c.events else 'none'}"
        if words == ["status"]:
            return (
                f"fake: cycles {c.cycles} overrun_cycles {c.overrun_cycles} runtime_state {c.runtime_state} "
                f"safety_mode {c.safety_mode} motion {c.motion_mode} events {len(c.events)} ft_zeroings {c.ft_zeroings}"
            )
        return f"could not understand: 'fake {' '.join(words)}'"
