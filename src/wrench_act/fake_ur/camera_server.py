"""The follower fake's scene cameras (`top`, `side`, `wrist`), rendered from its twin and served on a loopback address.

Protocol (TCP, one request at a time per connection, any number of requests per connection):

    request:  b"GET <camera>\\n"                           ASCII, one line
    image:    struct '>4sIII' (b"WAIM", height, width, 3)   16 bytes, big-endian
              + height * width * 3 bytes                   RGB uint8, row-major (H, W, 3), row 0 at the top
    error:    struct '>4sIII' (b"WERR", 0, 0, 0)
              + one UTF-8 line ending in b"\\n"            unknown camera or malformed request; the connection
                                                           and the server keep serving

Every image shows the twin's state at the moment the request is served. The 500 Hz physics loop is never held up
by rendering: under `controller.lock` the render thread copies the joint and mocap state into its own `MjData` of
the same (shared) `MjModel` and recomputes the poses there (a few microseconds; the model is shared, and the
task's `randomize` moves bodies in it under that lock); the OpenGL rendering runs after the lock is released. One
render thread owns the OpenGL context (contexts are per thread) and serves every client's request in turn.
"""

from __future__ import annotations

import atexit
import logging
import queue
import socket
import struct
import threading
import weakref
from concurrent.futures import Future
from typing import TYPE_CHECKING, Self

import mujoco
import numpy as np

from wrench_act.fake_ur.tcp_service import CLOSE_JOIN_S, TcpService
from wrench_act.sim.twin import CAMERAS

if TYPE_CHECKING:
    from wrench_act.fake_ur.controller import FakeURController

logger = logging.getLogger(__name__)

CAMERA_PORT = 30010
HEADER = struct.Struct(">4sIII")  # magic, height (px), width (px), channels
IMAGE_MAGIC, ERROR_MAGIC = b"WAIM", b"WERR"
MAX_REQUEST_BYTES = 256
_RENDERER_START_S = 10.0  # start() waits at most this long for the render thread's OpenGL context
_RENDER_WAIT_S = 5.0  # a client thread waits at most this long for its image


class FakeCameraServer(TcpService):
    """Serves `controller.twin`'s cameras (RGB, `image_height` x `image_width` of its TwinConfig) over TCP.

    host must be a loopback address (127.x.x.x); port=0 binds a free port, read it from `.port` after start().
    """

    name = "camera"
    client_timeout_s = _RENDER_WAIT_S  # bounds a send to a client that stopped reading (s)

    def __init__(self, controller: FakeURController, host: str, port: int = CAMERA_PORT) -> None:
        super().__init__(host, port)
        self.controller = controller
        self.height = int(controller.twin.config.image_height)
        self.width = int(controller.twin.config.image_width)
        self.cameras: tuple[str, ...] = CAMERAS
        self._lock = threading.Lock()
        self._render_thread: threading.Thread | None = None
        self._requests: queue.SimpleQueue[tuple[str, Future[np.ndarray]] | None] = queue.SimpleQueue()
        self.frames_served = 0

    # --- lifecycle ------------------------------------------------------------------------------------------------

    def start(self) -> Self:
        """Create the render thread's OpenGL context, then bind host:port and serve in background threads."""
        if self._render_thread is not None:
            return self
        ready: Future[None] = Future()
        self._requests = queue.SimpleQueue()
        self._render_thread = threading.Thread(
            target=self._render_loop, args=(ready,), name="fake-ur-camera-render", daemon=True
        )
        self._render_thread.start()
        try:
            ready.result(timeout=_RENDERER_START_S)
        except Exception as exc:
            self.close()
            raise RuntimeError(f"FakeCameraServer cannot create its renderer: {exc}") from exc
        try:
            super().start()
        except OSError:
            self.close()
            raise
        # Free the OpenGL context before EGL is terminated at exit (atexit runs hooks last-registered first).
        ref = weakref.ref(self)
        atexit.register(lambda: ref() is not None and ref().close())
        return self

    def closing(self) -> None:
        """End the render thread once the clients are shut down; their pending requests fail."""
        if self._render_thread is not None:
            self._requests.put(None)
            self._render_thread.join(timeout=CLOSE_JOIN_S)
            if not self._render_thread.is_alive():
                self._render_thread = None

    # --- rendering ------------------------------------------------------------------------------------------------

    def _render_loop(self, ready: Future[None]) -> None:
        """The only thread that touches the OpenGL context: one request at a time from every client."""
        model = self.controller.twin.model
        try:
            data = mujoco.MjData(model)
            renderer = mujoco.Renderer(model, self.height, self.width)
        except Exception as exc:  # noqa: BLE001 (handed to start(), which raises it)
            ready.set_exception(exc)
            return
        ready.set_result(None)
        try:
            while True:
                request = self._requests.get()
                if request is None or self.stopping:
                    if request is not None:
                        request[1].set_exception(ConnectionError("the camera server is closing"))
                    break
                camera, reply = request
                try:
                    self._snapshot(model, data)
                    reply.set_result(self._render(renderer, data, camera))
                except Exception as exc:
                    logger.exception("FakeCameraServer: rendering %r failed", camera)
                    reply.set_exception(exc)
        finally:
            renderer.close()
            while True:  # fail whatever arrived while closing
                try:
                    request = self._requests.get_nowait()
                except queue.Empty:
                    break
                if request is not None:
                    request[1].set_exception(ConnectionError("the camera server is closing"))

    def _snapshot(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Copy the twin's configuration into `data` and recompute poses and camera/light frames there.

        Done under the controller lock so that the state and the shared model (moved by `randomize` on reset) are
        read together; this costs microseconds, the rendering itself happens later, outside the lock.
        """
        src = self.controller.twin.data
        with self.controller.lock:
            data.time = src.time
            data.qpos[:] = src.qpos
            data.mocap_pos[:] = src.mocap_pos
            data.mocap_quat[:] = src.mocap_quat
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            mujoco.mj_camlight(model, data)

    def _render(self, renderer: mujoco.Renderer, data: mujoco.MjData, camera: str) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of `data` seen from `camera` (called without the controller lock)."""
        renderer.update_scene(data, camera=camera)
        return renderer.render()

    def _request_image(self, camera: str) -> np.ndarray:
        reply: Future[np.ndarray] = Future()
        self._requests.put((camera, reply))
        return reply.result(timeout=_RENDER_WAIT_S)

    # --- serving --------------------------------------------------------------------------------------------------

    def serve_client(self, sock: socket.socket) -> None:
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        peer = sock.getpeername()
        buffer = b""
        while not self.stopping:
            try:
                chunk = sock.recv(MAX_REQUEST_BYTES)
            except TimeoutError:
                continue
            if not chunk:
                return
            buffer += chunk
            while b"\n" in buffer and not self.stopping:
                raw, _, buffer = buffer.partition(b"\n")
                sock.sendall(self._reply(raw.decode("utf-8", errors="replace").strip()))
            if len(buffer) > MAX_REQUEST_BYTES:
                logger.warning("FakeCameraServer: request from %s:%d longer than %d bytes", *peer, MAX_REQUEST_BYTES)
                buffer = b""
                sock.sendall(_error(f"request longer than {MAX_REQUEST_BYTES} bytes; send 'GET <camera>\\n'"))

    def _reply(self, line: str) -> bytes:
        """One request line -> the bytes of its answer (image or error)."""
        tokens = line.split()
        if len(tokens) != 2 or tokens[0] != "GET":
            logger.warning("FakeCameraServer: malformed request %r", line)
            return _error(f"malformed request {line!r}; send 'GET <camera>\\n'")
        camera = tokens[1]
        if camera not in self.cameras:
            logger.warning("FakeCameraServer: request for unknown camera %r", camera)
            return _error(f"unknown camera {camera!r}; this fake serves {', '.join(self.cameras)}")
        try:
            image = self._request_image(camera)
        except Exception as exc:  # noqa: BLE001 (a failed render is answered with WERR; the server keeps serving)
            return _error(f"rendering camera {camera!r} failed: {exc}")
        with self._lock:
            self.frames_served += 1
        height, width, channels = image.shape
        return HEADER.pack(IMAGE_MAGIC, height, width, channels) + image.tobytes()


def _error(message: str) -> bytes:
    text = " ".join(message.splitlines())
    return HEADER.pack(ERROR_MAGIC, 0, 0, 0) + text.encode("utf-8") + b"\n"
