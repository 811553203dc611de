"""The twin leader UR5e: it mirrors the follower's TCP pose and its F/T handle reads the scripted person's push.

The leader's servoL tracking is idealised (the leader TCP is exactly at the commanded pose) and the handle is
massless, so the leader F/T reads exactly the wrench the person applies, plus sensor noise.
"""

import numpy as np

from wrench_act.arm.interface import ArmState, HandleCalibration
from wrench_act.errors import ArmNotConnectedError
from wrench_act.sim import registry
from wrench_act.sim.follower_arm import TwinFollowerArm
from wrench_act.sim.operators import OperatorInput, ScriptedOperator, make_operator

# The handle sensor's noise stream is seeded apart from the scene's (seed + this), so the two never coincide.
SENSOR_NOISE_SEED_OFFSET = 7919


class TwinLeaderArm:
    """Simulated leader arm (a `LeaderArm`) with a scripted person on its handle."""

    # The twin's handle is massless: its sensor reads the person's wrench alone.
    requires_handle_calibration = False

    def __init__(self, task: str, twin_id: str = "default", seed: int = 0, ft_noise_force_n: float = 0.05) -> None:
        self.task = task
        self.twin_id = twin_id
        self.seed = seed
        self.ft_noise_force_n = ft_noise_force_n
        self.operator: ScriptedOperator | None = None
        self._pose = np.zeros(6)
        self._twist = np.zeros(6)
        self._episode = -1
        self._follower_state: ArmState | None = None

    @property
    def is_connected(self) -> bool:
        return self.operator is not None

    def connect(self) -> None:
        self.operator = make_operator(self.task, seed=self.seed)
        self._rng = np.random.default_rng(self.seed + SENSOR_NOISE_SEED_OFFSET)
        registry.register_operator(self.twin_id)

    def identify_handle(self) -> HandleCalibration:
        """A massless handle on an unbiased sensor: nothing to identify."""
        return HandleCalibration(0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def start_mirroring(self, handle: HandleCalibration | None) -> None:
        """The twin leader mirrors from its first `servo_to_pose`; it needs no alignment move."""

    def follower(self) -> TwinFollowerArm:
        """The follower this leader is paired with (lerobot-record connects the teleoperator first)."""
        return registry.find_follower(self.twin_id)

    def read_follower_state(self) -> ArmState:
        """The follower's state, as the leader reads it from the follower controller (kept for `read_state`)."""
        self._follower_state = self.follower().read_state()
        return self._follower_state

    def servo_to_pose(self, tcp_pose: np.ndarray) -> None:
        self._pose = np.asarray(tcp_pose, dtype=float).copy()

    def read_state(self) -> ArmState:
        """Leader state; its F/T reading is the person's hand wrench given what they see and feel now."""
        if self.operator is None:
            raise ArmNotConnectedError("the twin leader is not connected; call connect() first")
        follower = self.follower()
        twin = follower.twin
        if twin.episode_index != self._episode:
            self._episode = twin.episode_index
            self.operator.new_episode(twin.scene_seed)
            if twin.scene_seed is not None:
                self._rng = np.random.default_rng(twin.scene_seed + SENSOR_NOISE_SEED_OFFSET)
        state = self._follower_state if self._follower_state is not None else follower.read_state()
        self._follower_state = None
        self._twist = state.tcp_twist
        obs = OperatorInput(
            time_s=twin.time_s,
            tcp_pose=self._pose,
            tcp_twist=self._twist,
            tcp_wrench=state.tcp_wrench,
            gripper_pos=state.gripper_pos,
            goal=twin.goal(),
        )
        hand_wrench, gripper = self.operator.act(obs)
        noise = np.zeros(6)
        noise[:3] = self.ft_noise_force_n * self._rng.standard_normal(3)
        return ArmState(
            time_s=twin.time_s,
            tcp_pose=self._pose.copy(),
            tcp_twist=self._twist.copy(),
            tcp_wrench=hand_wrench + noise,
            gripper_pos=gripper,
        )

    def stop(self) -> None:
        """The simulated leader holds no motion of its own: nothing to stop."""

    def disconnect(self) -> None:
        registry.unregister_operator(self.twin_id)
        self.operator = None
