"""A real VR controller (Quest 3 browser, or a phone) as the `ur5e_vr_pose` pose source.

The WebXR page streams the controller (`webxr_stream.py`); `control/vr_clutch.py` turns it into a clutched,
scaled, clamped and rate-limited TCP target in the follower's base frame. What this module adds is time:

- a stream older than `hold_s` holds the last target; older than that, `read_target` waits for the stream,
  so the follower gets no new target and its own watchdog releases the arm to zero wrench plus damping;
- when the stream comes back, the target restarts from where the follower is now (it may have drifted while
  damped), with the clutch released, so nothing jumps;
- no stream for `lost_timeout_s` is a `TeleopStreamLostError`.

The target starts at the follower's measured TCP pose, read from the twin in this process or, for a real
follower, from its controller over RTDE (`follower_ip`), and restarts there when the twin resets its scene.
"""

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from wrench_act.control.vr_clutch import ClutchedPoseTarget, ControllerSample, VRPoseSettings, calibration_yaw
from wrench_act.drivers.webxr_stream import WebXRPoseServer, WebXRServerSettings
from wrench_act.errors import ArmNotConnectedError, TeleopStreamLostError

logger = logging.getLogger(__name__)


@dataclass
class WebXRSettings:
    """The headset backend of `ur5e_vr_pose`: server, stream timing (s) and the controller-to-target mapping."""

    server: WebXRServerSettings = field(default_factory=WebXRServerSettings)
    mapping: VRPoseSettings = field(default_factory=VRPoseSettings)
    # A sample older than this (s) holds the last target; then the follower's watchdog releases it to damping.
    hold_s: float = 0.2
    # No sample for this long (s) ends teleoperation with an error.
    lost_timeout_s: float = 30.0
    # Calibration waits this long (s) for the operator's motion along the robot's +x.
    calibration_timeout_s: float = 120.0

    def __post_init__(self) -> None:
        for name in ("hold_s", "lost_timeout_s", "calibration_timeout_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"webxr.{name} must be a positive number of seconds, got {value}")


@dataclass
class FollowerPose:
    """Where the follower is: `tcp_pose()` (6,: m, rotation vector rad, base frame) and an episode counter that
    changes when its scene is reset (a real arm's stays 0)."""

    tcp_pose: Callable[[], np.ndarray]
    episode: Callable[[], int] = lambda: 0
    close: Callable[[], None] = lambda: None


def ur_rtde_follower_pose(follower_ip: str) -> FollowerPose:
    import rtde_receive

    receive = rtde_receive.RTDEReceiveInterface(follower_ip, 50.0)
    return FollowerPose(
        tcp_pose=lambda: np.asarray(receive.getActualTCPPose(), dtype=float), close=receive.disconnect
    )


class WebXRController:
    """Pose targets (m, rotation vector rad, base frame) and a gripper command from a WebXR controller."""

    def __init__(self, settings: WebXRSettings, follower: Callable[[], FollowerPose]) -> None:
        self.settings = settings
        self._make_follower = follower
        self.follower: FollowerPose | None = None
        self.server: WebXRPoseServer | None = None
        self.target: ClutchedPoseTarget | None = None
        self._episode = 0
        self._anchored = False  # the target starts from the follower's measured pose at the next read
        self.releases = 0  # how often a stale stream released the arm to damping

    @property
    def is_connected(self) -> bool:
        return self.server is not None

    def connect(self) -> None:
        self.follower = self._make_follower()
        self.server = WebXRPoseServer(self.settings.server)
        try:
            self.server.start()
        except Exception:
            self.server = None
            self.follower.close()
            raise

    def calibrate(self, announce: Callable[[str], None] = print) -> float:
        """Measure the yaw (rad) of the robot's +x axis in the headset's frame: the operator holds the grip button
        and moves the controller along +x. Retries a too short or vertical motion until `calibration_timeout_s`."""
        server = self._require()
        s = self.settings
        announce(
            f"VR calibration: open {server.url} in the headset's browser and enter VR. Then hold the grip "
            f"(squeeze) button, move the controller straight along the robot's +x axis by at least "
            f"{s.mapping.calibration_min_travel_m * 100:.0f} cm, and release."
        )
        deadline = time.monotonic() + s.calibration_timeout_s
        since, start = 0.0, None
        while True:
            sample = server.wait_for_sample(since, max(0.0, deadline - time.monotonic()))
            if sample is None:
                raise TeleopStreamLostError(
                    f"VR calibration: no complete motion within {s.calibration_timeout_s:.0f} s "
                    f"({server.samples_received} controller samples received from {server.url})"
                )
            since = sample.received_s
            if sample.clutch:
                start = start if start is not None else sample
                end = sample
                continue
            if start is None:
                continue
            try:
                yaw = calibration_yaw(start.position_m, end.position_m, s.mapping.calibration_min_travel_m)
            except ValueError as exc:
                announce(f"VR calibration: {exc}; try again")
                start = None
                continue
            announce(f"VR calibration done: the robot's +x is at yaw {np.degrees(yaw):+.1f} deg in the headset's frame")
            return yaw

    def start(self, yaw_rad: float) -> None:
        """Begin teleoperation with a calibration yaw (rad); the first target is the follower's pose then (the
        follower may connect after this: lerobot-record connects the teleoperator first)."""
        server = self._require()
        self.target = ClutchedPoseTarget(self.settings.mapping, yaw_rad)
        self._anchored = False
        if server.latest() is None:
            logger.warning("VR: waiting for the headset; open %s in its browser and enter VR", server.url)
            self._wait_for_stream(server, None, count_release=False)

    def read_target(self) -> tuple[np.ndarray, float]:
        """The pose target (6,) and gripper command (0 open, 1 closed) now."""
        server, follower, target = self._require(), self._require_follower(), self.target
        if target is None:
            raise ArmNotConnectedError(
                "ur5e_vr_pose has no calibration yet: run lerobot-calibrate --teleop.type=ur5e_vr_pose "
                "--teleop.backend=webxr (or connect with calibrate=True)"
            )
        now = time.monotonic()
        sample = server.latest()
        if sample is None or now - sample.received_s > self.settings.hold_s:
            sample = self._wait_for_stream(server, sample)
            self._anchored = False
            now = time.monotonic()
        episode = follower.episode()
        if not self._anchored or episode != self._episode:
            target.reset(follower.tcp_pose())
            self._episode, self._anchored = episode, True
        pose = target.update(sample, now)
        return pose, 1.0 if sample.gripper_closed else 0.0

    def _wait_for_stream(
        self, server: WebXRPoseServer, last: ControllerSample | None, count_release: bool = True
    ) -> ControllerSample:
        """Block until a fresh sample: meanwhile the follower gets no target and its watchdog damps the arm."""
        s = self.settings
        if count_release:
            self.releases += 1
            age = "no sample yet" if last is None else f"last sample {time.monotonic() - last.received_s:.2f} s ago"
            logger.warning("VR stream stale (%s): the arm is released to damping until it resumes", age)
        sample = server.wait_for_sample(last.received_s if last is not None else 0.0, s.lost_timeout_s)
        if sample is None:
            raise TeleopStreamLostError(
                f"the VR controller stream from {server.url} stopped for {s.lost_timeout_s:.0f} s "
                f"(webxr.lost_timeout_s); {server.samples_received} samples were received before"
            )
        logger.info("VR stream on: the target starts at the follower's pose")
        return sample

    def disconnect(self) -> None:
        if self.server is not None:
            self.server.stop()
        if self.follower is not None:
            self.follower.close()
        self.server, self.follower, self.target = None, None, None

    def _require(self) -> WebXRPoseServer:
        if self.server is None:
            raise ArmNotConnectedError("the WebXR controller is not connected; call connect() first")
        return self.server

    def _require_follower(self) -> FollowerPose:
        if self.follower is None:
            raise ArmNotConnectedError("the WebXR controller is not connected; call connect() first")
        return self.follower
