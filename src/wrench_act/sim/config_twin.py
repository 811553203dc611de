"""Data-only configuration of the MuJoCo twin."""

import math
from dataclasses import dataclass, field, replace

from wrench_act.arm.interface import ForceModeSettings
from wrench_act.choices import TwinClock
from wrench_act.sim.force_mode_controller import AdmittanceParams


@dataclass
class TwinPhysics:
    """Simulation internals a user rarely touches."""

    # "lockstep": each command is held for `control_period_s` of simulated time, however long the caller takes
    # (recording, lerobot-eval). "wall": simulated time follows the wall clock, the held command running on while
    # the caller is slow, as a real arm does (rollouts, so timing means the same as on hardware).
    clock: TwinClock = "lockstep"
    # Render the cameras in a thread of their own while the caller's step runs; each observation then shows the
    # previous observation's state (one control period of camera latency), deterministically. Off: the current
    # state, rendered on the caller's critical path. Rollouts turn it on, as real cameras stream on their own.
    render_in_background: bool = False
    # Policy / teleoperation period (s): in lockstep each command is held for this long (50 Hz).
    control_period_s: float = 0.02
    # Force-mode inner loop period (s); one physics step per cycle, 500 Hz as on the UR5e.
    inner_period_s: float = 0.002
    # Joint position servo gains (Nm/rad, Nms/rad) for the six arm joints: the UR5e's stiff joint control.
    servo_kp: tuple[float, ...] = (30000.0, 30000.0, 15000.0, 3000.0, 3000.0, 3000.0)
    servo_kv: tuple[float, ...] = (800.0, 800.0, 400.0, 60.0, 60.0, 60.0)
    admittance: AdmittanceParams = field(default_factory=AdmittanceParams)
    # Standard deviation of the F/T sensor noise (N, Nm); the Axia80 resolves about 0.03 N.
    ft_noise_force_n: float = 0.05
    ft_noise_torque_nm: float = 0.002
    # Simulated time the arm rests in force mode at the start of each episode, before time zero (s).
    settle_time_s: float = 0.2
    # The scripted person resets the scene when lerobot-record announces the next episode ("Recording episode
    # N", `sim/episode_announcements.py`). A caller that never announces gets the reset after a wall-clock pause
    # in the command stream this long (s), as while an episode is saved (a slow loop step stays under 0.15 s
    # here). Only an episode older than `scene_reset_min_episode_s` of simulated time is reset. Twin only.
    scene_reset_gap_s: float = 0.3
    scene_reset_min_episode_s: float = 1.0

    # Fault injection: the link to the twin drops after this much simulated time in total (s), as a pulled
    # Ethernet cable would; force mode then stops and every further call raises. None: never.
    link_drop_after_s: float | None = None

    def __post_init__(self) -> None:
        if self.clock not in ("lockstep", "wall"):
            raise ValueError(f"twin clock must be 'lockstep' or 'wall', got {self.clock!r}")
        ratio = self.control_period_s / self.inner_period_s
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise ValueError(
                f"control_period_s ({self.control_period_s}) must be a whole multiple of "
                f"inner_period_s ({self.inner_period_s})"
            )
        if len(self.servo_kp) != 6 or len(self.servo_kv) != 6:
            raise ValueError("servo_kp and servo_kv need one gain per arm joint (6)")


@dataclass
class TwinConfig:
    """What the twin simulates: task, physics, emulated controller and cameras."""

    task: str = "peg_insertion"
    # Seed of the first episode; episode k uses seed + k.
    seed: int = 0
    # Camera images (pixels).
    image_height: int = 240
    image_width: int = 320
    force_mode: ForceModeSettings = field(default_factory=ForceModeSettings)
    physics: TwinPhysics = field(default_factory=TwinPhysics)

    def __post_init__(self) -> None:
        if self.image_height < 16 or self.image_width < 16:
            raise ValueError(f"camera images must be at least 16x16 pixels, got {self.image_height}x{self.image_width}")


def self_reset_physics() -> TwinPhysics:
    """The default physics for a caller that starts every episode itself (a generator, a benchmark): no pause of
    the caller, however long on a loaded machine, is read as the next episode's start."""
    return replace(TwinPhysics(), scene_reset_gap_s=math.inf)
