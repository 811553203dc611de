"""The WebXR controller stream: the `teleop` package's page, served to a headset or phone browser, and its poses.

The page (`index.html` and `assets/` of the PyPI package `teleop`, the one LeRobot's phone teleoperator uses) opens
a WebSocket to `/ws` on the server that served it and sends, once per XR frame (at most ~100 Hz):

    {"type": "pose", "data": {"position": {"x", "y", "z"}, "orientation": {"x", "y", "z", "w"},
                              "move": bool, "gripper": "open" | "close", "scale": float, ...}}

in WebXR's `local-floor` space (m; x right, y up, z back). On a Quest the pose is the right controller's, `move`
is its squeeze (grip) button and the trigger toggles `gripper`; on a phone it is the phone itself and the on-screen
buttons. The server here is our own FastAPI app on a uvicorn server we can stop (the package's `Teleop.run()`
cannot be stopped); only the page comes from the package. One page at a time streams: a second connection (another
device on the network) is refused while the first is open.
"""

import asyncio
import importlib.util
import json
import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from wrench_act.control.vr_clutch import ControllerSample, quaternion_xyzw_to_matrix

logger = logging.getLogger(__name__)

START_TIMEOUT_S = 10.0  # start() waits at most this long for the server to listen
STOP_TIMEOUT_S = 5.0  # stop() waits at most this long for the server thread
PING_INTERVAL_S, PING_TIMEOUT_S = 2.0, 5.0  # WebSocket keep-alive ping period, and how long a pong may take (s)


@dataclass
class WebXRServerSettings:
    """Where the page is served. Quest and phone browsers allow WebXR only on https (or http://localhost)."""

    host: str = "0.0.0.0"  # all interfaces: the headset reaches the PC over the LAN
    port: int = 4443
    tls: bool = True
    # PEM files for https; None: the `teleop` package's bundled self-signed pair (the browser asks to accept it).
    ssl_certfile: str | None = None
    ssl_keyfile: str | None = None

    def __post_init__(self) -> None:
        if not 0 < self.port <= 65535:
            raise ValueError(f"webxr.port must lie in 1..65535, got {self.port}")
        if (self.ssl_certfile is None) != (self.ssl_keyfile is None):
            raise ValueError("webxr.ssl_certfile and webxr.ssl_keyfile go together: give both or neither")


def teleop_page_dir() -> Path:
    """The installed `teleop` package's folder (its `index.html`, `assets/`, bundled certificate)."""
    spec = importlib.util.find_spec("teleop")
    if spec is None or not spec.submodule_search_locations:
        raise ModuleNotFoundError(
            "the WebXR backend serves the page of the PyPI package `teleop`: pip install 'lerobot_robot_wrench_act[vr]'"
        )
    return Path(next(iter(spec.submodule_search_locations)))


def parse_pose_message(text: str, received_s: float) -> ControllerSample | None:
    """A `pose` message of the page as a sample; None for other message types. Malformed input: `ValueError`."""
    message = json.loads(text)
    if not isinstance(message, dict):
        raise ValueError("a message is a JSON object")
    if message.get("type") == "log":
        logger.info("WebXR page: %s", message.get("data"))
        return None
    if message.get("type") != "pose":
        return None
    data = message.get("data")
    if not isinstance(data, dict):
        raise ValueError("a pose message has a 'data' object")
    position = np.array([float(data["position"][k]) for k in "xyz"])
    quaternion = np.array([float(data["orientation"][k]) for k in "xyzw"])
    scale = float(data.get("scale", 1.0))
    if not (np.all(np.isfinite(position)) and np.all(np.isfinite(quaternion))):
        raise ValueError("position and orientation must be finite")
    if not 0.5 < float(np.linalg.norm(quaternion)) < 1.5:
        raise ValueError(f"orientation is not a unit quaternion (norm {np.linalg.norm(quaternion):.3f})")
    if not (math.isfinite(scale) and scale > 0.0):
        raise ValueError(f"scale must be a positive number, got {scale}")
    return ControllerSample(
        position_m=position,
        rotation=quaternion_xyzw_to_matrix(quaternion),
        clutch=data.get("move") is True,
        gripper_closed=data.get("gripper") == "close",
        scale=scale,
        received_s=received_s,
    )


class WebXRPoseServer:
    """Serves the page and keeps the newest controller sample; `wait_for_sample` blocks for a fresh one."""

    def __init__(self, settings: WebXRServerSettings) -> None:
        self.settings = settings
        self._latest: ControllerSample | None = None
        self._fresh = threading.Condition()
        self.samples_received = 0
        self.bad_messages = 0
        self.pages_connected = 0
        self.pages_refused = 0
        self._server = None
        self._thread: threading.Thread | None = None

    @property
    def url(self) -> str:
        scheme = "https" if self.settings.tls else "http"
        return f"{scheme}://{self.settings.host}:{self.settings.port}/"

    def latest(self) -> ControllerSample | None:
        with self._fresh:
            return self._latest

    def wait_for_sample(self, newer_than_s: float, timeout_s: float) -> ControllerSample | None:
        """The newest sample received after `newer_than_s` (monotonic s), waiting up to `timeout_s`; or None."""
        deadline = time.monotonic() + timeout_s
        with self._fresh:
            while self._latest is None or self._latest.received_s <= newer_than_s:
                remaining = deadline - time.monotonic()
                if remaining <= 0.0 or not self._fresh.wait(remaining):
                    return None
            return self._latest

    def _receive(self, text: str) -> None:
        try:
            sample = parse_pose_message(text, time.monotonic())
        except (ValueError, KeyError, TypeError) as exc:
            self.bad_messages += 1
            if self.bad_messages == 1:
                logger.warning("WebXR: ignoring a malformed message (%s); more are counted, not logged", exc)
            return
        if sample is None:
            return
        with self._fresh:
            self._latest = sample
            self.samples_received += 1
            self._fresh.notify_all()

    def _app(self):
        from fastapi import FastAPI, WebSocket, WebSocketDisconnect
        from fastapi.responses import FileResponse
        from fastapi.staticfiles import StaticFiles

        page = teleop_page_dir()
        app = FastAPI()
        app.mount("/assets", StaticFiles(directory=page / "assets"), name="assets")

        @app.get("/")
        async def index() -> FileResponse:
            return FileResponse(page / "index.html")

        @app.websocket("/ws")
        async def stream(websocket: WebSocket) -> None:
            await websocket.accept()
            if self.pages_connected >= 1:
                # One source drives the arm: a second page (another device on the network) is turned away.
                self.pages_refused += 1
                logger.warning("WebXR: refused a second page from %s; one is streaming already", websocket.client)
                await websocket.close(code=1008, reason="another page is streaming to this robot")
                return
            self.pages_connected += 1
            logger.info("WebXR: a page connected from %s", websocket.client)
            try:
                while True:
                    self._receive(await websocket.receive_text())
            except WebSocketDisconnect:
                logger.info("WebXR: the page disconnected")
            finally:
                self.pages_connected -= 1

        return app

    def start(self) -> None:
        import uvicorn

        s = self.settings
        tls = {}
        if s.tls:
            page = teleop_page_dir()
            tls = {
                "ssl_certfile": s.ssl_certfile or str(page / "cert.pem"),
                "ssl_keyfile": s.ssl_keyfile or str(page / "key.pem"),
            }
        config = uvicorn.Config(
            self._app(),
            host=s.host,
            port=s.port,
            log_level="warning",
            lifespan="off",
            # A page that vanished (Wi-Fi gone) is dropped within ~7 s, so the headset can connect again.
            ws_ping_interval=PING_INTERVAL_S,
            ws_ping_timeout=PING_TIMEOUT_S,
            **tls,
        )
        self._server = uvicorn.Server(config)
        self._thread = threading.Thread(target=self._serve, name="webxr-server", daemon=True)
        self._thread.start()
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self._server.started:
            if not self._thread.is_alive() or time.monotonic() > deadline:
                self.stop()
                raise OSError(f"the WebXR server cannot listen on {s.host}:{s.port} (in use, or not an address here)")
            time.sleep(0.01)
        logger.info("WebXR: open %s in the headset's (or phone's) browser, then 'Enter AR/VR'", self.url)

    def _serve(self) -> None:
        assert self._server is not None
        try:
            asyncio.run(self._server.serve())
        except (OSError, SystemExit) as exc:  # uvicorn exits on a bind failure
            logger.error("WebXR server on %s:%s stopped: %s", self.settings.host, self.settings.port, exc)

    def stop(self) -> None:
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=STOP_TIMEOUT_S)
        self._server, self._thread = None, None
