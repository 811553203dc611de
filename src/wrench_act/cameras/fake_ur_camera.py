"""A LeRobot camera that reads one scene camera of a `wrench-act-fake-ur` follower over TCP.

Config type `wrench_act_fake_ur` (`--robot.cameras='{top: {type: wrench_act_fake_ur, camera: top, port: 30010,
width: 320, height: 240, fps: 30}}'`). Frames are RGB uint8 (height, width, 3), as LeRobot cameras return by
default, and are exactly what the twin backend's cameras render. The wire protocol is documented in
`wrench_act.fake_ur.camera_server`.

After `connect()` a background thread fetches a frame every 1/fps s (30 Hz when fps is None) for `async_read()`
and `read_latest()`; `read()` fetches a fresh frame itself. LeRobot's `make_cameras_from_configs` builds this
camera from its config (it finds `FakeURCamera` in `wrench_act.cameras`, the config module's parent package).
"""

from __future__ import annotations

import contextlib
import logging
import math
import socket
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from lerobot.cameras.camera import Camera
from lerobot.cameras.configs import CameraConfig
from lerobot.utils.decorators import check_if_already_connected, check_if_not_connected
from numpy.typing import NDArray

from wrench_act.errors import WrenchActError
from wrench_act.fake_ur.camera_server import CAMERA_PORT, ERROR_MAGIC, HEADER, IMAGE_MAGIC

logger = logging.getLogger(__name__)

DEFAULT_FPS = 30  # polling rate of the background thread when the config gives no fps (Hz)
_MAX_SIDE_PX = 8192  # larger dimensions in a reply are taken as a broken stream
_MAX_ERROR_BYTES = 4096
_JOIN_S = 2.0


class FakeURCameraError(WrenchActError, RuntimeError):
    """The camera server refused the request (e.g. an unknown camera name) or its reply broke the protocol."""


class CameraSizeMismatchError(FakeURCameraError, ValueError):
    """The served image size differs from the camera config's width/height."""


@CameraConfig.register_subclass("wrench_act_fake_ur")
@dataclass
class FakeURCameraConfig(CameraConfig):
    """Where the fake serves and which of its cameras (`top`, `side`, `wrist`) to read.

    width/height (px) must equal the fake's TwinConfig image_width/image_height; None adopts the served size on
    connect. timeout_s bounds connecting and each frame request (s).
    """

    host: str = "127.0.0.1"
    port: int = CAMERA_PORT
    camera: str = "top"
    timeout_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.host:
            raise ValueError("FakeURCameraConfig.host cannot be empty")
        if not 1 <= self.port <= 65535:
            raise ValueError(f"FakeURCameraConfig.port must lie in 1..65535, got {self.port}")
        if not self.camera or any(c.isspace() for c in self.camera):
            raise ValueError(f"FakeURCameraConfig.camera must be a camera name without spaces, got {self.camera!r}")
        if not (math.isfinite(self.timeout_s) and self.timeout_s > 0.0):
            raise ValueError(f"FakeURCameraConfig.timeout_s must be a positive number of seconds, got {self.timeout_s}")
        for name in ("fps", "width", "height"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ValueError(f"FakeURCameraConfig.{name} must be positive or None, got {value}")


class FakeURCamera(Camera):
    """One camera of the fake UR's camera server, read like any LeRobot camera (RGB uint8, H x W x 3)."""

    def __init__(self, config: FakeURCameraConfig) -> None:
        super().__init__(config)
        self.config = config
        self._sock: socket.socket | None = None
        self._io_lock = threading.Lock()  # one request at a time on the socket
        self._frame_lock = threading.Lock()
        self._latest: NDArray[np.uint8] | None = None
        self._latest_s: float | None = None  # time.perf_counter() when the latest frame arrived (s)
        self._new_frame = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._connected = False
        self._error: Exception | None = None  # the background thread's latest failure, None after a success

    def __str__(self) -> str:
        return f"FakeURCamera({self.config.camera}@{self.config.host}:{self.config.port})"

    @property
    def is_connected(self) -> bool:
        return self._connected

    @staticmethod
    def find_cameras() -> list[dict[str, Any]]:
        """Nothing to detect: a fake UR camera is addressed by its config's host, port and camera name."""
        return []

    @check_if_already_connected
    def connect(self, warmup: bool = True) -> None:
        """Open the connection and read one frame (checks the camera name and image size), then start polling.

        The first frame is always read, so `warmup` changes nothing.
        """
        self._stop.clear()
        self._error = None
        try:
            self._fetch()
        except Exception:
            with self._io_lock:
                self._close_socket()
            raise
        self._connected = True
        self._thread = threading.Thread(target=self._read_loop, name=f"{self}_read_loop", daemon=True)
        self._thread.start()
        logger.info("%s connected (%dx%d)", self, self.width, self.height)

    @check_if_not_connected
    def read(self) -> NDArray[Any]:
        """A frame rendered after this call began: RGB uint8 (height, width, 3). Blocks up to timeout_s."""
        return self._fetch()

    @check_if_not_connected
    def async_read(self, timeout_ms: float = 200) -> NDArray[Any]:
        """The latest frame not yet returned by async_read, waiting up to timeout_ms (ms) for one."""
        if not self._new_frame.wait(timeout=timeout_ms / 1000.0):
            raise TimeoutError(f"{self}: no new frame within {timeout_ms} ms{self._error_detail()}")
        with self._frame_lock:
            frame = self._latest
            self._new_frame.clear()
        if frame is None:
            raise RuntimeError(f"{self}: no frame available")
        return frame

    @check_if_not_connected
    def read_latest(self, max_age_ms: int = 500) -> NDArray[Any]:
        """The latest frame at once, if it arrived at most max_age_ms (ms) ago."""
        with self._frame_lock:
            frame, arrived_s = self._latest, self._latest_s
        if frame is None or arrived_s is None:
            raise RuntimeError(f"{self} has not received any frame yet")
        age_ms = (time.perf_counter() - arrived_s) * 1e3
        if age_ms > max_age_ms:
            raise TimeoutError(
                f"{self}: latest frame is {age_ms:.0f} ms old (max {max_age_ms} ms){self._error_detail()}"
            )
        return frame

    @check_if_not_connected
    def disconnect(self) -> None:
        """Stop the polling thread (bounded join) and close the connection."""
        self._connected = False
        self._stop.set()
        sock = self._sock
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.shutdown(socket.SHUT_RDWR)  # wakes a request blocked in recv
        if self._thread is not None:
            self._thread.join(timeout=_JOIN_S)
            if self._thread.is_alive():
                logger.warning("%s: read thread did not stop within %.1f s", self, _JOIN_S)
            self._thread = None
        with self._io_lock:
            self._close_socket()
        with self._frame_lock:
            self._latest, self._latest_s = None, None
            self._new_frame.clear()
        logger.info("%s disconnected", self)

    # --- background polling ---------------------------------------------------------------------------------------

    def _read_loop(self) -> None:
        period_s = 1.0 / (self.fps or DEFAULT_FPS)
        next_s = time.monotonic()
        while not self._stop.is_set():
            try:
                self._fetch()
                self._error = None
            except Exception as exc:  # noqa: BLE001 (kept for async_read/read_latest to report; polling goes on)
                if self._stop.is_set():
                    break
                if self._error is None:  # log once per run of failures
                    logger.warning("%s: %s (retrying every %.3f s)", self, exc, period_s)
                self._error = exc
            next_s += period_s
            delay_s = next_s - time.monotonic()
            if delay_s < 0.0:
                next_s, delay_s = time.monotonic(), 0.0
            self._stop.wait(delay_s)

    def _error_detail(self) -> str:
        error = self._error
        return f" (last error: {error})" if error is not None else ""

    # --- protocol -------------------------------------------------------------------------------------------------

    def _fetch(self) -> NDArray[np.uint8]:
        with self._io_lock:
            frame = self._request()
        with self._frame_lock:
            self._latest, self._latest_s = frame, time.perf_counter()
            self._new_frame.set()
        return frame

    def _request(self) -> NDArray[np.uint8]:
        """One GET on the socket (reconnecting if an earlier request broke it). Call with _io_lock held."""
        cfg = self.config
        if self._sock is None:
            if self._stop.is_set():
                raise ConnectionError(f"{self} is disconnecting")
            try:
                self._sock = socket.create_connection((cfg.host, cfg.port), timeout=cfg.timeout_s)
            except OSError as exc:
                raise ConnectionError(
                    f"{self}: cannot reach a fake UR camera server at {cfg.host}:{cfg.port} ({exc}); "
                    "is wrench-act-fake-ur serving this address?"
                ) from exc
            self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        try:
            self._sock.sendall(f"GET {cfg.camera}\n".encode("ascii"))
            magic, height, width, channels = HEADER.unpack(self._recv_exact(HEADER.size))
            if magic == ERROR_MAGIC:
                raise FakeURCameraError(f"{self}: the server refused: {self._recv_line()}")
            if magic != IMAGE_MAGIC or channels != 3 or not (0 < height <= _MAX_SIDE_PX and 0 < width <= _MAX_SIDE_PX):
                self._close_socket()
                raise FakeURCameraError(
                    f"{self}: not a fake UR camera reply (magic {magic!r}, {height}x{width}x{channels})"
                )
            payload = self._recv_exact(height * width * channels)
        except TimeoutError as exc:
            self._close_socket()
            raise TimeoutError(f"{self}: no reply within {cfg.timeout_s} s") from exc
        except OSError as exc:
            self._close_socket()
            raise ConnectionError(f"{self}: connection to the camera server lost ({exc})") from exc
        self._check_size(height, width)
        return np.frombuffer(payload, dtype=np.uint8).reshape(height, width, channels)

    def _check_size(self, height: int, width: int) -> None:
        """Adopt the served size where the config gives none; raise if it differs from the configured one."""
        if (self.height is not None and height != self.height) or (self.width is not None and width != self.width):
            raise CameraSizeMismatchError(
                f"{self} serves {height}x{width} (height x width) images but its config asks for "
                f"{self.height}x{self.width}: set the camera's height/width to the fake's TwinConfig "
                "image_height/image_width"
            )
        self.height, self.width = height, width

    def _recv_exact(self, size: int) -> bytearray:
        assert self._sock is not None
        buffer = bytearray(size)
        view, received = memoryview(buffer), 0
        while received < size:
            n = self._sock.recv_into(view[received:])
            if n == 0:
                raise ConnectionError("the server closed the connection")
            received += n
        return buffer

    def _recv_line(self) -> str:
        assert self._sock is not None
        line = bytearray()
        while not line.endswith(b"\n"):
            chunk = self._sock.recv(1)
            if not chunk:
                raise ConnectionError("the server closed the connection")
            line += chunk
            if len(line) > _MAX_ERROR_BYTES:
                self._close_socket()
                raise FakeURCameraError(f"{self}: error line longer than {_MAX_ERROR_BYTES} bytes")
        return line.decode("utf-8", errors="replace").strip()

    def _close_socket(self) -> None:
        if self._sock is not None:
            with contextlib.suppress(OSError):
                self._sock.close()
            self._sock = None


def fake_ur_cameras(host: str, height: int, width: int, fps: int = 30) -> dict[str, FakeURCameraConfig]:
    """Configs for the three cameras (`top`, `side`, `wrist`) a follower `wrench-act-fake-ur` on `host` serves."""
    from wrench_act.features import CAMERA_NAMES

    return {
        name: FakeURCameraConfig(host=host, camera=name, width=width, height=height, fps=fps) for name in CAMERA_NAMES
    }
