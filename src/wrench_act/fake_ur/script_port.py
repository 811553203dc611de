"""The script port of the fake controller (30003): it receives URScript programs and starts the one it emulates.

ur_rtde uploads `def rtde_control(): ... end` in one write and never reads from this port. The fake does not run
URScript: it recognises ur_rtde's control script, reads the register offset ur_rtde injected into it (0, or 24
with FLAG_UPPER_RANGE_REGISTERS) and starts its `VirtualControlScript`. Any other program is logged by name and
not run.
"""

import logging
import re
import socket
import threading
import time

from wrench_act.fake_ur.controller import FakeURController

logger = logging.getLogger(__name__)

_PROGRAM_NAME = re.compile(r"^\s*def\s+(\w+)\s*\(\s*\)\s*:", re.MULTILINE)
_INT_OFFSET = re.compile(r"# int register offset\s*\n\s*(\d+)")
_END = re.compile(r"\nend\s*$")
RTDE_CONTROL_PROGRAM = "rtde_control"
# A program is complete once it ends with a top-level `end` and nothing more arrives for this long (s).
QUIET_S = 0.02


class ScriptPort:
    """Accepts programs on (host, 30003)."""

    def __init__(self, controller: FakeURController, host: str, port: int = 30003) -> None:
        self.controller, self.host, self.port = controller, host, port
        self.programs: list[str] = []  # names of the programs received
        self._stopping = threading.Event()
        self._listener: socket.socket | None = None
        self._threads: list[threading.Thread] = []

    def start(self) -> None:
        self._listener = socket.create_server((self.host, self.port))
        self._listener.settimeout(0.2)
        thread = threading.Thread(target=self._accept, name="script-accept", daemon=True)
        self._threads.append(thread)
        thread.start()

    def _accept(self) -> None:
        assert self._listener is not None
        while not self._stopping.is_set():
            try:
                sock, _ = self._listener.accept()
            except TimeoutError:
                continue
            except OSError:
                break
            sock.settimeout(QUIET_S)
            thread = threading.Thread(target=self._serve, args=(sock,), name="script-client", daemon=True)
            self._threads.append(thread)
            thread.start()

    def _serve(self, sock: socket.socket) -> None:
        text, last_data_s = "", time.monotonic()
        with sock:
            while not self._stopping.is_set():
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

    def close(self) -> None:
        self._stopping.set()
        if self._listener is not None:
            self._listener.close()
        for thread in self._threads:
            thread.join(timeout=1.0)
