"""The fake UR's camera server and the `wrench_act_fake_ur` LeRobot camera, over real TCP sockets on loopback."""

import socket
import threading
import time
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from lerobot.cameras.utils import make_cameras_from_configs

from wrench_act.cameras import CameraSizeMismatchError, FakeURCamera, FakeURCameraConfig, FakeURCameraError
from wrench_act.fake_ur.camera_server import ERROR_MAGIC, HEADER, IMAGE_MAGIC, FakeCameraServer
from wrench_act.fake_ur.controller import FakeURController
from wrench_act.features import CAMERA_NAMES
from wrench_act.sim.config_twin import TwinConfig

pytestmark = pytest.mark.timeout(10)

HOST = "127.0.0.31"
HEIGHT, WIDTH = 48, 64


@pytest.fixture
def controller() -> Iterator[FakeURController]:
    """A fake controller whose 500 Hz loop is not running: tests step it themselves under its lock."""
    fake = FakeURController(TwinConfig(image_height=HEIGHT, image_width=WIDTH))
    yield fake
    fake.close()


@pytest.fixture
def server(controller: FakeURController) -> Iterator[FakeCameraServer]:
    with FakeCameraServer(controller, HOST, 0) as served:
        yield served


@pytest.fixture
def make_camera(server: FakeCameraServer) -> Iterator[Callable[..., FakeURCamera]]:
    """Factory: `make_camera(camera="top", **config_fields)` -> a connected camera, disconnected at teardown."""
    cameras: list[FakeURCamera] = []

    def _make(camera: str = "top", **fields) -> FakeURCamera:
        fields = {"height": HEIGHT, "width": WIDTH, "fps": 30, **fields}
        cam = FakeURCamera(FakeURCameraConfig(host=HOST, port=server.port, camera=camera, **fields))
        cameras.append(cam)
        cam.connect()
        return cam

    yield _make
    for cam in cameras:
        if cam.is_connected:
            cam.disconnect()


def twin_render(controller: FakeURController, camera: str) -> np.ndarray:
    """What the twin backend's camera shows for the controller's current state."""
    with controller.lock:
        controller.twin.forward()
        return controller.twin.render(camera)


def move_arm(controller: FakeURController, cycles: int = 300) -> None:
    """Step the twin with a 0.1 m/s reference twist along base x (the RTDE loop's lock held, as it does)."""
    twist = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0])
    with controller.lock:
        for _ in range(cycles):
            controller.twin.step_twist(twist)


def raw_request(sock: socket.socket, line: bytes) -> tuple[bytes, int, int, bytes]:
    """Send one raw request line; (magic, height, width, payload): the image bytes or the error line."""
    sock.sendall(line)
    header = recv_exact(sock, HEADER.size)
    magic, height, width, channels = HEADER.unpack(header)
    if magic == ERROR_MAGIC:
        payload = b""
        while not payload.endswith(b"\n"):
            chunk = sock.recv(1)
            assert chunk, "the server closed the connection in the middle of an error line"
            payload += chunk
        return magic, height, width, payload
    return magic, height, width, recv_exact(sock, height * width * channels)


def recv_exact(sock: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = sock.recv(size - len(data))
        assert chunk, "the server closed the connection"
        data += chunk
    return data


def camera_threads() -> set[threading.Thread]:
    return {t for t in threading.enumerate() if t.name.startswith(("fake-ur-camera", "FakeURCamera("))}


def test_lerobot_factory_builds_the_camera_and_it_reads_rgb_images_of_the_configured_shape(
    server: FakeCameraServer,
) -> None:
    config = FakeURCameraConfig(host=HOST, port=server.port, camera="side", height=HEIGHT, width=WIDTH, fps=30)
    assert config.type == "wrench_act_fake_ur"
    cameras = make_cameras_from_configs({"side": config})
    cam = cameras["side"]
    assert isinstance(cam, FakeURCamera)
    with cam:
        assert cam.is_connected
        for image in (cam.read(), cam.async_read(timeout_ms=1000), cam.read_latest()):
            assert image.shape == (HEIGHT, WIDTH, 3)
            assert image.dtype == np.uint8
            assert image.std() > 1.0, "a blank image: the scene was not rendered"
    assert not cam.is_connected


def test_every_served_camera_shows_exactly_what_the_twin_renders_for_the_same_state(
    controller: FakeURController, make_camera: Callable[..., FakeURCamera]
) -> None:
    move_arm(controller, cycles=100)  # away from the state the server saw at start
    for name in CAMERA_NAMES:
        served = make_camera(name).read()
        np.testing.assert_array_equal(served, twin_render(controller, name), err_msg=f"camera {name!r}")


def test_wrist_image_follows_the_arm_when_it_moves(
    controller: FakeURController, make_camera: Callable[..., FakeURCamera]
) -> None:
    wrist = make_camera("wrist")
    before = wrist.read()
    tcp_before = controller.twin.tcp_pose()[:3].copy()
    move_arm(controller, cycles=300)  # about 6 cm along x
    with controller.lock:
        controller.twin.forward()
        moved_m = float(np.linalg.norm(controller.twin.tcp_pose()[:3] - tcp_before))
    assert moved_m > 0.03, f"the arm moved only {moved_m:.4f} m"
    after = wrist.read()
    changed = np.abs(after.astype(int) - before.astype(int)).max(axis=2) > 10
    assert changed.mean() > 0.01, f"only {changed.mean():.2%} of the wrist image changed after a {moved_m:.3f} m move"
    np.testing.assert_array_equal(after, twin_render(controller, "wrist"))
    # The polling thread catches up as well.
    deadline = time.monotonic() + 2.0
    while not np.array_equal(wrist.async_read(timeout_ms=1000), after):
        assert time.monotonic() < deadline, "async_read still returns the image from before the move"


def test_unknown_camera_name_is_a_clear_error_and_the_server_keeps_serving(
    server: FakeCameraServer, make_camera: Callable[..., FakeURCamera]
) -> None:
    with pytest.raises(FakeURCameraError, match=r"unknown camera 'gripper_cam'.*top, side, wrist"):
        make_camera("gripper_cam")
    # The same connection answers the next requests: an error, then an image, then another error.
    with socket.create_connection((HOST, server.port), timeout=2.0) as sock:
        magic, _, _, line = raw_request(sock, b"GET nope\n")
        assert magic == ERROR_MAGIC and b"unknown camera 'nope'" in line
        magic, height, width, image = raw_request(sock, b"GET top\n")
        assert (magic, height, width, len(image)) == (IMAGE_MAGIC, HEIGHT, WIDTH, HEIGHT * WIDTH * 3)
        magic, _, _, line = raw_request(sock, b"HELLO\n")
        assert magic == ERROR_MAGIC and b"malformed request" in line
    # And other clients are still served.
    assert make_camera("top").read().shape == (HEIGHT, WIDTH, 3)


def test_size_mismatch_between_config_and_server_is_a_clear_error(
    make_camera: Callable[..., FakeURCamera],
) -> None:
    with pytest.raises(CameraSizeMismatchError, match=r"serves 48x64 .* asks for 240x320.*image_height/image_width"):
        make_camera("top", height=240, width=320)
    adopted = make_camera("top", height=None, width=None)
    assert (adopted.height, adopted.width) == (HEIGHT, WIDTH)


def test_camera_with_no_server_is_a_clear_connection_error(server: FakeCameraServer) -> None:
    port = server.port
    server.close()
    cam = FakeURCamera(FakeURCameraConfig(host=HOST, port=port, height=HEIGHT, width=WIDTH, timeout_s=0.5))
    with pytest.raises(ConnectionError, match=r"cannot reach a fake UR camera server at 127\.0\.0\.31"):
        cam.connect()
    assert not cam.is_connected


def test_rendering_runs_without_the_controller_lock(
    controller: FakeURController, server: FakeCameraServer, make_camera: Callable[..., FakeURCamera]
) -> None:
    lock_free_while_rendering: list[bool] = []
    render = server._render

    def render_and_probe(*args):
        probe = threading.Thread(target=lambda: lock_free_while_rendering.append(try_lock()))
        probe.start()
        probe.join(timeout=2.0)
        return render(*args)

    def try_lock() -> bool:
        acquired = controller.lock.acquire(timeout=0.5)
        if acquired:
            controller.lock.release()
        return acquired

    server._render = render_and_probe
    make_camera("wrist").read()
    assert lock_free_while_rendering and all(lock_free_while_rendering)


def test_close_ends_every_server_and_camera_thread(controller: FakeURController) -> None:
    before = camera_threads()
    server = FakeCameraServer(controller, HOST, 0).start()
    cam = FakeURCamera(FakeURCameraConfig(host=HOST, port=server.port, camera="top", height=HEIGHT, width=WIDTH))
    cam.connect()
    idle_client = socket.create_connection((HOST, server.port), timeout=2.0)  # connected, never sends
    cam.async_read(timeout_ms=1000)
    assert len(camera_threads() - before) >= 4  # render, accept, two clients; the camera's poller
    started_s = time.monotonic()
    cam.disconnect()
    server.close()
    assert time.monotonic() - started_s < 3.0
    assert not cam.is_connected
    assert not [t.name for t in camera_threads() - before if t.is_alive()]
    with pytest.raises(OSError):
        socket.create_connection((HOST, server.port), timeout=0.5).close()
    assert idle_client.recv(1) == b""  # the server dropped it
    idle_client.close()
    server.close()  # idempotent


def test_a_device_camera_read_returns_the_newest_frame_without_waiting_for_the_next(make_camera) -> None:
    """The robot's cameras never gate LeRobot's loop: at 5 fps, ten reads in a row take far less than one frame
    period (200 ms), where waiting for each next frame would take about 2 s."""
    from wrench_act.backends import DeviceCamera

    camera = DeviceCamera(make_camera("top", fps=5))
    first = camera.read()
    start = time.monotonic()
    frames = [camera.read() for _ in range(10)]
    took_s = time.monotonic() - start
    assert took_s < 0.05, f"ten reads took {took_s * 1e3:.0f} ms at 5 fps"
    assert all(frame.shape == (HEIGHT, WIDTH, 3) for frame in [first, *frames])
