"""The script port of the fake controller (30003): it receives URScript programs and starts the one it emulates.

ur_rtde uploads `def rtde_control(): ... end` in one write and never reads from this port. The fake does not run
URScript: it recognises ur_rtde's control script, reads the register offset ur_rtde injected into it (0, or 24
with FLAG_UPPER_RANGE_REGISTERS) and starts its `VirtualControlScript`. Any other program is logged by name and
not run.
"""

import logging
import re
import socket
import time

from wrench_act.fake_ur.controller import FakeURController
from wrench_act.fake_ur.tcp_service import TcpService

logger = logging.getLogger(__name__)

_PROGRAM_NAME = re.compile(r"^\s*def\s+(\w+)\s*\(\s*\)\s*:", re.MULTILINE)
_INT_OFFSET = re.compile(r"# int register offset\s*\n\s*(\d+)")
_END = re.compile(r"\nend\s*$")
RTDE_CONTROL_PROGRAM = "rtde_control"
# A program is complete once it ends with a top-level `end` and nothing more arrives for this long (s).
QUIET_S = 0.02


class ScriptPort(TcpService):
    """Accepts programs on (host, 30003)."""

    name = "script"
    client_timeout_s = QUIET_S

    def __init__(self, controller: FakeURController, host: str, port: int = 30003) -> None:
        super().__init__(host, port)
        self.controller = controller
        self.programs: list[str] = []  # names of the programs received

    def serve_client(self, sock: socket.socket) -> None:
        text, last_data_s = "", time.monotonic()
        with sock:
            while not self.stopping:
                try:
                    chunk = sock.recv(65536)
                except TimeoutError:
                    if text and _END.search(text) and time.monotonic() - last_data_s >= QUIET_S:
                        self._run(text)
                        text = ""
                    continue
                except OSError:
                    return
                if not chunk:
                    if text:
                        self._run(text)
                    return
                text += chunk.decode("utf-8", errors="replace")
                last_data_s = time.monotonic()

    def _run(self, program: str) -> None:
        match = _PROGRAM_NAME.search(program)
        name = match.group(1) if match else "<no def>"
        self.programs.append(name)
        if name != RTDE_CONTROL_PROGRAM:
            logger.warning("script port: program %r received; the fake only emulates ur_rtde's control script", name)
            return
        offset = _INT_OFFSET.search(program)
        self.controller.stop_program("a new program was uploaded")
        self.controller.start_program(int(offset.group(1)) if offset else 0)
