"""The twin's VR controller: a scripted person points at TCP pose targets while watching the follower."""

import numpy as np

from wrench_act.errors import ArmNotConnectedError
from wrench_act.sim import registry
from wrench_act.sim.operators import OperatorInput, ScriptedPoseOperator, make_vr_operator


class TwinVRController:
    """Pose targets (m, rotation vector rad, base frame) from the scripted VR operator of `task`."""

    def __init__(self, task: str, twin_id: str = "default", seed: int = 0) -> None:
        self.task, self.twin_id, self.seed = task, twin_id, seed
        self.operator: ScriptedPoseOperator | None = None
        self._episode = -1

    @property
    def is_connected(self) -> bool:
        return self.operator is not None

    def connect(self) -> None:
        self.operator = make_vr_operator(self.task, seed=self.seed)
        registry.register_operator(self.twin_id)

    def read_target(self) -> tuple[np.ndarray, float]:
        """The pose target (6,) and gripper command the person gives now."""
        if self.operator is None:
            raise ArmNotConnectedError("the twin VR controller is not connected; call connect() first")
        follower = registry.find_follower(self.twin_id)
        twin = follower.twin
        if twin.episode_index != self._episode:
            self._episode = twin.episode_index
            self.operator.new_episode(twin.scene_seed)
        state = follower.read_state()
        obs = OperatorInput(
            twin.time_s, state.tcp_pose, state.tcp_twist, state.tcp_wrench, state.gripper_pos, twin.goal()
        )
        return self.operator.act(obs)

    def disconnect(self) -> None:
        registry.unregister_operator(self.twin_id)
        self.operator = None
