"""The twin as a `FollowerArm` that can reset its own scene: force mode on the simulated follower UR5e.

Lockstep clock (default): each `command_wrench` holds the new target for one control period (10 force-mode
cycles at 500 Hz) and advances the simulation by that much, so a 50 Hz caller sees simulated time advance 20 ms per
call. Wall clock (`physics.clock="wall"`): every call first advances the simulation by the wall time since the
last one, the held target running meanwhile, as on the real arm.
"""

import functools
import threading
import time
from collections.abc import Callable
from typing import ParamSpec, TypeVar

import numpy as np

from wrench_act.arm.interface import ArmState
from wrench_act.control.command_loop import CommandLoop, make_command_loop
from wrench_act.control.impedance import ImpedanceGains
from wrench_act.control.wrench_law import WrenchLawGains
from wrench_act.errors import ArmConnectionLostError, ArmNotConnectedError, InvalidWrenchError, SafetyFaultError
from wrench_act.safety import ContactForceLimitError, SafetyLimits
from wrench_act.sim import registry
from wrench_act.sim.config_twin import TwinConfig
from wrench_act.sim.episode_announcements import EpisodeAnnouncements
from wrench_act.sim.twin import Ur5eTwin
from wrench_act.spatial import unwrap_rotvec

# Simulated time force mode runs on zero wrench when stopping, as forceModeStop's stopl brings the arm to rest (s).
STOP_SETTLE_S = 0.2

P = ParamSpec("P")
R = TypeVar("R")


def _one_caller_at_a_time(method: Callable[P, R]) -> Callable[P, R]:
    """The simulation is one MuJoCo state that every call advances or reads, as the real arm is one controller:
    calls from several threads (a record loop and a monitor) take turns, as the real driver's do."""

    @functools.wraps(method)
    def serialised(self, *args: P.args, **kwargs: P.kwargs) -> R:
        with self._lock:
            return method(self, *args, **kwargs)

    return serialised


class TwinFollowerArm:
    """Simulated follower in force mode; every cycle's wrench comes from the command loop's `tick` (wrench or pose
    action space), so it has passed the safety layer."""

    def __init__(
        self,
        config: TwinConfig,
        limits: SafetyLimits,
        gains: WrenchLawGains,
        twin_id: str = "default",
        action_space: str = "wrench",
        impedance: ImpedanceGains | None = None,
    ) -> None:
        self.config = config
        self.twin_id = twin_id
        self.action_space = action_space
        self.loop: CommandLoop = make_command_loop(action_space, limits, gains, impedance)
        self.twin: Ur5eTwin | None = None
        self._last_command_wall_s: float | None = None
        self._rotvec_ref: np.ndarray | None = None
        self._total_time_s = 0.0
        self._link_lost = False
        self._fault: SafetyFaultError | None = None  # latched until the next scene (a protective stop)
        self._simulated_to_wall_s: float | None = None  # wall clock: the monotonic time the simulation has reached
        self._announcements = EpisodeAnnouncements()  # lerobot-record's "Recording episode N" lines
        self._lock = threading.RLock()

    @property
    def is_connected(self) -> bool:
        return self.twin is not None

    @_one_caller_at_a_time
    def connect(self) -> None:
        self.twin = Ur5eTwin(self.config)
        self.reset_scene(self.config.seed)
        registry.register_follower(self.twin_id, self)
        self._announcements.install()

    def _require(self) -> Ur5eTwin:
        if self.twin is None:
            raise ArmNotConnectedError("the twin follower is not connected; call connect() first")
        drop_after = self.config.physics.link_drop_after_s
        if not self._link_lost and drop_after is not None and self._total_time_s >= drop_after:
            self._link_lost = True
            # What the controller does when its client vanishes: its watchdog ends force mode.
            self.loop.clear()
            for _ in range(round(STOP_SETTLE_S / self.config.physics.inner_period_s)):
                self.twin.step(self.loop.tick)
        if self._fault is not None:
            raise self._fault
        if self._link_lost:
            raise ArmConnectionLostError(
                f"lost the link to the follower after {self._total_time_s:.2f} s; force mode was stopped by the "
                "controller watchdog and the arm is at rest"
            )
        return self.twin

    @_one_caller_at_a_time
    def reset_scene(self, seed: int | None = None) -> None:
        """New episode: the scene is re-randomised and force mode re-entered at rest holding zero wrench."""
        self._fault = None  # a person clears the stop when they reset the cell
        twin = self._require()
        twin.reset(seed)
        self.loop.clear()
        self._last_command_wall_s = None
        self._rotvec_ref = None
        self._simulated_to_wall_s = None

    @_one_caller_at_a_time
    def read_state(self) -> ArmState:
        twin = self._require()
        physics = self.config.physics
        announced = self._announcements.take()
        if registry.has_operator(self.twin_id) and twin.time_s >= physics.scene_reset_min_episode_s:
            # The scripted person resets the scene when lerobot-record starts the next episode. Other callers
            # get the same when their loop pauses for longer than scene_reset_gap_s (an episode being saved).
            # Without a person at the leader (a policy rollout) nothing resets, however long the policy takes.
            paused = (
                not self._announcements.seen
                and self._last_command_wall_s is not None
                and time.monotonic() - self._last_command_wall_s > physics.scene_reset_gap_s
            )
            if announced or paused:
                self.reset_scene(self.config.seed + twin.episode_index + 1)
        self._follow_wall_clock()
        twin.forward()
        pose = twin.tcp_pose()
        pose[3:] = unwrap_rotvec(pose[3:], self._rotvec_ref)
        self._rotvec_ref = pose[3:].copy()
        return ArmState(
            time_s=twin.time_s,
            tcp_pose=pose,
            tcp_twist=twin.tcp_twist(),
            tcp_wrench=twin.measured_wrench.copy(),
            gripper_pos=twin.gripper_pos(),
            commanded_wrench=self.loop.last_command.copy(),
            watchdog_tripped=self.loop.last_report.watchdog_tripped,
        )

    def command_wrench(self, wrench: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._command("wrench", wrench, gripper_pos)

    def command_pose(self, tcp_pose: np.ndarray, gripper_pos: float) -> np.ndarray:
        return self._command("pose", tcp_pose, gripper_pos)

    @_one_caller_at_a_time
    def _command(self, space: str, target: np.ndarray, gripper_pos: float) -> np.ndarray:
        """Hold `target` of action space `space` for one control period while the 500 Hz loop runs."""
        twin = self._require()
        if self.action_space != space:
            self.loop.clear()  # bad input still leaves the arm safe: nothing is held
            raise ValueError(f"this follower runs the {self.action_space!r} action space, not {space!r}")
        if not np.isfinite(gripper_pos):
            self.loop.clear()
            raise InvalidWrenchError(f"non-finite gripper command {gripper_pos}; holding zero wrench")
        self._follow_wall_clock()
        accepted = self.loop.set_target(target, twin.time_s)
        twin.set_gripper(gripper_pos)
        if self.config.physics.clock == "lockstep":
            self.advance(self.config.physics.control_period_s)
        self._last_command_wall_s = time.monotonic()
        return accepted

    def _follow_wall_clock(self) -> None:
        """Wall clock: simulate, on the held target, the whole force-mode cycles the wall clock has run since the
        last call (the first call of an episode starts the clock)."""
        if self.config.physics.clock != "wall":
            return
        now_s, inner_s = time.monotonic(), self.config.physics.inner_period_s
        if self._simulated_to_wall_s is None:
            self._simulated_to_wall_s = now_s
            return
        cycles = int((now_s - self._simulated_to_wall_s) / inner_s)
        if cycles > 0:
            self.advance(cycles * inner_s)
            self._simulated_to_wall_s += cycles * inner_s

    @_one_caller_at_a_time
    def clear_target(self) -> None:
        self.loop.clear()

    @_one_caller_at_a_time
    def render(self, camera: str) -> np.ndarray:
        """Camera `camera`'s image of the scene now (RGB uint8, image_height x image_width x 3)."""
        return self._require().render(camera)

    @_one_caller_at_a_time
    def advance(self, duration_s: float) -> None:
        """Let `duration_s` of simulated time pass, the force-mode loop running on whatever target is held."""
        twin = self._require()
        for _ in range(round(duration_s / self.config.physics.inner_period_s)):
            twin.step(self.loop.tick)
            try:
                self.loop.check_contact(twin.measured_wrench, twin.time_s)
            except ContactForceLimitError as exc:
                fault = ContactForceLimitError(f"{exc}; force mode stopped")
                self._stop_on_fault(fault)
                raise fault from None
        self._total_time_s += duration_s

    def _stop_on_fault(self, fault: SafetyFaultError) -> None:
        """Force mode stops as on the robot: zero target, damped to rest, the fault latched until the next scene."""
        self.loop.clear()
        for _ in range(round(STOP_SETTLE_S / self.config.physics.inner_period_s)):
            self.twin.step(self.loop.tick)
        self._fault = fault

    @_one_caller_at_a_time
    def stop(self) -> None:
        """Leave force mode: zero target and let the damping bring the arm to rest (as forceModeStop + stopl)."""
        if self.twin is None or self._link_lost or self._fault is not None:  # a fault has stopped it already
            return
        self.loop.clear()
        self.advance(STOP_SETTLE_S)
        self.twin.force_mode.reset()

    @_one_caller_at_a_time
    def disconnect(self) -> None:
        if self.twin is None:
            return
        self.stop()
        self._announcements.remove()
        registry.unregister_follower(self.twin_id, self)
        self.twin.close()
        self.twin = None
