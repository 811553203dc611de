"""The scripted person at a fake leader's handle: they watch the follower's scene and push the leader's Axia80.

The leader fake runs this in a thread. At `rate_hz` it asks the follower fake what the person sees and feels
(`fake state` on the follower's dashboard: follower TCP pose, twist, F/T, the scene's goal), lets the task's
scripted operator decide the hand wrench (base frame at the TCP, N, Nm) and the gripper command, and turns the
wrench into what the leader's handle sensor reads: the load on the sensor, in the sensor frame, about its origin.
The gripper command is the leader's tool digital input (held = close).

The hand holds the handle through a grip (`HandGrip`, a spring-damper, 1,000 N/m by default): at each decision it
places itself where the grip pushes the intended force at the handle's pose then, and holds still until the next;
between decisions the sensor reads what the grip pushes as the handle moves (at the Net F/T's rate). So the
handle's own motion, the leader mirroring the follower, feeds back into the push, as with a real hand. Torques
pass as intended.

The person keeps their hands off the handle until the follower is in force mode (so the leader's tare on connect
sees an untouched handle), then starts an episode on a freshly reset scene. Between episodes they reset the
follower's scene, as a person resets the cell: after a success held for `hold_after_success_s`, or at the task's
time limit.
"""

import json
import logging
import socket
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from wrench_act.fake_ur.controller import FakeURController
from wrench_act.fake_ur.handle import HandGrip
from wrench_act.sim.operators import OperatorInput, make_operator
from wrench_act.spatial import cross3

logger = logging.getLogger(__name__)

DASHBOARD_PORT = 29999


@dataclass
class PersonSettings:
    follower_host: str
    task: str = "peg_insertion"
    seed: int = 0
    rate_hz: float = 100.0
    hold_after_success_s: float = 0.5
    # Bit of actual_digital_input_bits the person's gripper button drives (16 = tool digital input 0).
    gripper_input_bit: int = 16
    # How the hand holds the handle.
    grip: HandGrip = field(default_factory=HandGrip)


def hand_wrench_to_sensor(leader: FakeURController, hand_wrench: np.ndarray) -> np.ndarray:
    """A hand wrench (6,) (base frame at the leader TCP; N, Nm) as the leader's handle sensor reads it: the load on
    the sensor, in the sensor frame, about the sensor origin (the twin's `ft_sensor` site)."""
    with leader.lock:
        twin = leader.twin
        twin.forward()
        p_sensor, r_sensor = twin.ft_sensor_pose()
        p_tcp = twin.tcp_pose_matrix()[0].copy()
    force, torque_tcp = hand_wrench[:3], hand_wrench[3:]
    torque_sensor = torque_tcp + cross3(p_tcp - p_sensor, force)
    return np.concatenate([r_sensor.T @ force, r_sensor.T @ torque_sensor])


class ScriptedPerson:
    """Drives one leader fake's handle sensor and gripper button from the follower fake's scene."""

    def __init__(self, leader: FakeURController, settings: PersonSettings) -> None:
        self.leader, self.settings = leader, settings
        self.operator = make_operator(settings.task, seed=settings.seed)
        self._hand_position: np.ndarray | None = None  # where the hand holds still (m, base); None: hands off
        self._hand_torque = np.zeros(3)  # the torque the hand applies (Nm, base frame at the TCP)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._episode = None
        self._success_since_s: float | None = None
        self._stream = None
        self._started = False  # the follower went into force mode and the first episode began

    def sensor_wrench(self) -> np.ndarray:
        """What the leader's handle sensor reads now (N, Nm, sensor frame): the FakeNetFT's source."""
        with self._lock:
            hand, torque = self._hand_position, self._hand_torque.copy()
        if hand is None:
            return np.zeros(6)
        position, velocity = self._handle_motion()
        force = self.settings.grip.force(hand, position, velocity)
        return self._to_sensor(np.concatenate([force, torque]))

    def _handle_motion(self) -> tuple[np.ndarray, np.ndarray]:
        """The leader TCP's position (m) and velocity (m/s), base frame: where the hand grips the handle."""
        with self.leader.lock:
            twin = self.leader.twin
            twin.forward()
            return twin.tcp_pose_matrix()[0].copy(), twin.tcp_twist()[:3].copy()

    def _hold(self, hand_wrench: np.ndarray) -> None:
        """Place the hand where its grip pushes `hand_wrench`'s force (N) at the handle now, and hold still."""
        position, velocity = self._handle_motion()
        grip = self.settings.grip
        hand = position + (hand_wrench[:3] + grip.damping_ns_m * velocity) / grip.stiffness_n_m
        with self._lock:
            self._hand_position, self._hand_torque = hand, hand_wrench[3:].copy()

    def _let_go(self) -> None:
        with self._lock:
            self._hand_position = None

    def start(self) -> "ScriptedPerson":
        self._thread = threading.Thread(target=self._run, name="scripted-person", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._disconnect()

    def _ask(self, command: str) -> str:
        if self._stream is None:
            sock = socket.create_connection((self.settings.follower_host, DASHBOARD_PORT), timeout=1.0)
            self._stream = sock.makefile("rw", newline="\n")
            self._stream.readline()  # banner
        self._stream.write(command + "\n")
        self._stream.flush()
        return self._stream.readline().strip()

    def _disconnect(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None

    def _run(self) -> None:
        period_s = 1.0 / self.settings.rate_hz
        while not self._stop.wait(period_s):
            try:
                reply = self._ask("fake state")
            except OSError:
                self._disconnect()  # the follower fake is not up (yet): hands off the handle
                self._let_go()
                continue
            if not reply.startswith("fake: {"):
                continue
            self._step(json.loads(reply[len("fake: ") :]))

    def _step(self, state: dict) -> None:
        if not state["force_mode"]:
            self._started = False
            self._let_go()
            self._press_gripper_button(False)
            return
        if not self._started:
            self._started = True
            self._ask(f"fake reset {self.settings.seed}")
            return
        if state["episode"] != self._episode:
            self._episode, self._success_since_s = state["episode"], None
            self.operator.new_episode(state.get("scene_seed"))
        goal = {k: np.asarray(v) for k, v in state["goal"].items()}
        obs = OperatorInput(
            time_s=state["time_s"],
            tcp_pose=np.asarray(state["tcp_pose"]),
            tcp_twist=np.asarray(state["tcp_twist"]),
            tcp_wrench=np.asarray(state["tcp_wrench"]),
            gripper_pos=float(state["gripper_pos"]),
            goal=goal,
        )
        hand_wrench, gripper = self.operator.act(obs)
        self._hold(np.asarray(hand_wrench, dtype=float))
        self._press_gripper_button(gripper > 0.5)
        self._maybe_reset_scene(state)

    def _to_sensor(self, hand_wrench: np.ndarray) -> np.ndarray:
        return hand_wrench_to_sensor(self.leader, hand_wrench)

    def _press_gripper_button(self, pressed: bool) -> None:
        bit = 1 << self.settings.gripper_input_bit
        with self.leader.lock:
            bits = self.leader.digital_input_bits
            self.leader.digital_input_bits = (bits | bit) if pressed else (bits & ~bit)

    def _maybe_reset_scene(self, state: dict) -> None:
        now = time.monotonic()
        if state["success"]:
            self._success_since_s = self._success_since_s or now
        else:
            self._success_since_s = None
        held = self._success_since_s is not None and now - self._success_since_s >= self.settings.hold_after_success_s
        if held or state["time_s"] >= state["time_limit_s"]:
            seed = self.settings.seed + state["episode"] + 1
            logger.info(
                "person: episode %d %s; resetting the scene (seed %d)",
                state["episode"],
                "succeeded" if held else "timed out",
                seed,
            )
            self._ask(f"fake reset {seed}")
